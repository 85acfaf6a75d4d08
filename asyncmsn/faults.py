"""Failure injection: scheduled faults as engine processes, and what the survivors notice.

Each fault of a scenario's ``faults`` list is a SimPy process that sleeps until its time and
then interrupts the robots it names, with the fault as the interrupt's cause. Nobody is told:
the neighbours of a crashed robot notice only when its packets age past their
``neighbour_timeout`` and they forget it (``Fleet.on_drop``). Each injection and each such
detection is a row of ``faults.parquet``:

``t, kind, robot, detector, event, delay``: ``event`` is ``injected`` (``detector`` -1) or
``detected`` (``detector`` the robot that noticed, ``delay`` seconds since the injection).
"""

from __future__ import annotations

import math
from collections.abc import Generator, Sequence
from typing import TYPE_CHECKING

import simpy

if TYPE_CHECKING:
    from asyncmsn.config.models import CrashFault
    from asyncmsn.recording.recorder import Recorder
    from asyncmsn.robot.fleet import Fleet
    from asyncmsn.robot.process import Robot


class FaultInjector:
    """Runs a fault schedule against the robots and records injections and detections.

    Args:
        env: The SimPy environment.
        robots: The robot processes, indexed by id.
        fleet: Their shared state; its ``on_drop`` hook is taken over for detection.
        faults: The schedule (validated ``faults`` entries of a scenario).
        recorder: Where the rows go.
    """

    def __init__(
        self,
        env: simpy.Environment,
        robots: Sequence[Robot],
        fleet: Fleet,
        faults: Sequence[CrashFault],
        recorder: Recorder,
    ):
        self.env = env
        self.robots = robots
        self.fleet = fleet
        self.recorder = recorder
        self.crashed: dict[int, float] = {}
        """Time of each crashed robot's crash, by id."""
        fleet.on_drop = self._forgotten
        for fault in faults:
            env.process(self._crash(fault))

    def _crash(self, fault: CrashFault) -> Generator[simpy.Event, object, None]:
        yield self.env.timeout(fault.at - self.env.now)
        now = self.env.now
        for robot_id in fault.robots:
            if robot_id in self.crashed:
                continue
            self.robots[robot_id].crash(cause=fault)
            self.crashed[robot_id] = now
            self.recorder.fault(now, fault.kind, robot_id, -1, "injected", math.nan)

    def _forgotten(self, t: float, robot: int, sender: int) -> None:
        crashed_at = self.crashed.get(sender)
        if crashed_at is not None and robot not in self.crashed:
            self.recorder.fault(t, "crash", sender, robot, "detected", t - crashed_at)
