"""Robot processes: each robot beacons on its own clock until it is interrupted.

A robot's state is row ``id`` of the shared ``Kinematics`` arrays, its table is row ``id`` of
the fleet's ``TableStore``; between events nothing is computed. What it hears is delivered by
the channel to the fleet, which updates the control of every receiver (``on_receive``); with
``periodic`` updates the robot itself asks for its update right after each beacon instant.
An ``on_receive`` robot that has heard nothing for longer than the neighbour timeout updates
at its own beacon instant too: it forgets the silent neighbours (that is how it detects their
failure) instead of holding a command computed from them forever.

Beacon instants are ``period`` apart on the robot's own clock (``offset + rate t``), so a
drifting clock beacons at a slightly different true rate. With a ``BeaconTrigger`` the robot
only transmits at an instant when it has moved more than ``distance`` since its last packet or
has been silent for ``max_interval`` (periodic event-triggered beaconing); the instants it
stays silent are counted in ``Fleet.suppressed``.

``ControlLoop`` is the fast inner loop of the ``neighbours`` and ``predict`` holds.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Generator
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np
import simpy

from asyncmsn import kernels
from asyncmsn.radio.packet import Packet

if TYPE_CHECKING:
    from asyncmsn.radio.channel import Channel
    from asyncmsn.robot.fleet import Fleet


@dataclass(frozen=True)
class BeaconTrigger:
    """Event-triggered beaconing: transmit only when there is news.

    Attributes:
        distance: Transmit when the robot has moved more than this since its last packet,
            metres.
        max_interval: Transmit anyway once this long has passed since the last packet, on the
            robot's clock, seconds.
    """

    distance: float
    max_interval: float


class BeaconCalendar(Protocol):
    """What a robot asks of a calendar holding its beacon instants (``robot.beacons.Beacons``).

    Injected, so that this module, the slow path, does not depend on the fast path that
    reproduces it.
    """

    seq: np.ndarray
    """Each held robot's next sequence number."""

    def add(self, robot: Robot) -> None:
        """Take ``robot`` (created now, in id order) instead of a process of its own."""

    def give_process(self, robot: Robot) -> simpy.Process:
        """Hand ``robot``, out of the calendar, a process waiting for its pending instant."""


class Robot:
    """One robot's process.

    Args:
        robot_id: Index into the shared arrays.
        env: The SimPy environment.
        fleet: Shared state, tables, clocks and update procedure.
        channel: The radio it beacons on.
        rng: The robot's own random stream (beacon phase and jitter).
        trigger: Event-triggered beaconing; ``None`` beacons at every instant. Default None.
        beacons: A calendar to hold the robot's beacon instants instead of a process of its
            own (``robot.beacons``), until anything asks for its process. Default None.
    """

    def __init__(
        self,
        robot_id: int,
        env: simpy.Environment,
        fleet: Fleet,
        channel: Channel,
        rng: np.random.Generator,
        trigger: BeaconTrigger | None = None,
        beacons: BeaconCalendar | None = None,
    ):
        self.id = robot_id
        self.env = env
        self.fleet = fleet
        self.kin = fleet.kin
        self.channel = channel
        self.rng = rng
        self.trigger = trigger
        self._seq = 0
        self.muted = False
        """A dead transmitter: beacon instants pass without a packet."""
        self.lie: Callable[[float, float, float, float], tuple[float, ...]] | None = None
        """What a byzantine robot reports instead of ``(x, y, vx, vy)``; ``None``: the truth."""
        self._last_sent: tuple[float, float, float] | None = None
        self._me = np.array([robot_id], dtype=np.int64)
        self._beacons = beacons
        self.first_wake: simpy.Event | None = None
        """The first beacon instant, when a calendar started the robot (``run_from_start``)."""
        self._process: simpy.Process | None = None
        if beacons is None:
            self._process = env.process(self.run())
        else:
            beacons.add(self)

    @property
    def process(self) -> simpy.Process:
        """The robot's SimPy process (taking the robot out of a beacon calendar first)."""
        self.leave_calendar()
        return self._process

    @process.setter
    def process(self, process: simpy.Process) -> None:
        self._process = process

    @property
    def in_calendar(self) -> bool:
        """Whether a beacon calendar holds the robot's instants (it has no process yet)."""
        return self._beacons is not None

    def leave_calendar(self) -> None:
        """Give the robot a process of its own if a calendar held it (``Beacons.give_process``)."""
        if self._beacons is not None:
            beacons, self._beacons = self._beacons, None
            self._process = beacons.give_process(self)

    @property
    def seq(self) -> int:
        """The sequence number of the robot's next packet."""
        if self._beacons is not None:
            return int(self._beacons.seq[self.id])
        return self._seq

    @seq.setter
    def seq(self, value: int) -> None:
        self._seq = value

    def run_from_start(self) -> Generator[simpy.Event, object, None]:
        """``run`` from the first instant a calendar's start drew (``first_wake``)."""
        return (yield from self.run(self.first_wake))

    def run(self, wake: simpy.Event | None = None) -> Generator[simpy.Event, object, None]:
        """Beacon every period (with phase and jitter if configured) until interrupted.

        Args:
            wake: The pending beacon instant to wait for first; None (default) starts afresh,
                with the phase.
        """
        settings = self.fleet.settings
        # A period on the robot's own clock lasts period / rate of true time.
        period = settings.period / self.fleet.clock[self.id, 1]
        jitter = settings.jitter
        periodic = settings.controller_on and not settings.update_on_receive
        guarded = settings.controller_on and settings.update_on_receive
        last_update, timeout = self.fleet.last_update, settings.timeout
        # Even a zero phase is a timeout: robot actions are normal-priority events, after
        # the urgent arrivals due at the same instant (see radio.channel).
        if wake is None:
            wake = self.env.timeout(self.rng.uniform(0.0, period) if jitter > 0 else 0.0)
        while True:
            # Sleep until the beacon instant, taking fault interrupts on the way (inline, not
            # a helper generator: this is every beacon's path).
            while True:
                try:
                    yield wake
                    break
                except simpy.Interrupt as interrupt:
                    if not self._take(interrupt.cause):
                        return
                    if wake.processed:
                        break
            if self.muted:
                self.fleet.muted_beacons += 1
            elif self.trigger is None or self._news():
                self.beacon()
            else:
                self.fleet.suppressed += 1
            if periodic or (guarded and self.env.now - last_update[self.id] > timeout):
                self.channel.flush(self.env.now)
                self.fleet.update(self._me)
            if not self.fleet.ideal_clocks:  # a clock_skew fault may have changed the rate
                period = settings.period / self.fleet.clock[self.id, 1]
            wait = period
            if jitter > 0:
                wait *= 1.0 + jitter * (self.rng.random() - 0.5)
            wake = self.env.timeout(wait)

    def _take(self, cause: object) -> bool:
        """Take a fault's interrupt; False when it stops the robot.

        The cause either has an ``apply(robot)`` (it changes the robot, which then sleeps on
        until its next beacon instant, unchanged) or has not (a crash: the process ends).
        """
        apply = getattr(cause, "apply", None)
        if apply is None:
            return False
        apply(self)
        return True

    def affect(self, cause: object) -> None:
        """Deliver a fault's effect (an object with ``apply(robot)``) as an interrupt."""
        if self.process.is_alive:
            self.process.interrupt(cause)
        else:
            cause.apply(self)

    def _news(self) -> bool:
        if self._last_sent is None:
            return True
        stamp, x, y = self._last_sent
        now = self.fleet.local_time(self.id, self.env.now)
        if now - stamp >= self.trigger.max_interval:
            return True
        px, py = self.kin.position_of(self.id, self.env.now)
        return math.hypot(px - x, py - y) > self.trigger.distance

    def beacon(self) -> None:
        """Broadcast a packet of the robot's current position and velocity, stamped by its clock."""
        t = self.env.now
        kin = self.kin
        x, y, vx, vy = kernels.state_at(self.id, t, kin.p, kin.v, kin.u, kin.t)
        if self.lie is not None:
            x, y, vx, vy = self.lie(x, y, vx, vy)
        fleet = self.fleet
        stamp = t if fleet.ideal_clocks else fleet.local_time(self.id, t)
        listed = () if fleet.advertise is None else fleet.advertise(self.id)
        packet = Packet(self.id, self.seq, t, x, y, vx, vy, stamp, listed)
        self.seq += 1
        if self.trigger is not None:
            self._last_sent = (stamp, x, y)
        self.channel.broadcast(packet)

    def crash(self, cause: object = "crash") -> None:
        """Stop for good: no motion, no radio; the process is interrupted with ``cause``."""
        now = self.env.now
        self.kin.stop(self.id, now)
        self.kin.alive[self.id] = False
        self.channel.set_listening(self.id, False)
        self.fleet.index.note_change(self.id, now)
        if self.process.is_alive:
            self.process.interrupt(cause)

    def restart(self) -> None:
        """Come back after a crash with an empty neighbour table, and beacon again.

        The sequence counter survives the reboot (kept in non-volatile memory): receivers that
        still hold an older packet of this robot must take the new ones as newer.
        """
        now = self.env.now
        self.kin.alive[self.id] = True
        self.kin.t[self.id] = now
        self.fleet.forget_all(self.id, now)
        self.channel.set_listening(self.id, True)
        self.fleet.index.note_change(self.id, now)
        self._last_sent = None
        self.process = self.env.process(self.run())


class ControlLoop:
    """The robots' own-state feedback loop under the ``neighbours`` and ``predict`` holds.

    Every ``1 / rate`` seconds it re-evaluates eq. 4 for every running robot from the robot's
    own position and velocity at that instant and the neighbours of its last update
    (``Fleet.hold``); between ticks u is constant, so robot motion stays closed form. The
    loops of all robots tick together (they are fast and their phase does not matter to the
    radio), which makes one engine event and one compiled call per tick. As ``rate`` grows the
    robot's own state acts continuously, the model of ``theory.neighbours_hold_map``; the
    difference is a ZOH of the own-state terms over ``1 / rate``, first order in ``1 / rate``.

    Args:
        env: The SimPy environment.
        fleet: Whose robots it drives.
        channel: Flushed first, so deferred arrivals due now are in the tables.
        rate: Ticks per second, Hz.
    """

    def __init__(self, env: simpy.Environment, fleet: Fleet, channel: Channel, rate: float):
        self.env = env
        self.fleet = fleet
        self.channel = channel
        self.rate = float(rate)
        self.ticks = 0
        self.process = env.process(self.run())

    def run(self) -> Generator[simpy.Event, object, None]:
        """Tick at multiples of ``1 / rate`` (computed, never accumulated, so they do not drift)."""
        alive = self.fleet.kin.alive
        step = 0
        while True:
            step += 1
            yield self.env.timeout(step / self.rate - self.env.now)
            self.channel.flush(self.env.now)
            self.fleet.hold(np.flatnonzero(alive))
            self.ticks += 1
