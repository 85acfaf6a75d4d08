"""Pydantic models of a scenario file.

Every field carries its unit and default in its attribute docstring, which the generated
configuration reference shows (``base.field_docs``, ``reference.py``). Unknown keys are errors
(``extra="forbid"``).
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import (
    Discriminator,
    Field,
    Tag,
    field_validator,
    model_validator,
)

from asyncmsn.config.base import FieldError, Strict, kind_or
from asyncmsn.config.fault_models import ROBOT_FAULTS, Fault, PartitionFault, RobustConfig
from asyncmsn.config.ns3_models import Ns3Config
from asyncmsn.config.radio_models import LossSetting, MacSetting, NoMacConfig, WallLossConfig
from asyncmsn.config.reference_models import ReferenceConfig
from asyncmsn.config.unicycle_models import UnicycleConfig
from asyncmsn.config.world_models import WorldConfig

# --- robots -----------------------------------------------------------------------------


class UniformPlacement(Strict):
    """Robots placed independently and uniformly at random in an axis-aligned box."""

    kind: Literal["uniform"] = "uniform"
    """Selects this variant (``uniform``). Default ``uniform`` when omitted in its section."""
    box: tuple[float, float, float, float] = (0.0, 0.0, 100.0, 100.0)
    """Box ``[xmin, ymin, xmax, ymax]`` in metres. Default ``[0, 0, 100, 100]``."""

    @field_validator("box")
    @classmethod
    def _box_is_proper(cls, box: tuple[float, float, float, float]):
        if not all(math.isfinite(v) for v in box):
            raise ValueError("box coordinates must be finite")
        if not (box[2] > box[0] and box[3] > box[1]):
            raise ValueError("box must satisfy xmax > xmin and ymax > ymin")
        return box


class ExplicitPlacement(Strict):
    """Robots placed at the listed coordinates, one pair per robot."""

    kind: Literal["explicit"] = "explicit"
    """Selects this variant (``explicit``); required to choose it. Default ``explicit``."""
    positions: list[tuple[float, float]]
    """Coordinates ``[[x, y], ...]`` in metres, one row per robot. No default."""

    @field_validator("positions")
    @classmethod
    def _finite(cls, positions: list[tuple[float, float]]):
        for row, (x, y) in enumerate(positions):
            if not (math.isfinite(x) and math.isfinite(y)):
                raise ValueError(f"position {row} is not finite: [{x}, {y}]")
        return positions


Placement = Annotated[
    Annotated[UniformPlacement, Tag("uniform")] | Annotated[ExplicitPlacement, Tag("explicit")],
    kind_or("uniform"),
]


class ClockConfig(Strict):
    """Each robot's clock: it reads ``offset + (1 + drift · 1e-6) t`` at true time t.

    Robots stamp packets and measure ages and beacon periods on their own clocks. Random
    offsets and drifts are drawn once per scenario from the clock stream; explicit lists,
    one entry per robot, replace the draws.
    """

    offset_std: float = Field(0.0, ge=0)
    """Standard deviation of the normal clock offsets in seconds. Default 0 (synchronised)."""
    drift_std: float = Field(0.0, ge=0, lt=1e5)
    """Standard deviation of the normal clock drifts in ppm (parts per million of rate).
    Default 0."""
    offsets: list[float] | None = None
    """Explicit offset of each robot's clock in seconds. Default none (drawn)."""
    drifts: list[float] | None = None
    """Explicit drift of each robot's clock in ppm. Default none (drawn)."""

    @field_validator("drifts")
    @classmethod
    def _rate_positive(cls, drifts: list[float] | None):
        if drifts is not None and any(not (-1e6 < d < 1e6 and math.isfinite(d)) for d in drifts):
            raise ValueError("every drift must be finite and within (-1e6, 1e6) ppm")
        return drifts


class RobotsConfig(Strict):
    """The robot population."""

    count: int = Field(50, ge=1, le=1_000_000)
    """Number of robots (dimensionless). Default 50. With explicit placement it must equal
    the number of positions."""
    placement: Placement = Field(default_factory=UniformPlacement)
    """Initial positions: ``kind: uniform`` or ``kind: explicit``. Default uniform."""
    dynamics: Literal["holonomic", "unicycle"] = "holonomic"
    """Robot model: ``holonomic`` is the paper's double integrator (eq. 1), unit mass;
    ``unicycle`` steers a unicycle's point ahead to follow it (see ``unicycle``).
    Default ``holonomic``."""
    unicycle: UnicycleConfig = Field(default_factory=UnicycleConfig)
    """Offset, wheel limits and initial headings of unicycle robots; unused by
    ``holonomic``. Default: ``UnicycleConfig()``."""
    clock: ClockConfig = Field(default_factory=ClockConfig)
    """The robots' clocks. Default: ideal clocks (no offset, no drift)."""

    @model_validator(mode="after")
    def _count_matches_positions(self):
        explicit = isinstance(self.placement, ExplicitPlacement)
        if explicit and len(self.placement.positions) != self.count:
            raise ValueError(
                f"count is {self.count} but placement.positions has "
                f"{len(self.placement.positions)} rows"
            )
        for name in ("offsets", "drifts"):
            values = getattr(self.clock, name)
            if values is not None and len(values) != self.count:
                raise ValueError(f"count is {self.count} but clock.{name} has {len(values)} rows")
        return self

    @model_validator(mode="after")
    def _one_heading_per_robot(self):
        headings = self.unicycle.headings
        if isinstance(headings, list) and len(headings) != self.count:
            raise FieldError(
                ("unicycle", "headings"), f"count is {self.count} but {len(headings)} are given"
            )
        return self


# --- controller ---------------------------------------------------------------------------


class LloydConfig(Strict):
    """Settings of the ``lloyd`` law (Cortés et al. 2004/2005; ``asyncmsn.control.lloyd``)."""

    kp: float = Field(0.25, gt=0)
    """Gain k_p in 1/s² of the pull towards the cell's centroid (unit mass); with the default
    ``controller.kv`` = 1 the pull is critically damped. Default 0.25."""
    radius: float | None = Field(None, gt=0)
    """Radius r in metres of the disc each robot's cell is clipped to (the limited-range
    cell). Exact from what a robot hears when ``r <= radio.range / 2``; larger radii use robots
    the robot cannot hear of, so its cell may come out too large. Default none:
    ``radio.range / 2``."""


class RepulsiveConfig(Strict):
    """Settings of the ``repulsive`` law (Howard et al. 2002; ``asyncmsn.control.repulsive``)."""

    gain: float = Field(100.0, gt=0)
    """Gain k_rep in m³/s² of the inverse-square repulsion between robots: a neighbour at
    distance d pushes with k_rep / d² m/s². Default 100."""
    obstacle_gain: float | None = Field(None, gt=0)
    """Gain in m³/s² of the same repulsion from sensed obstacle points. Default none: ``gain``."""
    min_distance: float = Field(1.0, gt=0)
    """Softening distance in metres: closer pairs are pushed as if this far apart (the force
    is capped at gain / min_distance²), so that near-coincident robots get a finite push.
    Default 1."""


class ControllerConfig(Strict):
    """The deployment law (``kind``) and when and how it runs.

    The settings of the kinds not selected are validated but unused, so that one file can carry
    every kind's settings and a sweep can vary ``controller.kind`` alone.
    """

    kind: Literal["spring", "lloyd", "repulsive"] = "spring"
    """``spring``: the paper's virtual springs (eq. 4, gains ``k``, ``c``); ``lloyd``: move to
    the centroid of the own limited-range Voronoi cell (section ``lloyd``); ``repulsive``:
    inverse-square repulsion from neighbours and obstacles (section ``repulsive``). Every kind
    is damped by ``kv``. Default ``spring``."""
    enabled: bool = True
    """If false, robots stay put and only the radio runs. Default true."""
    k: float = Field(0.25, gt=0)
    """Spring gain k in 1/s² (force per metre of stretch, unit mass) of the ``spring`` kind;
    the metrics' distance error uses it whatever the kind. Default 0.25."""
    c: float = Field(40.0, gt=0)
    """Natural length c of every spring in metres (``spring`` kind; also the padding of the
    default coverage region and the metrics' reference length). Default 40."""
    kv: float = Field(1.0, ge=0)
    """Velocity damping k_v in 1/s, of every kind. Default 1.0."""
    lloyd: LloydConfig = Field(default_factory=LloydConfig)
    """Settings of the ``lloyd`` kind. Default: ``LloydConfig()``."""
    repulsive: RepulsiveConfig = Field(default_factory=RepulsiveConfig)
    """Settings of the ``repulsive`` kind. Default: ``RepulsiveConfig()``."""
    update: Literal["on_receive", "periodic"] = "on_receive"
    """When u is recomputed: ``on_receive`` at every packet arrival, ``periodic`` at the robot's
    own beacon instants. Default ``on_receive``."""
    hold: Literal["zoh", "neighbours", "predict"] = "zoh"
    """What is held between updates. ``zoh``: the whole u, damping included. ``neighbours``:
    the neighbours' positions from their packets; the robot's own position and velocity act
    through an inner loop at ``control_rate``. ``predict``: as ``neighbours``, with each
    neighbour's position dead-reckoned from its packet's position, velocity and age.
    Default ``zoh``."""
    control_rate: float = Field(50.0, gt=0, allow_inf_nan=False)
    """Rate of the own-state inner loop of the ``neighbours`` and ``predict`` holds, in Hz;
    unused by ``zoh``. Default 50."""
    max_accel: float | None = Field(None, gt=0)
    """Actuator limit on ``|u|`` in m/s²: each new command is scaled down to it (exact: the
    held input stays constant). Default none."""
    max_speed: float | None = Field(None, gt=0)
    """Speed limit in m/s: when the held command would take the robot past it, the robot
    cruises at that speed from the instant it reaches it until its next command; a command
    given at the limit keeps only its part that does not raise the speed. Default none."""
    reference: ReferenceConfig | None = None
    """A group reference the whole network follows, a sweeping formation: waypoints, speed,
    gain, start (``asyncmsn.config.reference_models``). Default none: the robots deploy in
    place."""

    @model_validator(mode="after")
    def _reference_can_be_followed(self):
        ref = self.reference
        if ref is None:
            return self
        if not self.enabled:
            raise FieldError(("reference",), "needs the controller (controller.enabled is false)")
        if self.kv + ref.gain <= 0:
            raise FieldError(
                ("reference", "gain"), "must be > 0 when kv is 0: nothing would track the reference"
            )
        if self.max_speed is not None and ref.speed > self.max_speed:
            raise FieldError(
                ("reference", "speed"),
                f"{ref.speed:g} m/s is faster than controller.max_speed ({self.max_speed:g} m/s)",
            )
        return self


# --- neighbourhood ------------------------------------------------------------------------


class NeighbourhoodConfig(Strict):
    """How each robot chooses the neighbours its springs attach to."""

    kind: Literal["dt", "local_dt", "pdt", "pdt_knn", "all_in_range"] = "pdt"
    """``dt``: global Delaunay of true positions (centralised oracle baseline, paper Fig. 11b);
    ``local_dt``: Delaunay of the robot and the table entries in range; ``pdt``: Gabriel test
    over the table (paper's partial DT); ``pdt_knn``: Gabriel test over the ``knn`` closest
    table entries; ``all_in_range``: every table entry in range (the disc graph, for the
    ``repulsive`` and ``lloyd`` controllers). Default ``pdt``."""
    knn: int = Field(8, ge=1)
    """Number of closest table entries ``pdt_knn`` considers (dimensionless). Default 8."""
    consistency: Literal["none", "mutual"] | None = None
    """``mutual``: keep edge i–j only while j's latest packet lists i among its candidates
    (beacons then carry the sender's candidate list, ``1 + 4 m`` bytes for m candidates),
    the elimination of the paper's Section II-B; ``none``: every robot keeps what it
    selects, so an edge may be one-sided. Not available with the ``dt`` oracle. Default
    (unset): ``mutual`` for ``pdt_knn``, ``none`` for the others. ``pdt_knn`` needs it: a
    robot ranks its neighbour among its ``knn`` closest while the neighbour, in a denser
    spot, does not rank it back, and such a one-sided spring pushes one end only, breaking
    action = reaction; the whole network then drifts and never comes to rest (Fig. 11 d:
    its centroid moves 5.8 m in 120 s). ``pdt`` (range-limited Gabriel) is consistent by
    geometry and ``local_dt`` nearly so, hence ``none``. The value in use is
    :attr:`consistency_in_use`."""

    @property
    def consistency_in_use(self) -> Literal["none", "mutual"]:
        """``consistency``, or its default for ``kind`` when unset."""
        if self.consistency is not None:
            return self.consistency
        return "mutual" if self.kind == "pdt_knn" else "none"

    @model_validator(mode="after")
    def _oracle_needs_no_filter(self):
        if self.kind == "dt" and self.consistency_in_use != "none":
            raise FieldError(("consistency",), "the dt oracle is consistent already; use none")
        return self


# --- radio --------------------------------------------------------------------------------


class ConstantLatency(Strict):
    """Every copy arrives after the same delay."""

    kind: Literal["constant"] = "constant"
    """Selects this variant (``constant``). Default ``constant`` when omitted in its section."""
    value: float = Field(0.0, ge=0)
    """Delay in seconds. Default 0."""


class UniformLatency(Strict):
    """Delay drawn uniformly in ``[low, high]`` per copy."""

    kind: Literal["uniform"] = "uniform"
    """Selects this variant (``uniform``); required to choose it. Default ``uniform``."""
    low: float = Field(0.0, ge=0)
    """Smallest delay in seconds. Default 0."""
    high: float = Field(0.01, ge=0)
    """Largest delay in seconds. Default 0.01."""

    @model_validator(mode="after")
    def _ordered(self):
        if self.high < self.low:
            raise ValueError("high must be >= low")
        return self


class ExponentialLatency(Strict):
    """Delay drawn from an exponential distribution per copy."""

    kind: Literal["exponential"] = "exponential"
    """Selects this variant (``exponential``); required to choose it. Default ``exponential``."""
    mean: float = Field(0.01, gt=0)
    """Mean delay in seconds. Default 0.01."""


Latency = Annotated[
    Annotated[ConstantLatency, Tag("constant")]
    | Annotated[UniformLatency, Tag("uniform")]
    | Annotated[ExponentialLatency, Tag("exponential")],
    kind_or("constant"),
]


class BeaconTriggerConfig(Strict):
    """Event-triggered beaconing, checked at every beacon instant."""

    distance: float = Field(gt=0)
    """Transmit when the robot has moved more than this since its last packet, metres.
    No default."""
    max_interval: float = Field(1.0, gt=0)
    """Transmit anyway when this long has passed since the last packet (robot's clock),
    seconds. Default 1."""


class TimeoutInPeriods(Strict):
    """A neighbour timeout counted in beacon periods, so that it scales with ``radio.rate``."""

    periods: float = Field(gt=0)
    """The timeout in beacon periods (dimensionless): ``periods / rate`` seconds. A neighbour
    then survives about ``periods - 1`` lost beacons in a row, whatever the rate (exactly how
    many depends on the jitter and the latency). No default."""


def _timeout_form(value: Any) -> str:
    return "periods" if isinstance(value, dict | TimeoutInPeriods) else "seconds"


NeighbourTimeout = Annotated[
    Annotated[float, Field(gt=0), Tag("seconds")] | Annotated[TimeoutInPeriods, Tag("periods")],
    Discriminator(_timeout_form),
]
"""Type of ``radio.neighbour_timeout``: seconds, or a mapping ``{periods: N}``."""


class RadioConfig(Strict):
    """The broadcast channel: a disc of radius ``range``, loss models, a MAC, random latency."""

    range: float = Field(150.0, gt=0)
    """Communication range in metres (a copy reaches robots within it at send time).
    Default 150."""
    rate: float = Field(5.0, gt=0, allow_inf_nan=False)
    """Beacons per second per robot (Hz). Default 5."""
    jitter: float = Field(0.0, ge=0, lt=1)
    """0: every robot beacons at exactly t = 0, 1/rate, 2/rate, ...; > 0: a random phase in
    [0, 1/rate) and each period stretched by a uniform factor in [-jitter/2, jitter/2] of the
    period (fraction, dimensionless). Default 0."""
    loss: LossSetting = 0.0
    """Loss per copy in range: a number (independent drop probability, dimensionless), or
    ``{kind: independent | shadowing | gilbert_elliott, ...}``, or a list of those (a copy
    survives only if every one keeps it). Default 0 (no loss)."""
    mac: MacSetting = Field(default_factory=NoMacConfig)
    """Shared-medium contention: ``{kind: none | aloha | csma, ...}`` or the kind's name.
    Default ``none`` (copies never collide)."""
    latency: Latency = Field(default_factory=ConstantLatency)
    """Delay per copy: a number (constant seconds) or ``{kind: uniform, low, high}`` or
    ``{kind: exponential, mean}``. Default 0 s."""
    neighbour_timeout: NeighbourTimeout = 2.0
    """A table entry whose packet is older than this is dropped: seconds, or ``{periods: N}``
    beacon periods (``N / rate`` seconds, which keeps the tolerance to lost beacons fixed
    while a sweep varies the rate). Read it in seconds as ``neighbour_timeout_seconds``.
    Default 2 s."""
    trigger: BeaconTriggerConfig | None = None
    """Event-triggered beaconing: at each beacon instant (``rate``) transmit only if moved more
    than ``trigger.distance`` or silent for ``trigger.max_interval``. Default none (always
    transmit)."""
    backend: Literal["native", "ns3"] = "native"
    """Who carries the frames: ``native`` (this package's models above) or ``ns3`` (every
    robot an ns-3 node, every beacon a frame through ns-3's stack, set by ``ns3``; needs
    ``pip install -e '.[ns3]'``). Under ``ns3`` the PHY decides who hears a frame (``range``
    still bounds the neighbours the controller uses) and ``loss``, ``mac`` and ``latency``
    must keep their defaults. Default ``native``."""
    ns3: Ns3Config = Field(default_factory=Ns3Config)
    """The ns-3 backend's device, MAC and channel (read under ``backend: ns3``). Default:
    ``Ns3Config()`` (LR-WPAN, ALOHA, log-distance)."""

    @model_validator(mode="after")
    def _ns3_carries_its_own_models(self):
        if self.backend != "ns3":
            return self
        from asyncmsn.radio.ns3.loader import MISSING, available

        if not available():
            raise FieldError(("backend",), MISSING)
        if self.loss != 0.0:
            raise FieldError(("loss",), "must be 0 under backend ns3 (ns-3's PHY decides losses)")
        if not isinstance(self.mac, NoMacConfig):
            raise FieldError(("mac",), "must be none under backend ns3 (set radio.ns3.mac)")
        if not isinstance(self.latency, ConstantLatency) or self.latency.value != 0.0:
            raise FieldError(("latency",), "must be 0 under backend ns3 (ns-3 times the frames)")
        return self

    @property
    def neighbour_timeout_seconds(self) -> float:
        """The neighbour timeout in seconds, whichever way it was given."""
        timeout = self.neighbour_timeout
        if isinstance(timeout, TimeoutInPeriods):
            return timeout.periods / self.rate
        return timeout

    @field_validator("latency", mode="before")
    @classmethod
    def _number_is_constant(cls, value):
        if isinstance(value, int | float) and not isinstance(value, bool):
            return {"kind": "constant", "value": value}
        return value


# --- logging ------------------------------------------------------------------------------


class LoggingConfig(Strict):
    """What is recorded, and how often."""

    interval: float = Field(0.5, gt=0, allow_inf_nan=False)
    """Sampling period of the state and metrics tables in simulated seconds. Default 0.5."""
    packets: bool = False
    """Record one row per copy in ``packets.parquet`` (costly for big runs). Default false."""
    topology: bool = True
    """Record gained/lost neighbour events in ``topology.parquet``. Default true."""


# --- verdict ------------------------------------------------------------------------------


class VerdictConfig(Strict):
    """The rule that judges a run ``converged``, ``unstable`` or ``undecided``.

    See ``asyncmsn.verdict.VerdictRule`` for the rule itself and ``docs/verdict.md``.
    """

    window: float = Field(0.2, gt=0, le=1)
    """Fraction of the run, at its end, over which the energy's decay rate is fitted
    (dimensionless). Default 0.2."""
    rest_window: float | None = Field(None, gt=0)
    """Seconds every robot must have been at rest at the end of the run for it to be
    converged; ``None`` (the default) for twice the warm-up (neighbour timeout plus a beacon
    period), long enough for every robot to hear its neighbours at rest and act on it."""
    speed_tol: float = Field(0.05, ge=0)
    """Speed in m/s below which a robot counts as at rest. Default 0.05."""
    growth_tol: float = Field(1e-3, ge=0)
    """Relative growth of the perturbation energy tolerated over the rest window
    (dimensionless). Default 1e-3."""
    divergence_factor: float = Field(100.0, gt=1)
    """Growth of the perturbation energy (kinetic energy plus the potential's excess over its
    best-known level) over the energy available after warm-up that means divergence
    (dimensionless). Default 100."""
    energy_floor: float = Field(1e-9, ge=0)
    """Perturbation energy in m²/s² below which nothing counts as divergence. Default 1e-9."""
    stop_on_divergence: bool = True
    """End the run at the first observation that shows divergence (the summary says so).
    Default true."""
    watch_interval: float | None = Field(None, gt=0)
    """Seconds between the verdict's own exact observations of the state, independent of
    ``logging.interval``; ``None`` (the default) for the beacon period ``1 / radio.rate``."""


# --- faults -------------------------------------------------------------------------------


# --- coverage -----------------------------------------------------------------------------


class CoverageConfig(Strict):
    """Coverage evaluation (paper Section IV-A) of the running robots' true positions.

    Every sample adds ``coverage_area``, ``hull_area``, ``cvt_energy`` and
    ``mean_centroid_distance`` to ``metrics.parquet`` (see ``asyncmsn.geometry.coverage``).
    """

    enabled: bool = True
    """Compute the coverage columns; false leaves them out of the metrics and the summary
    (about 1.5 ms per sample at 50 robots, 12 ms at 1000, 130 ms at 10 000). Default true."""
    region: tuple[float, float, float, float] | list[tuple[float, float]] | None = None
    """Region the cells and the covered area are bounded by, in metres: a box
    ``[xmin, ymin, xmax, ymax]`` or the vertices ``[[x, y], ...]`` of a convex polygon.
    Default none: the world's arena if there is one, else a box centred on the start that
    holds the start padded by ``controller.c`` and a square of the area the robots occupy as
    a triangular lattice at spacing ``c``, ``n (√3/2) c²``, grown by ``sensing_radius``
    (``asyncmsn.simulation.default_coverage_box``), so that a dispersal does not fill it at
    once. The summary's ``final_coverage_fraction`` is stated against this region and
    ``coverage_region_source`` says which it was."""
    sensing_radius: float = Field(30.0, gt=0)
    """Radius of each robot's sensing disc in metres. Default 30."""
    swept_cell: float = Field(0.5, gt=0)
    """Cell size in metres of the raster that measures the area swept by a formation
    following ``controller.reference`` (``asyncmsn.geometry.sweep``, which states its error
    bound); unused without a reference. Default 0.5."""

    @field_validator("region")
    @classmethod
    def _region_is_convex(cls, region):
        if region is not None:
            # Imported here so that loading a config does not pull in scipy's spatial module.
            from asyncmsn.geometry.coverage import as_region

            # GeometryError is a ValueError, so pydantic reports its message for this field.
            as_region(region)
        return region


# --- the whole scenario -------------------------------------------------------------------


class ScenarioConfig(Strict):
    """A complete, validated scenario."""

    seed: int = Field(0, ge=0)
    """Root seed of the ``numpy.random.SeedSequence`` (dimensionless). Default 0."""
    duration: float = Field(60.0, gt=0, allow_inf_nan=False)
    """Simulated time in seconds. Default 60."""
    robots: RobotsConfig = Field(default_factory=RobotsConfig)
    """The robot population. Default: ``RobotsConfig()`` (50 uniform robots)."""
    controller: ControllerConfig = Field(default_factory=ControllerConfig)
    """The deployment law. Default: ``ControllerConfig()`` (the spring law)."""
    neighbourhood: NeighbourhoodConfig = Field(default_factory=NeighbourhoodConfig)
    """Neighbour selection. Default: ``pdt``."""
    radio: RadioConfig = Field(default_factory=RadioConfig)
    """The broadcast channel. Default: ``RadioConfig()``."""
    logging: LoggingConfig = Field(default_factory=LoggingConfig)
    """Recording options. Default: ``LoggingConfig()``."""
    verdict: VerdictConfig = Field(default_factory=VerdictConfig)
    """How the run is judged. Default: ``VerdictConfig()``."""
    coverage: CoverageConfig = Field(default_factory=CoverageConfig)
    """Coverage evaluation. Default: ``CoverageConfig()`` (on, 30 m sensing radius)."""
    faults: list[Fault] = Field(default_factory=list)
    """Scheduled failures, e.g. ``[{kind: crash, robots: [3, 7], at: 20}]``; the kinds are in
    ``asyncmsn.config.fault_models``. Default none."""
    robust: RobustConfig = Field(default_factory=RobustConfig)
    """Receivers' plausibility checks against false positions. Default: off."""
    world: WorldConfig | None = None
    """Arena, obstacles and obstacle links (paper Section III-C). Default none: open
    space."""

    @model_validator(mode="after")
    def _robots_start_in_free_space(self):
        if self.world is None:
            return self
        from asyncmsn.world.world import World

        world = World.from_config(self.world)
        placement = self.robots.placement
        if isinstance(placement, UniformPlacement):
            # Random robots that land on obstacles are drawn again: the box needs free space.
            xmin, ymin, xmax, ymax = placement.box
            grid = np.stack(np.meshgrid(np.linspace(xmin, xmax, 65), np.linspace(ymin, ymax, 65)))
            if not world.free(grid.reshape(2, -1).T, margin=self.world.contact_gap).any():
                raise FieldError(
                    ("robots", "placement", "box"), "has no free space in the world's arena"
                )
            return self
        free = world.free(placement.positions, margin=self.world.contact_gap)
        if not free.all():
            row = int(np.flatnonzero(~free)[0])
            raise FieldError(
                ("robots", "placement", "positions", row),
                f"{list(placement.positions[row])} {world.blame(placement.positions[row])}",
            )
        return self

    def _faults_do_not_contradict(self) -> None:
        """Reject schedules that ask the impossible of one robot (where it can be told).

        Only faults naming ``robots`` at a time ``at`` are checked (random ones cannot be):
        two faults of the same kind on one robot whose intervals overlap, and any fault on a
        robot after it has crashed for good.
        """
        fixed = [
            (row, fault)
            for row, fault in enumerate(self.faults)
            if isinstance(fault, ROBOT_FAULTS) and fault.robots is not None and fault.at is not None
        ]
        for row, fault in fixed:
            end = fault.at + (getattr(fault, "duration", None) or math.inf)
            for other_row, other in fixed:
                if other_row >= row:
                    break
                shared = sorted(set(fault.robots) & set(other.robots))
                if not shared:
                    continue
                if other.kind == "crash" and fault.at >= other.at:
                    raise FieldError(
                        ("faults", row, "at"),
                        f"robots {shared} crashed for good at {other.at:g} s (faults[{other_row}])",
                    )
                if fault.kind == "crash" and other.at >= fault.at:
                    raise FieldError(
                        ("faults", other_row, "at"),
                        f"robots {shared} crash for good at {fault.at:g} s (faults[{row}])",
                    )
                other_end = other.at + (getattr(other, "duration", None) or math.inf)
                if other.kind == fault.kind and fault.at < other_end and other.at < end:
                    raise FieldError(
                        ("faults", row, "at"),
                        f"robots {shared} are already under {fault.kind} from {other.at:g} s "
                        f"(faults[{other_row}])",
                    )

    @model_validator(mode="after")
    def _faults_fit_the_scenario(self):
        n = self.robots.count
        for row, fault in enumerate(self.faults):
            if isinstance(fault, ROBOT_FAULTS) and fault.robots is not None:
                named, where = fault.robots, "robots"
            elif isinstance(fault, PartitionFault):
                named, where = [*fault.groups[0], *fault.groups[1]], "groups"
            else:
                named, where = [], ""
            unknown = [r for r in named if not 0 <= r < n]
            if unknown:
                raise FieldError(
                    ("faults", row, where),
                    f"robot ids {unknown} do not exist (robots.count is {n})",
                )
            at = getattr(fault, "at", None)
            if at is not None and at >= self.duration:
                raise FieldError(
                    ("faults", row, "at"),
                    f"{at:g} s is not before the end of the run (duration {self.duration:g} s)",
                )
        self._faults_do_not_contradict()
        self._faults_fit_the_backend()
        return self

    def _faults_fit_the_backend(self) -> None:
        """Under ``radio.backend: ns3`` only the link faults ns-3 models (partitions)."""
        if self.radio.backend != "ns3":
            return
        for row, fault in enumerate(self.faults):
            if fault.kind in ("blackout", "loss_burst", "latency_spike"):
                raise FieldError(
                    ("faults", row, "kind"),
                    f"{fault.kind} is not modelled under radio.backend ns3 (partition is)",
                )

    @model_validator(mode="after")
    def _walls_stop_radio_only_in_a_world(self):
        loss = self.radio.loss
        items = loss if isinstance(loss, list) else [loss]
        for number, item in enumerate(items):
            if isinstance(item, WallLossConfig) and self.world is None:
                where = ("radio", "loss", number) if isinstance(loss, list) else ("radio", "loss")
                raise FieldError(
                    (*where, "kind"), "'walls' needs a world with walls (world.arena, obstacles)"
                )
        return self

    @model_validator(mode="after")
    def _lloyd_cells_are_bounded(self):
        ctl = self.controller
        if ctl.kind != "lloyd" or self.coverage.region is not None:
            return self
        radius = ctl.lloyd.radius if ctl.lloyd.radius is not None else self.radio.range / 2
        if not math.isfinite(radius):
            raise FieldError(
                ("controller", "lloyd", "radius"),
                "lloyd cells are unbounded: give a finite radius (or radio.range) "
                "or a coverage.region",
            )
        return self
