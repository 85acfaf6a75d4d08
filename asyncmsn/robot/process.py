"""A robot: a SimPy process that beacons every period until it is interrupted.

Its state is row ``id`` of the shared ``Kinematics`` arrays, its table is row ``id`` of the
fleet's ``TableStore``; between events nothing is computed. What it hears is delivered by the
channel to the fleet, which updates the control of every receiver (``on_receive``); with
``periodic`` updates the robot itself asks for its update right after each beacon.
"""

from __future__ import annotations

from collections.abc import Generator
from typing import TYPE_CHECKING

import numpy as np
import simpy

from asyncmsn import kernels
from asyncmsn.radio.packet import Packet

if TYPE_CHECKING:
    from asyncmsn.radio.channel import Channel
    from asyncmsn.robot.fleet import Fleet


class Robot:
    """One robot's process.

    Args:
        robot_id: Index into the shared arrays.
        env: The SimPy environment.
        fleet: Shared state, tables and update procedure.
        channel: The radio it beacons on.
        rng: The robot's own random stream (beacon phase and jitter).
    """

    def __init__(
        self,
        robot_id: int,
        env: simpy.Environment,
        fleet: Fleet,
        channel: Channel,
        rng: np.random.Generator,
    ):
        self.id = robot_id
        self.env = env
        self.fleet = fleet
        self.kin = fleet.kin
        self.channel = channel
        self.rng = rng
        self.seq = 0
        self._me = np.array([robot_id], dtype=np.int64)
        self.process = env.process(self.run())

    def run(self) -> Generator[simpy.Event, object, None]:
        """Beacon every period (with phase and jitter if configured) until interrupted."""
        settings = self.fleet.settings
        period, jitter = settings.period, settings.jitter
        periodic = settings.controller_on and not settings.update_on_receive
        try:
            # Even a zero phase is a timeout: robot actions are normal-priority events, after
            # the urgent arrivals due at the same instant (see radio.channel).
            yield self.env.timeout(self.rng.uniform(0.0, period) if jitter > 0 else 0.0)
            while True:
                self.beacon()
                if periodic:
                    self.channel.flush(self.env.now)
                    self.fleet.update(self._me)
                wait = period
                if jitter > 0:
                    wait *= 1.0 + jitter * (self.rng.random() - 0.5)
                yield self.env.timeout(wait)
        except simpy.Interrupt:
            return

    def beacon(self) -> None:
        """Broadcast a timestamped packet of the robot's current position and velocity."""
        t = self.env.now
        kin = self.kin
        x, y, vx, vy = kernels.state_at(self.id, t, kin.p, kin.v, kin.u, kin.t)
        packet = Packet(self.id, self.seq, t, x, y, vx, vy)
        self.seq += 1
        self.channel.broadcast(packet)

    def crash(self) -> None:
        """Stop for good: no motion, no radio (used by failure injection)."""
        now = self.env.now
        self.kin.stop(self.id, now)
        self.kin.alive[self.id] = False
        self.channel.set_listening(self.id, False)
        self.fleet.index.note_change(self.id, now)
        if self.process.is_alive:
            self.process.interrupt("crash")
