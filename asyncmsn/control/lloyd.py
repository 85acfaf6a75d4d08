"""Coverage control: every robot moves to the centroid of its own limited-range Voronoi cell.

Source: J. Cortés, S. Martínez, T. Karataş and F. Bullo, "Coverage control for mobile sensing
networks", IEEE Trans. Robotics and Automation 20(2), 2004 (the continuous-time Lloyd
algorithm, ``ṗ_i = -k (p_i - C_{V_i})``), in its limited-range form of J. Cortés, S. Martínez
and F. Bullo, "Spatially-distributed coverage optimization and control with limited-range
interactions", ESAIM: COCV 11, 2005, where robot i uses the cell clipped to the disc it can
see, ``V_i ∩ D(p_i, r)``, computable from the robots within ``2r``.

For the double integrator (unit mass) with damping, robot i applies

    u_i = -k_p (p_i - C_i) - k_v v_i,

    C_i = centroid of  W_i = {q : ‖q − p_i‖ <= ‖q − p_j‖ for every neighbour j} ∩ R ∩ D(p_i, r),

with uniform density, over the neighbour positions the robot's neighbourhood strategy hands
it (from its packets, held as the configured hold says), ``R`` the convex region when one is
given (``coverage.region``) and ``r`` the visibility radius (default ``radio.range / 2``, so
that every robot that can cut ``W_i`` is within range). The centroid is exact (see
:mod:`asyncmsn.geometry.cell`). Parameters: ``k_p`` in 1/s² (``controller.lloyd.kp``, default
0.25), ``k_v`` in 1/s (``controller.kv``, default 1), ``r`` in metres
(``controller.lloyd.radius``).

The cell is the true limited-range cell only if the neighbours include every robot within
``2r`` that cuts it: ``neighbourhood.kind: all_in_range`` (every robot heard in range) gives
exactly that when ``r <= radio.range / 2``, as do ``local_dt`` (the Delaunay neighbours among
those heard) and the ``dt`` oracle; ``pdt`` keeps only the Gabriel subset of the Delaunay
neighbours, so a robot's cell may come out larger than it is. A cell without area (the robot
sees no part of the region) has no centroid; the robot then only brakes (``C_i = p_i``),
which is what the gradient of the limited-range energy gives for a cell of zero mass.

Under the first-order law and continuous communication the coverage energy
``H = Σ_i ∫_{W_i} ‖q − p_i‖² dq`` (with the points beyond the discs weighted ``r²``, in the
limited-range version) never increases. With the double integrator it does so only
approximately, the better the more heavily the pull is damped (``k_v² >= 4 k_p``: critically
damped or more; tested in a square). The law has no potential energy in m²/s² (its objective
H is in m⁴ and is logged as ``cvt_energy`` when coverage is evaluated), so the metrics'
potential energy is 0 under it and the total energy is the kinetic energy.
"""

from __future__ import annotations

import math

import numpy as np

from asyncmsn.geometry.cell import cell_moments, start_polygon
from asyncmsn.geometry.coverage import Region


class LloydLaw:
    """``u_i = -k_p (p_i - C_i) - k_v v_i`` (see the module docstring).

    Args:
        kp: Gain towards the centroid in 1/s². Default 0.25.
        kv: Velocity damping in 1/s. Default 1.0.
        radius: Visibility radius r in metres; ``inf`` for none (then ``region`` is needed).
            Default ``inf``.
        region: The convex region cells are clipped to, or ``None``. Default ``None``.

    Raises:
        ValueError: If neither a finite radius nor a region bounds the cells.
    """

    compiled = False
    """No compiled kernel: the fleet runs its generic per-robot path."""

    def __init__(
        self,
        kp: float = 0.25,
        kv: float = 1.0,
        radius: float = math.inf,
        region: Region | None = None,
    ):
        self.kp, self.kv, self.radius = float(kp), float(kv), float(radius)
        self.region = region
        if region is None and not math.isfinite(self.radius):
            raise ValueError("lloyd cells need a finite radius or a region to be bounded")
        self._start = None if region is None else start_polygon(np.zeros(2), region, self.radius)

    def centroid(self, own: np.ndarray, nbr_pos: np.ndarray) -> np.ndarray:
        """``C_i`` of the robot at ``own`` given its neighbours' positions, metres, shape (2,).

        ``own`` itself when the cell has no area.
        """
        own = np.asarray(own, dtype=np.float64)
        start = self._start if self._start is not None else start_polygon(own, None, self.radius)
        others = np.ascontiguousarray(nbr_pos, dtype=np.float64).reshape(-1, 2)
        area, cx, cy = cell_moments(own[0], own[1], others, start, self.radius)
        return np.array([cx, cy]) if area > 0 else own.copy()

    def control(
        self,
        own_id: int,
        own: np.ndarray,
        velocity: np.ndarray,
        nbr_ids: np.ndarray,
        nbr_pos: np.ndarray,
    ) -> np.ndarray:
        """``u_i`` in m/s², shape (2,)."""
        return -self.kp * (own - self.centroid(own, nbr_pos)) - self.kv * velocity

    def potential_energy(self, positions: np.ndarray, edges: np.ndarray) -> float:
        """0: the law has no potential in m²/s² (see the module docstring)."""
        return 0.0
