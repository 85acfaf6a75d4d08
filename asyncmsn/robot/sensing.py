"""Obstacle sensing: every robot samples the obstacles around it at its own rate.

At each sensing instant (``k / sensing_rate``, the same for every robot) each running
robot reads the closest point of every obstacle within ``sensing_range`` of its true
position (``World.sense``), and of every crashed robot when those are left as static
obstacles. The readings are held until the next instant, as packets are. A new reading is
news like a packet: robots that update on arrival update on it too.
"""

from __future__ import annotations

from collections.abc import Generator
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import simpy

    from asyncmsn.robot.fleet import Fleet
    from asyncmsn.world.world import World


class ObstacleSensing:
    """The sensing process of all robots.

    Args:
        env: The SimPy environment.
        fleet: The robots (positions, liveness, the update procedure).
        world: What there is to sense.
        rate: Sensing instants per second (Hz).
        sensing_range: Distance within which an obstacle is sensed, metres.
        crashed_are_obstacles: Whether crashed robots are sensed as point obstacles.
        readings: The list to keep the readings in, one entry per robot (shared with the
            control law); a new one if omitted.
    """

    def __init__(
        self,
        env: simpy.Environment,
        fleet: Fleet,
        world: World,
        rate: float,
        sensing_range: float,
        crashed_are_obstacles: bool = False,
        readings: list[np.ndarray] | None = None,
    ):
        self.env, self.fleet, self.world = env, fleet, world
        self.period = 1.0 / rate
        self.range = sensing_range
        self.crashed_are_obstacles = crashed_are_obstacles
        n = len(fleet.kin)
        self.readings = readings if readings is not None else [np.zeros((0, 2))] * n
        """Each robot's latest readings: closest obstacle points, shape (m_i, 2), metres."""
        self.instants = 0
        """Sensing instants so far."""
        env.process(self.run())

    def sense(self) -> np.ndarray:
        """Take every running robot's readings now; return the ids of those robots."""
        kin = self.fleet.kin
        t = self.env.now
        running = np.flatnonzero(kin.alive)
        positions = kin.positions_at(t, running)
        seen = self.world.sense(positions, self.range)
        wrecks = np.flatnonzero(~kin.alive) if self.crashed_are_obstacles else ()
        if len(wrecks):
            wreck_at = kin.positions_at(t, wrecks)
            near = np.hypot(*(positions[:, None, :] - wreck_at[None, :, :]).T).T <= self.range
        for row, i in enumerate(running.tolist()):
            points = seen[row]
            if len(wrecks) and near[row].any():
                points = np.concatenate([points, wreck_at[near[row]]])
            self.readings[i] = points
        self.instants += 1
        return running

    def run(self) -> Generator[simpy.Event, object, None]:
        """Sense at every instant; robots that update on arrival then update."""
        step = 0
        while True:
            running = self.sense()
            if self.fleet.reacts and len(running):
                self.fleet.update(running)
            step += 1
            yield self.env.timeout(step * self.period - self.env.now)
