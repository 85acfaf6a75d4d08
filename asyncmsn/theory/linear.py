"""Linear stability of the sampled spring law: closed forms the simulator is checked against.

Robot ``i`` (double integrator, unit mass) applies

    u_i = -Σ_j k (d_ij - c) ê_ij - k_v v_i,   p_ij = p_i - p_j, d_ij = |p_ij|, ê_ij = p_ij / d_ij.

Linearised about a configuration with its graph held fixed, ``u = -K x - k_v v`` where ``x`` and
``v`` are the displacement and velocity stacked robot by robot, ``(x_0, y_0, x_1, y_1, ...)``
(metres and m/s), and ``K`` (2n × 2n, 1/s²) is the tangent stiffness ``-∂F/∂p`` of the spring
forces: per edge the 2 × 2 block

    S = k [ê êᵀ + (1 - c/d) (I - ê êᵀ)]

assembled like a graph Laplacian (``K_ii += S``, ``K_jj += S``, ``K_ij -= S``, ``K_ji -= S``).
At an equilibrium where every edge has ``d = c``, ``S = k ê êᵀ``. ``K`` is symmetric, so it
has real eigenvalues ``λ`` (1/s²) and orthonormal eigenvectors, and under a hold of the *whole*
input (this module's ZOH, latency and loss models) the 2n modes decouple: each mode is the
scalar system ``ẍ = -λ x - k_v ẋ`` sampled.

Zero modes. Rigid translations always, and the rigid rotation at an equilibrium, have
``λ = 0``: the linearised system is marginal along them (the position eigenvalue is exactly 1:
a rigid displacement is another equilibrium, not a failure). They are excluded from the
stability and contraction figures. A mode counts as zero when ``|λ| <= ZERO_RTOL · max|λ|``
(``ZERO_RTOL = 1e-9``; the eigenvalues of an assembled ``K`` that are exactly zero in exact
arithmetic come out at about 1e-16 · max|λ|). What is excluded is the marginal eigenvalue 1
only: the rigid-body *velocity* of a zero mode still decays by ``1 - k_v h`` per period and
carries kinetic energy, so ``|1 - k_v h|`` is kept in the contraction factor of
:func:`predict` (it is below 1 exactly when ``h < 2/k_v``, a bound every nonzero mode
already imposes, so it never changes the critical period).

Negative ``λ`` (compressed springs, ``d < c``, have negative transverse stiffness) are unstable
in continuous time; no sampling period stabilises them (``zoh_critical_period`` returns 0).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import scipy.linalg

if TYPE_CHECKING:
    from asyncmsn.config.models import ScenarioConfig

__all__ = [
    "ZERO_RTOL",
    "Prediction",
    "critical_period",
    "damping",
    "equilibrium_stiffness",
    "hex_patch",
    "latency_critical_period",
    "latency_hold_contraction",
    "latency_hold_map",
    "latency_mode_matrix",
    "latency_spectral_radius",
    "neighbours_hold_map",
    "neighbours_hold_spectral_radius",
    "predict",
    "scenario_edges",
    "scenario_prediction",
    "tangent_stiffness",
    "worst_case_loss_radius",
    "zero_mode_tolerance",
    "zoh_critical_period",
    "zoh_mode_matrix",
    "zoh_spectral_radius",
]

NEAR_EQUILIBRIUM = 0.05
"""Relative edge-length error (dimensionless) up to which ``scenario_prediction`` linearises
about the nearby equilibrium instead of the configuration itself."""

ZERO_RTOL = 1e-9
"""Eigenvalues of ``K`` with ``|λ| <= ZERO_RTOL · max|λ|`` are zero modes (dimensionless)."""


def hex_patch(radius: int, spacing: float) -> np.ndarray:
    """A hexagonal patch of the triangular lattice: a spring equilibrium when spacing = c.

    Args:
        radius: Lattice steps from the centre to the rim (``3r(r + 1) + 1`` points: radius 2
            gives 19).
        spacing: Lattice spacing in metres.

    Returns:
        Positions (n, 2) in metres, centred on the origin, in a fixed order (rows of the
        lattice from bottom to top, left to right).
    """
    rows = [
        (spacing * (a + b / 2), spacing * b * math.sqrt(3) / 2)
        for b in range(-radius, radius + 1)
        for a in range(-radius, radius + 1)
        if abs(a + b) <= radius
    ]
    return np.array(rows, dtype=float).reshape(-1, 2)


# --- the tangent stiffness ------------------------------------------------------------------


def tangent_stiffness(
    positions: np.ndarray, edges: np.ndarray, k: float, c: float | np.ndarray
) -> np.ndarray:
    """Tangent stiffness ``K = -∂F/∂p`` of the spring forces for a fixed graph.

    Args:
        positions: Robot positions, shape (n, 2), metres.
        edges: Undirected edges ``(i, j)``, shape (m, 2), each listed once (a repeated row
            counts as a second spring).
        k: Spring gain, 1/s² (force per metre of stretch, unit mass).
        c: Natural length, metres (or one per edge, shape (m,)).

    Returns:
        Symmetric array (2n, 2n) in 1/s², rows and columns ordered ``(x_0, y_0, x_1, ...)``.

    Raises:
        ValueError: On a self-loop or an edge of zero length (no direction).
    """
    positions = np.asarray(positions, dtype=float)
    edges = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    n = len(positions)
    stiffness = np.zeros((2 * n, 2 * n))
    if len(edges) == 0:
        return stiffness
    i, j = edges[:, 0], edges[:, 1]
    if np.any(i == j):
        raise ValueError("self-loop in edges")
    offsets = positions[i] - positions[j]
    dist = np.hypot(offsets[:, 0], offsets[:, 1])
    if np.any(dist == 0):
        raise ValueError("edge of zero length: the tangent stiffness is undefined")
    units = offsets / dist[:, None]
    outer = units[:, :, None] * units[:, None, :]
    blocks = k * (outer + (1.0 - c / dist)[:, None, None] * (np.eye(2) - outer))
    view = stiffness.reshape(n, 2, n, 2)
    for a, b, s in zip(i.tolist(), j.tolist(), blocks, strict=True):
        view[a, :, a, :] += s
        view[b, :, b, :] += s
        view[a, :, b, :] -= s
        view[b, :, a, :] -= s
    return stiffness


def equilibrium_stiffness(positions: np.ndarray, edges: np.ndarray, k: float) -> np.ndarray:
    """``K`` with every spring taken at rest: per edge ``S = k ê êᵀ`` along its current direction.

    Near an equilibrium (every ``|d - c|`` small) this is the equilibrium's ``K`` to first
    order in the length errors, with its zero modes intact: the transverse terms
    ``(1 - c/d)`` of :func:`tangent_stiffness` turn the rigid rotation of a slightly perturbed
    lattice into a tiny negative mode, which is a property of the perturbation, not of the
    equilibrium the robots return to. It is positive semi-definite.

    Args:
        positions: Robot positions, shape (n, 2), metres.
        edges: Undirected edges ``(i, j)``, shape (m, 2), each listed once.
        k: Spring gain, 1/s².

    Returns:
        Symmetric array (2n, 2n) in 1/s², ordered like :func:`tangent_stiffness`.
    """
    positions = np.asarray(positions, dtype=float)
    edges = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    offsets = positions[edges[:, 0]] - positions[edges[:, 1]]
    # Natural length = current length, edge by edge: the transverse factor vanishes.
    return tangent_stiffness(positions, edges, k, np.hypot(offsets[:, 0], offsets[:, 1]))


def zero_mode_tolerance(eigenvalues: np.ndarray) -> float:
    """The ``|λ|`` (1/s²) at or below which an eigenvalue of ``K`` is a zero mode.

    Args:
        eigenvalues: Eigenvalues of ``K``, 1/s².

    Returns:
        ``ZERO_RTOL · max|λ|``, or ``0.0`` if ``K`` is zero.
    """
    eigenvalues = np.asarray(eigenvalues, dtype=float)
    return ZERO_RTOL * float(np.max(np.abs(eigenvalues))) if eigenvalues.size else 0.0


# --- synchronous zero-order hold --------------------------------------------------------------


def zoh_mode_matrix(lam: float, kv: float, h: float) -> np.ndarray:
    """Exact one-period map of ``(x, v)`` for one mode under a zero-order hold of period h.

    The input ``u = -λ x_k - k_v v_k`` computed at the sample is held for ``h`` seconds; the
    double integrator is then integrated exactly: ``x' = x + h v + h²/2 u``, ``v' = v + h u``.

    Args:
        lam: Eigenvalue λ of the mode, 1/s².
        kv: Velocity damping k_v, 1/s.
        h: Hold period, seconds.

    Returns:
        ``[[1 - λh²/2, h - k_v h²/2], [-λh, 1 - k_v h]]`` (dimensionless, s and 1/s entries).
    """
    return np.array(
        [
            [1.0 - lam * h * h / 2.0, h - kv * h * h / 2.0],
            [-lam * h, 1.0 - kv * h],
        ]
    )


def _radius(matrix: np.ndarray) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(matrix)))) if matrix.size else 0.0


def zoh_spectral_radius(lam: float, kv: float, h: float) -> float:
    """Spectral radius of :func:`zoh_mode_matrix`: the per-period contraction of one mode.

    Args:
        lam: Eigenvalue λ of the mode, 1/s².
        kv: Velocity damping k_v, 1/s.
        h: Hold period, seconds.

    Returns:
        The largest ``|μ|`` over the two eigenvalues μ of the map (dimensionless, per period).
    """
    return _radius(zoh_mode_matrix(lam, kv, h))


def zoh_critical_period(lam: float, kv: float) -> float:
    """Largest hold period for which a mode is asymptotically stable under the ZOH.

    The characteristic polynomial of :func:`zoh_mode_matrix` is ``z² - tr z + det`` with
    ``tr = 2 - k_v h - λh²/2`` and ``det = 1 - k_v h + λh²/2``. Jury's test for a quadratic
    (both roots strictly inside the unit circle) is ``|det| < 1``, ``1 - tr + det > 0`` and
    ``1 + tr + det > 0``:

    * ``1 - tr + det = λh² > 0`` holds for every ``h > 0`` iff ``λ > 0``;
    * ``det < 1`` ⇔ ``λh²/2 < k_v h`` ⇔ ``h < 2k_v/λ``;
    * ``1 + tr + det = 4 - 2k_v h > 0`` ⇔ ``h < 2/k_v``;
    * ``det > -1`` ⇔ ``2 - k_v h + λh²/2 > 0`` is implied by ``h < 2/k_v``.

    Hence ``h* = min(2/k_v, 2k_v/λ)``. The second term binds when ``λ > k_v²``: at
    ``h = 2k_v/λ``, ``det = 1`` and ``tr = 2 - 4k_v²/λ`` lies in ``(-2, 2)``, so a complex
    pair crosses the unit circle (oscillatory instability). The first binds when ``λ < k_v²``:
    at ``h = 2/k_v`` a real root crosses ``-1`` (period-two flip).

    Args:
        lam: Eigenvalue λ of the mode, 1/s².
        kv: Velocity damping k_v, 1/s.

    Returns:
        ``h*`` in seconds: stable for ``0 < h < h*``, a root on the unit circle at ``h*``.
        ``0.0`` when no period is stable (``λ < 0``, or ``k_v = 0``); for ``λ = 0`` (a zero
        mode, marginal for every h) the bound ``2/k_v`` of its velocity part.
    """
    if kv <= 0 or lam < 0:
        return 0.0
    if lam == 0:
        return 2.0 / kv
    return min(2.0 / kv, 2.0 * kv / lam)


# --- constant latency -------------------------------------------------------------------------


def latency_mode_matrix(lam: float, kv: float, h: float, tau: float) -> np.ndarray:
    """Lifted one-period map of one mode under a ZOH of period h with a constant latency τ.

    Packets sent at ``t_k = kh`` arrive at ``kh + τ``; the input ``u_k = -λ x_k - k_v v_k``
    computed from the state at ``t_k`` is applied from ``kh + τ`` to ``(k+1)h + τ``. Write
    ``τ = q h + r`` with ``q = floor(τ/h)`` and ``0 <= r < h``. Over ``[kh, (k+1)h]`` the
    input is ``u_{k-q-1}`` for the first ``r`` seconds and ``u_{k-q}`` for the last
    ``σ = h - r``, so with exact integration of the double integrator

        x_{k+1} = x_k + h v_k + (r²/2 + σ r) u_{k-q-1} + σ²/2 u_{k-q}
        v_{k+1} = v_k + r u_{k-q-1} + σ u_{k-q}.

    The state is augmented with the ``q + 1`` held inputs ``(u_{k-1}, ..., u_{k-q-1})`` (m/s²)
    and shifted each period; ``u_k`` itself is computed from ``(x_k, v_k)``. ``τ >= h`` is
    handled by those extra delay states; at ``τ = 0`` the map is the ZOH map with a zero
    eigenvalue added, and the result is continuous in τ across multiples of h.

    Args:
        lam: Eigenvalue λ of the mode, 1/s².
        kv: Velocity damping k_v, 1/s.
        h: Beacon (hold) period, seconds.
        tau: Constant latency τ >= 0, seconds.

    Returns:
        Square array of size ``q + 3`` acting on ``(x_k, v_k, u_{k-1}, ..., u_{k-q-1})``.

    Raises:
        ValueError: If ``h <= 0`` or ``tau < 0``.
    """
    if h <= 0 or tau < 0:
        raise ValueError("need h > 0 and tau >= 0")
    q = math.floor(tau / h)
    r = min(max(tau - q * h, 0.0), h)  # rounding of tau / h
    if r == h:
        q, r = q + 1, 0.0
    sigma = h - r
    size = q + 3
    u_now = np.zeros(size)
    u_now[:2] = (-lam, -kv)

    def held(lag: int) -> np.ndarray:
        """Row vector of ``u_{k-lag}`` over the lifted state."""
        if lag == 0:
            return u_now
        row = np.zeros(size)
        row[1 + lag] = 1.0
        return row

    first, second = held(q + 1), held(q)
    lifted = np.zeros((size, size))
    lifted[0, :2] = (1.0, h)
    lifted[0] += (r * r / 2.0 + sigma * r) * first + sigma * sigma / 2.0 * second
    lifted[1, 1] = 1.0
    lifted[1] += r * first + sigma * second
    lifted[2] = u_now
    for lag in range(2, q + 2):
        lifted[1 + lag, lag] = 1.0
    return lifted


def latency_spectral_radius(lam: float, kv: float, h: float, tau: float) -> float:
    """Per-period contraction of one mode under a ZOH of period h and constant latency τ.

    Args:
        lam: Eigenvalue λ of the mode, 1/s².
        kv: Velocity damping k_v, 1/s.
        h: Beacon (hold) period, seconds.
        tau: Constant latency, seconds (any τ >= 0, see :func:`latency_mode_matrix`).

    Returns:
        Spectral radius of the lifted map (dimensionless, per period).
    """
    return _radius(latency_mode_matrix(lam, kv, h, tau))


# --- the neighbours hold ----------------------------------------------------------------------


def neighbours_hold_map(stiffness: np.ndarray, kv: float, h: float) -> np.ndarray:
    """Exact one-period map of ``(x, v)`` when only the neighbours' positions are held.

    Each robot's own position and velocity act continuously (its damping and its own end of
    every spring), its neighbours' positions are those of their last packets. With
    ``K = D + O`` (``D`` the 2 × 2 diagonal blocks, ``O`` the rest), over one period

        ẋ = v,   v̇ = -D x - k_v v - O x_k

    with ``x_k`` the displacement at the last sample. The augmented system ``(x, v, x_k)``
    with ``ẋ_k = 0`` is linear and time invariant, so the map is read off
    ``expm(h M)``, ``M = [[0, I, 0], [-D, -k_v I, -O], [0, 0, 0]]``.

    Args:
        stiffness: ``K`` (2n, 2n) in 1/s², from :func:`tangent_stiffness`.
        kv: Velocity damping k_v, 1/s.
        h: Beacon (hold) period, seconds.

    Returns:
        Array (4n, 4n) mapping ``(x_k, v_k)`` to ``(x_{k+1}, v_{k+1})`` (m, m/s).
    """
    stiffness = np.asarray(stiffness, dtype=float)
    size = len(stiffness)
    diagonal, off = _split_blocks(stiffness)
    eye = np.eye(size)
    generator = np.zeros((3 * size, 3 * size))
    generator[:size, size : 2 * size] = eye
    generator[size : 2 * size, :size] = -diagonal
    generator[size : 2 * size, size : 2 * size] = -kv * eye
    generator[size : 2 * size, 2 * size :] = -off
    flow = scipy.linalg.expm(h * generator)[: 2 * size]
    one_period = flow[:, : 2 * size].copy()
    one_period[:, :size] += flow[:, 2 * size :]  # x_k enters both as x(0) and as the held x_k
    return one_period


def _nonzero_subspace(stiffness: np.ndarray) -> np.ndarray:
    """Orthonormal basis (4n, ·) of the complement of ``{(z, 0) : K z = 0}``."""
    eigenvalues, vectors = np.linalg.eigh(stiffness)
    keep = np.abs(eigenvalues) > zero_mode_tolerance(eigenvalues)
    size = len(stiffness)
    basis = np.zeros((2 * size, int(keep.sum()) + size))
    basis[:size, : keep.sum()] = vectors[:, keep]
    basis[size:, keep.sum() :] = np.eye(size)
    return basis


def neighbours_hold_spectral_radius(stiffness: np.ndarray, kv: float, h: float) -> float:
    """Per-period contraction of the full system under the neighbours hold, zero modes removed.

    The modes of ``K`` do not decouple under this hold (``D`` and ``O`` need not commute with
    ``K``), so the 4n-dimensional map of :func:`neighbours_hold_map` is used whole. Its zero
    modes are projected out exactly: for ``z`` in the kernel of ``K`` (tolerance as in
    :func:`zero_mode_tolerance`), ``(z, 0)`` is a fixed point (``D z + O z = K z = 0``), so
    ``Z = {(z, 0)}`` is an invariant subspace with eigenvalue 1. In an orthonormal basis
    ``[Z, W]``, ``W`` spanning its orthogonal complement, the map is block upper triangular;
    the eigenvalues left once Z is removed are those of ``Wᵀ Φ W``. Only the marginal
    eigenvalue 1 of each zero mode is removed: rigid-body velocities (in ``W``) stay.

    Args:
        stiffness: ``K`` (2n, 2n) in 1/s², from :func:`tangent_stiffness`.
        kv: Velocity damping k_v, 1/s.
        h: Beacon (hold) period, seconds.

    Returns:
        The spectral radius of ``Wᵀ Φ W`` (dimensionless, per period).
    """
    stiffness = np.asarray(stiffness, dtype=float)
    basis = _nonzero_subspace(stiffness)
    return _radius(basis.T @ neighbours_hold_map(stiffness, kv, h) @ basis)


# --- latency as the simulator realises it -------------------------------------------------------


def latency_hold_map(stiffness: np.ndarray, kv: float, h: float, tau: float) -> np.ndarray:
    """Exact one-period map of the whole system under ``on_receive`` + ``zoh`` with latency τ.

    This is what the simulator does with synchronous beacons and a constant latency: the
    packets sent at ``t_k = kh`` arrive at ``s_k = kh + τ``, and there each robot recomputes
    and holds ``u`` from its *own* state then and its neighbours' positions in the packets:

        u_k = -D x(s_k) - k_v v(s_k) - O x(t_k),   held on [s_k, s_{k+1}),

    with ``K = D + O`` as in :func:`neighbours_hold_map`. (:func:`latency_mode_matrix` is the
    other model, where the whole input is computed at the send instant and applied late; it
    decouples into modes of ``K``, this one does not.) Write ``τ = q h + r``, ``0 <= r < h``,
    ``σ = h - r``. Over ``[t_k, t_{k+1}]`` the input is ``u_old = u_{k-q-1}`` for ``r`` seconds
    and then ``u_new = u_{k-q}``, computed at ``t_k + r`` from ``x_a = x_k + r v_k + r²/2
    u_old``, ``v_a = v_k + r u_old`` and the neighbours' ``x_{k-q}``. The lifted state is
    ``(x_k, v_k, u_old, x_{k-1}, ..., x_{k-q})``; at ``τ = 0`` the map is the ZOH map
    ``x' = x + h v + h²/2 u``, ``v' = v + h u`` with ``u = -K x - k_v v`` (plus a dead block).

    Args:
        stiffness: ``K`` (2n, 2n) in 1/s², from :func:`tangent_stiffness`.
        kv: Velocity damping k_v, 1/s.
        h: Beacon period, seconds.
        tau: Constant latency τ >= 0, seconds.

    Returns:
        Square array of size ``2n (3 + q)`` (m, m/s, m/s², m blocks).

    Raises:
        ValueError: If ``h <= 0`` or ``tau < 0``.
    """
    if h <= 0 or tau < 0:
        raise ValueError("need h > 0 and tau >= 0")
    stiffness = np.asarray(stiffness, dtype=float)
    q = math.floor(tau / h)
    r = min(max(tau - q * h, 0.0), h)  # rounding of tau / h
    if r == h:
        q, r = q + 1, 0.0
    sigma = h - r
    size = len(stiffness)
    diagonal, off = _split_blocks(stiffness)
    eye = np.eye(size)
    blocks = 3 + q
    lifted = np.zeros((blocks * size, blocks * size))

    def row(*pieces: tuple[int, np.ndarray]) -> np.ndarray:
        """A block row over the lifted state from ``(block index, coefficient)`` pairs."""
        out = np.zeros((size, blocks * size))
        for block, coefficient in pieces:
            out[:, block * size : (block + 1) * size] += coefficient
        return out

    x_arrival = row((0, eye), (1, r * eye), (2, r * r / 2.0 * eye))
    v_arrival = row((1, eye), (2, r * eye))
    sent = row((0, eye)) if q == 0 else row((2 + q, eye))  # the neighbours' x_{k-q}
    u_new = -diagonal @ x_arrival - kv * v_arrival - off @ sent
    lifted[:size] = row((0, eye), (1, h * eye), (2, (r * r / 2.0 + sigma * r) * eye))
    lifted[:size] += sigma * sigma / 2.0 * u_new
    lifted[size : 2 * size] = v_arrival + sigma * u_new
    lifted[2 * size : 3 * size] = u_new
    for lag in range(1, q + 1):  # x_{k+1-lag}: x_k into the first slot, the rest shifted
        source = row((0, eye)) if lag == 1 else row((1 + lag, eye))
        lifted[(2 + lag) * size : (3 + lag) * size] = source
    return lifted


def _split_blocks(stiffness: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(D, O)``: the 2 × 2 diagonal blocks of ``K`` and the rest."""
    diagonal = np.zeros_like(stiffness)
    for i in range(len(stiffness) // 2):
        block = slice(2 * i, 2 * i + 2)
        diagonal[block, block] = stiffness[block, block]
    return diagonal, stiffness - diagonal


def latency_hold_contraction(stiffness: np.ndarray, kv: float, h: float, tau: float) -> float:
    """Per-period contraction of :func:`latency_hold_map`, the marginal zero modes removed.

    For ``z`` in the kernel of ``K``, ``(z, 0, 0, z, ..., z)`` is a fixed point of the map
    (every input is ``-K z = 0``); those fixed points are projected out as in
    :func:`neighbours_hold_spectral_radius`. At ``τ = 0`` the result equals
    ``predict(...).contraction`` (tested).

    Args:
        stiffness: ``K`` (2n, 2n) in 1/s², from :func:`tangent_stiffness`.
        kv: Velocity damping k_v, 1/s.
        h: Beacon period, seconds.
        tau: Constant latency τ >= 0, seconds.

    Returns:
        The spectral radius over the complement of the fixed points (dimensionless, per
        period).
    """
    mapping = latency_hold_map(stiffness, kv, h, tau)
    size = len(stiffness)
    blocks = len(mapping) // size
    eigenvalues, vectors = np.linalg.eigh(np.asarray(stiffness, dtype=float))
    kernel = vectors[:, np.abs(eigenvalues) <= zero_mode_tolerance(eigenvalues)]
    fixed = np.zeros((len(mapping), kernel.shape[1]))
    for block in [0, *range(3, blocks)]:
        fixed[block * size : (block + 1) * size] = kernel
    # The trailing columns of a complete QR of the fixed points span their complement.
    complement = np.linalg.qr(fixed, mode="complete")[0][:, fixed.shape[1] :]
    return _radius(complement.T @ mapping @ complement)


def critical_period(
    contraction: Callable[[float], float],
    h_min: float,
    h_max: float,
    points: int = 12,
    rtol: float = 1e-6,
) -> float:
    """The first period at which a contraction factor reaches 1, scanning up from ``h_min``.

    For holds without a closed form (latency, the neighbours hold, worst-case loss): the
    contraction is evaluated on a geometric grid of ``points`` periods in ``[h_min, h_max]``
    and the first crossing is refined by bisection to a relative ``rtol``. Only that first
    crossing is reported; an unstable band narrower than the grid step, or a system that
    re-stabilises at longer periods, is not looked for.
    The lifted latency maps grow with ``τ / h``: keep ``h_min`` a fair fraction of τ
    (:func:`latency_critical_period` uses ``τ / 3``).

    Args:
        contraction: Period in seconds to the per-period spectral radius.
        h_min: Shortest period examined, seconds (> 0).
        h_max: Longest period examined, seconds.
        points: Grid size (dimensionless). Default 12.
        rtol: Relative accuracy of the crossing (dimensionless). Default 1e-6.

    Returns:
        The critical period in seconds: ``0.0`` if already unstable at ``h_min``, ``inf`` if
        stable on the whole grid.
    """
    if contraction(h_min) >= 1.0:
        return 0.0
    grid = np.geomspace(h_min, h_max, points)
    low = h_min
    for high in grid[1:]:
        if contraction(float(high)) >= 1.0:
            break
        low = float(high)
    else:
        return math.inf
    high = float(high)
    while high - low > rtol * high:
        middle = 0.5 * (low + high)
        if contraction(middle) >= 1.0:
            high = middle
        else:
            low = middle
    return 0.5 * (low + high)


def latency_critical_period(
    stiffness: np.ndarray, kv: float, tau: float = 0.0, lost_rounds: int = 0
) -> float:
    """Critical beacon period of ``on_receive`` + ``zoh`` with latency τ and lost rounds.

    With ``m = lost_rounds`` whole beacon rounds lost between two that arrive (the worst case
    of :func:`worst_case_loss_radius`, repeated), the system is that of
    :func:`latency_hold_map` with period ``(m + 1) h``, so its critical beacon period is the
    latency system's divided by ``m + 1``. At ``τ = 0`` it is the closed form ``min(2/k_v,
    2k_v/λ_max) / (m + 1)``; otherwise :func:`critical_period` scans from
    ``max(h*/20, τ/3)`` to ``2 h*`` (``h*`` the ZOH critical period).

    Args:
        stiffness: ``K`` (2n, 2n) in 1/s², from :func:`tangent_stiffness`.
        kv: Velocity damping k_v, 1/s.
        tau: Constant latency τ >= 0, seconds.
        lost_rounds: Consecutive lost rounds ``m >= 0``.

    Returns:
        The critical beacon period in seconds (``0.0``: no period in the scanned range is
        stable, e.g. with negative modes; ``inf``: all are).

    Raises:
        ValueError: If ``tau < 0`` or ``lost_rounds < 0``.
    """
    if tau < 0 or lost_rounds < 0:
        raise ValueError("need tau >= 0 and lost_rounds >= 0")
    stiffness = np.asarray(stiffness, dtype=float)
    eigenvalues = np.linalg.eigvalsh(stiffness)
    tol = zero_mode_tolerance(eigenvalues)
    if np.any(eigenvalues < -tol) or kv <= 0:
        return 0.0
    zoh = min(
        [zoh_critical_period(float(lam), kv) for lam in eigenvalues[eigenvalues > tol]]
        or [2.0 / kv]
    )
    if tau > 0:
        zoh = critical_period(
            lambda h: latency_hold_contraction(stiffness, kv, h, tau),
            h_min=max(zoh / 20.0, tau / 3.0),
            h_max=2.0 * zoh,
        )
    return zoh / (lost_rounds + 1)


# --- loss -------------------------------------------------------------------------------------


def worst_case_loss_radius(lam: float, kv: float, h: float, m: int) -> float:
    """Contraction of one mode over a hold stretched by ``m`` consecutive lost rounds.

    When every packet of ``m`` consecutive beacon rounds is lost, the input computed at the
    last round that arrived is held for ``(m + 1) h`` seconds: the ZOH map with period
    ``(m + 1) h``. Its spectral radius is the contraction per stretched hold when that pattern
    repeats; the mode stays stable under it iff ``(m + 1) h < zoh_critical_period(lam, kv)``.
    For a per-second figure take the power ``1 / ((m + 1) h)``.

    Args:
        lam: Eigenvalue λ of the mode, 1/s².
        kv: Velocity damping k_v, 1/s.
        h: Beacon period, seconds.
        m: Number of consecutive lost rounds, >= 0.

    Returns:
        ``zoh_spectral_radius(lam, kv, (m + 1) h)`` (dimensionless, per stretched hold).

    Raises:
        ValueError: If ``m < 0``.
    """
    if m < 0:
        raise ValueError("m must be >= 0")
    return zoh_spectral_radius(lam, kv, (m + 1) * h)


# --- predictions ------------------------------------------------------------------------------


@dataclass(frozen=True)
class Prediction:
    """What the linearisation predicts about a configuration under a synchronous ZOH.

    Attributes:
        eigenvalues: Eigenvalues of ``K``, ascending, 1/s².
        lambda_max: Largest eigenvalue, 1/s².
        n_zero: Number of zero modes (``|λ| <= zero_tol``).
        n_negative: Number of negative modes (below ``-zero_tol``): unstable in continuous
            time whatever the period.
        zero_tol: The zero-mode tolerance used, 1/s².
        critical_period: ``h*``, seconds: the minimum of :func:`zoh_critical_period` over the
            positive modes (``inf`` if there are none and ``k_v = 0``). Stable for ``h < h*``
            only when ``n_negative == 0``.
        critical_rate: ``1 / h*``, beacons per second (Hz).
        period: The period ``h`` asked about, seconds, or ``None``.
        contraction: With ``h``: the per-period spectral radius over the nonzero modes, the
            damped rigid-body velocity ``|1 - k_v h|`` included if there are zero modes (see
            the module docstring); dimensionless. ``None`` without ``h``.
        stable: With ``h``: ``contraction < 1``; ``None`` without ``h``.
        max_length_error: ``max |d - c|`` over the edges, metres: 0 at an equilibrium, where
            the linearisation describes small motions about a rest state; otherwise it is
            the tangent dynamics about a configuration the robots are moving away from.
    """

    eigenvalues: np.ndarray
    lambda_max: float
    n_zero: int
    n_negative: int
    zero_tol: float
    critical_period: float
    critical_rate: float
    period: float | None = None
    contraction: float | None = None
    stable: bool | None = None
    max_length_error: float = 0.0
    about: str = "the configuration"
    """What ``K`` was taken at: ``the configuration`` itself, or ``the nearby equilibrium``
    (:func:`equilibrium_stiffness`) when every edge was within ``near_equilibrium`` of c."""
    stiffness: np.ndarray | None = None
    """The ``K`` (2n, 2n) used, 1/s², for the holds without a closed form."""


def predict(
    positions: np.ndarray,
    edges: np.ndarray,
    k: float,
    c: float,
    kv: float,
    h: float | None = None,
    near_equilibrium: float | None = None,
) -> Prediction:
    """Linear stability of a configuration and graph under a synchronous ZOH of period h.

    Args:
        positions: Robot positions, shape (n, 2), metres.
        edges: Undirected edges, shape (m, 2), each once.
        k: Spring gain, 1/s².
        c: Natural length, metres.
        kv: Velocity damping, 1/s.
        h: Beacon period in seconds to evaluate, or ``None`` for the spectrum and ``h*`` only.
        near_equilibrium: Relative length error (dimensionless): when every edge has
            ``|d - c| <= near_equilibrium · c``, take ``K`` at the nearby equilibrium
            (:func:`equilibrium_stiffness`) rather than at the configuration, whose transverse
            terms would report a spurious negative mode. Default none (the configuration).

    Returns:
        The :class:`Prediction`.
    """
    positions = np.asarray(positions, dtype=float)
    edges = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    offsets = positions[edges[:, 0]] - positions[edges[:, 1]]
    errors = np.abs(np.hypot(offsets[:, 0], offsets[:, 1]) - c)
    near = (
        near_equilibrium is not None
        and errors.size > 0
        and float(errors.max()) <= near_equilibrium * c
    )
    if near:
        stiffness = equilibrium_stiffness(positions, edges, k)
    else:
        stiffness = tangent_stiffness(positions, edges, k, c)
    eigenvalues = np.linalg.eigvalsh(stiffness)
    tol = zero_mode_tolerance(eigenvalues)
    zero = np.abs(eigenvalues) <= tol
    positive = eigenvalues[eigenvalues > tol]
    n_negative = int(np.count_nonzero(eigenvalues < -tol))
    periods = [zoh_critical_period(float(lam), kv) for lam in positive]
    if not periods:
        periods = [2.0 / kv if kv > 0 else math.inf]
    critical = min(periods)
    contraction = stable = None
    if h is not None:
        radii = [zoh_spectral_radius(float(lam), kv, h) for lam in eigenvalues[~zero]]
        if zero.any():
            radii.append(abs(1.0 - kv * h))
        contraction = max(radii) if radii else 0.0
        stable = bool(contraction < 1.0)
    return Prediction(
        eigenvalues=eigenvalues,
        lambda_max=float(eigenvalues[-1]) if eigenvalues.size else 0.0,
        n_zero=int(zero.sum()),
        n_negative=n_negative,
        zero_tol=tol,
        critical_period=critical,
        critical_rate=1.0 / critical if critical > 0 else math.inf,
        period=h,
        contraction=contraction,
        stable=stable,
        max_length_error=float(errors.max()) if errors.size else 0.0,
        about="the nearby equilibrium" if near else "the configuration",
        stiffness=stiffness,
    )


def scenario_edges(cfg: ScenarioConfig, positions: np.ndarray) -> np.ndarray:
    """The graph the configured neighbourhood builds under full information within range.

    ``pdt`` and ``pdt_knn`` use the Gabriel graph of the true positions, ``dt`` and
    ``local_dt`` their Delaunay triangulation; edges longer than ``radio.range`` are dropped.
    (``pdt_knn``'s ``knn`` cap and ``local_dt``'s local triangulation are not modelled: on
    well-spread configurations both agree with the global graphs.)

    Args:
        cfg: The scenario.
        positions: Positions, shape (n, 2), metres.

    Returns:
        Edges ``(i, j)``, ``i < j``, shape (m, 2).
    """
    from asyncmsn.geometry import delaunay_edges, gabriel_edges

    kind = cfg.neighbourhood.kind
    edges = gabriel_edges(positions) if kind in ("pdt", "pdt_knn") else delaunay_edges(positions)
    if len(edges) == 0:
        return edges
    offsets = positions[edges[:, 0]] - positions[edges[:, 1]]
    return edges[np.hypot(offsets[:, 0], offsets[:, 1]) <= cfg.radio.range]


def scenario_prediction(cfg: ScenarioConfig) -> Prediction:
    """The prediction for a scenario's initial configuration at its beacon period.

    Positions are those the simulator places (same seed and stream), the graph is
    :func:`scenario_edges`, and ``h = 1 / radio.rate``. The initial configuration is rarely an
    equilibrium: its ``K`` then carries the transverse terms ``(1 - c/d)``, negative for
    compressed springs (see ``Prediction.n_negative``).

    Args:
        cfg: The validated scenario.

    Returns:
        The :class:`Prediction` with ``period = 1 / radio.rate`` seconds; taken at the nearby
        equilibrium when every initial edge is within ``NEAR_EQUILIBRIUM`` of c.
    """
    from asyncmsn.simulation import initial_positions
    from asyncmsn.streams import Streams

    positions = initial_positions(cfg, Streams(cfg.seed))
    ctl = cfg.controller
    edges = scenario_edges(cfg, positions)
    return predict(
        positions, edges, ctl.k, ctl.c, damping(cfg), h=1.0 / cfg.radio.rate,
        near_equilibrium=NEAR_EQUILIBRIUM,
    )  # fmt: skip


def damping(cfg: ScenarioConfig) -> float:
    """The velocity damping the linearisation of a scenario sees, 1/s.

    ``controller.kv``, plus the reference gain ``k_ref`` of a sweeping formation: its law is
    ``u = -F - (k_v + k_ref)(v - ṙ)`` (``asyncmsn.control.reference``), and on a straight leg,
    where ``ṙ`` is constant, it is the plain law with damping ``k_v + k_ref`` in the frame
    moving with the reference. The held ``ṙ`` term is then the same for every robot, a rigid
    motion, so the ZOH theory holds there unchanged (a corner is a transient it does not
    cover).

    Args:
        cfg: The validated scenario.

    Returns:
        ``k_v`` or ``k_v + k_ref``, 1/s.
    """
    ctl = cfg.controller
    return ctl.kv + (ctl.reference.gain if ctl.reference is not None else 0.0)
