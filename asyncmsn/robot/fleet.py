"""What all robots share: their tables, their neighbour sets, and the update procedure.

An update of robot ``i`` at time ``t``

1. advances it to ``t`` (closed form),
2. takes the fresh table rows within range (entries older than the timeout are dropped),
3. selects neighbours among them (or asks the oracle),
4. computes u by the control law from the positions in the packets (dead-reckoned to now
   under the ``predict`` hold), applies the actuator limits (``kernels.limit_input``) and
   holds it,
5. records the neighbours gained and lost (the paper's topological events).

Under the ``zoh`` hold that u, damping included, stays constant until the next update. Under
``neighbours`` and ``predict`` a fast inner loop (``hold``, driven by ``ControlLoop``)
re-evaluates u from the robot's own current state and the neighbour set of its last update.

Ages are computed on the reader's own clock (``clock`` rows ``(offset, rate)``) from the stamp
the sender's clock put in the packet.

For the built-in spring law over ``pdt``/``pdt_knn`` the whole update of every receiver of an
arrival runs in one compiled call (``kernels.receive_and_update``, ``kernels.update_robots``);
any other strategy or law, and any kinematics with more state than ``p, v`` (unicycles, see
``Kinematics.compiled_advance``), runs the generic path below, which computes the same numbers.
The compiled calls advance each robot they update themselves, adding its segment to its
odometer as ``Kinematics.advance`` does (``kernels.advance``).

Fast paths here, each with the slow path it reproduces and the tests that prove it bit for bit:

* the compiled update (``kernels.receive_and_update``, ``kernels.update_robots``) reproduces
  the generic one (``TableStore.deliver``, ``Fleet._generic_update``):
  ``tests/test_simulation.py::test_compiled_update_equals_generic_path_bit_for_bit``,
  ``tests/test_limits.py::test_limits_give_the_same_numbers_on_the_generic_path``;
* ``Fleet.receive_batch`` (``robot.arrivals``) reproduces ``Fleet.receive`` one engine instant
  at a time: ``tests/test_fast_paths.py::test_copies_taken_in_batches_equal_one_instant_at_a_time``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from typing import TYPE_CHECKING

import numpy as np

from asyncmsn import kernels
from asyncmsn.radio.packet import STORED, Packet
from asyncmsn.robot import arrivals
from asyncmsn.robot.table import TableStore

if TYPE_CHECKING:
    import simpy

    from asyncmsn.control import ControlLaw
    from asyncmsn.radio.index import RangeIndex
    from asyncmsn.recording.recorder import Recorder
    from asyncmsn.robot.neighbourhood import Neighbourhood
    from asyncmsn.robot.state import Kinematics
    from asyncmsn.robot.walls import WallContacts


@dataclass(frozen=True)
class RobotSettings:
    """What every robot of a scenario shares.

    Attributes:
        period: Beacon period in seconds (1 / rate).
        jitter: Per-period jitter as a fraction of the period; 0 means synchronous beacons.
        radio_range: Range in metres used to filter the table for local neighbourhoods.
        timeout: Age in seconds past which a table entry is dropped.
        controller_on: Whether the control law runs at all.
        update_on_receive: Recompute u at each arrival (else at own beacon instants).
        hold: ``zoh``, ``neighbours`` or ``predict`` (see the module docstring).
        max_accel: Largest ``|u|``, m/s²; ``inf`` for none.
        max_speed: Largest speed, m/s; ``inf`` for none (see ``kernels.limit_input``).
    """

    period: float
    jitter: float
    radio_range: float
    timeout: float
    controller_on: bool
    update_on_receive: bool
    hold: str = "zoh"
    max_accel: float = math.inf
    max_speed: float = math.inf


class Fleet:
    """Shared tables and the update procedure of all robots.

    Args:
        env: The SimPy environment (for the current time).
        kinematics: Shared state arrays.
        index: The radio's range index (its motion bounds are raised on every update).
        neighbourhood: Neighbour-selection strategy.
        law: The control law (see ``asyncmsn.control.ControlLaw``).
        settings: Shared scenario settings.
        recorder: Where topological events go.
        clock: Every robot's clock ``(offset s, rate)``, shape (n, 2). Default ideal clocks.
        walls: Physical walls robots cannot pass (``robot.walls``). Default none.
    """

    def __init__(
        self,
        env: simpy.Environment,
        kinematics: Kinematics,
        index: RangeIndex,
        neighbourhood: Neighbourhood,
        law: ControlLaw,
        settings: RobotSettings,
        recorder: Recorder,
        clock: np.ndarray | None = None,
        walls: WallContacts | None = None,
    ):
        n = len(kinematics)
        self.env = env
        self.kin = kinematics
        self.index = index
        self.neighbourhood = neighbourhood
        self.law = law
        self.settings = settings
        self.recorder = recorder
        self.tables = TableStore(n)
        self.clock = np.array([[0.0, 1.0]] * n) if clock is None else np.asarray(clock, float)
        """Clock of each robot: row ``(offset, rate)``, reading ``offset + rate t`` (s)."""
        self.ideal_clocks = bool(
            (self.clock[:, 0] == 0.0).all() and (self.clock[:, 1] == 1.0).all()
        )
        """Whether every clock reads true time (stamps are then the true send times)."""
        self.predict = settings.hold == "predict"
        # Current neighbour sets, sorted, robot i's in _nbr[i, :_nbr_count[i]].
        self._nbr = np.zeros((n, self.tables.capacity), dtype=np.int64)
        self._nbr_count = np.zeros(n, dtype=np.int64)
        # Output buffers of the compiled update (see kernels.update_robots).
        self._out_int = np.zeros((3, n), dtype=np.int64)
        self._out_sets = np.zeros((2, n, self.tables.capacity), dtype=np.int64)
        self._out_time = np.zeros(n)
        # Senders whose rows timed out during one compiled call (kernels.note_drops): one row
        # per table row of every robot, the most a single call can drop.
        self._drops = np.zeros((1 + n * self.tables.capacity, 3))
        self.on_drop: Callable[[float, int, int, float], None] | None = None
        """Called as ``on_drop(t, robot, sender, stamp)`` when a robot forgets a sender whose
        packets have timed out, ``stamp`` being that of the last one it held (how failure
        detection learns of it); ``None``: nobody listens."""
        # Per robot: the time of its last update, and the time from its last input change
        # until its speed reaches the limit (kernels.limit_input).
        self._times = np.column_stack([np.full(n, -np.inf), np.full(n, np.inf)])
        self.last_update = self._times[:, 0]
        """Time of each robot's last update (selection and control), seconds (a view)."""
        self._saturations = np.zeros(n, dtype=np.int64)
        self.limits_speed = math.isfinite(settings.max_speed)
        self.updates = 0
        """Control updates so far, all robots together."""
        self.suppressed = 0
        """Beacon instants at which an event-triggered robot stayed silent."""
        self.muted_beacons = 0
        """Beacon instants that passed while a robot's transmitter was dead."""
        self.frozen = np.zeros(n, dtype=bool)
        """Robots whose actuators are stuck: their input stays zero whatever they compute."""
        self._any_frozen = False
        self.accept: Callable[[Packet, np.ndarray], np.ndarray] | None = None
        """Receiver-side plausibility check: returns the receivers that accept the packet."""
        selection = neighbourhood.compiled_selection
        self.compiled = (
            selection is not None
            and getattr(law, "compiled", False)
            and kinematics.compiled_advance
        )
        """Whether updates run the fused compiled kernel (tests switch it off). Never with
        kinematics whose rows hold more than the kernels advance (unicycle headings)."""
        knn, gabriel = selection if selection is not None else (0, False)
        # Only the compiled kernels read the spring gains; other laws need not have them.
        gains = (law.k, law.c, law.kv) if self.compiled else (math.nan,) * 3
        params = [settings.timeout, settings.radio_range**2, *gains, knn, gabriel]
        params += [self.predict, settings.max_accel, settings.max_speed]
        self._params = np.array(params, dtype=float)
        self._heard = getattr(neighbourhood, "heard", None)
        self._forget = getattr(neighbourhood, "forget", None)
        self.advertise: Callable[[int], tuple[int, ...]] | None = getattr(
            neighbourhood, "advertise", None
        )
        """What a robot lists in its beacons (mutual consistency), or ``None``."""
        self.reacts = settings.controller_on and settings.update_on_receive
        """Whether an arrival triggers an update (else arrivals only fill tables)."""
        self.walls = walls
        if walls is not None:
            walls.on_contact = self._touched_wall

    def neighbours_of(self, i: int) -> np.ndarray:
        """Robot ``i``'s current neighbour ids, sorted (a view)."""
        return self._nbr[i, : self._nbr_count[i]]

    @property
    def neighbours(self) -> list[np.ndarray]:
        """Every robot's current neighbour ids, sorted (views)."""
        nbr = self._nbr
        return [nbr[i, :count] for i, count in enumerate(self._nbr_count.tolist())]

    @property
    def neighbour_rows(self) -> tuple[np.ndarray, np.ndarray]:
        """``neighbours`` as ``(ids, counts)`` (``metrics.NeighbourSets``): no array per robot."""
        return self._nbr, self._nbr_count

    @property
    def degrees(self) -> np.ndarray:
        """Every robot's current number of neighbours (a copy)."""
        return self._nbr_count.copy()

    @property
    def receive_many(self) -> Callable[[np.ndarray, np.ndarray, np.ndarray], None] | None:
        """Store many arrivals in one call (``TableStore.deliver_many``), or ``None``.

        Available when arrivals only fill tables: nothing reacts to, checks or listens to
        each one.
        """
        if self.reacts or self.accept is not None or self._heard is not None:
            return None
        return self.tables.deliver_many

    def receive(self, packet: Packet, receivers: np.ndarray) -> None:
        """Copies of ``packet`` arrive at ``receivers`` now (called by the channel)."""
        if self.accept is not None:
            receivers = self.accept(packet, receivers)
            if len(receivers) == 0:
                return
        self.take(packet, receivers)

    def take(self, packet: Packet, receivers: np.ndarray) -> None:
        """Store ``packet`` in the tables of ``receivers`` and react, past any ``accept``."""
        if not (self.reacts and self.compiled):
            self.tables.deliver(receivers, packet)
            if self._heard is not None:
                self._heard(packet, receivers)
            if self.reacts:
                self.update(receivers)
            return
        t = self.env.now
        kin, index, tables = self.kin, self.index, self.tables
        while True:
            changed = kernels.receive_and_update(
                receivers, *packet[:STORED], t, kin.p, kin.v, kin.u, kin.t, kin.odometer,
                index.snapshot, index.bounds, tables.ids, tables.seq, tables.data, tables.size,
                self.clock, self._drops, self._nbr, self._nbr_count, self._times, self._params,
                self._out_int, self._out_sets,
            )  # fmt: skip
            if changed >= 0:
                break
            tables.grow()
            self._fit_neighbour_store(tables.capacity)
        self._after_update(t, receivers, changed)

    def batch_receiver(self) -> Callable[[np.ndarray, np.ndarray, np.ndarray], None] | None:
        """``receive_batch`` when copies may be taken ahead of their engine instants, or None.

        That needs an update that touches nothing but the arrays the compiled kernel writes:
        no check, listener, stuck actuator, wall or speed limit acting on each arrival.
        """
        if not (self.reacts and self.compiled) or self.accept is not None:
            return None
        if self._heard is not None or self._any_frozen or self.walls is not None:
            return None
        return None if self.limits_speed else self.receive_batch

    def receive_batch(self, times: np.ndarray, fields: np.ndarray, receivers: np.ndarray) -> None:
        """Copy k brings packet ``fields[k]`` to ``receivers[k]`` at ``times[k]``, seconds.

        ``fields[k]`` is ``Packet[:STORED]``. The copies are taken in order, each as
        ``receive`` takes it at its own time (``robot.arrivals``); only for the
        fleets ``batch_receiver`` says may. Reproduces ``receive`` at each copy's instant
        (``tests/test_fast_paths.py::test_copies_taken_in_batches_equal_one_instant_at_a_time``).
        """
        kin, index, tables = self.kin, self.index, self.tables
        start, total = 0, len(receivers)
        while start < total:
            self._fit_neighbour_store(tables.capacity)
            stop, changed, full = arrivals.receive_copies(
                times, fields, receivers, start, kin.p, kin.v, kin.u, kin.t, index.snapshot,
                index.bounds, tables.ids, tables.seq, tables.data, tables.size, self.clock,
                self._drops, self._nbr, self._nbr_count, self._times, self._params,
                self._out_int, self._out_sets, self._out_time, kin.odometer,
            )  # fmt: skip
            if changed:
                self._record_changes(self._out_time, changed)
            if self._drops[0, 0]:
                self._report_drops(float(times[stop - 1]))
            self.updates += stop - start
            if full:
                tables.grow()
            start = stop

    def _record_changes(self, t: float | np.ndarray, changed: int) -> None:
        # t: the time of every change, or each change's time (``receive_batch``).
        ids, sizes, sets = self._out_int[0], self._out_int[1:], self._out_sets
        times = t[:changed].tolist() if isinstance(t, np.ndarray) else [t] * changed
        self.recorder.topology_changes(times, ids[:changed].tolist(), sizes, sets)

    def _fit_neighbour_store(self, size: int) -> None:
        width = self._nbr.shape[1]
        if size > width:
            grown = np.zeros((len(self._nbr), size), dtype=np.int64)
            grown[:, :width] = self._nbr
            self._nbr = grown
            self._out_sets = np.zeros((2, len(self._nbr), size), dtype=np.int64)
            self._drops = np.zeros((1 + len(self._nbr) * size, 3))

    def update(self, robots: np.ndarray) -> None:
        """Recompute and hold the control input of each of ``robots`` from what it knows."""
        t = self.env.now
        if not self.compiled:
            for i in robots.tolist():
                self._note_neighbours(t, i, np.sort(self._generic_update(t, i)))
            self.last_update[robots] = t
            self._after_update(t, robots, 0)
            return
        kin, index, tables = self.kin, self.index, self.tables
        # Deliveries may have grown the tables; a neighbour set can be as large as a table.
        self._fit_neighbour_store(tables.capacity)
        changed = kernels.update_robots(
            robots, t, kin.p, kin.v, kin.u, kin.t, kin.odometer, index.snapshot, index.bounds,
            tables.ids, tables.seq, tables.data, tables.size, self.clock, self._drops,
            self._nbr, self._nbr_count, self._times, self._params, self._out_int,
            self._out_sets,
        )  # fmt: skip
        self._after_update(t, robots, changed)

    def _after_update(self, t: float, robots: np.ndarray, changed: int) -> None:
        self._inputs_set(robots)
        if changed:
            self._record_changes(t, changed)
        if self._drops[0, 0]:
            self._report_drops(t)
        self.updates += len(robots)

    def _inputs_set(self, robots: np.ndarray) -> None:
        """What follows every new input of ``robots``: stuck actuators, walls, speed limit."""
        if self._any_frozen:
            self._hold_frozen()
        walls = self.walls
        if walls is not None:
            t = self.env.now
            for i in walls.constrain(robots.tolist()):
                self._limit(i)
                self.index.note_change(i, t)
        if self.limits_speed:
            self._watch_speed(robots)
        if walls is not None:
            walls.schedule(robots.tolist())

    def _touched_wall(self, i: int) -> None:
        # The contact rewrote the robot's velocity and input: limits and index follow.
        self._limit(i)
        self.index.note_change(i, self.env.now)
        if self.limits_speed:
            self._watch_speed(np.array([i]))

    def _watch_speed(self, robots: np.ndarray) -> None:
        # Each new input supersedes the robot's pending saturation; schedule the new one.
        for i in robots.tolist():
            self._saturations[i] += 1
            tau = self._times[i, 1]
            if math.isfinite(tau):
                event = self.env.timeout(tau)
                event.callbacks.append(partial(self._saturate, i, int(self._saturations[i])))

    def _saturate(self, i: int, version: int, event: simpy.Event) -> None:
        """Robot ``i`` reaches its speed limit now: it cruises, its input off until updated."""
        if version != self._saturations[i] or not self.kin.alive[i]:
            return
        t = self.env.now
        self.kin.advance(i, t)
        self.kin.u[i] = 0.0
        self._times[i, 1] = math.inf
        self.index.note_change(i, t)
        if self.walls is not None:
            self.walls.schedule([i])

    def _hold_frozen(self) -> None:
        # A stuck robot computes its command but cannot act on it; nothing moved meanwhile,
        # since its input was zero and its velocity too (``freeze`` stops it).
        self.kin.u[self.frozen] = 0.0

    def freeze(self, i: int, t: float, stuck: bool) -> None:
        """Stick robot ``i``'s actuators at ``t`` (it stops where it is), or free them."""
        if stuck:
            self.kin.stop(i, t)
            self.index.note_change(i, t)
        self.frozen[i] = stuck
        self._any_frozen = bool(self.frozen.any())

    def forget_all(self, i: int, t: float) -> None:
        """Empty robot ``i``'s table and neighbour set (a reboot), recording the loss."""
        self.tables.clear(i)
        old = self.neighbours_of(i).copy()
        if len(old):
            self.recorder.topology_change(t, i, old, np.zeros(0, dtype=np.int64))
        self._nbr_count[i] = 0
        self.last_update[i] = t
        if self._forget is not None:
            self._forget(i, old)

    def _report_drops(self, t: float) -> None:
        drops = self._drops
        count = int(drops[0, 0])
        drops[0, 0] = 0
        if self.on_drop is not None:
            for robot, sender, stamp in drops[1 : 1 + count].tolist():
                self.on_drop(t, int(robot), int(sender), stamp)

    def hold(self, robots: np.ndarray) -> None:
        """Re-evaluate u of ``robots`` from their own state now and their held neighbours.

        The inner loop of the ``neighbours`` and ``predict`` holds (``kernels.hold_robots``):
        no selection, no topological event, no table change.
        """
        t = self.env.now
        kin, index, tables = self.kin, self.index, self.tables
        if self.compiled:
            kernels.hold_robots(
                robots, t, kin.p, kin.v, kin.u, kin.t, kin.odometer, index.snapshot,
                index.bounds, tables.ids, tables.data, tables.size, self.clock, self._nbr,
                self._nbr_count, self._times, self._params,
            )  # fmt: skip
            self._inputs_set(robots)
            return
        for i in robots.tolist():
            kin.advance(i, t)
            now = self.local_time(i, t)
            table_ids, data = tables.ids_of(i), tables.data_of(i)
            # In the held set's order, as the compiled loop sums them.
            rows = [
                r
                for j in self.neighbours_of(i).tolist()
                for r in np.flatnonzero(table_ids == j)[:1]
            ]
            rows = np.array(rows, dtype=np.intp)
            rows = rows[now - data[rows, 0] <= self.settings.timeout]
            pos = self._positions(data[rows], now)
            kin.u[i] = self.law.control(i, kin.p[i].copy(), kin.v[i], table_ids[rows], pos)
            self._limit(i)
            self.index.note_change(i, t)
        self._inputs_set(robots)

    def skew_clock(self, i: int, t: float, jump: float, drift_ppm: float) -> None:
        """At ``t``, step robot ``i``'s clock by ``jump`` s and change its drift by ``drift_ppm``.

        The offset is adjusted so that the drift change alone leaves the reading continuous.
        """
        offset, rate = self.clock[i]
        new_rate = rate + 1e-6 * drift_ppm
        if new_rate <= 0:
            raise ValueError(f"robot {i}'s clock would stop or run backwards")
        self.clock[i] = (offset + (rate - new_rate) * t + jump, new_rate)
        self.ideal_clocks = False

    def _limit(self, i: int) -> None:
        settings = self.settings
        self._times[i, 1] = kernels.limit_input(
            i, self.kin.v, self.kin.u, settings.max_accel, settings.max_speed
        )

    def local_time(self, i: int, t: float) -> float:
        """Robot ``i``'s clock reading at true time ``t``, seconds."""
        return self.clock[i, 0] + self.clock[i, 1] * t

    def local_times(self, t: float) -> np.ndarray:
        """Every robot's clock reading at true time ``t``, seconds, shape (n,)."""
        return self.clock[:, 0] + self.clock[:, 1] * t

    def _positions(self, rows: np.ndarray, now: float) -> np.ndarray:
        """Senders' positions from table rows, dead-reckoned to ``now`` under ``predict``."""
        if not self.predict:
            return rows[:, 1:3].copy()
        age = now - rows[:, 0]
        return rows[:, 1:3] + age[:, None] * rows[:, 3:5]

    def _generic_update(self, t: float, i: int) -> np.ndarray:
        kin, tables, settings = self.kin, self.tables, self.settings
        kin.advance(i, t)
        own = kin.p[i].copy()
        data = tables.data_of(i)
        now = self.local_time(i, t)
        everywhere = self._positions(data, now)
        fresh, usable = kernels.usable_rows(
            data, everywhere, now, settings.timeout, own[0], own[1], settings.radio_range**2
        )
        if self.neighbourhood.oracle:
            ids, pos = self.neighbourhood.select(i, t, own, None, None)
        else:
            ids, pos = tables.ids_of(i)[usable], everywhere[usable]
            ids, pos = self.neighbourhood.select(i, t, own, ids, pos)
        kin.u[i] = self.law.control(i, own, kin.v[i], ids, pos)
        self._limit(i)
        self.index.note_change(i, t)
        if not fresh.all():
            stale = np.flatnonzero(~fresh)
            kernels.note_drops(i, tables.ids_of(i)[stale], data[stale, 0], self._drops)
            if self._forget is not None:
                self._forget(i, tables.ids_of(i)[stale])
            tables.remove_rows(i, stale)
        return np.asarray(ids, dtype=np.int64)

    def _note_neighbours(self, t: float, i: int, ids: np.ndarray) -> None:
        old = self.neighbours_of(i)
        if not kernels.same_ids(ids, old):
            self.recorder.topology_change(t, i, old.copy(), ids)
            self._fit_neighbour_store(len(ids))
            self._nbr[i, : len(ids)] = ids
            self._nbr_count[i] = len(ids)
