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

from asyncmsn import engine, kernel_cache, kernels
from asyncmsn.engine import NORMAL
from asyncmsn.jit import njit
from asyncmsn.radio import calendar, compiled, contention, packetlog, reception
from asyncmsn.radio.calendar import COPIES
from asyncmsn.radio.channel import CopyStatus
from asyncmsn.radio.draws import UniformBlock
from asyncmsn.radio.packet import Packet
from asyncmsn.recording import columns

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


# hold, release and _sift_up are inlined where they are compiled in: run_contended keeps the
# MAC's waiting steps in a heap of its own through them, at every step (as calls, their
# arguments went through the stack each time; 3-8 % of the csma run, interleaved A/B).
@njit(cache=True, inline="always")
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


@njit(cache=True, inline="always")
def hold(at, eid, heap, where, meta, i):  # pragma: no cover - compiled
    """Put robot ``i`` (its instant ``at[i]``, ``eid[i]`` set) into the heap."""
    j = meta[HELD]
    meta[HELD] = j + 1
    heap[j] = i
    _sift_up(at, eid, heap, where, j)


@njit(cache=True, inline="always")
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
    delay_u, delay_at, out, stats, log, log_meta,
):  # pragma: no cover - compiled  # fmt: skip
    """Run, in key order, every beacon instant whose key precedes ``(limit_t, limit_p, limit_e)``.

    Robot ``i`` beacons at ``at[i]`` with the state of ``kernels.state_at`` and the stamp of
    its clock (``ideal``: the true time), as ``Robot.beacon``; the packet goes out through
    ``radio.compiled.broadcast`` taking eid ``meta[NEXT_EID]``; its next instant is one period
    (``base_period / clock[i, 1]``) later, times ``1 + jitter (u - 0.5)`` with its next draw
    ``ju[i, jat[i]]`` when ``jitter > 0``, under the eid after. ``stats`` gathers beacons,
    copies in range and copies kept; ``log, log_meta`` are the packet log's arrays
    (``Channel.log_arrays``).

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
        x, y, vx, vy, stamp = _beacon_state(i, t, p, v, u, tstamp, clock, ideal)
        code = compiled.broadcast(
            i, seq[i], t, x, y, vx, vy, stamp, t, next_eid, extra, params, t_ref, margin, bounds,
            indptr, indices, p, v, u, tstamp, range2, ids, pos, work, rows, ints, links, arena,
            cmeta, loss_u, loss_at, delay_u, delay_at, out, log, log_meta,
        )  # fmt: skip
        if code < 0:
            break
        code = DONE
        stats[0] += 1
        stats[1] += out[0]
        stats[2] += out[1]
        seq[i] += 1
        at[i] = t + _next_wait(i, base_period, jitter, clock, ju, jat)
        eid[i] = next_eid + 1
        next_eid += 2
        _sift_down(at, eid, heap, where, meta[HELD], 0)
    meta[NEXT_EID] = next_eid
    return code


@njit(cache=True)
def _beacon_state(i, t, p, v, u, tstamp, clock, ideal):  # pragma: no cover - compiled
    """``(x, y, vx, vy, stamp)`` of robot ``i``'s beacon at ``t``, as ``Robot.beacon``."""
    x, y, vx, vy = kernels.state_at(i, t, p, v, u, tstamp)
    stamp = t if ideal else clock[i, 0] + clock[i, 1] * t
    return x, y, vx, vy, stamp


@njit(cache=True)
def _next_wait(i, base_period, jitter, clock, ju, jat):  # pragma: no cover - compiled
    """Robot ``i``'s wait until its next instant, as ``Robot.run`` draws it."""
    wait = base_period / clock[i, 1]
    if jitter > 0.0:
        wait *= 1.0 + jitter * (ju[i, jat[i]] - 0.5)
        jat[i] += 1
    return wait


# Without numba's reference counting (``_nrt=False``): with it, a third of the time went to
# atomic increments and decrements of the arrays the inlined steps unpack, at every step.
# Nothing reachable from here may allocate (numba then refuses to compile it): the kernels it
# calls inherit the setting when compiled from here, which is sound for every caller of a
# kernel that neither allocates nor returns an array (hence ``calendar.fits``, not ``room``).
@njit(cache=True, _nrt=False)
def run_contended(
    at, eid, heap, where, meta, seq, ju, jat, base_period, jitter, clock, ideal, limit_t,
    limit_p, limit_e, copies_limit, mac, params, medium, index, kin, draws, cal, slots,
    scratch, stats, sched, packet,
):  # pragma: no cover - compiled  # fmt: skip
    """``run_beacons`` with a MAC: beacon instants and the MAC's steps, in key order.

    The robots' instants are in the heap as in ``run_beacons``; the MAC's waiting steps
    (beacons waiting for a backoff or the turnaround, ``radio.contention``'s step slots) in
    a heap of their own (``Contention.at`` .. ``held``, in ``slots``), each keyed by the
    engine id its timeout would take: the first of the two heads runs next. At an instant,
    the MAC's timeout is taken before the robot's next one, as ``Robot.run`` does. ``mac`` ..
    ``scratch`` are ``Contention.args()``, ``stats`` its counts (``S_*``), ``sched`` and
    ``packet`` scratch.

    Returns:
        As ``run_beacons``, the robot short of jitter draws in ``stats[S_ROBOT]``, with
        ``radio.contention.ready``'s codes besides.
    """
    fields, kinds, free, smeta, wait_at, wait_eid, waiting, wait_where, held = slots
    p, v, u, tstamp = kin[0], kin[1], kin[2], kin[3]
    cmeta = cal[4]
    code = DONE
    next_eid = meta[NEXT_EID]
    while meta[HELD] > 0 or held[HELD] > 0:
        q = heap[0]
        s = waiting[0]
        robot = held[HELD] == 0 or (
            meta[HELD] > 0 and (at[q] < wait_at[s] if at[q] != wait_at[s] else eid[q] < wait_eid[s])
        )
        t, e = (at[q], eid[q]) if robot else (wait_at[s], wait_eid[s])
        if t > limit_t or (t == limit_t and (limit_p < 1 or (limit_p == 1 and e > limit_e))):
            break
        if cmeta[COPIES] > copies_limit:
            code = FLUSH
            break
        if robot and jitter > 0.0 and jat[q] >= ju.shape[1]:
            stats[contention.S_ROBOT] = q
            code = MORE_JITTER
            break
        src = q if robot else int(fields[s, 0])
        kind = contention.START if robot else kinds[s, 0]
        m = contention.ready(kind, src, t, mac, params, medium, index, kin, draws, cal, slots)
        if m < 0:
            code = m
            break
        code = DONE
        nb = 0
        if robot:
            x, y, vx, vy, stamp = _beacon_state(q, t, p, v, u, tstamp, clock, ideal)
            packet[0] = q
            packet[1] = seq[q]
            packet[2] = t
            packet[3] = x
            packet[4] = y
            packet[5] = vx
            packet[6] = vy
            packet[7] = stamp
            stats[contention.S_BEACONS] += 1
            seq[q] += 1
        else:
            for f in range(packet.shape[0]):
                packet[f] = fields[s, f]
            nb = kinds[s, 1]
        waits = contention.step(
            kind, nb, packet, t, m, mac, params, medium, index, kin, draws, cal, slots,
            scratch, stats, sched,
        )  # fmt: skip
        if robot:
            # The robot's next instant takes its engine id after the MAC's timeout.
            at[q] = t + _next_wait(q, base_period, jitter, clock, ju, jat)
            eid[q] = next_eid + waits
            _sift_down(at, eid, heap, where, meta[HELD], 0)
            if waits:
                smeta[contention.FREE] -= 1
                s = free[smeta[contention.FREE]]
                for f in range(packet.shape[0]):
                    fields[s, f] = packet[f]
        elif not waits:
            release(wait_at, wait_eid, waiting, wait_where, held, s)
            free[smeta[contention.FREE]] = s
            smeta[contention.FREE] += 1
        if waits:
            # A step that waits again keeps its slot, re-keyed where it is in the heap.
            kinds[s, 0] = int(sched[1])
            kinds[s, 1] = int(sched[2])
            wait_at[s] = sched[0]
            wait_eid[s] = next_eid
            if robot:
                hold(wait_at, wait_eid, waiting, wait_where, held, s)
            else:
                _sift_down(wait_at, wait_eid, waiting, wait_where, held[HELD], 0)
        next_eid += waits + (1 if robot else 0)
    meta[NEXT_EID] = next_eid
    return code


class _BeaconWake(simpy.Event):
    """The engine event at the calendar's first instant, keyed as that instant's timeout."""


class Beacons:
    """The beacon instants of robots that only beacon (the fast path of the module docstring).

    Args:
        env: The SimPy environment (with ``engine.has_keys``: its ids and queue are used).
        fleet: Shared state, clocks and settings.
        channel: The radio; it must have its compiled broadcast (``Channel._fast``) or its
            compiled MAC (``Channel.contention``, whose waiting steps then run in turn with
            the instants, ``run_contended``).
    """

    def __init__(self, env: simpy.Environment, fleet: Fleet, channel: Channel):
        self.env, self.fleet, self.channel = env, fleet, channel
        self.keys = engine.Keys(env)
        n = len(fleet.kin)
        self.n = n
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

    def _head(self) -> tuple[float, int] | None:
        """Engine key ``(time, eid)`` of the first held instant or waiting MAC step, or None."""
        keys = []
        if self.meta[HELD]:
            i = int(self.heap[0])
            keys.append((float(self.at[i]), int(self.eid[i])))
        state = self.channel.contention
        if state is not None and state.head() is not None:
            keys.append(state.head())
        return min(keys) if keys else None

    def _schedule_wake(self) -> None:
        key = self._head()
        if key is None:
            return
        if self._wake is not None and self._wake.value == key:
            return
        wake = engine.triggered(_BeaconWake(self.env), key)
        wake.callbacks.append(self._woken)
        self._wake = wake
        self.keys.push(key[0], NORMAL, key[1], wake)

    def suits(self) -> bool:
        """Whether the held robots may still run here (else they all get processes)."""
        channel, fleet = self.channel, self.fleet
        if channel._fast is None and channel.contention is None:
            return False
        if channel.impairments:
            return False
        if channel.contention is not None and not channel.batch_fates:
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
        if self.channel.contention is not None:
            self._run_contended()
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
                delay.position, out, stats, *channel.log_arrays,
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

    def _run_contended(self) -> None:
        """``_woken`` with the compiled MAC: instants and MAC steps by ``run_contended``."""
        channel, fleet = self.channel, self.fleet
        mac = channel.contention
        keys = self.keys
        limit = keys.next_key()
        first = keys.take()
        self.meta[NEXT_EID] = first
        while True:
            code = run_contended(
                self.at, self.eid, self.heap, self.where, self.meta, self.seq, self.jitter_draws,
                self.jitter_used, fleet.settings.period, fleet.settings.jitter, fleet.clock,
                fleet.ideal_clocks, *limit, channel.flush_at, *mac.args(), mac.stats,
                mac.sched, mac.packet,
            )  # fmt: skip
            if code == DONE:
                break
            t = self._head()[0]
            if code == FLUSH:
                channel.flush_early(t)
            elif code == MORE_JITTER:
                # Every held robot past half its block too: one return instead of one each
                # (a block gives the stream's draws whenever it is refilled).
                low = self.jitter_used[: self.n] >= JITTER_DRAWS // 2
                low &= self.where[: self.n] >= 0
                low[int(mac.stats[contention.S_ROBOT])] = True
                for i in np.flatnonzero(low).tolist():
                    self._refill(i)
            elif code == contention.MORE_SLOTS:
                mac.grow()
            else:
                mac.prepare(code, t)
        # The engine's counter goes on after the ids taken here.
        keys.skip(int(self.meta[NEXT_EID]) - first - 1)
        channel.add_contention_counts(mac.take_stats())
        self._schedule_wake()

    def _end_contention(self) -> None:
        """Hand the compiled MAC's state to the slow path, and every robot a process.

        Each waiting step becomes the engine event its timeout would have been, under the
        same key (``Csma._assess`` or ``Channel.transmit`` of its packet); the copies in
        flight go to the channel's queue (``Channel.end_contention``).
        """
        channel = self.channel
        mac = channel.mac
        state = channel.contention
        for s, t, e in state.take_waiting():
            src, seq, *rest = state.fields[s].tolist()
            packet = Packet(int(src), int(seq), *rest)
            kind, nb = state.kinds[s].tolist()
            if kind == contention.ASSESS:
                act = lambda _, p=packet, b=nb: mac._assess(channel, p, b)  # noqa: E731
            else:
                act = lambda _, p=packet: channel.transmit(p)  # noqa: E731
            self._event_at((t, e), act)
        channel.end_contention()
        for other in self.robots:
            other.leave_calendar()

    def _event_at(self, key: tuple[float, int], callback) -> simpy.Event:
        """An engine event under ``key`` calling ``callback`` (the wake, if it has that key)."""
        if self._wake is not None and self._wake.value == key:
            # One event per engine key: the calendar's wake becomes this one.
            wake, self._wake = self._wake, None
            wake.callbacks.remove(self._woken)
            engine.triggered(wake, None)
        else:
            wake = engine.triggered(simpy.Event(self.env))
            self.keys.push(key[0], NORMAL, key[1], wake)
        if callback is not None:
            wake.callbacks.append(callback)
        return wake

    def give_process(self, robot: Robot) -> simpy.Process:
        """Hand ``robot`` a process of its own, waiting for its pending instant (see above).

        The robot must have left the calendar (``robot.in_calendar`` false). Under the
        compiled MAC every other robot leaves too (``_end_contention``).
        """
        if self.channel.contention is not None:
            self._end_contention()
        i, env = robot.id, self.env
        if not self._started:
            # Its start is still to come: the starting process does it in turn.
            return env.process(robot.run_from_start())
        release(self.at, self.eid, self.heap, self.where, self.meta, i)
        self._release_block(i)
        robot.seq = int(self.seq[i])
        wake = self._event_at((float(self.at[i]), int(self.eid[i])), None)
        self._schedule_wake()
        return env.process(robot.run(wake))


def beacon_calendar(
    env: simpy.Environment, fleet: Fleet, channel: Channel, trigger: BeaconTrigger | None
) -> Beacons | None:
    """A ``Beacons`` for a scenario whose robots only beacon, or None (robots get processes)."""
    if trigger is not None or fleet.settings.controller_on:
        return None
    if channel._fast is None and channel.contention is None:
        return None
    if fleet.advertise is not None:
        return None
    if not engine.has_keys(env):
        return None
    return Beacons(env, fleet, channel)


kernel_cache.follow(
    sys.modules[__name__], engine, kernels, calendar, compiled, contention, reception, packetlog,
    columns,
)  # fmt: skip
