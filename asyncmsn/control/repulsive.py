"""Potential-field deployment: inverse-square repulsion from neighbours and obstacles.

Source: A. Howard, M. J. Matarić and G. S. Sukhatme, "Mobile sensor network deployment using
potential fields: a distributed, scalable solution to the area coverage problem", Proc.
DARS 2002. Every robot is a charged particle pushed away by the others and by obstacles, and
slowed by viscous friction. Robot i (double integrator, unit mass) applies

    u_i = -k_rep Σ_j (p_j - p_i) / ‖p_i - p_j‖³ - k_v v_i

over the neighbour positions its neighbourhood strategy hands it (from its packets), plus,
where a world senses obstacle points ``o_m`` for it, the same field from those points,

    a_obs = -k_obs Σ_m (o_m - p_i) / ‖p_i - o_m‖³         (:meth:`RepulsiveLaw.obstacle_accel`).

The force is ``-∂U/∂p_i`` of the pair potential ``U = Σ_pairs k_rep / r_ij``, so under
continuous all-to-all interaction the energy ``U + ½ Σ ‖v_i‖²`` never increases
(``dE/dt = -k_v Σ ‖v_i‖²``): starting at rest with ``E_0 = U(0)``, every pair keeps
``r_ij >= k_rep / E_0``. Sampled (held) inputs and changing neighbour sets make that
approximate.

Softening: closer than ``d_min`` a pair is pushed as if ``d_min`` apart (force capped at
``k_rep / d_min²``; the potential continues linearly, ``U(r) = k_rep (2 - r/d_min) / d_min``,
so it stays the force's potential), and coincident robots are pushed apart along a direction
fixed by their ids (``kernels.pair_direction``, as the spring law does). A robot within
``kernels.COINCIDENT`` (1e-9 m) of an obstacle point gets no push from it (no direction). The
sums run compiled (:func:`inverse_square`).

Parameters: ``k_rep`` in m³/s² (``controller.repulsive.gain``, default 100), ``k_obs`` in
m³/s² (``controller.repulsive.obstacle_gain``, default ``k_rep``), ``d_min`` in metres
(``controller.repulsive.min_distance``, default 1), ``k_v`` in 1/s (``controller.kv``,
default 1). The stiffness of a pair at distance r is ``2 k_rep / r³`` in 1/s², which is what
the beacon period has to be short against.
"""

from __future__ import annotations

import sys

import numpy as np

from asyncmsn import kernel_cache, kernels
from asyncmsn.control.spring import edge_lengths
from asyncmsn.jit import njit
from asyncmsn.kernels import COINCIDENT, pair_direction

_NO_IDS = np.zeros(0, dtype=np.int64)


@njit(cache=True)
def inverse_square(own_id, ox, oy, ids, pos, gain, d_min, tie):  # pragma: no cover - compiled
    """``gain Σ_r ê_r / max(d_r, d_min)²``, ``ê_r`` the unit vector from ``pos[r]`` to the robot.

    Args:
        own_id: The robot's id (for the coincident-pair direction).
        ox: The robot's x, metres.
        oy: The robot's y, metres.
        ids: Ids of the sources, shape (m,) (read only when ``tie``).
        pos: Source positions, shape (m, 2), metres.
        gain: m³/s².
        d_min: Softening distance, metres.
        tie: Push coincident sources apart along ``kernels.pair_direction`` (robots); else a source
            within ``COINCIDENT`` of the robot pushes not at all (obstacle points).

    Returns:
        ``(ax, ay)`` in m/s².
    """
    fx = 0.0
    fy = 0.0
    for r in range(pos.shape[0]):
        other = ids[r] if tie else -1
        d, ex, ey = pair_direction(own_id, ox, oy, other, pos[r, 0], pos[r, 1])
        if d < COINCIDENT and not tie:
            continue
        near = max(d, d_min)
        w = gain / (near * near)
        fx += w * ex
        fy += w * ey
    return fx, fy


class RepulsiveLaw:
    """Inverse-square repulsion plus viscous damping (see the module docstring).

    Args:
        gain: k_rep in m³/s². Default 100.
        kv: Velocity damping in 1/s. Default 1.0.
        obstacle_gain: k_obs in m³/s²; ``None`` for ``gain``. Default ``None``.
        min_distance: Softening distance d_min in metres, > 0. Default 1.
    """

    compiled = False
    """No compiled kernel: the fleet runs its generic per-robot path."""

    def __init__(
        self,
        gain: float = 100.0,
        kv: float = 1.0,
        obstacle_gain: float | None = None,
        min_distance: float = 1.0,
    ):
        self.gain, self.kv = float(gain), float(kv)
        self.obstacle_gain = self.gain if obstacle_gain is None else float(obstacle_gain)
        self.min_distance = float(min_distance)
        if not self.min_distance > 0:
            raise ValueError(f"min_distance must be > 0, got {min_distance}")

    def repulsion(
        self, own_id: int, own: np.ndarray, nbr_ids: np.ndarray, nbr_pos: np.ndarray
    ) -> np.ndarray:
        """``-k_rep Σ_j (p_j - p_i)/‖p_i - p_j‖³`` (softened) in m/s², shape (2,)."""
        ids = np.asarray(nbr_ids, dtype=np.int64)
        pos = np.ascontiguousarray(nbr_pos, dtype=np.float64).reshape(-1, 2)
        fx, fy = inverse_square(
            own_id, own[0], own[1], ids, pos, self.gain, self.min_distance, True
        )
        return np.array([fx, fy])

    def control(
        self,
        own_id: int,
        own: np.ndarray,
        velocity: np.ndarray,
        nbr_ids: np.ndarray,
        nbr_pos: np.ndarray,
    ) -> np.ndarray:
        """``u_i`` in m/s², shape (2,) (without the obstacle term)."""
        return self.repulsion(own_id, own, nbr_ids, nbr_pos) - self.kv * velocity

    def obstacle_accel(self, own: np.ndarray, points: np.ndarray) -> np.ndarray:
        """``-k_obs Σ_m (o_m - p_i)/‖p_i - o_m‖³`` (softened) from obstacle points, m/s², (2,).

        Args:
            own: The robot's position, shape (2,), metres.
            points: Sensed obstacle points, shape (m, 2), metres (m may be 0).
        """
        pos = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 2)
        ox, oy = float(own[0]), float(own[1])
        fx, fy = inverse_square(
            -1, ox, oy, _NO_IDS, pos, self.obstacle_gain, self.min_distance, False
        )
        return np.array([fx, fy])

    def pair_potential(self, dist: np.ndarray) -> np.ndarray:
        """``U(r)`` of one pair in m²/s² (softened below ``d_min``, see the module docstring)."""
        d_min = self.min_distance
        dist = np.asarray(dist, dtype=float)
        inner = self.gain * (2.0 - dist / d_min) / d_min
        return np.where(dist >= d_min, self.gain / np.maximum(dist, d_min), inner)

    def potential_energy(self, positions: np.ndarray, edges: np.ndarray) -> float:
        """``Σ_edges U(r_ij)`` over the undirected ``edges`` (each once), m²/s²."""
        if len(edges) == 0:
            return 0.0
        return float(self.pair_potential(edge_lengths(positions, edges)).sum())


# Its kernels call those of asyncmsn.kernels: numba's cache must follow that file too.
kernel_cache.follow(sys.modules[__name__], kernels)
