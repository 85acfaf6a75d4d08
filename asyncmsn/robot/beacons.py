"""Beacon instants of robots that only beacon, run in compiled batches in the engine's order.

With the controller off a robot's process (``Robot.run``) only beacons: at each instant it
sends a packet of its closed-form state and sleeps a period, jittered by its own stream. At
n = 10 000 the engine's queue of 10 000 processes costs twice per event what it costs at
1 000. ``Beacons`` holds the robots' instants in a heap in arrays instead and runs them in
compiled calls (``run_beacons``): each instant as ``Robot.beacon`` and ``Channel.broadcast``
do it (through ``radio.compiled.broadcast``), then the next instant as ``Robot.run`` draws it,
from the robot's own stream (``UniformBlock``s).

Exactness. The engine runs events in the order of ``(time, priority, eid)``, the eid taken
from its counter when the event is scheduled (the contract of ``asyncmsn.engine``, the one
module that touches SimPy's internals). A robot's process takes one eid for its
broadcast, then one for the timeout of its next instant; the calendar takes the same ids at
the same moments (it draws them from the engine's counter), and runs an instant exactly when
the engine would have resumed the process: every instant whose key ``(time, NORMAL, eid)``
precedes the engine's next event runs before that event, in key order. Nothing reads the
state in between, so running instants ahead of ``env.now`` cannot be seen; copies go to the
channel's calendar with their own engine keys. The processes' start at ``t = 0`` (each draws
its phase and takes the eid of its first timeout, in robot order) is done by one process
started where the first robot's would have been.

A robot leaves the calendar for a SimPy process of its own, waiting for its pending instant
under the same key, as soon as anything asks for its process (a fault, a crash,
``robot.process``); all leave at once when the scenario no longer suits the compiled path (a
link fault, for instance).

Reproduces: a SimPy process per robot (``Robot.run``, ``Robot.beacon``, ``Channel.broadcast``).
Proved bit for bit, every output, by ``tests/test_fast_paths.py``:
``test_beacon_calendar_equals_a_process_per_robot``, ``test_beacon_calendar_with_drifting_clocks``,
``test_robots_asked_for_their_process_before_the_start_keep_their_turn``,
``test_robots_leave_the_calendar_for_faults_exactly`` and
``test_early_flushes_apply_deferred_copies_in_the_same_order``.
"""

from __future__ import annotations

import sys
from collections.abc import Generator
from typing import TYPE_CHECKING

import numpy as np
import simpy
from numba import njit

from asyncmsn import engine, kernel_cache, kernels
from asyncmsn.engine import NORMAL
from asyncmsn.radio import calendar, compiled
from asyncmsn.radio.calendar import COPIES
from asyncmsn.radio.channel import CopyStatus
from asyncmsn.radio.draws import UniformBlock

if TYPE_CHECKING:
    from asyncmsn.radio.channel import Channel
    from asyncmsn.robot.fleet import Fleet
    from asyncmsn.robot.process import BeaconTrigger, Robot

DONE, FLUSH, MORE_JITTER = 0, 1, 2
"""What ``run_beacons`` returns besides ``radio.compiled.broadcast``'s negative codes: every
instant before the limit has run, the channel's calendar wants an early flush, or a robot's
block of jitter draws is used up (its id in ``stats[3]``)."""
HELD, NEXT_EID = 0, 1
"""Fields of ``meta``: robots in the heap, the next engine id to take."""
JITTER_DRAWS = 32
"""Jitter draws a robot's block holds."""


@njit(cache=True)
def _before(at, eid, a, b):  # pragma: no cover - compiled
    if at[a] != at[b]:
        return at[a] < at[b]
    return eid[a] < eid[b]


@njit(cache=True)
def _sift_down(at, eid, heap, where, held, j):  # pragma: no cover - compiled
    i = heap[j]
    while True:
        child = 2 * j + 1
        if child >= held:
            break
        if child + 1 < held and _before(at, eid, heap[child + 1], heap[child]):
            child += 1
        if not _before(at, eid, heap[child], i):
            break
        heap[j] = heap[child]
        where[heap[j]] = j
        j = child
    heap[j] = i
    where[i] = j


@njit(cache=True)
def _sift_up(at, eid, heap, where, j):  # pragma: no cover - compiled
    i = heap[j]
    while j > 0:
        parent = (j - 1) // 2
        if not _before(at, eid, i, heap[parent]):
            break
        heap[j] = heap[parent]
        where[heap[j]] = j
        j = parent
    heap[j] = i
    where[i] = j


@njit(cache=True)
def hold(at, eid, heap, where, meta, i):  # pragma: no cover - compiled
    """Put robot ``i`` (its instant ``at[i]``, ``eid[i]`` set) into the heap."""
    j = meta[HELD]
    meta[HELD] = j + 1
    heap[j] = i
    _sift_up(at, eid, heap, where, j)


@njit(cache=True)
def release(at, eid, heap, where, meta, i):  # pragma: no cover - compiled
    """Take robot ``i`` out of the heap."""
    j = where[i]
    last = meta[HELD] - 1
    meta[HELD] = last
    where[i] = -1
    if j == last:
        return
    moved = heap[last]
    heap[j] = moved
    where[moved] = j
    _sift_down(at, eid, heap, where, last, j)
    _sift_up(at, eid, heap, where, where[moved])


@njit(cache=True)
def run_beacons(
    at, eid, heap, where, meta, seq, ju, jat, base_period, jitter, clock, ideal, limit_t,
    limit_p, limit_e, copies_limit, extra, params, p, v, u, tstamp, t_ref, margin, bounds,
    indptr, indices, range2, ids, pos, work, rows, ints, links, arena, cmeta, loss_u, loss_at,
    delay_u, delay_at, out, stats,
):  # pragma: no cover - compiled  # fmt: skip
    """Run, in key order, every beacon instant whose key precedes ``(limit_t, limit_p, limit_e)``.

    Robot ``i`` beacons at ``at[i]`` with the state of ``kernels.state_at`` and the stamp of
    its clock (``ideal``: the true time), as ``Robot.beacon``; the packet goes out through
    ``radio.compiled.broadcast`` taking eid ``meta[NEXT_EID]``; its next instant is one period
    (``base_period / clock[i, 1]``) later, times ``1 + jitter (u - 0.5)`` with its next draw
    ``ju[i, jat[i]]`` when ``jitter > 0``, under the eid after. ``stats`` gathers beacons,
    copies in range and copies kept.

    Returns:
        ``DONE``, ``FLUSH`` (the channel's calendar holds more than ``copies_limit`` copies),
        ``MORE_JITTER`` (robot ``stats[3]`` needs draws) or a negative code of ``broadcast``;
        on any but ``DONE`` the instant at the head has not run: call again after seeing to it.
    """
    code = DONE
    next_eid = meta[NEXT_EID]
    while meta[HELD] > 0:
        i = heap[0]
        t = at[i]
        # The instant's engine key is (t, NORMAL, eid[i]).
        if t > limit_t or (
            t == limit_t and (limit_p < NORMAL or (limit_p == NORMAL and eid[i] > limit_e))
        ):
            break
        if cmeta[COPIES] > copies_limit:
            code = FLUSH
            break
        if jitter > 0.0 and jat[i] >= ju.shape[1]:
            stats[3] = i
            code = MORE_JITTER
            break
        x, y, vx, vy = kernels.state_at(i, t, p, v, u, tstamp)
        stamp = t if ideal else clock[i, 0] + clock[i, 1] * t
        code = compiled.broadcast(
            i, seq[i], t, x, y, vx, vy, stamp, t, next_eid, extra, params, t_ref, margin, bounds,
            indptr, indices, p, v, u, tstamp, range2, ids, pos, work, rows, ints, links, arena,
            cmeta, loss_u, loss_at, delay_u, delay_at, out,
        )  # fmt: skip
        if code < 0:
            break
        code = DONE
        stats[0] += 1
        stats[1] += out[0]
        stats[2] += out[1]
        seq[i] += 1
        period = base_period / clock[i, 1]
        wait = period
        if jitter > 0.0:
            wait *= 1.0 + jitter * (ju[i, jat[i]] - 0.5)
            jat[i] += 1
        at[i] = t + wait
        eid[i] = next_eid + 1
        next_eid += 2
        _sift_down(at, eid, heap, where, meta[HELD], 0)
    meta[NEXT_EID] = next_eid
    return code


class _BeaconWake(simpy.Event):
    """The engine event at the calendar's first instant, keyed as that instant's timeout."""


class Beacons:
    """The beacon instants of robots that only beacon (the fast path of the module docstring).

    Args:
        env: The SimPy environment (with ``engine.has_keys``: its ids and queue are used).
        fleet: Shared state, clocks and settings.
        channel: The radio; it must have its compiled broadcast (``Channel._fast``).
    """

    def __init__(self, env: simpy.Environment, fleet: Fleet, channel: Channel):
        self.env, self.fleet, self.channel = env, fleet, channel
        self.keys = engine.Keys(env)
        n = len(fleet.kin)
        self.at = np.zeros(n)
        """Each held robot's next instant, seconds."""
        self.eid = np.zeros(n, dtype=np.int64)
        """The engine id of each held robot's pending timeout."""
        self.heap = np.zeros(n, dtype=np.int64)
        self.where = np.full(n, -1, dtype=np.int64)
        self.meta = np.zeros(2, dtype=np.int64)
        self.seq = np.zeros(n, dtype=np.int64)
        """Each held robot's next sequence number."""
        self.jitter_draws = np.zeros((n, JITTER_DRAWS))
        """Each robot's block of jitter draws (``UniformBlock`` rows)."""
        self.jitter_used = np.full(n, JITTER_DRAWS, dtype=np.int64)
        """Position of each robot's next draw in its row."""
        self._blocks: list[UniformBlock | None] = [None] * n
        self._stats = np.zeros(4, dtype=np.int64)
        self.robots: list[Robot] = []
        self._started = False
        self._wake: _BeaconWake | None = None

    def add(self, robot: Robot) -> None:
        """Take ``robot`` (created now, in id order) instead of a process of its own."""
        if not self.robots:
            # Where the first robot's process would start: every robot starts there.
            self.env.process(self._start())
        self.robots.append(robot)

    def _start(self) -> Generator[simpy.Event, object, None]:
        # What every robot process does when it starts (Robot.run, to its first yield).
        settings, clock, env = self.fleet.settings, self.fleet.clock, self.env
        jitter = settings.jitter
        for robot in self.robots:
            i = robot.id
            period = settings.period / clock[i, 1]
            if not robot.in_calendar:
                # Given its process before the start: its start happens here, in turn.
                robot.first_wake = env.timeout(
                    robot.rng.uniform(0.0, period) if jitter > 0 else 0.0
                )
                continue
            phase = 0.0
            if jitter > 0:
                self._refill(i)
                phase = 0.0 + (period - 0.0) * self.jitter_draws[i, 0]  # rng.uniform(0, period)
                self.jitter_used[i] += 1
            self.at[i] = env.now + phase
            self.eid[i] = self.keys.take()
            hold(self.at, self.eid, self.heap, self.where, self.meta, i)
        self._started = True
        self._schedule_wake()
        return
        yield  # a generator, started by the engine like a robot's process

    def _refill(self, i: int) -> None:
        block = self._blocks[i]
        if block is None:
            rng, row, used = self.robots[i].rng, self.jitter_draws[i], self.jitter_used[i : i + 1]
            block = self._blocks[i] = UniformBlock(rng, JITTER_DRAWS, row, used)
        block.refill()

    def _release_block(self, i: int) -> None:
        block = self._blocks[i]
        if block is not None:
            block.release()
            self._blocks[i] = None

    def _schedule_wake(self) -> None:
        if not self.meta[HELD]:
            return
        i = int(self.heap[0])
        key = (float(self.at[i]), int(self.eid[i]))
        if self._wake is not None and self._wake.value == key:
            return
        wake = engine.triggered(_BeaconWake(self.env), key)
        wake.callbacks.append(self._woken)
        self._wake = wake
        self.keys.push(key[0], NORMAL, key[1], wake)

    def suits(self) -> bool:
        """Whether the held robots may still run here (else they all get processes)."""
        channel, fleet = self.channel, self.fleet
        if channel._fast is None or channel.log is not None or channel.impairments:
            return False
        return channel.deferred and fleet.advertise is None and not fleet.settings.controller_on

    def _woken(self, event: simpy.Event) -> None:
        if event is not self._wake:
            return  # superseded by a wake at an earlier instant
        self._wake = None
        if not self.suits():
            for robot in self.robots:
                robot.leave_calendar()
            return
        channel, fleet = self.channel, self.fleet
        index, calendar, kin = channel.index, channel._calendar, fleet.kin
        loss, delay, out, stats = (
            channel._loss_draws,
            channel._delay_draws,
            channel._out,
            self._stats,
        )
        keys = self.keys
        limit = keys.next_key()
        first = keys.take()
        self.meta[NEXT_EID] = first
        stats[:] = 0
        while True:
            code = run_beacons(
                self.at, self.eid, self.heap, self.where, self.meta, self.seq, self.jitter_draws,
                self.jitter_used, fleet.settings.period, fleet.settings.jitter, fleet.clock,
                fleet.ideal_clocks, *limit, channel.flush_at, channel.extra_delay, channel._fast,
                kin.p, kin.v, kin.u, kin.t, index.t_ref, index.margin, index.bounds,
                index.indptr, index.indices, index.range2, index.scratch_ids, index.scratch_pos,
                index.scratch_work, calendar.rows, calendar.ints, calendar.links,
                calendar.arena, calendar.meta, loss.values, loss.position, delay.values,
                delay.position, out, stats,
            )  # fmt: skip
            if code == DONE:
                break
            if code == FLUSH:
                channel.flush_early(float(self.at[self.heap[0]]))
            elif code == MORE_JITTER:
                self._refill(int(stats[3]))
            else:
                channel.prepare(code, float(self.at[self.heap[0]]))
        # The engine's counter goes on after the ids taken here.
        keys.skip(int(self.meta[NEXT_EID]) - first - 1)
        beacons, in_range, kept = stats[:3].tolist()
        channel.broadcasts += beacons
        counts = channel.counts
        counts[CopyStatus.OUT_OF_RANGE] += beacons * (channel.n - 1) - in_range
        counts[CopyStatus.LOST] += in_range - kept
        counts[CopyStatus.IN_FLIGHT] += kept
        self._schedule_wake()

    def give_process(self, robot: Robot) -> simpy.Process:
        """Hand ``robot`` a process of its own, waiting for its pending instant (see above).

        The robot must have left the calendar (``robot.in_calendar`` false).
        """
        i, env = robot.id, self.env
        if not self._started:
            # Its start is still to come: the starting process does it in turn.
            return env.process(robot.run_from_start())
        release(self.at, self.eid, self.heap, self.where, self.meta, i)
        self._release_block(i)
        robot.seq = int(self.seq[i])
        key = (float(self.at[i]), int(self.eid[i]))
        if self._wake is not None and self._wake.value == key:
            # The calendar's wake is this very instant's: it becomes the robot's timeout (one
            # event per engine key).
            wake, self._wake = self._wake, None
            wake.callbacks.remove(self._woken)
            engine.triggered(wake, None)
        else:
            wake = engine.triggered(simpy.Event(env))
            self.keys.push(key[0], NORMAL, key[1], wake)
        self._schedule_wake()
        return env.process(robot.run(wake))


def beacon_calendar(
    env: simpy.Environment, fleet: Fleet, channel: Channel, trigger: BeaconTrigger | None
) -> Beacons | None:
    """A ``Beacons`` for a scenario whose robots only beacon, or None (robots get processes)."""
    if trigger is not None or fleet.settings.controller_on or channel._fast is None:
        return None
    if channel.log is not None or fleet.advertise is not None:
        return None
    if not engine.has_keys(env):
        return None
    return Beacons(env, fleet, channel)


kernel_cache.follow(sys.modules[__name__], engine, kernels, calendar, compiled)
