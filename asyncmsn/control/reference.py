"""A group reference for sweeping formations, and how any law follows it.

The reference point ``r(t)`` rests at the first waypoint ``w_0`` until ``start``, then runs
along the polyline ``w_0 w_1 … w_m`` at constant speed ``s`` and rests at ``w_m`` from the end
on. Its velocity ``ṙ(t)`` is ``s`` times the unit direction of the current leg (0 before the
start and after the end), piecewise constant and right-continuous.

Every robot evaluates its law in the frame moving with ``ṙ``: positions enter the laws only
as differences, so the frame changes nothing but the velocity the damping acts on,

    u_i = law_i(p, v_i - ṙ(t)) - k_ref (v_i - ṙ(t))

which for the spring law (eq. 4) is ``u_i = -F_i - (k_v + k_ref)(v_i - ṙ(t))``. Damping the
plain ``v_i`` instead, with ``k_ref (ṙ - v_i)`` added, would leave the group cruising at
``k_ref / (k_v + k_ref)`` of the reference speed, since ``-k_v v_i`` never vanishes at speed.

**Corners.** ``ṙ`` jumps at a corner; its derivative, an impulse, is not fed forward (it would
be an unbounded input). The robots' velocities relax to the new leg's at the rate
``k_t = k_v + k_ref`` instead, and the group rounds the corner.

**What the centroid does.** The spring forces of a graph both ends use cancel in pairs, so
with continuous communication the centroid ``c`` of n robots obeys
``c̈ = -k_t (ċ - ṙ)``, i.e. ``ċ + k_t (c - r)`` is constant: the centroid is the reference
passed through a first-order lag of time constant ``1/k_t``. A formation at rest with its
centroid on ``w_0`` keeps ``ċ = k_t (r - c)``: on a straight leg at speed s it trails the
reference by ``s/k_t`` once the transient ``e^{-k_t t}`` has passed, it cuts corners the way
that filter does, and it comes to rest on the last waypoint. Meanwhile the formation moves as
a rigid body: a velocity common to all robots is a rigid mode the springs do not see.

**Asynchrony.** The term is part of ``u`` and so is held like the rest of it: under the ``zoh``
hold it is evaluated at the robot's updates and held until the next; under ``neighbours`` and
``predict`` at every tick of the own-state loop. Stale packets matter more for a moving
group: under ``zoh`` and ``neighbours`` a robot sees each neighbour where it was one packet age
``τ`` ago, ``s τ`` behind, so each spring pulls the robot back and the group drags below the
reference speed; ``predict`` dead-reckons the neighbours along their reported velocities and
removes this. ``r(t)`` is read on each robot's own clock (the schedule is each robot's own
copy), so clock offsets make the robots turn at different true times.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np


class PathReference:
    """A polyline traversed at constant speed.

    Args:
        waypoints: Corners ``[[x, y], ...]`` in metres, at least two, consecutive ones distinct.
        speed: Speed along the path in m/s, > 0.
        start: Time in seconds at which the reference leaves the first waypoint. Default 0.

    Raises:
        ValueError: Fewer than two waypoints, a zero-length leg, or a speed that is not > 0.
    """

    def __init__(self, waypoints: Sequence[Sequence[float]], speed: float, start: float = 0.0):
        points = np.asarray(waypoints, dtype=float)
        if points.ndim != 2 or points.shape[1] != 2 or len(points) < 2:
            raise ValueError("a path needs at least two waypoints [[x, y], ...]")
        legs = np.diff(points, axis=0)
        lengths = np.hypot(legs[:, 0], legs[:, 1])
        if not (lengths > 0).all():
            raise ValueError(f"leg {int(np.argmin(lengths))} of the path has zero length")
        if not speed > 0:
            raise ValueError(f"speed must be > 0 (got {speed})")
        self.waypoints = points
        self.speed = float(speed)
        self.start = float(start)
        self.length = float(lengths.sum())
        """Length of the path in metres."""
        self.end = self.start + self.length / self.speed
        """Time in seconds at which the reference reaches the last waypoint."""
        self._velocities = legs * (self.speed / lengths)[:, None]
        # Leg k runs over [times[k], times[k + 1]); cumulative sums, not accumulated steps.
        self._times = self.start + np.concatenate([[0.0], np.cumsum(lengths)]) / self.speed

    def _leg(self, t: float) -> int:
        """The leg under way at ``t`` (between start and end), right-continuous at corners."""
        leg = int(np.searchsorted(self._times, t, side="right")) - 1
        return min(max(leg, 0), len(self._velocities) - 1)

    def position(self, t: float) -> np.ndarray:
        """``r(t)`` in metres, shape (2,)."""
        if t <= self.start:
            return self.waypoints[0].copy()
        if t >= self.end:
            return self.waypoints[-1].copy()
        leg = self._leg(t)
        return self.waypoints[leg] + (t - self._times[leg]) * self._velocities[leg]

    def velocity(self, t: float) -> np.ndarray:
        """``ṙ(t)`` in m/s, shape (2,): the current leg's, 0 before ``start`` and from ``end``."""
        if t < self.start or t >= self.end:
            return np.zeros(2)
        return self._velocities[self._leg(t)].copy()


class WithReference:
    """A control law evaluated in the frame moving with a group reference.

    Args:
        law: Any law with ``control(own_id, own, velocity, nbr_ids, nbr_pos)``.
        reference: The path, e.g. :class:`PathReference` (anything with ``velocity(t)``).
        clock: ``clock(own_id)`` is robot ``own_id``'s clock reading now, seconds.
        gain: Extra velocity-tracking gain k_ref in 1/s. Default 0.
    """

    compiled = False
    """The fused kernels know only the plain spring law: the reference runs the generic
    path, which honours holds, radio and faults alike."""

    def __init__(
        self, law, reference: PathReference, clock: Callable[[int], float], gain: float = 0.0
    ):
        self.law, self.reference, self.clock, self.gain = law, reference, clock, float(gain)

    # The fleet and the theory read the wrapped law's gains.
    k = property(lambda self: self.law.k)
    c = property(lambda self: self.law.c)
    kv = property(lambda self: self.law.kv)

    def __getattr__(self, name: str):
        # Whatever else the fleet or the metrics ask of a law is the wrapped law's.
        if name == "law":
            raise AttributeError(name)
        return getattr(self.law, name)

    def control(
        self,
        own_id: int,
        own: np.ndarray,
        velocity: np.ndarray,
        nbr_ids: np.ndarray,
        nbr_pos: np.ndarray,
    ) -> np.ndarray:
        """``law(own, v - ṙ(t), …) - k_ref (v - ṙ(t))`` in m/s², shape (2,)."""
        relative = velocity - self.reference.velocity(self.clock(own_id))
        u = self.law.control(own_id, own, relative, nbr_ids, nbr_pos)
        if self.gain:
            u = u - self.gain * relative
        return u
