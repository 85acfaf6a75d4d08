"""Obstacle links (paper Section III-C, eq. 9) and how any law gains them.

Robot ``i`` senses the closest point ``q_l`` of each obstacle ``l`` within its sensing
range and adds one link per sensed obstacle: with ``p_il = p_i - q_l`` and ``d = |p_il|``,

    V_i += ½ Σ_l k_o (d - c_o)²,        u_i += -Σ_l k_o (d - c_o) p_il / d        (eq. 9)

``d`` is the distance from ``p_i`` to the obstacle, whose gradient is ``p_il / d`` wherever
the closest point is unique, so the added input is exactly ``-∂V/∂p_i`` (tested by finite
differences). With ``repulsive_only`` a link acts only while ``d < c_o``: the potential is
then ``½ k_o min(d - c_o, 0)²``, still continuously differentiable. The readings ``q_l``
come from the last sensing instant (``robot.sensing``); between instants they are held,
like the neighbours' packets, while ``p_i`` is the robot's own current position.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

ObstacleTerm = Callable[[np.ndarray, np.ndarray], np.ndarray]
"""``term(own, points) -> acceleration (2,)`` from sensed obstacle points (m, 2)."""


class ObstacleSprings:
    """Eq. 9's obstacle links.

    Args:
        k: Gain k_o in 1/s² (unit mass). Default 0.25.
        c: Desired distance c_o to each obstacle in metres. Default 20.
        repulsive_only: Apply a link only while closer than ``c``. Default False.
    """

    def __init__(self, k: float = 0.25, c: float = 20.0, repulsive_only: bool = False):
        self.k, self.c, self.repulsive_only = float(k), float(c), bool(repulsive_only)

    def _stretch(
        self, own: np.ndarray, points: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        offsets = own - points
        dist = np.hypot(offsets[:, 0], offsets[:, 1])
        stretch = dist - self.c
        if self.repulsive_only:
            stretch = np.minimum(stretch, 0.0)
        return offsets, dist, stretch

    def __call__(self, own: np.ndarray, points: np.ndarray) -> np.ndarray:
        """``-Σ_l k_o (d - c_o) p_il / d`` in m/s², shape (2,)."""
        if len(points) == 0:
            return np.zeros(2)
        offsets, dist, stretch = self._stretch(own, points)
        # A robot is kept at least ``contact_gap`` from every wall, so d > 0.
        return -(self.k * stretch / dist) @ offsets

    def potential(self, own: np.ndarray, points: np.ndarray) -> float:
        """``½ Σ_l k_o (d - c_o)²`` (clipped at ``c_o`` when repulsive only), m²/s²."""
        if len(points) == 0:
            return 0.0
        return float(0.5 * self.k * np.sum(self._stretch(own, points)[2] ** 2))


class WithObstacles:
    """A control law plus an obstacle term evaluated on each robot's held readings.

    Args:
        law: Any law with ``control(own_id, own, velocity, nbr_ids, nbr_pos)``.
        term: The obstacle term, e.g. :class:`ObstacleSprings`.
        readings: Each robot's sensed obstacle points, (m_i, 2) per robot; the sensing
            process replaces the entries in place.
    """

    compiled = False
    """The fused kernels know only the plain spring law: obstacles run the generic path."""

    def __init__(self, law, term: ObstacleTerm, readings: Sequence[np.ndarray]):
        self.law, self.term, self.readings = law, term, readings

    # What the fleet, the metrics and the theory read of the wrapped law.
    k = property(lambda self: self.law.k)
    c = property(lambda self: self.law.c)
    kv = property(lambda self: self.law.kv)

    def potential_energy(self, positions: np.ndarray, edges: np.ndarray) -> float:
        """The wrapped law's potential over the robots' edges (obstacle links not counted)."""
        return self.law.potential_energy(positions, edges)

    def control(
        self,
        own_id: int,
        own: np.ndarray,
        velocity: np.ndarray,
        nbr_ids: np.ndarray,
        nbr_pos: np.ndarray,
    ) -> np.ndarray:
        """The wrapped law's input plus the obstacle term, m/s², shape (2,)."""
        u = self.law.control(own_id, own, velocity, nbr_ids, nbr_pos)
        points = self.readings[own_id]
        if len(points):
            u = u + self.term(own, points)
        return u
