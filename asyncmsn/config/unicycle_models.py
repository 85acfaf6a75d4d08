"""Pydantic model of the ``robots.unicycle`` section (``robots.dynamics: unicycle``).

A unicycle robot is steered by its point ahead, ``offset`` metres in front of its axle; the
method is in ``asyncmsn.robot.unicycle``. Checks that need the robot count (the length of an
explicit heading list) are in ``RobotsConfig``.
"""

from __future__ import annotations

import math
from typing import Literal

from pydantic import Field, field_validator

from asyncmsn.config.base import Strict


class UnicycleConfig(Strict):
    """Unicycle robots: axle position, heading, forward speed and turn rate with limits.

    Used only with ``robots.dynamics: unicycle``. The robot's reference point (radio,
    neighbours, control, the ``x, y`` of the tables) is its point ahead; placement positions
    are points ahead too.
    """

    offset: float = Field(0.5, gt=0, allow_inf_nan=False)
    """Distance b from the axle to the controlled point ahead along the heading, metres.
    Default 0.5."""
    max_forward_speed: float | None = Field(None, gt=0, allow_inf_nan=False)
    """Limit on the forward speed ``|s|`` of the axle, m/s. Default none."""
    max_turn_rate: float | None = Field(None, gt=0, allow_inf_nan=False)
    """Limit on the turn rate ``|ω|``, rad/s. Default none. With either limit the point
    ahead's speed is capped at ``min(max_forward_speed, offset · max_turn_rate)`` (and
    ``controller.max_speed``), which keeps both wheel limits whatever the heading."""
    heading_step: float = Field(0.01, gt=0, allow_inf_nan=False)
    """Longest substep of the fixed-step RK4 integration of the heading, seconds; a substep
    is also short enough that the robot turns at most 0.02 rad in it. Default 0.01."""
    headings: Literal["random"] | float | list[float] = "random"
    """Initial headings in radians (0 faces +x, counter-clockwise positive): ``random``
    (uniform in [-π, π) from the heading stream), one number for every robot, or one per
    robot. Default ``random``."""

    @field_validator("headings")
    @classmethod
    def _finite(cls, headings):
        values = headings if isinstance(headings, list) else [headings]
        for row, value in enumerate(values):
            if value != "random" and not math.isfinite(value):
                raise ValueError(f"heading {row} is not finite: {value}")
        return headings
