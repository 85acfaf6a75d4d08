"""Config model of ``controller.reference``: the group reference of a sweeping formation.

Every robot follows one reference point ``r(t)`` that runs along a polyline of waypoints at
constant speed; the law is evaluated in the frame moving with ``ṙ(t)`` (see
``asyncmsn.control.reference``), so the springs keep the formation's shape while the whole
group sweeps along the path.
"""

from __future__ import annotations

import math

from pydantic import Field, field_validator

from asyncmsn.config.base import Strict


class ReferenceConfig(Strict):
    """A polyline traversed at constant speed from ``start``, then held at its last point."""

    waypoints: list[tuple[float, float]] = Field(min_length=2)
    """Corners ``[[x, y], ...]`` of the path in metres, at least two, consecutive ones
    distinct. The reference rests at the first until ``start`` and at the last after the
    end. No default."""
    speed: float = Field(gt=0)
    """Speed of the reference point along the path in m/s. No default."""
    gain: float = Field(0.0, ge=0)
    """Extra velocity-tracking gain k_ref in 1/s on top of the law's own damping
    ``controller.kv``: every robot adds ``-k_ref (v_i - ṙ(t))``. Default 0 (``kv`` alone
    tracks)."""
    start: float = Field(0.0, ge=0)
    """Time in seconds (on each robot's own clock) at which the reference leaves the first
    waypoint. Default 0."""

    @field_validator("waypoints")
    @classmethod
    def _proper_legs(cls, waypoints: list[tuple[float, float]]):
        for row, (x, y) in enumerate(waypoints):
            if not (math.isfinite(x) and math.isfinite(y)):
                raise ValueError(f"waypoint {row} is not finite: [{x}, {y}]")
        for row in range(1, len(waypoints)):
            if waypoints[row] == waypoints[row - 1]:
                raise ValueError(
                    f"waypoints {row - 1} and {row} coincide ({list(waypoints[row])}): "
                    "a leg has zero length"
                )
        return waypoints

    @field_validator("speed")
    @classmethod
    def _finite_speed(cls, speed: float):
        if not math.isfinite(speed):
            raise ValueError("speed must be finite")
        return speed
