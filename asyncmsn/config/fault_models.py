"""Pydantic models of the fault schedule (``faults:``), one model per fault kind.

Robot faults name their targets in one of three ways (``robots``, a random ``fraction``, or a
``region`` at injection time) and their time in one of two (``at``, or ``mtbf``: each target
fails independently after an exponential time with that mean). Channel faults (``partition``,
``blackout``, ``loss_burst``, ``latency_spike``) act on links for an interval instead. Where a
fault can end, ``duration`` says when (none: it lasts to the end of the run). Checks that need
the whole scenario (robot ids, times within the run) are in ``ScenarioConfig``.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import Field, Tag, field_validator, model_validator

from asyncmsn.config.base import FieldError, Strict, kind_or

Box = tuple[float, float, float, float]


def _check_box(box: Box | None) -> Box | None:
    if box is not None:
        if not all(math.isfinite(v) for v in box):
            raise ValueError("region coordinates must be finite")
        if not (box[2] > box[0] and box[3] > box[1]):
            raise ValueError("region must satisfy xmax > xmin and ymax > ymin")
    return box


class RobotFault(Strict):
    """What every fault on robots shares: its targets and its time."""

    robots: list[int] | None = None
    """Ids of the affected robots (0-based). Default none (use ``fraction`` or ``region``)."""
    fraction: float | None = Field(None, gt=0, le=1)
    """Affect this fraction of the robots, a random subset drawn from the fault stream
    (dimensionless, rounded to the nearest count, at least one). Default none."""
    region: Box | None = None
    """Affect the running robots inside ``[xmin, ymin, xmax, ymax]`` (metres) at the time of
    the fault; only with ``at``. Default none."""
    at: float | None = Field(None, ge=0)
    """Time of the fault in simulated seconds. Default none (use ``mtbf``)."""
    mtbf: float | None = Field(None, gt=0)
    """Mean time between failures in seconds: each target fails at an independent exponential
    time with this mean (later than the run: never). Default none (use ``at``)."""

    _check_region = field_validator("region")(classmethod(lambda cls, box: _check_box(box)))

    @field_validator("robots")
    @classmethod
    def _distinct(cls, robots: list[int] | None):
        if robots is not None and (not robots or len(set(robots)) != len(robots)):
            raise ValueError("robot ids must be a non-empty list without repeats")
        return robots

    @model_validator(mode="after")
    def _one_target_one_time(self):
        named = [k for k in ("robots", "fraction", "region") if getattr(self, k) is not None]
        if len(named) != 1:
            raise FieldError(
                ("robots",), f"give exactly one of robots, fraction, region (got {named or 'none'})"
            )
        if (self.at is None) == (self.mtbf is None):
            raise FieldError(("at",), "give exactly one of at, mtbf")
        if self.region is not None and self.at is None:
            raise FieldError(("region",), "a region is resolved at a time: use it with at")
        return self


class Lasting(Strict):
    """A fault that can end."""

    duration: float | None = Field(None, gt=0)
    """How long the fault lasts in seconds. Default none (to the end of the run)."""


class CrashFault(RobotFault):
    """Crash-stop: the robots stop moving and transmitting for good."""

    kind: Literal["crash"] = "crash"
    """Selects this fault (``crash``). Default ``crash`` when omitted."""


class FreezeFault(RobotFault, Lasting):
    """Actuators stuck: the robot cannot move but keeps beaconing (a position it cannot leave)."""

    kind: Literal["freeze"] = "freeze"
    """Selects this fault (``freeze``). No default."""


class MuteFault(RobotFault, Lasting):
    """Transmitter dead: the robot sends nothing, but hears and moves."""

    kind: Literal["mute"] = "mute"
    """Selects this fault (``mute``). No default."""


class DeafFault(RobotFault, Lasting):
    """Receiver dead: copies reaching the robot are lost (``receiver_down``)."""

    kind: Literal["deaf"] = "deaf"
    """Selects this fault (``deaf``). No default."""


class RebootFault(RobotFault):
    """Crash, then restart after ``duration`` with an empty neighbour table."""

    kind: Literal["reboot"] = "reboot"
    """Selects this fault (``reboot``). No default."""
    duration: float = Field(gt=0)
    """Down time in seconds before the robot restarts. No default."""


class ByzantineFault(RobotFault, Lasting):
    """The robot broadcasts false positions."""

    kind: Literal["byzantine"] = "byzantine"
    """Selects this fault (``byzantine``). No default."""
    mode: Literal["offset", "noise", "frozen"] = "offset"
    """``offset``: true position plus ``offset``; ``noise``: plus independent normal noise of
    standard deviation ``noise`` per packet; ``frozen``: the position at the fault's start,
    with zero velocity, for ever after. Default ``offset``."""
    offset: tuple[float, float] = (20.0, 0.0)
    """Offset of the reported position in metres (``offset`` mode). Default ``[20, 0]``."""
    noise: float = Field(5.0, ge=0)
    """Standard deviation of the reported-position noise in metres (``noise`` mode).
    Default 5."""


class ClockSkewFault(RobotFault):
    """The robot's clock jumps and/or changes its drift (for good)."""

    kind: Literal["clock_skew"] = "clock_skew"
    """Selects this fault (``clock_skew``). No default."""
    jump: float = 0.0
    """Step added to the clock's reading in seconds. Default 0."""
    drift: float = 0.0
    """Change of the clock's drift in ppm, the reading staying continuous. Default 0."""


class LinkFault(Strict):
    """What every fault on the channel shares: an interval."""

    at: float = Field(ge=0)
    """Start of the fault in simulated seconds. No default."""
    duration: float | None = Field(None, gt=0)
    """Length of the interval in seconds. Default none (to the end of the run)."""


class PartitionFault(LinkFault):
    """Links between two groups of robots are cut (copies across are ``blocked``)."""

    kind: Literal["partition"] = "partition"
    """Selects this fault (``partition``). No default."""
    groups: tuple[list[int], list[int]]
    """The two groups of robot ids, ``[[...], [...]]``, disjoint. No default."""

    @field_validator("groups")
    @classmethod
    def _disjoint(cls, groups: tuple[list[int], list[int]]):
        if not groups[0] or not groups[1]:
            raise ValueError("both groups need at least one robot")
        if set(groups[0]) & set(groups[1]):
            raise ValueError("the groups must be disjoint")
        return groups


class BlackoutFault(LinkFault):
    """A jamming zone: no copy is delivered to a receiver inside the region."""

    kind: Literal["blackout"] = "blackout"
    """Selects this fault (``blackout``). No default."""
    region: Box
    """The jammed region ``[xmin, ymin, xmax, ymax]`` in metres. No default."""

    _check_region = field_validator("region")(classmethod(lambda cls, box: _check_box(box)))


class LossBurstFault(LinkFault):
    """Extra independent loss on every link for an interval."""

    kind: Literal["loss_burst"] = "loss_burst"
    """Selects this fault (``loss_burst``). No default."""
    loss: float = Field(0.5, ge=0, le=1)
    """Drop probability per copy during the burst, on top of the radio's own (dimensionless).
    Default 0.5."""


class LatencySpikeFault(LinkFault):
    """Extra delay on every copy sent during an interval."""

    kind: Literal["latency_spike"] = "latency_spike"
    """Selects this fault (``latency_spike``). No default."""
    delay: float = Field(0.5, gt=0)
    """Delay added to each copy in seconds. Default 0.5."""


ROBOT_FAULTS = (
    CrashFault,
    FreezeFault,
    MuteFault,
    DeafFault,
    RebootFault,
    ByzantineFault,
    ClockSkewFault,
)
LINK_FAULTS = (PartitionFault, BlackoutFault, LossBurstFault, LatencySpikeFault)

Fault = Annotated[
    Annotated[CrashFault, Tag("crash")]
    | Annotated[FreezeFault, Tag("freeze")]
    | Annotated[MuteFault, Tag("mute")]
    | Annotated[DeafFault, Tag("deaf")]
    | Annotated[RebootFault, Tag("reboot")]
    | Annotated[ByzantineFault, Tag("byzantine")]
    | Annotated[ClockSkewFault, Tag("clock_skew")]
    | Annotated[PartitionFault, Tag("partition")]
    | Annotated[BlackoutFault, Tag("blackout")]
    | Annotated[LossBurstFault, Tag("loss_burst")]
    | Annotated[LatencySpikeFault, Tag("latency_spike")],
    kind_or("crash"),
]


class RobustConfig(Strict):
    """Receivers' defence against false positions (byzantine robots)."""

    range_tolerance: float | None = Field(None, gt=0)
    """Reject a packet whose claimed position is farther from the receiver than the measured
    range by more than this, in metres (the radio measures the true distance, as ranging
    would). Default none (off)."""
    max_speed: float | None = Field(None, gt=0)
    """Reject a packet whose position moved from the sender's previous one faster than this,
    in m/s, by their time stamps. Default none (off)."""

    @property
    def enabled(self) -> bool:
        """Whether any check is on."""
        return self.range_tolerance is not None or self.max_speed is not None
