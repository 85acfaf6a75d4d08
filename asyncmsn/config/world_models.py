"""Config models of the ``world`` section: the arena, obstacles and how robots sense them.

Every obstacle is solid: robots (points) never enter a polygon or a disc and never cross a
segment; the arena's boundary is a wall on every side. Each robot senses the obstacles
within ``sensing_range`` at ``sensing_rate`` and adds one eq. 9 link per sensed obstacle
(see ``asyncmsn.control.obstacles``); each edge of the arena counts as one obstacle (so a
robot in a corridor has a link to each wall), a polygon, a segment or a disc counts as one.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import Field, Tag, field_validator, model_validator

from asyncmsn.config.base import FieldError, Strict, kind_or

Point = tuple[float, float]


def _finite(points: list[Point], what: str) -> None:
    for row, (x, y) in enumerate(points):
        if not (math.isfinite(x) and math.isfinite(y)):
            raise ValueError(f"{what} {row} is not finite: [{x}, {y}]")


class PolygonObstacle(Strict):
    """A solid simple polygon (convex or not)."""

    kind: Literal["polygon"] = "polygon"
    """Selects this variant (``polygon``). Default ``polygon`` when omitted."""
    vertices: list[Point] = Field(min_length=3)
    """Corners ``[[x, y], ...]`` in metres, in either orientation. No default."""

    @field_validator("vertices")
    @classmethod
    def _proper(cls, vertices: list[Point]):
        _finite(vertices, "vertex")
        # Imported here so that loading a config does not pull in the geometry modules.
        from asyncmsn.world.shapes import check_simple_polygon

        check_simple_polygon(vertices)
        return vertices


class SegmentObstacle(Strict):
    """A thin wall from ``a`` to ``b``, impassable from either side."""

    kind: Literal["segment"] = "segment"
    """Selects this variant (``segment``); required to choose it. Default ``segment``."""
    a: Point
    """One end ``[x, y]`` in metres. No default."""
    b: Point
    """The other end ``[x, y]`` in metres. No default."""

    @model_validator(mode="after")
    def _proper(self):
        _finite([self.a, self.b], "end")
        if self.a == self.b:
            raise FieldError(("b",), "a segment needs two distinct ends")
        return self


class DiscObstacle(Strict):
    """A solid disc."""

    kind: Literal["disc"] = "disc"
    """Selects this variant (``disc``); required to choose it. Default ``disc``."""
    centre: Point
    """Centre ``[x, y]`` in metres. No default."""
    radius: float = Field(gt=0, allow_inf_nan=False)
    """Radius in metres. No default."""

    @field_validator("centre")
    @classmethod
    def _finite_centre(cls, centre: Point):
        _finite([centre], "centre")
        return centre


ObstacleConfig = Annotated[
    Annotated[PolygonObstacle, Tag("polygon")]
    | Annotated[SegmentObstacle, Tag("segment")]
    | Annotated[DiscObstacle, Tag("disc")],
    kind_or("polygon"),
]


class WorldConfig(Strict):
    """The environment (paper Section III-C): an arena, obstacles, and obstacle sensing."""

    arena: tuple[float, float, float, float] | list[Point] | None = None
    """The walls robots stay within, in metres: a box ``[xmin, ymin, xmax, ymax]`` or the
    corners ``[[x, y], ...]`` of a simple polygon. Default none (open space)."""
    obstacles: list[ObstacleConfig] = Field(default_factory=list)
    """Solid obstacles: ``{kind: polygon, vertices}``, ``{kind: segment, a, b}`` or
    ``{kind: disc, centre, radius}``. Default none."""
    sensing_range: float = Field(30.0, gt=0)
    """Distance in metres within which a robot senses an obstacle's closest point.
    Default 30."""
    sensing_rate: float = Field(10.0, gt=0, allow_inf_nan=False)
    """Obstacle readings per second per robot (Hz); the readings are held between samples,
    like packets. Default 10."""
    k_obstacle: float = Field(0.25, ge=0)
    """Gain k_il of every obstacle link (eq. 9) in 1/s² (unit mass). Default 0.25."""
    c_obstacle: float = Field(20.0, ge=0)
    """Desired distance c_il from a robot to each sensed obstacle in metres. Default 20."""
    repulsive_only: bool = False
    """Apply an obstacle link only while the robot is closer than ``c_obstacle`` (the link
    pushes, never pulls). Default false (eq. 9 as written)."""
    crashed_robots: Literal["removed", "obstacle"] = "removed"
    """What a crashed robot becomes: ``removed`` from the arena (nobody senses it), or a
    static ``obstacle`` that survivors sense and link to like any other. Default
    ``removed``."""
    contact_gap: float = Field(1e-6, gt=0, le=1e-2)
    """Distance in metres at which a robot that hits a wall is put back on its side, so that
    it slides along the wall instead of touching it. Default 1e-6."""

    @field_validator("arena")
    @classmethod
    def _arena_is_proper(cls, arena):
        if arena is None:
            return arena
        from asyncmsn.world.shapes import arena_polygon

        arena_polygon(arena)  # raises ValueError with the reason
        return arena
