"""The model: builds a scenario from its config, runs it on the SimPy engine, returns tables.

Model (this module), agents (``robot``), space (``radio.index``) and data collection
(``recording``) are kept apart; the recorder is passed in.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Generator
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd
import simpy

from asyncmsn import engine
from asyncmsn.config.models import (
    ConstantLatency,
    ExplicitPlacement,
    ExponentialLatency,
    ScenarioConfig,
    UniformLatency,
)
from asyncmsn.control import make_law
from asyncmsn.faults import FaultInjector
from asyncmsn.geometry import GeometryError, as_points
from asyncmsn.geometry.coverage import Region, as_region
from asyncmsn.metrics import (
    COVERAGE_COLUMNS,
    coverage_metrics,
    mutual_edges,
    network_metrics,
    used_edges,
)
from asyncmsn.radio.build import loss_model, mac_model
from asyncmsn.radio.channel import Channel
from asyncmsn.radio.delay import ConstantDelay, DelayModel, ExponentialDelay, UniformDelay
from asyncmsn.radio.index import RangeIndex
from asyncmsn.radio.ns3.sync import Ns3Environment
from asyncmsn.recording.recorder import Recorder
from asyncmsn.recovery import recovery_summary
from asyncmsn.result import Result
from asyncmsn.robot.fleet import Fleet, RobotSettings
from asyncmsn.robot.mobile import beacon_calendar
from asyncmsn.robot.neighbourhood import make_neighbourhood
from asyncmsn.robot.process import BeaconTrigger, ControlLoop, Robot
from asyncmsn.robot.unicycle import build_kinematics, point_speed_limit
from asyncmsn.streams import Component, Streams
from asyncmsn.verdict import VerdictRule, split_caution
from asyncmsn.world.shapes import arena_polygon

if TYPE_CHECKING:
    from asyncmsn.world.world import World

# Walls, obstacles and references are imported where a scenario has them: a run in open
# space does not pay for their modules (and their compiled kernels) at start-up.

PLACEMENT_ROUNDS = 1000
"""Rounds of redrawing robots that landed on obstacles before a placement is refused."""


def initial_positions(
    cfg: ScenarioConfig, streams: Streams, world: World | None = None
) -> np.ndarray:
    """Initial positions (n, 2) in metres, drawn from the placement stream if random.

    With a world, robots drawn outside free space (outside the arena, on or in an obstacle)
    are drawn again, in id order, until all are free.

    Raises:
        ValueError: If free space in the placement box is too small to place the robots.
    """
    placement = cfg.robots.placement
    if isinstance(placement, ExplicitPlacement):
        return as_points(placement.positions)
    xmin, ymin, xmax, ymax = placement.box
    rng = streams.generator(Component.PLACEMENT)
    positions = rng.uniform((xmin, ymin), (xmax, ymax), size=(cfg.robots.count, 2))
    if world is None:
        return positions
    for _ in range(PLACEMENT_ROUNDS):
        blocked = np.flatnonzero(~world.free(positions, margin=world.gap))
        if len(blocked) == 0:
            return positions
        positions[blocked] = rng.uniform((xmin, ymin), (xmax, ymax), size=(len(blocked), 2))
    raise ValueError(
        f"robots.placement.box: too little free space; {len(blocked)} robots still on "
        f"obstacles after {PLACEMENT_ROUNDS} redraws"
    )


def bounding_region(cfg: ScenarioConfig) -> Region | None:
    """The region the scenario bounds the robots' cells by, ``None`` if it gives none.

    The explicit ``coverage.region``, else the world's arena (its bounding box if it is not
    convex). Obstacles are not cut out of it.
    """
    if cfg.coverage.region is not None:
        return as_region(cfg.coverage.region)
    if cfg.world is not None and cfg.world.arena is not None:
        arena = arena_polygon(cfg.world.arena)
        try:
            return as_region(arena)
        except GeometryError:  # not convex: its bounding box
            lo, hi = arena.min(axis=0), arena.max(axis=0)
            return as_region((lo[0], lo[1], hi[0], hi[1]))
    return None


def default_coverage_box(
    initial: np.ndarray, c: float, sensing_radius: float
) -> tuple[float, float, float, float]:
    """The coverage region of a scenario that names none: room for the network to deploy.

    A box centred on the start's bounding box that holds both the start padded by ``c`` on
    every side and a square of the area ``n`` robots occupy as a triangular lattice of
    spacing ``c`` (``n (√3/2) c²``) grown by the sensing radius on every side. A dense start
    that disperses to the spring length then covers a fraction of it that says how far it
    got (the start box alone would be filled at once and read 100 %); a sparse start that
    congregates is inside it and shows its coverage shrinking.

    Args:
        initial: Initial positions (n, 2), metres.
        c: The spring's natural length, metres.
        sensing_radius: Radius of the sensing discs, metres.

    Returns:
        ``(xmin, ymin, xmax, ymax)`` in metres.
    """
    lo, hi = initial.min(axis=0), initial.max(axis=0)
    centre = (lo + hi) / 2
    lattice = math.sqrt(len(initial) * math.sqrt(3) / 2) * c + 2 * sensing_radius
    half = np.maximum((hi - lo) / 2 + c, lattice / 2)
    return (
        float(centre[0] - half[0]),
        float(centre[1] - half[1]),
        float(centre[0] + half[0]),
        float(centre[1] + half[1]),
    )


def coverage_region(cfg: ScenarioConfig, initial: np.ndarray) -> Region | None:
    """The region coverage is evaluated in, ``None`` when coverage is off.

    The :func:`bounding_region`, else :func:`default_coverage_box`.
    """
    if not cfg.coverage.enabled:
        return None
    region = bounding_region(cfg)
    if region is not None:
        return region
    box = default_coverage_box(initial, cfg.controller.c, cfg.coverage.sensing_radius)
    return as_region(box)


def coverage_region_source(cfg: ScenarioConfig) -> str:
    """Where the coverage region comes from: ``coverage.region``, ``world.arena`` or ``default``."""
    if cfg.coverage.region is not None:
        return "coverage.region"
    if cfg.world is not None and cfg.world.arena is not None:
        return "world.arena"
    return "default"


def coverage_summary(last: pd.Series, region: Region | None, source: str = "default") -> dict:
    """The region (m², where from), the final coverage figures and the covered fraction.

    Empty when coverage is off. ``final_coverage_fraction`` is the covered area over the
    region's area (dimensionless), meaningful against the region named by
    ``coverage_region_source``.
    """
    if region is None:
        return {}
    final = {f"final_{name}": float(last[name]) for name in COVERAGE_COLUMNS}
    return dict(
        coverage_region_area=region.area,
        coverage_region_source=source,
        coverage_region_box=[float(v) for v in (*region.vertices.min(0), *region.vertices.max(0))],
        **final,
        final_coverage_fraction=float(last["coverage_area"]) / region.area,
    )


def robot_clocks(cfg: ScenarioConfig, streams: Streams) -> np.ndarray:
    """Every robot's clock as rows ``(offset s, rate)``, drawn from the clock stream if random.

    Offsets and drifts are both always drawn (zeros when their spread is 0), so one setting
    never shifts the numbers of the other.
    """
    clock, n = cfg.robots.clock, cfg.robots.count
    rng = streams.generator(Component.CLOCK)
    offsets = rng.normal(0.0, clock.offset_std, n)
    drifts = rng.normal(0.0, clock.drift_std, n)
    if clock.offsets is not None:
        offsets = np.array(clock.offsets, dtype=float)
    if clock.drifts is not None:
        drifts = np.array(clock.drifts, dtype=float)
    return np.column_stack([offsets, 1.0 + 1e-6 * drifts])


def delay_model(latency: ConstantLatency | UniformLatency | ExponentialLatency) -> DelayModel:
    """The delay model a ``radio.latency`` setting describes."""
    if isinstance(latency, ConstantLatency):
        return ConstantDelay(latency.value)
    if isinstance(latency, UniformLatency):
        return UniformDelay(latency.low, latency.high)
    return ExponentialDelay(latency.mean)


class Simulation:
    """A scenario ready to run.

    Args:
        cfg: The validated scenario.
        recorder: Where data go; a default ``Recorder`` following ``cfg.logging`` if omitted.
        verdict_rule: How the run is judged. Default ``VerdictRule()``.
        progress: Called with the simulated time (s) at every state sample, e.g. a
            progress bar (``asyncmsn.progress.RunProgress``). Default none.
    """

    def __init__(
        self,
        cfg: ScenarioConfig,
        recorder: Recorder | None = None,
        verdict_rule: VerdictRule | None = None,
        progress: Callable[[float], object] | None = None,
    ):
        self.cfg = cfg
        self.progress = progress
        self.recorder = recorder or Recorder(
            log_topology=cfg.logging.topology, log_packets=cfg.logging.packets
        )
        self.verdict_rule = verdict_rule or VerdictRule.from_config(cfg.verdict)
        self.warmup = cfg.radio.neighbour_timeout_seconds + 1.0 / cfg.radio.rate
        """Seconds from the start over which the divergence reference energy is taken."""
        self.stopped: tuple[float, str] | None = None
        """``(time, reason)`` when the run ended early on divergence, else ``None``."""
        # The ns-3 backend steps ns-3 to each engine event (radio.ns3.sync). Times are floats
        # from the start: an int clock would compile every kernel taking a time twice.
        self.env = simpy.Environment(0.0) if cfg.radio.backend == "native" else Ns3Environment()
        streams = Streams(cfg.seed)
        self.world = None
        if cfg.world is not None:
            from asyncmsn.world.world import World

            self.world = World.from_config(cfg.world)
        """The arena and obstacles, ``None`` in open space."""
        self.initial_positions = initial_positions(cfg, streams, self.world)
        self.coverage_region = coverage_region(cfg, self.initial_positions)
        """Where coverage is evaluated; ``None`` when ``coverage.enabled`` is false."""
        self.kin = build_kinematics(cfg.robots, self.initial_positions, streams)
        radio = cfg.radio
        self.index = RangeIndex(self.kin, radio.range)
        loss = loss_model(radio.loss, self.world)
        self.channel = (
            self._ns3_channel(streams)
            if radio.backend == "ns3"
            else Channel(
                self.env,
                self.index,
                loss,
                delay_model(radio.latency),
                loss_rng=streams.generator(Component.CHANNEL_LOSS),
                delay_rng=streams.generator(Component.CHANNEL_DELAY),
                log=self.recorder.packets,
                mac=mac_model(
                    radio.mac,
                    loss,
                    streams.generator(Component.CHANNEL_MAC),
                    streams.generator(Component.RECEPTION),
                ),
            )
        )
        ctl = cfg.controller
        self.law = make_law(ctl, bounding_region(cfg), radio.range)
        readings = [np.zeros((0, 2))] * len(self.kin)
        self.walls = None
        if cfg.world is not None:
            from asyncmsn.control.obstacles import ObstacleSprings, WithObstacles
            from asyncmsn.robot.walls import WallContacts

            wcfg = cfg.world
            # Eq. 9's links for the springs; a law with its own obstacle field uses that.
            term = getattr(self.law, "obstacle_accel", None)
            if ctl.kind == "spring":
                term = ObstacleSprings(wcfg.k_obstacle, wcfg.c_obstacle, wcfg.repulsive_only)
            if term is not None:
                self.law = WithObstacles(self.law, term, readings)
            self.walls = WallContacts(self.env, self.kin, self.world)
        self.reference = self.sweep = None
        if ctl.reference is not None:
            from asyncmsn.control.reference import PathReference, WithReference
            from asyncmsn.formation import SweepObserver

            ref = ctl.reference
            self.reference = PathReference(ref.waypoints, ref.speed, ref.start)
            # Outermost, so that every term inside sees the velocity in the moving frame.
            self.law = WithReference(self.law, self.reference, self._clock_now, ref.gain)
            self.sweep = SweepObserver(
                len(self.kin), cfg.coverage.sensing_radius, cfg.coverage.swept_cell, ref.start
            )
            # A group cruising at the reference speed has kinetic energy ½ n s² however quietly
            # it started: that is no divergence, a hundredfold of it is.
            rule, cruise = self.verdict_rule, 0.5 * len(self.kin) * ref.speed**2
            floor = max(rule.energy_floor, rule.divergence_factor * cruise)
            self.verdict_rule = replace(rule, energy_floor=floor)
        self.watch = self.verdict_rule.watch(self.warmup)
        """Exact observations of the dynamics the verdict is judged on."""
        self._watched_edges: np.ndarray | None = None

        nbhd = cfg.neighbourhood
        self.neighbourhood = make_neighbourhood(
            nbhd.kind, nbhd.knn, self.kin, nbhd.consistency_in_use
        )
        settings = RobotSettings(
            period=1.0 / radio.rate,
            jitter=radio.jitter,
            radio_range=radio.range,
            timeout=radio.neighbour_timeout_seconds,
            controller_on=ctl.enabled,
            update_on_receive=ctl.update == "on_receive",
            hold=ctl.hold,
            max_accel=math.inf if ctl.max_accel is None else ctl.max_accel,
            max_speed=min(
                math.inf if ctl.max_speed is None else ctl.max_speed, point_speed_limit(cfg.robots)
            ),
        )
        self.fleet = Fleet(
            self.env,
            self.kin,
            self.index,
            self.neighbourhood,
            self.law,
            settings,
            self.recorder,
            clock=robot_clocks(cfg, streams),
            walls=self.walls,
        )
        # The sampler is created first so that at any instant it observes the state before
        # the robots act (t = 0 is the initial configuration).
        self.env.process(self._sampler(cfg.logging.interval))
        if cfg.controller.enabled:
            # Robots without a controller never move: the samples see all there is to judge,
            # and probing every beacon period would cost a static radio study a third of its
            # run time (it splits the channel's deferred batches).
            watch_interval = self.verdict_rule.watch_interval or 1.0 / radio.rate
            self.env.process(self._watcher(watch_interval))
        self.sensing = None
        if cfg.world is not None:
            from asyncmsn.robot.sensing import ObstacleSensing

            self.sensing = ObstacleSensing(
                self.env,
                self.fleet,
                self.world,
                cfg.world.sensing_rate,
                cfg.world.sensing_range,
                crashed_are_obstacles=cfg.world.crashed_robots == "obstacle",
                readings=readings,
            )
        trigger = radio.trigger and BeaconTrigger(
            radio.trigger.distance, radio.trigger.max_interval
        )
        beacons = beacon_calendar(self.env, self.fleet, self.channel, trigger)
        self.robots = [
            Robot(i, self.env, self.fleet, self.channel, rng, trigger=trigger, beacons=beacons)
            for i, rng in enumerate(streams.generators(Component.ROBOT, len(self.kin)))
        ]
        self.faults = FaultInjector(
            self.env,
            self.robots,
            self.fleet,
            self.channel,
            cfg.faults,
            self.recorder,
            streams,
            cfg.robust,
        )
        # After the fault injector, which may install a receiver-side check.
        self.channel.attach(
            self.fleet.receive,
            deferred=not self.fleet.reacts,
            sink_many=self.fleet.receive_many,
            sink_batch=self.fleet.batch_receiver,
        )
        self.control_loop = None
        if ctl.enabled and ctl.hold != "zoh":
            self.control_loop = ControlLoop(self.env, self.fleet, self.channel, ctl.control_rate)

    def _ns3_channel(self, streams: Streams):
        """The ns-3 backend's channel (``radio.backend: ns3``), ns-3 loaded on first use."""
        from asyncmsn.radio.ns3.channel import Ns3Channel

        return Ns3Channel(
            self.env,
            self.kin,
            self.cfg.radio.ns3,
            streams.generator(Component.NS3),
            log=self.recorder.packets,
        )

    # --- observation ----------------------------------------------------------------------

    def edges_in_use(self) -> np.ndarray:
        """Undirected edges some running robot uses now, shape (m, 2)."""
        return used_edges(self.fleet.neighbour_rows, self.kin.alive)

    def table_ages(self, t: float) -> np.ndarray:
        """Ages in seconds of every fresh table entry of every running robot.

        As the robots compute them, on their own clocks from the senders' stamps: with
        offsets or drift these differ from the true ages (that is what clocks do to them).
        """
        timeout = self.cfg.radio.neighbour_timeout_seconds
        ages = self.fleet.tables.ages(self.fleet.local_times(t), np.flatnonzero(self.kin.alive))
        return ages[ages <= timeout]

    def sample(self) -> None:
        """Record the state and metrics tables at the current time."""
        t = self.env.now
        self.channel.flush(t, inclusive=t < self.cfg.duration)
        kin = self.kin
        positions, velocities = kin.positions_at(t), kin.velocities_at(t)
        degrees = self.fleet.degrees
        self.recorder.sample_states(
            t, positions, velocities, kin.u, degrees, kin.alive, kin.state_columns(t)
        )
        edges = self.edges_in_use()
        ctl = self.cfg.controller
        row = network_metrics(
            t, positions, velocities, kin.alive, edges, degrees, self.table_ages(t), ctl.k, ctl.c,
            potential=self.law.potential_energy(positions, edges),
            mutual=mutual_edges(self.fleet.neighbour_rows, kin.alive),
        )  # fmt: skip
        if self.coverage_region is not None:
            radius = self.cfg.coverage.sensing_radius
            row.update(coverage_metrics(positions, kin.alive, self.coverage_region, radius))
        if self.sweep is not None:
            row.update(self.sweep.observe(t, positions, kin.alive))
        self.recorder.add_metrics(row)
        speeds = np.hypot(velocities[kin.alive, 0], velocities[kin.alive, 1])
        return self._observe(
            t, positions, edges, row["potential_energy"], row["kinetic_energy"], speeds
        )

    def probe(self) -> bool:
        """Show the watch the state now without recording a sample; whether the run stops."""
        t = self.env.now
        self.channel.flush(t, inclusive=t < self.cfg.duration)
        kin = self.kin
        positions, velocities = kin.positions_at(t), kin.velocities_at(t)
        velocities = velocities[kin.alive]
        edges = self.edges_in_use()
        potential = self.law.potential_energy(positions, edges)
        kinetic = float(0.5 * np.einsum("ij,ij->", velocities, velocities))
        speeds = np.hypot(velocities[:, 0], velocities[:, 1])
        return self._observe(t, positions, edges, potential, kinetic, speeds)

    def _observe(
        self,
        t: float,
        positions: np.ndarray,
        edges: np.ndarray,
        potential: float,
        kinetic: float,
        speeds: np.ndarray,
    ) -> bool:
        """Feed the watch; on divergence with ``stop_on_divergence``, stop the run now.

        Args:
            t: Now, s.
            positions: True positions now, (n, 2), m.
            edges: The graph in use now, (m, 2).
            potential: Its potential energy, m²/s².
            kinetic: Kinetic energy of the running robots, m²/s².
            speeds: Speeds of the running robots, m/s.
        """
        # What the graph's changes since the last observation added, at today's positions:
        # a new edge brings its stored energy with it, which no control law put there.
        previous, alive = self._watched_edges, self.kin.alive
        self._watched_edges = edges
        added = 0.0
        if previous is not None and not np.array_equal(previous, edges):
            kept = previous[alive[previous[:, 0]] & alive[previous[:, 1]]]
            added = potential - self.law.potential_energy(positions, kept)
        tol = self.verdict_rule.speed_tol
        top = float(speeds.max()) if len(speeds) else 0.0
        moving = int((speeds >= tol).sum())
        reason = self.watch.observe(t, potential, kinetic, top, moving, len(speeds), added)
        if reason is None or not self.verdict_rule.stop_on_divergence or self.stopped:
            return False
        self.stopped = (t, reason)
        # How SimPy itself ends env.run(until=...): an event whose callback raises
        # StopSimulation; nothing after this instant's urgent arrivals runs.
        halt = self.env.event()
        engine.stop_at(halt)
        halt.succeed()
        return True

    def _sampler(self, interval: float) -> Generator[simpy.Event, object, None]:
        # Sample times are computed as multiples of the interval, never accumulated, so
        # that they do not drift.
        step = 0
        while not self.sample():
            if self.progress is not None:
                self.progress(self.env.now)
            step += 1
            yield self.env.timeout(step * interval - self.env.now)

    def _watcher(self, interval: float) -> Generator[simpy.Event, object, None]:
        # The watch's own instants, on its own grid and at the end of the warm-up (where the
        # reference energy is taken), so that the verdict does not depend on the logging.
        step, warmup_seen = 1, False
        while True:
            due = step * interval
            if not warmup_seen and self.warmup <= due:
                due, warmup_seen = self.warmup, True
            else:
                step += 1
            if due >= self.cfg.duration:
                return  # the final sample is the last observation
            yield self.env.timeout(due - self.env.now)
            if self.stopped or self.probe():
                return

    # --- running --------------------------------------------------------------------------

    def run(self) -> Result:
        """Run to ``duration``, take a final sample, and build the tables and summary."""
        self.env.run(until=float(self.cfg.duration))
        # The engine stops before the events at the end; copies due then stay in flight.
        end = self.env.now if self.stopped else self.cfg.duration
        self.channel.flush(end, inclusive=False)
        self.kin.advance_all(end)
        metrics = self.recorder.metrics_table()
        if len(metrics) == 0 or metrics["t"].iloc[-1] < end:
            self.sample()
        tables = {
            "states": self.recorder.states_table(),
            "metrics": self.recorder.metrics_table(),
            "topology": self.recorder.topology_table(),
            "faults": self.recorder.faults_table(),
        }
        packets = self.recorder.packets_table()
        if packets is not None:
            tables["packets"] = packets
        return Result(
            config=self.cfg,
            tables=tables,
            summary=self.summary(tables["metrics"]),
            final_positions=self.kin.positions_at(end),
            final_edges=self.edges_in_use(),
            initial_positions=self.initial_positions,
        )

    def summary(self, metrics: pd.DataFrame) -> dict:
        """Counts, final values and the verdict of a finished run (JSON-ready)."""
        last = metrics.iloc[-1]
        end_time = float(last["t"])
        judged = self.verdict_rule.judge(self.watch, end_time)
        verdict, reason = judged.verdict, judged.reason
        if verdict == "converged":
            reason += split_caution(metrics)
        if self.stopped is not None:
            reason = f"{self.stopped[1]}; run stopped at t = {self.stopped[0]:g} s"
        return dict(
            robots=len(self.kin),
            duration=self.cfg.duration,
            end_time=end_time,
            stopped_early=self.stopped is not None,
            seed=self.cfg.seed,
            broadcasts=int(self.channel.broadcasts),
            packets=self.channel.status_counts(),
            mac=self.channel.mac_counts(),
            control_updates=int(self.fleet.updates),
            beacons_suppressed=int(self.fleet.suppressed),
            control_ticks=int(self.control_loop.ticks if self.control_loop else 0),
            topology_events=int(self.recorder.topology_events),
            final_potential_energy=float(last["potential_energy"]),
            final_kinetic_energy=float(last["kinetic_energy"]),
            final_total_energy=float(last["total_energy"]),
            final_mean_abs_distance_error=float(last["mean_abs_distance_error"]),
            final_n_components=int(last["n_components"]),
            max_speed=float(metrics["max_speed"].max()),
            **distance_summary(self.kin.distances_at(end_time)),
            verdict=verdict,
            verdict_reason=reason,
            decay_rate=judged.decay_rate,
            at_rest_since=judged.at_rest_since,
            time_to_converge=judged.at_rest_since if verdict == "converged" else None,
            index_rebuilds=int(self.index.rebuilds),
            **fault_summary(self.recorder.faults_table()),
            muted_beacons=int(self.fleet.muted_beacons),
            **self.world_summary(),
            **coverage_summary(last, self.coverage_region, coverage_region_source(self.cfg)),
            **self.sweep_summary(metrics),
            **recovery_summary(
                metrics, self.recorder.faults_table(), self.recorder.packets_table, self.cfg.faults
            ),
        )

    def _clock_now(self, i: int) -> float:
        """Robot ``i``'s clock reading now, seconds (what the reference is read on)."""
        return self.fleet.local_time(i, self.env.now)

    def sweep_summary(self, metrics: pd.DataFrame) -> dict:
        """The path's length (m) and end (s), swept area and formation error; empty without."""
        if self.sweep is None:
            return {}
        return dict(
            reference_length=self.reference.length,
            reference_end_time=self.reference.end,
            **self.sweep.summary(metrics),
        )

    def world_summary(self) -> dict:
        """Wall contacts and sensing instants; empty in open space."""
        if self.walls is None:
            return {}
        return dict(
            wall_contacts=int(self.walls.contacts.sum()),
            robots_that_touched_walls=int((self.walls.contacts > 0).sum()),
            obstacle_sensing_instants=int(self.sensing.instants),
        )


def distance_summary(distances: np.ndarray) -> dict:
    """Total, mean and largest distance travelled by the robots (m; crashed ones included)."""
    return dict(
        total_distance_travelled=float(distances.sum()),
        mean_distance_travelled=float(distances.mean()),
        max_distance_travelled=float(distances.max()),
    )


def _finite_or_none(value: float) -> float | None:
    return value if math.isfinite(value) else None


def fault_summary(faults: pd.DataFrame) -> dict:
    """Injections, detections and detection delays (s) of a ``faults`` table, JSON-ready."""
    detected = faults[faults["event"] == "detected"]
    delays = detected["delay"].to_numpy()
    return dict(
        faults_injected=int((faults["event"] == "injected").sum()),
        packets_rejected=int((faults["event"] == "rejected").sum()),
        fault_detections=len(detected),
        mean_detection_delay=float(delays.mean()) if len(delays) else None,
        max_detection_delay=float(delays.max()) if len(delays) else None,
    )


def run(
    cfg: ScenarioConfig,
    recorder: Recorder | None = None,
    progress: Callable[[float], object] | None = None,
) -> Result:
    """Build and run a scenario; the one-call entry point for notebooks and tests.

    Args:
        cfg: The validated scenario.
        recorder: Where data go. Default: a ``Recorder`` following ``cfg.logging``.
        progress: Called with the simulated time (s) at every state sample. Default none.

    Returns:
        The tables, summary and final state.
    """
    return Simulation(cfg, recorder, progress=progress).run()


def run_to_folder(
    cfg: ScenarioConfig,
    out_dir: str | Path,
    progress: Callable[[float], object] | None = None,
    picture: bool | Callable[[Result, Path], None] = True,
) -> Result:
    """Run a scenario and write its results folder (tables, summary, manifest, picture).

    Args:
        cfg: The validated scenario.
        out_dir: The results folder.
        progress: Called with the simulated time (s) at every state sample. Default none.
        picture: How to draw the picture, as for
            :func:`asyncmsn.recording.writer.write_run`. Default in this process.

    Returns:
        The run's result.
    """
    from asyncmsn.recording.writer import write_run

    result = run(cfg, progress=progress)
    write_run(result, Path(out_dir), picture=picture)
    return result
