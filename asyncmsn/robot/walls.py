"""Physical walls: robots slide along them and never pass through (``world`` section).

A robot's motion between events is a parabola (``robot.state``), so the instant it first
meets a wall is a root (``world.impact``), computed whenever its input changes. One engine
event waits for the earliest such instant over all robots. At a contact the robot is put
``contact_gap`` back on its free side and loses the parts of its velocity and input that
point into the wall (a perfectly inelastic contact with a frictionless wall: the wall's
reaction cancels them); it then slides along the wall until its next input. Every later
input of a robot touching a wall loses its part into the wall in the same way, and a robot
wedged in a corner it cannot slide out of stops until an input leads out.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from typing import TYPE_CHECKING

import numpy as np

from asyncmsn.world import impact
from asyncmsn.world.world import project_out

if TYPE_CHECKING:
    import simpy

    from asyncmsn.robot.state import Kinematics
    from asyncmsn.world.world import World


class WallContacts:
    """Schedules and resolves every robot's contacts with the walls of a world.

    Args:
        env: The SimPy environment.
        kinematics: Shared robot state; contacts rewrite a robot's row.
        world: The walls.
    """

    def __init__(self, env: simpy.Environment, kinematics: Kinematics, world: World):
        n = len(kinematics)
        self.env = env
        self.kin = kinematics
        self.world = world
        self.due = np.full(n, math.inf)
        """Time of each robot's next contact under its current input, seconds."""
        self.contacts = np.zeros(n, dtype=np.int64)
        """Contacts so far, per robot."""
        self.on_contact: Callable[[int], None] | None = None
        """Called as ``on_contact(robot)`` once a contact has rewritten the robot's state."""
        self._armed: simpy.Event | None = None
        self._armed_at = math.inf

    def constrain(self, robots: Iterable[int]) -> list[int]:
        """Remove the parts of new inputs that push robots touching a wall into it.

        Returns:
            The robots whose input or velocity changed.
        """
        kin, changed = self.kin, []
        for i in robots:
            normals = self.world.contact_normals(kin.p[i])
            if len(normals) == 0:
                continue
            u, v = project_out(kin.u[i], normals), project_out(kin.v[i], normals)
            if not (np.array_equal(u, kin.u[i]) and np.array_equal(v, kin.v[i])):
                kin.u[i], kin.v[i] = u, v
                changed.append(i)
        return changed

    def schedule(self, robots: Iterable[int]) -> None:
        """Recompute the next contact of ``robots`` after their motion changed."""
        for i in robots:
            self.due[i] = self._next_contact(i)[0]
        self._arm()

    def _next_contact(self, i: int) -> tuple[float, int, int]:
        kin = self.kin
        if not kin.alive[i]:
            return math.inf, impact.NO_WALL, -1
        tau, kind, index = self.world.first_impact(kin.p[i], kin.v[i], kin.u[i])
        return kin.t[i] + tau, kind, index

    def _arm(self) -> None:
        first = float(self.due.min(initial=math.inf))
        if first >= self._armed_at or not math.isfinite(first):
            return
        event = self.env.timeout(max(first - self.env.now, 0.0))
        event.callbacks.append(self._fire)
        self._armed, self._armed_at = event, first

    def _fire(self, event: simpy.Event) -> None:
        if event is not self._armed:
            return  # superseded by an earlier contact
        self._armed, self._armed_at = None, math.inf
        now = self.env.now
        # The event's time is the due time up to rounding; a due time recomputed from the
        # robot's current state confirms the contact.
        slack = 1e-9 * (1.0 + abs(now))
        for i in np.flatnonzero(self.due <= now + slack).tolist():
            due, kind, index = self._next_contact(i)
            if due <= now + slack:
                self._touch(i, now, kind, index)
                due = self._next_contact(i)[0]
            self.due[i] = due
        self._arm()

    def _touch(self, i: int, t: float, kind: int, index: int) -> None:
        kin, world = self.kin, self.world
        kin.advance(i, t)
        kin.p[i] = world.settle(world.push_out(kin.p[i], kin.v[i], kind, index))
        normals = world.contact_normals(kin.p[i])
        kin.v[i] = project_out(kin.v[i], normals)
        kin.u[i] = project_out(kin.u[i], normals)
        self.contacts[i] += 1
        if self.on_contact is not None:
            self.on_contact(i)
