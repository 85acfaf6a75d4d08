"""Failure injection: scheduled faults as engine processes, and what the survivors notice.

Each fault of a scenario's ``faults`` list is a SimPy process that sleeps until its time and
then acts: robot faults interrupt or alter the robots they target (a crash interrupts the
robot's process with the fault as the cause), link faults put an impairment on the channel
for their interval. Nobody is told: the neighbours of a silent robot (crashed, rebooting,
muted) notice only when its packets age past their ``neighbour_timeout`` and they forget it
(``Fleet.on_drop``). Every injection, end, detection and rejected packet is a row of
``faults.parquet``:

``t, kind, robot, detector, event, delay, age``, with ``event`` one of ``injected`` and
``ended`` (``detector`` -1), ``detected`` (``detector`` the robot that forgot the silent one,
``delay`` seconds since the injection, ``age`` the age of the last packet it had heard, on its
own clock: just over the timeout; for ``clock_skew``, a receiver whose clock disagrees with
``robot``'s stamps by more than the timeout, see ``ClockCheck``) and ``rejected``
(``detector`` refused a packet of ``robot`` that failed a plausibility check,
``RobustConfig``). Link faults have ``robot`` -1.

Random targets (``fraction``) and times (``mtbf``) come from the fault's own stream, keyed by
its position in the list, so adding a fault never changes another's draws.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Generator, Sequence
from typing import TYPE_CHECKING

import numpy as np
import simpy

from asyncmsn.config.fault_models import (
    LINK_FAULTS,
    BlackoutFault,
    ByzantineFault,
    ClockSkewFault,
    CrashFault,
    DeafFault,
    FreezeFault,
    LatencySpikeFault,
    LossBurstFault,
    MuteFault,
    PartitionFault,
    RebootFault,
    RobustConfig,
)
from asyncmsn.streams import Component

if TYPE_CHECKING:
    from asyncmsn.config.fault_models import Fault
    from asyncmsn.radio.channel import Channel
    from asyncmsn.radio.packet import Packet
    from asyncmsn.recording.recorder import Recorder
    from asyncmsn.robot.fleet import Fleet
    from asyncmsn.robot.process import Robot
    from asyncmsn.streams import Streams

SILENT = (CrashFault, RebootFault, MuteFault)
"""Faults that stop a robot's packets: the ones its neighbours can detect by the timeout."""


# --- link impairments ---------------------------------------------------------------------


class Partition:
    """Cuts every link between group ``a`` and group ``b`` (both directions)."""

    def __init__(self, n: int, a: Sequence[int], b: Sequence[int]):
        self.side = np.zeros(n, dtype=np.int8)
        self.side[list(a)] = 1
        self.side[list(b)] = 2

    def blocks(self, src: int, receivers: np.ndarray, there: np.ndarray) -> np.ndarray:
        """Copies whose sender and receiver are on opposite sides."""
        mine, theirs = self.side[src], self.side[receivers]
        return (mine != 0) & (theirs != 0) & (theirs != mine)


class Blackout:
    """A jammed region: no copy reaches a receiver inside it."""

    def __init__(self, box: tuple[float, float, float, float]):
        self.box = box

    def blocks(self, src: int, receivers: np.ndarray, there: np.ndarray) -> np.ndarray:
        """Copies whose receiver is inside the box at send time."""
        xmin, ymin, xmax, ymax = self.box
        x, y = there[:, 0], there[:, 1]
        return (x >= xmin) & (x <= xmax) & (y >= ymin) & (y <= ymax)


class LossBurst:
    """Independent extra loss on every link."""

    def __init__(self, p: float, rng: np.random.Generator):
        self.p, self.rng = p, rng

    def blocks(self, src: int, receivers: np.ndarray, there: np.ndarray) -> np.ndarray:
        """Each copy independently with probability ``p``."""
        return self.rng.random(len(receivers)) < self.p


# --- false positions ------------------------------------------------------------------------


def lie_for(fault: ByzantineFault, truth: tuple[float, float], rng: np.random.Generator):
    """What a byzantine robot reports instead of ``(x, y, vx, vy)``."""
    if fault.mode == "offset":
        dx, dy = fault.offset
        return lambda x, y, vx, vy: (x + dx, y + dy, vx, vy)
    if fault.mode == "noise":
        sigma = fault.noise
        return lambda x, y, vx, vy: (
            x + sigma * rng.standard_normal(),
            y + sigma * rng.standard_normal(),
            vx,
            vy,
        )
    x0, y0 = truth
    return lambda x, y, vx, vy: (x0, y0, 0.0, 0.0)


class PlausibilityCheck:
    """Receivers refuse packets whose positions cannot be true (the robust mode).

    Two checks, each optional: the claimed position must agree with the range the receiver
    measures to the sender (the simulator knows the true distance at arrival, as ranging
    would) within ``range_tolerance``; and it must not have moved from the sender's previous
    packet in the receiver's table faster than ``max_speed`` by their time stamps. A refused
    copy was delivered by the radio but never reaches the table.

    Args:
        settings: Which checks, with their thresholds.
        fleet: The receivers' state and tables.
        env: For the current time.
        recorder: Where ``rejected`` rows go.
    """

    def __init__(
        self, settings: RobustConfig, fleet: Fleet, env: simpy.Environment, recorder: Recorder
    ):
        self.settings, self.fleet, self.env, self.recorder = settings, fleet, env, recorder
        self.rejected = 0

    def __call__(self, packet: Packet, receivers: np.ndarray) -> np.ndarray:
        """The receivers that accept ``packet``."""
        t, kin = self.env.now, self.fleet.kin
        claimed = np.array([packet.x, packet.y])
        own = kin.positions_at(t, receivers)
        ok = np.ones(len(receivers), dtype=bool)
        tolerance = self.settings.range_tolerance
        if tolerance is not None:
            sender = kin.positions_at(t, np.array([packet.src]))[0]
            measured = np.linalg.norm(own - sender, axis=1)
            ok &= np.abs(np.linalg.norm(own - claimed, axis=1) - measured) <= tolerance
        if self.settings.max_speed is not None:
            for q, r in enumerate(receivers.tolist()):
                previous = self.fleet.tables.get(r, packet.src)
                if previous is None or not ok[q]:
                    continue
                elapsed = max(packet.stamp - previous[0], 0.0)
                jump = math.hypot(packet.x - previous[1], packet.y - previous[2])
                ok[q] = jump <= self.settings.max_speed * elapsed + 1e-9
        if not ok.all():
            for r in receivers[~ok].tolist():
                self.recorder.fault(t, "byzantine", packet.src, r, "rejected", math.nan)
            self.rejected += int((~ok).sum())
        return receivers[ok]


# --- clocks --------------------------------------------------------------------------------


class ClockCheck:
    """Receivers judge freshness on their own clock when a packet's stamp cannot be right.

    A neighbour's packets are judged by their age, the receiver's clock minus the sender's
    stamp. A clock that jumps by more than the timeout (``clock_skew``) breaks that for good:
    a sender stepped back looks older than the timeout in every packet and everyone drops
    it; one stepped forward makes its own clock say that everything it heard is stale. A
    packet that arrives with an age beyond ``±timeout`` is therefore inconsistent (latency is
    far below the timeout): the receiver stores it stamped with its own clock at arrival, so
    the sender stays a neighbour as long as it is heard, and reports the pair once per jump,
    as a ``detected`` row of ``faults.parquet`` (``robot`` the sender, ``detector`` the
    receiver, ``age`` the apparent age on the receiver's clock, ``delay`` since the latest
    jump). Installed only when the scenario has ``clock_skew`` faults, so that every other
    run keeps the radio's batched fast paths.

    Args:
        fleet: The receivers' state, clocks and tables.
        env: For the current time.
        recorder: Where ``detected`` rows go.
        timeout: The neighbour timeout, seconds.
        inner: A check that runs first (the plausibility check), or ``None``.
    """

    def __init__(
        self,
        fleet: Fleet,
        env: simpy.Environment,
        recorder: Recorder,
        timeout: float,
        inner: Callable[[Packet, np.ndarray], np.ndarray] | None = None,
    ):
        self.fleet, self.env, self.recorder = fleet, env, recorder
        self.timeout, self.inner = timeout, inner
        self.jumps: list[float] = []
        """Times of the ``clock_skew`` injections so far, s."""
        self._reported: set[tuple[int, int, int]] = set()

    def __call__(self, packet: Packet, receivers: np.ndarray) -> np.ndarray:
        """The receivers whose clocks agree with ``packet``'s stamp; the others are served."""
        if self.inner is not None:
            receivers = self.inner(packet, receivers)
        if not len(receivers):
            return receivers
        t, clock = self.env.now, self.fleet.clock
        local = clock[receivers, 0] + clock[receivers, 1] * t
        age = local - packet.stamp
        odd = np.abs(age) > self.timeout
        if not odd.any():
            return receivers
        since = self.jumps[-1] if self.jumps else math.nan
        for r, now, apparent in zip(receivers[odd].tolist(), local[odd], age[odd], strict=True):
            key = (r, packet.src, len(self.jumps))
            if key not in self._reported:
                self._reported.add(key)
                self.recorder.fault(
                    t, "clock_skew", packet.src, r, "detected", t - since, float(apparent)
                )
            self.fleet.take(packet._replace(stamp=float(now)), np.array([r]))
        return receivers[~odd]


# --- the injector ---------------------------------------------------------------------------


class FaultEffect:
    """The cause of a fault's interrupt: what the robot's process does when it takes it.

    Args:
        fault: The fault's config entry (``freeze``, ``mute``, ``deaf``, ``byzantine`` or
            ``clock_skew``).
        begins: True when the fault starts, False when it ends.
        lie: For a starting ``byzantine`` fault, what the robot reports instead of the truth.
    """

    def __init__(self, fault: Fault, begins: bool, lie: Callable | None = None):
        self.fault, self.begins, self.lie = fault, begins, lie

    def apply(self, robot: Robot) -> None:
        """Change ``robot`` now (called by its process when it takes the interrupt)."""
        fault, begins, now = self.fault, self.begins, robot.env.now
        if isinstance(fault, FreezeFault):
            robot.fleet.freeze(robot.id, now, begins)
        elif isinstance(fault, MuteFault):
            robot.muted = begins
        elif isinstance(fault, DeafFault):
            robot.channel.set_listening(robot.id, not begins)
        elif isinstance(fault, ByzantineFault):
            robot.lie = self.lie if begins else None
        elif isinstance(fault, ClockSkewFault):
            robot.fleet.skew_clock(robot.id, now, fault.jump, fault.drift)

    def __repr__(self) -> str:
        return f"FaultEffect({self.fault.kind} {'begins' if self.begins else 'ends'})"


class FaultInjector:
    """Runs a fault schedule against the robots and the channel, and records what happens.

    Args:
        env: The SimPy environment.
        robots: The robot processes, indexed by id.
        fleet: Their shared state; its ``on_drop`` hook is taken over for detection.
        channel: Where link faults act.
        faults: The schedule (validated ``faults`` entries of a scenario).
        recorder: Where the rows go.
        streams: Source of each fault's random stream.
        robust: Receivers' plausibility checks. Default: off.
    """

    def __init__(
        self,
        env: simpy.Environment,
        robots: Sequence[Robot],
        fleet: Fleet,
        channel: Channel,
        faults: Sequence[Fault],
        recorder: Recorder,
        streams: Streams,
        robust: RobustConfig | None = None,
    ):
        self.env = env
        self.robots = robots
        self.fleet = fleet
        self.channel = channel
        self.recorder = recorder
        self.silent: dict[int, tuple[str, float]] = {}
        """Robots whose packets a fault has stopped: ``(kind, since)`` by id."""
        self._noticed: set[tuple[int, int, float]] = set()
        fleet.on_drop = self._forgotten
        self.check = None
        if robust is not None and robust.enabled:
            self.check = PlausibilityCheck(robust, fleet, env, recorder)
            fleet.accept = self.check
        self.clock_check = None
        if any(isinstance(fault, ClockSkewFault) for fault in faults):
            timeout = fleet.settings.timeout
            self.clock_check = ClockCheck(fleet, env, recorder, timeout, inner=self.check)
            fleet.accept = self.clock_check
        n = len(robots)
        for index, fault in enumerate(faults):
            rng = streams.generator(Component.FAULTS, index)
            if isinstance(fault, LINK_FAULTS):
                env.process(self._link_fault(fault, rng))
                continue
            targets = self._targets(fault, n, rng)
            if fault.mtbf is not None:
                times = rng.exponential(fault.mtbf, size=len(targets))
                for robot_id, at in zip(targets, times.tolist(), strict=True):
                    env.process(self._robot_fault(fault, [robot_id], at, rng))
            else:
                env.process(self._robot_fault(fault, targets, fault.at, rng))

    @staticmethod
    def _targets(fault, n: int, rng: np.random.Generator) -> list[int] | None:
        if fault.robots is not None:
            return list(fault.robots)
        if fault.fraction is not None:
            count = max(1, round(fault.fraction * n))
            return sorted(rng.choice(n, size=count, replace=False).tolist())
        return None  # a region, resolved when the fault strikes

    def _inside(self, box: tuple[float, float, float, float]) -> list[int]:
        kin = self.fleet.kin
        positions = kin.positions_at(self.env.now)
        x, y = positions[:, 0], positions[:, 1]
        inside = (x >= box[0]) & (x <= box[2]) & (y >= box[1]) & (y <= box[3]) & kin.alive
        return np.flatnonzero(inside).tolist()

    def _robot_fault(
        self, fault, targets: list[int] | None, at: float, rng: np.random.Generator
    ) -> Generator[simpy.Event, object, None]:
        yield self.env.timeout(at - self.env.now)
        now = self.env.now
        if targets is None:
            targets = self._inside(fault.region)
        struck = [r for r in targets if self.fleet.kin.alive[r]]
        if isinstance(fault, ClockSkewFault) and struck:
            self.clock_check.jumps.append(now)
        for robot_id in struck:
            self._begin(fault, robot_id, rng)
            self.recorder.fault(now, fault.kind, robot_id, -1, "injected", math.nan)
        duration = getattr(fault, "duration", None)
        if duration is None or isinstance(fault, CrashFault | ClockSkewFault):
            return
        yield self.env.timeout(duration)
        for robot_id in struck:
            if self._end(fault, robot_id):
                self.recorder.fault(self.env.now, fault.kind, robot_id, -1, "ended", math.nan)

    def _begin(self, fault, robot_id: int, rng: np.random.Generator) -> None:
        now, robot, fleet = self.env.now, self.robots[robot_id], self.fleet
        if isinstance(fault, SILENT):
            self.silent.setdefault(robot_id, (fault.kind, now))
        if isinstance(fault, CrashFault | RebootFault):
            robot.crash(cause=fault)
            return
        lie = None
        if isinstance(fault, ByzantineFault):
            lie = lie_for(fault, fleet.kin.position_of(robot_id, now), rng)
        robot.affect(FaultEffect(fault, True, lie))

    def _end(self, fault, robot_id: int) -> bool:
        """Undo ``fault`` on ``robot_id``; False when there was nothing to undo (it crashed)."""
        robot, fleet = self.robots[robot_id], self.fleet
        if isinstance(fault, RebootFault):
            if self.silent.get(robot_id, ("",))[0] != "reboot":
                return False  # crashed for good meanwhile
            robot.restart()
        elif not fleet.kin.alive[robot_id]:
            return False
        else:
            robot.affect(FaultEffect(fault, False))
        if isinstance(fault, SILENT):
            self.silent.pop(robot_id, None)
        return True

    def _link_fault(self, fault, rng: np.random.Generator) -> Generator[simpy.Event, object, None]:
        yield self.env.timeout(fault.at - self.env.now)
        channel = self.channel
        # Copies due before the fault arrive under the old conditions.
        channel.flush(self.env.now)
        impairment = None
        if isinstance(fault, PartitionFault):
            impairment = Partition(channel.n, *fault.groups)
        elif isinstance(fault, BlackoutFault):
            impairment = Blackout(fault.region)
        elif isinstance(fault, LossBurstFault):
            impairment = LossBurst(fault.loss, rng)
        elif isinstance(fault, LatencySpikeFault):
            channel.extra_delay += fault.delay
        if impairment is not None:
            channel.impairments.append(impairment)
        self.recorder.fault(self.env.now, fault.kind, -1, -1, "injected", math.nan)
        if fault.duration is None:
            return
        yield self.env.timeout(fault.duration)
        channel.flush(self.env.now)
        if impairment is not None:
            channel.impairments.remove(impairment)
        else:
            channel.extra_delay -= fault.delay
        self.recorder.fault(self.env.now, fault.kind, -1, -1, "ended", math.nan)

    def _forgotten(self, t: float, robot: int, sender: int, stamp: float) -> None:
        silent = self.silent.get(sender)
        if silent is None or not self.fleet.kin.alive[robot]:
            return
        kind, since = silent
        key = (robot, sender, since)
        if key not in self._noticed:
            self._noticed.add(key)
            age = self.fleet.local_time(robot, t) - stamp
            self.recorder.fault(t, kind, sender, robot, "detected", t - since, age)
