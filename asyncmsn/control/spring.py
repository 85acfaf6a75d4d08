"""The virtual-spring deployment law of the paper (eqs. 4-6) and its potential.

With ``p_ij = p_i - p_j``, ``d = |p_ij|`` and ``ê = p_ij / d``, robot ``i`` applies

    u_i = -Σ_j k (d - c) ê - k_v v_i                                             (eq. 4)

which is exactly ``-∂V/∂p_i - k_v v_i`` for the potential counted once per edge,
``V = ½ Σ_edges k (d - c)²``. (Eq. 7 counts each edge twice and so has gain 2k: same law.)

Coincident robots have no direction between them; rather than divide by zero, the pair uses
a fixed direction derived from the two ids, opposite for the two robots, so they separate.
"""

from __future__ import annotations

import math

import numpy as np

from asyncmsn import kernels
from asyncmsn.kernels import COINCIDENT

_GOLDEN_ANGLE = math.pi * (3.0 - math.sqrt(5.0))


def tie_break_directions(own_id: int, other_ids: np.ndarray) -> np.ndarray:
    """Unit vectors from each ``other`` towards ``own`` for coincident pairs, shape (m, 2).

    The direction of pair {a, b} depends only on the unordered pair, and the two robots get
    opposite vectors, so the pair's forces still cancel (momentum is conserved).
    """
    other_ids = np.asarray(other_ids, dtype=np.int64)
    low = np.minimum(own_id, other_ids)
    high = np.maximum(own_id, other_ids)
    angle = _GOLDEN_ANGLE * (low * 7919 + high)
    sign = np.where(own_id < other_ids, 1.0, -1.0)
    return sign[:, None] * np.column_stack([np.cos(angle), np.sin(angle)])


class SpringLaw:
    """Eq. 4: springs to the neighbours plus velocity damping (compiled per-robot kernel).

    Args:
        k: Spring gain in 1/s² (unit mass). Default 0.25.
        c: Natural length in metres. Default 40.
        kv: Velocity damping in 1/s. Default 1.0.
    """

    compiled = True
    """``kernels.spring_update`` implements this law; subclasses that change it set False."""

    def __init__(self, k: float = 0.25, c: float = 40.0, kv: float = 1.0):
        self.k, self.c, self.kv = float(k), float(c), float(kv)

    def spring_force(
        self, own_id: int, own: np.ndarray, nbr_ids: np.ndarray, nbr_pos: np.ndarray
    ) -> np.ndarray:
        """``F_i`` of eq. 5: ``Σ_j k (d - c) ê_ij`` over the given neighbours, shape (2,)."""
        fx, fy = kernels.spring_force(own_id, own[0], own[1], nbr_ids, nbr_pos, self.k, self.c)
        return np.array([fx, fy])

    def control(
        self,
        own_id: int,
        own: np.ndarray,
        velocity: np.ndarray,
        nbr_ids: np.ndarray,
        nbr_pos: np.ndarray,
    ) -> np.ndarray:
        """``u_i`` of eq. 4 in m/s², shape (2,)."""
        return -self.spring_force(own_id, own, nbr_ids, nbr_pos) - self.kv * velocity

    def potential_energy(self, positions: np.ndarray, edges: np.ndarray) -> float:
        """``½ Σ_edges k (d - c)²`` over the undirected ``edges`` (each once), m²/s²."""
        return potential_energy(positions, edges, self.k, self.c)


def edge_lengths(positions: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Length in metres of each edge ``(i, j)`` of ``edges`` (shape (m, 2))."""
    offsets = positions[edges[:, 0]] - positions[edges[:, 1]]
    return np.sqrt(np.einsum("ij,ij->i", offsets, offsets))


def potential_energy(positions: np.ndarray, edges: np.ndarray, k: float, c: float) -> float:
    """``½ Σ_edges k (d - c)²`` with each undirected edge listed once, in m²/s²."""
    if len(edges) == 0:
        return 0.0
    return float(0.5 * k * np.sum((edge_lengths(positions, edges) - c) ** 2))


def graph_forces(positions: np.ndarray, edges: np.ndarray, k: float, c: float) -> np.ndarray:
    """Spring force ``-∂V/∂p_i`` on every robot for a fixed graph, shape (n, 2).

    Equal to ``-F_i`` of eq. 5 summed over each robot's neighbours in ``edges``.
    """
    n = len(positions)
    out = np.zeros((n, 2))
    if len(edges) == 0:
        return out
    i, j = edges[:, 0], edges[:, 1]
    offsets = positions[i] - positions[j]
    dist = np.sqrt(np.einsum("ij,ij->i", offsets, offsets))
    units = np.empty_like(offsets)
    far = dist >= COINCIDENT
    units[far] = offsets[far] / dist[far, None]
    for row in np.flatnonzero(~far):
        units[row] = tie_break_directions(int(i[row]), np.array([j[row]]))[0]
    pull = (-k * (dist - c))[:, None] * units
    for axis in range(2):
        out[:, axis] = np.bincount(i, pull[:, axis], n) - np.bincount(j, pull[:, axis], n)
    return out
