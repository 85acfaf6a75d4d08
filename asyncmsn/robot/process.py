"""A robot: a SimPy process that beacons, listens, and holds its control between updates.

Between events nothing is computed: the robot's state lives in the shared ``Kinematics``
arrays and is advanced in closed form when its input changes. An update

1. advances the robot to now,
2. drops table entries older than the timeout,
3. selects neighbours among the fresh entries within range (or asks the oracle),
4. computes u by the spring law from the positions in the packets (zero-order hold: the
   whole u, damping included, stays constant until the next update),
5. records the neighbours gained and lost (the paper's topological events).
"""

from __future__ import annotations

from collections.abc import Generator
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import simpy

from asyncmsn import kernels
from asyncmsn.radio.packet import Packet
from asyncmsn.robot.table import NeighbourTable

if TYPE_CHECKING:
    from asyncmsn.control.spring import SpringLaw
    from asyncmsn.radio.channel import Channel
    from asyncmsn.recording.recorder import Recorder
    from asyncmsn.robot.neighbourhood import Neighbourhood
    from asyncmsn.robot.state import Kinematics


@dataclass(frozen=True)
class RobotSettings:
    """What every robot of a scenario shares.

    Attributes:
        period: Beacon period in seconds (1 / rate).
        jitter: Per-period jitter as a fraction of the period; 0 means synchronous beacons.
        radio_range: Range in metres used to filter the table for local neighbourhoods.
        timeout: Age in seconds past which a table entry is dropped.
        controller_on: Whether the spring law runs at all.
        update_on_receive: Recompute u at each arrival (else at own beacon instants).
    """

    period: float
    jitter: float
    radio_range: float
    timeout: float
    controller_on: bool
    update_on_receive: bool


class Robot:
    """One robot's behaviour; its state is row ``robot_id`` of the shared arrays.

    Args:
        robot_id: Index into the shared arrays.
        env: The SimPy environment.
        kinematics: Shared state arrays.
        channel: The radio it beacons on and listens to.
        neighbourhood: Neighbour-selection strategy.
        law: The control law.
        settings: Shared scenario settings.
        rng: The robot's own random stream (beacon phase and jitter).
        recorder: Where topological events go.
    """

    def __init__(
        self,
        robot_id: int,
        env: simpy.Environment,
        kinematics: Kinematics,
        channel: Channel,
        neighbourhood: Neighbourhood,
        law: SpringLaw,
        settings: RobotSettings,
        rng: np.random.Generator,
        recorder: Recorder,
    ):
        self.id = robot_id
        self.env = env
        self.kin = kinematics
        self.channel = channel
        self.neighbourhood = neighbourhood
        self.law = law
        self.settings = settings
        self.rng = rng
        self.recorder = recorder
        self.table = NeighbourTable()
        self.neighbours = np.zeros(0, dtype=np.intp)
        self.seq = 0
        self.updates = 0
        self.compiled = getattr(law, "compiled", False)
        """Use the fused compiled update when the neighbourhood allows it."""
        channel.attach(robot_id, self.receive)
        self.process = env.process(self.run())

    # --- behaviour ------------------------------------------------------------------------

    def run(self) -> Generator[simpy.Event, object, None]:
        """Beacon every period (with phase and jitter if configured) until interrupted."""
        settings = self.settings
        period, jitter = settings.period, settings.jitter
        try:
            if jitter > 0:
                yield self.env.timeout(self.rng.uniform(0.0, period))
            while True:
                self.beacon()
                if settings.controller_on and not settings.update_on_receive:
                    self.update()
                wait = period
                if jitter > 0:
                    wait *= 1.0 + jitter * (self.rng.random() - 0.5)
                yield self.env.timeout(wait)
        except simpy.Interrupt:
            return

    def beacon(self) -> None:
        """Broadcast a timestamped packet of the robot's current position and velocity."""
        t = self.env.now
        kin, i = self.kin, self.id
        tau = t - kin.t[i]
        px, py = kin.p[i]
        vx, vy = kin.v[i]
        ux, uy = kin.u[i]
        packet = Packet(
            i,
            self.seq,
            t,
            px + tau * (vx + 0.5 * tau * ux),
            py + tau * (vy + 0.5 * tau * uy),
            vx + tau * ux,
            vy + tau * uy,
        )
        self.seq += 1
        self.channel.broadcast(packet)

    def receive(self, packet: Packet) -> None:
        """Keep the newest packet per sender (copies may arrive out of order)."""
        self.table.store(packet)
        if self.settings.update_on_receive and self.settings.controller_on:
            self.update()

    def update(self) -> None:
        """Recompute and hold the control input from what the robot knows now."""
        selection = self.neighbourhood.compiled_selection
        if self.compiled and selection is not None:
            ids = self._compiled_update(*selection)
        else:
            ids = np.sort(self._generic_update())
        if not kernels.same_ids(ids, self.neighbours):
            self.recorder.topology_change(self.env.now, self.id, self.neighbours, ids)
            self.neighbours = ids
        self.updates += 1

    def _compiled_update(self, knn: int, gabriel: bool) -> np.ndarray:
        kin, table, index, law = self.kin, self.table, self.channel.index, self.law
        ids, stale = kernels.spring_update(
            self.id, self.env.now, kin.p, kin.v, kin.u, kin.t, index.snapshot, index.bounds,
            table.data, table.ids, self.settings.timeout, self.settings.radio_range**2,
            law.k, law.c, law.kv, knn, gabriel,
        )  # fmt: skip
        if len(stale):
            table.remove_rows(stale)
        return ids

    def _generic_update(self) -> np.ndarray:
        t = self.env.now
        kin, i = self.kin, self.id
        kin.advance(i, t)
        own = kin.p[i].copy()
        table = self.table
        fresh, usable = kernels.usable_rows(
            table.data, t, self.settings.timeout, own[0], own[1], self.settings.radio_range**2
        )
        if self.neighbourhood.oracle:
            ids, pos = self.neighbourhood.select(i, t, own, None, None)
        else:
            ids, pos = table.ids[usable], table.data[usable, 1:3]
            ids, pos = self.neighbourhood.select(i, t, own, ids, pos)
        if not fresh.all():
            table.remove_rows(np.flatnonzero(~fresh))
        kin.u[i] = self.law.control(i, own, kin.v[i], ids, pos)
        self.channel.index.note_change(i, t)
        return ids

    def crash(self) -> None:
        """Stop for good: no motion, no radio (used by failure injection)."""
        self.kin.stop(self.id, self.env.now)
        self.kin.alive[self.id] = False
        self.channel.listening[self.id] = False
        self.channel.index.note_change(self.id, self.env.now)
        if self.process.is_alive:
            self.process.interrupt("crash")
