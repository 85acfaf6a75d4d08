"""The equilibrium a configuration relaxes to with its graph held, and its rigid motions.

The spring potential of a fixed graph is ``V(p) = Σ_edges k/2 (d_ij - c)²`` (m²/s², unit mass):
its gradient is minus the spring force, ``∇V = -F``, and its Hessian is the tangent stiffness
``K`` of :func:`asyncmsn.theory.linear.tangent_stiffness`. A configuration that is close to,
but not at, an equilibrium (a perturbed lattice, a run's final state with forces of 1e-13)
carries transverse terms ``k (1 - c/d)`` that turn a zero mode slightly negative; linearising
there asks about the tangent dynamics of a moving configuration. :func:`relax` instead finds
the nearby local minimum of ``V`` (same graph) by a trust-region Newton method with the exact
Hessian (``scipy.optimize.minimize(method="trust-exact")``), and the linearisation is taken
there.

The rigid motions (two translations and the rotation about the centroid) leave ``V``
unchanged, so at an equilibrium they are exact zero modes of ``K`` whatever its stress:
:func:`rigid_basis` gives them explicitly, so that they can be removed before stability is
judged rather than recognised by a tolerance.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.optimize

from asyncmsn.theory.linear import tangent_stiffness

__all__ = [
    "Equilibrium",
    "gabriel_equilibrium",
    "potential",
    "relax",
    "rigid_basis",
    "shape_distance",
    "spring_forces",
]


def _lengths(positions: np.ndarray, edges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    offsets = positions[edges[:, 0]] - positions[edges[:, 1]]
    return offsets, np.hypot(offsets[:, 0], offsets[:, 1])


def potential(positions: np.ndarray, edges: np.ndarray, k: float, c: float) -> float:
    """Stored spring energy ``Σ k/2 (d - c)²`` of a fixed graph, m²/s² (unit mass).

    Args:
        positions: Robot positions, shape (n, 2), metres.
        edges: Undirected edges, shape (m, 2), each once.
        k: Spring gain, 1/s².
        c: Natural length, metres.

    Returns:
        The potential energy, m²/s².
    """
    _, dist = _lengths(np.asarray(positions, float), np.asarray(edges, np.int64).reshape(-1, 2))
    return float(0.5 * k * np.sum((dist - c) ** 2))


def spring_forces(positions: np.ndarray, edges: np.ndarray, k: float, c: float) -> np.ndarray:
    """Spring force on each robot, ``F_i = -Σ_j k (d_ij - c) ê_ij`` (m/s²), shape (n, 2)."""
    positions = np.asarray(positions, float)
    edges = np.asarray(edges, np.int64).reshape(-1, 2)
    offsets, dist = _lengths(positions, edges)
    pull = (k * (dist - c) / dist)[:, None] * offsets
    forces = np.zeros_like(positions)
    np.add.at(forces, edges[:, 0], -pull)
    np.add.at(forces, edges[:, 1], pull)
    return forces


def rigid_basis(positions: np.ndarray) -> np.ndarray:
    """Orthonormal basis (2n, 3) of the rigid motions: x and y translation, rotation.

    Args:
        positions: Positions (n, 2), metres; the rotation is about their centroid.

    Returns:
        Columns spanning the displacements ``(a - ω y_i, b + ω x_i)`` (coordinates relative
        to the centroid), orthonormal (dimensionless). For one robot the rotation column is
        zero, and only the two translations are returned.
    """
    positions = np.asarray(positions, float)
    n = len(positions)
    centred = positions - positions.mean(axis=0)
    basis = np.zeros((2 * n, 3))
    basis[0::2, 0] = 1.0
    basis[1::2, 1] = 1.0
    basis[0::2, 2] = -centred[:, 1]
    basis[1::2, 2] = centred[:, 0]
    # The rotation is orthogonal to both translations about the centroid.
    norms = np.linalg.norm(basis, axis=0)
    keep = norms > 1e-12 * max(1.0, float(np.abs(centred).max(initial=0.0)))
    return basis[:, keep] / norms[keep]


@dataclass(frozen=True)
class Equilibrium:
    """The local minimum of the spring potential next to a configuration, graph held.

    Attributes:
        positions: Equilibrium positions (n, 2), metres.
        start: The configuration it was relaxed from (n, 2), metres.
        energy: Stored spring energy there, m²/s² (0 for an unstressed equilibrium).
        moved: Largest distance a robot moved in relaxing, metres.
        max_force: Largest ``|F_i|`` left at the equilibrium, m/s².
        start_force: Largest ``|F_i|`` at the start, m/s².
        converged: Whether the optimiser met its gradient tolerance.
    """

    positions: np.ndarray
    start: np.ndarray
    energy: float
    moved: float
    max_force: float
    start_force: float
    converged: bool


def relax(
    positions: np.ndarray,
    edges: np.ndarray,
    k: float,
    c: float,
    force_tol: float = 1e-10,
) -> Equilibrium:
    """Relax a configuration to the nearby local minimum of the potential, edges held.

    Newton's method in a trust region (``trust-exact``) with gradient ``-F`` and Hessian
    ``K`` converges quadratically near a minimum; the rigid motions are flat directions of
    ``V``, which the trust region handles (the step has no component along them to first
    order, so the centroid and orientation stay where they were).

    Args:
        positions: Start positions (n, 2), metres.
        edges: Undirected edges (m, 2), each once.
        k: Spring gain, 1/s².
        c: Natural length, metres.
        force_tol: Stop when every force component is below ``force_tol · k · c`` (m/s²,
            relative). Default 1e-10.

    Returns:
        The :class:`Equilibrium`.
    """
    start = np.asarray(positions, float)
    edges = np.asarray(edges, np.int64).reshape(-1, 2)
    start_force = float(np.abs(spring_forces(start, edges, k, c)).max(initial=0.0))
    tol = force_tol * k * c
    if len(edges) == 0 or start_force <= tol:
        found, converged = start, True
    else:
        shape = start.shape
        result = scipy.optimize.minimize(
            lambda flat: potential(flat.reshape(shape), edges, k, c),
            start.ravel(),
            jac=lambda flat: -spring_forces(flat.reshape(shape), edges, k, c).ravel(),
            hess=lambda flat: tangent_stiffness(flat.reshape(shape), edges, k, c),
            method="trust-exact",
            options={"gtol": tol, "maxiter": 500},
        )
        found = result.x.reshape(shape)
        converged = bool(np.abs(spring_forces(found, edges, k, c)).max() <= 10 * tol)
    return Equilibrium(
        positions=found,
        start=start,
        energy=potential(found, edges, k, c),
        moved=float(np.hypot(*(found - start).T).max(initial=0.0)),
        max_force=float(np.abs(spring_forces(found, edges, k, c)).max(initial=0.0)),
        start_force=start_force,
        converged=converged,
    )


def shape_distance(positions: np.ndarray, reference: np.ndarray) -> float:
    """Distance from ``positions`` to ``reference`` moved rigidly onto them (Kabsch), metres.

    The rigid motions are removed exactly, by the least-squares rotation and translation
    (Kabsch 1976, via the SVD of the cross-covariance), not to first order: a patch turned by
    θ keeps a second-order residual ``θ² |p|`` in a linear projection, a floor that hides the
    decay of its shape.

    Args:
        positions: Positions (n, 2), metres.
        reference: The shape to compare with (n, 2), metres.

    Returns:
        ``min over rotations R and translations b of |positions - (reference R + b)|``.
    """
    a = positions - positions.mean(axis=0)
    b = reference - reference.mean(axis=0)
    u, _, vt = np.linalg.svd(b.T @ a)
    if np.linalg.det(u @ vt) < 0:  # a reflection is not a rigid motion
        u[:, -1] *= -1
    return float(np.linalg.norm(a - b @ (u @ vt)))


def gabriel_equilibrium(
    n: int, k: float, c: float, seed: int = 0, spread: float = 0.5, min_energy: float = 1.0
) -> tuple[np.ndarray, np.ndarray, float]:
    """A stressed equilibrium whose Gabriel graph is its own, from a random crowd.

    ``n`` robots uniform in a square of side ``spread · c · sqrt(n)`` are relaxed with their
    Gabriel graph held, the graph is rebuilt, and so on until it no longer changes; seeds
    ``seed, seed + 1, ...`` are tried until the result stores at least ``min_energy``.

    Args:
        n: Robots.
        k: Spring gain, 1/s².
        c: Natural length, metres.
        seed: First seed tried. Default 0.
        spread: Side of the square per ``c sqrt(n)`` (dimensionless); a crowd (< 1) is
            stressed once relaxed. Default 0.5.
        min_energy: Least stored energy accepted, m²/s². Default 1.

    Returns:
        ``(positions centred on the origin, edges, energy)``.
    """
    from asyncmsn.geometry import gabriel_edges

    for attempt in range(seed, seed + 200):
        positions = np.random.default_rng(attempt).uniform(0, spread * c * np.sqrt(n), (n, 2))
        try:
            with np.errstate(divide="ignore", invalid="ignore"):
                for _ in range(15):
                    edges = gabriel_edges(positions)
                    relaxed = relax(positions, edges, k, c)
                    positions = relaxed.positions
                    if np.array_equal(gabriel_edges(positions), edges):
                        break
                else:
                    continue
        except ValueError:  # two robots met: an edge of zero length
            continue
        if relaxed.energy >= min_energy and relaxed.converged:
            return positions - positions.mean(axis=0), edges, relaxed.energy
    raise ValueError("no self-consistent stressed equilibrium in 200 seeds")
