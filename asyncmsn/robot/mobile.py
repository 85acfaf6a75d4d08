"""Controlled robots' beacon instants and the copies they hear, run together in compiled calls.

The mobile case (the spring law's compiled update, ``on_receive``: every copy a robot hears
recomputes its control, held until the next) spends its time between two kinds of engine
event, a robot's beacon instant (``Robot.run``: the beacon, the update of a robot that has
heard nothing for longer than the neighbour timeout, the next instant) and the arrival of a
broadcast's copies (``Channel._woken`` taking them from the radio calendar and
``Fleet.receive_batch`` storing each and updating its receiver). ``MobileBeacons`` keeps
both kinds of event in arrays, the instants in ``robot.beacons``' heap and the copies in the
radio calendar (``radio.calendar``), and runs every one of them that comes before the engine's
next event of anyone else in one compiled call (``run_mobile``): in key order, the copies
``(arrival, URGENT, eid)`` and the instants ``(time, NORMAL, eid)`` merged, each exactly as
its engine event does it. A call stops at the engine's next foreign event (a sample, the
verdict's watch, a fault, the end), so every reader finds the state it would have found.

Exactness. The ids are the engine's, taken as the process path takes them (one for a
broadcast, one for the robot's next timeout, in that order; ``asyncmsn.engine``'s contract).
A copy is stored and its receiver updated at its own arrival time as
``arrivals.receive_copies`` does (``kernels.store_one``, ``kernels.spring_update``); a beacon
goes out as ``Beacons`` sends it (``beacons._beacon_state``, ``radio.compiled.broadcast``) and
its robot updates after it when ``t - last_update > timeout``, as ``Robot.run`` does. Changes
of neighbour set are written, row by row, straight into the recorder's topology log
(``Recorder.topology_log``, through ``recording.topology.record_change`` as
``Recorder.topology_change`` writes them) and counted as its events; stale senders dropped are
noted with their times and reported to ``Fleet.on_drop`` in order after the call (its one
user, failure detection, reads only what foreign events change). The engine's counter and
the channel's and fleet's counts are brought up to date after every call.

Coverage: controller on with ``on_receive`` updates, the compiled update (``Fleet.compiled``:
holonomic robots, the spring law over a compiled selection such as ``pdt`` or ``pdt_knn``
without mutual consistency; any hold), no MAC, the packet log on or off (the copies lost at send
time logged by the compiled broadcast, those taken here by ``packetlog.log_delivered``), no link
fault, every robot listening, no receiver check, listener, stuck actuator, wall or speed limit
(``Fleet.batch_receiver``), no advertised lists, no beacon trigger, the compiled broadcast's
loss and delay models. Anything else, from the start or as soon as it appears (at the next wake,
or when anything asks for a robot's process: a fault), hands every robot its own process and the
copies in flight to the channel's own wakes (``_hand_over``), keyed as they would have been;
unicycles, periodic updates and the other uncovered cases never start here.

Speed. Besides the engine's work per event, the call saves what a big fleet's memory costs:
a copy's receiver is a random robot, its rows far from the last one's, so as soon as a copy
is taken the next one's receiver is fetched into the cache (``_prefetch``, a hint that reads
and writes nothing) while this one updates. And it runs without numba's reference counting
(``_nrt=False``, as ``robot.beacons.run_contended``): with it, every array view the inlined
steps take (a table row, a slice of a neighbour set, a robot's candidates) was counted up and
down, atomically, and the call took 2.1-2.6 µs per update at n = 10 000 against 1.1-1.3
without (``benchmarks/mobile_call.py``). So nothing reachable from it allocates: the update's
work arrays are the caller's (``MobileBeacons._work``), the ``knn`` selection writes a mask
(``kernels.nearest_into``) and the broadcast leaves compacting the calendar to the caller
(``radio.compiled.GROW``).

Reproduces: a SimPy process per robot (``Robot.run``, ``Robot.beacon``,
``Channel.broadcast``) with the channel's wakes delivering copies (``Channel._woken``,
``Fleet.receive_batch``). Proved bit for bit, every table and the summary, by
``tests/test_mobile_fast_path.py``: ``test_mobile_calendar_equals_a_process_per_robot``
(holonomic fleets; tables, topology rows and the packet log growing; the ``predict`` hold's
control loop), ``test_mobile_calendar_leaves_uncovered_fleets_to_the_process_path``
(unicycles, walls and obstacles, a MAC), ``test_mobile_calendar_hands_over_to_processes_exactly``
(faults mid-run), ``test_robots_asked_for_their_process_before_the_start_all_leave_in_turn``,
``test_a_latency_spike_stays_in_the_calendar`` and
``test_stale_neighbours_are_reported_at_their_own_times``; and by every mobile test of
``tests/test_fast_paths.py`` and ``tests/test_simulation.py``, whose fast side runs here.
"""

from __future__ import annotations

import sys
from collections.abc import Generator

import numpy as np
import simpy

from asyncmsn import engine, jit, kernel_cache, kernels
from asyncmsn.engine import NORMAL, URGENT
from asyncmsn.jit import njit
from asyncmsn.radio import calendar, compiled, packetlog
from asyncmsn.radio import channel as channel_module
from asyncmsn.radio.calendar import GROUP_BITS, GROUPS
from asyncmsn.radio.channel import Channel, CopyStatus
from asyncmsn.radio.draws import UniformBlock
from asyncmsn.recording import columns, topology
from asyncmsn.robot import beacons
from asyncmsn.robot.beacons import HELD, JITTER_DRAWS, NEXT_EID, Beacons

DONE, MORE_JITTER, TABLE_FULL, MORE_ROOM = 0, 2, 3, 4
"""What ``run_mobile`` returns besides ``radio.compiled.broadcast``'s negative codes: done,
a robot's jitter draws are used up, the first group's receiver has a full table, or the
topology log's chunk needs room; on any but ``DONE`` the first item has not run."""
S_BEACONS, S_IN_RANGE, S_KEPT, S_COPIES, S_UPDATES, S_TOPOLOGY, S_AUX = range(7)
"""Fields of ``run_mobile``'s ``stats``: counts (``S_TOPOLOGY`` the topological events, logged
or not), then the robot short of jitter draws or the topology rows the first item needs."""


if jit.compiled():
    from asyncmsn.robot.prefetch import prefetch as _prefetch
else:

    def _prefetch(arr, i, r):
        """A cache hint, which interpreted kernels have no use for."""


@njit(cache=True)
def _prefetch_robot(
    j, p, v, u, tstamp, odometer, snapshot, ids, tseq, data, size, clock, nbr, nbr_count, times
):  # pragma: no cover - compiled  # fmt: skip
    """Fetch what robot ``j``'s next receipt reads (its rows are far apart in big fleets)."""
    _prefetch(p, j, 0)
    _prefetch(v, j, 0)
    _prefetch(u, j, 0)
    _prefetch(snapshot, j, 0)
    _prefetch(clock, j, 0)
    _prefetch(times, j, 0)
    _prefetch(tstamp, j, 0)
    _prefetch(odometer, j, 0)
    _prefetch(size, j, 0)
    _prefetch(nbr_count, j, 0)
    _prefetch(nbr, j, 0)
    last = ids.shape[1] - 1
    for r in (0, min(8, last)):
        _prefetch(ids, j, r)
        _prefetch(tseq, j, r)
    # Every row (40 bytes; the lines they start in are not known here): a hint for a line
    # already asked for costs next to nothing, a line missed a wait.
    for r in range(min(16, data.shape[1])):
        _prefetch(data, j, r)


@njit(cache=True)
def _urgent_precedes(t, eid, limit_t, limit_p, limit_e):  # pragma: no cover - compiled
    # Whether key (t, URGENT, eid) comes before (limit_t, limit_p, limit_e).
    if t != limit_t:
        return t < limit_t
    if limit_p != URGENT:
        return True
    return eid < limit_e


@njit(cache=True)
def _normal_precedes(t, eid, limit_t, limit_p, limit_e):  # pragma: no cover - compiled
    # Whether key (t, NORMAL, eid) comes before (limit_t, limit_p, limit_e).
    if t != limit_t:
        return t < limit_t
    if limit_p != NORMAL:
        return limit_p > NORMAL
    return eid < limit_e


@njit(cache=True)
def _note_topology(i, t, chosen, m, nbr, nbr_count, topo, topo_meta, stats):  # pragma: no cover
    """Hold ``chosen[:m]`` as robot ``i``'s set; log its gains, then losses, at ``t``.

    The rows and events ``Recorder.topology_change`` makes of the change (``note_set``'s
    comparison), written into the topology log's chunk ``topo`` by the same writer; the caller
    made room for ``2 * capacity`` rows, so it never refuses.
    """
    before = nbr_count[i]
    if kernels.same_ids(chosen[:m], nbr[i, :before]):
        return
    stats[S_TOPOLOGY] += topology.record_change(topo, topo_meta, t, i, nbr[i, :before], chosen[:m])
    for r in range(m):  # a slice assignment would allocate (it may copy an overlapping source)
        nbr[i, r] = chosen[r]
    nbr_count[i] = m


@njit(cache=True)
def _no_room(topo, topo_meta, drops, rows):  # pragma: no cover - compiled
    # Whether updates that may drop `rows` table rows (and so change sets of at most
    # 2 * rows ids) could overrun the drop buffer or the topology log's chunk.
    if drops[0, 0] + rows >= drops.shape[0]:
        return True
    return topo_meta[columns.ON] != 0 and topo_meta[columns.COUNT] + 2 * rows > topo.shape[1]


@njit(cache=True)
def _table_full(ids, size, i, src):  # pragma: no cover - compiled
    # Whether kernels.store_one would refuse a packet of src to robot i.
    if size[i] < ids.shape[1]:
        return False
    for r in range(size[i]):
        if ids[i, r] == src:
            return False
    return True


@njit(cache=True)
def _update(
    i, t, p, v, u, tstamp, odometer, snapshot, bounds, ids, tseq, data, size, clock, drops,
    drop_times, nbr, nbr_count, times, up, work, topo, topo_meta, stats,
):  # pragma: no cover - compiled  # fmt: skip
    """Robot ``i``'s whole update at ``t`` (``spring_update``), its drops and changes noted."""
    timeout, range2, k, c, kv, knn, gabriel, predict, amax, vmax = up
    pos, chosen, rows, keep, dist2 = work
    dropped = np.int64(drops[0, 0])
    m = kernels.spring_update(
        i, t, p, v, u, tstamp, odometer, snapshot, bounds, ids, tseq, data, size, clock, drops,
        times, timeout, range2, k, c, kv, knn, gabriel, predict, amax, vmax, pos, chosen, rows,
        keep, dist2,
    )  # fmt: skip
    for d in range(dropped + 1, np.int64(drops[0, 0]) + 1):
        drop_times[d] = t
    _note_topology(i, t, chosen, m, nbr, nbr_count, topo, topo_meta, stats)


@njit(cache=True, _nrt=False)
def run_mobile(
    at, eid, heap, where, meta, seq, ju, jat, base_period, jitter, clock, ideal, limit_t,
    limit_p, limit_e, extra, bparams, t_ref, margin, bounds, indptr, indices, p, v, u, tstamp,
    odometer, range2, qids, qpos, qwork, rows, ints, links, arena, cmeta, loss_u, loss_at,
    delay_u, delay_at, out, log, log_meta, snapshot, ids, tseq, data, size, drops, drop_times,
    nbr, nbr_count, times, uparams, work, topo, topo_meta, stats,
):  # pragma: no cover - compiled  # fmt: skip
    """Run, in key order, every beacon instant and copy whose key precedes the limit.

    Robot instants are ``run_beacons``' (``at`` .. ``ideal``, the broadcast's arguments
    ``extra`` .. ``log_meta``; the copies taken are logged there too, when a log is kept), each
    followed by the robot's update when it has heard nothing for longer than the timeout
    (``times[i, 0]`` is its last update); the calendar's groups (``rows`` .. ``cmeta``) are
    taken first to last, each copy stored in its receiver's table (``ids`` .. ``size``) and the
    receiver updated at the copy's arrival (``uparams``: ``kernels.P_*``). Dropped senders go to
    ``drops`` with their times in ``drop_times``, changes of neighbour set to the topology log's
    chunk (``topo``, ``topo_meta``: ``recording.columns``), counts to ``stats`` (``S_*``).

    Returns:
        ``DONE``, ``MORE_JITTER`` (robot ``stats[S_AUX]`` needs draws), ``TABLE_FULL``,
        ``MORE_ROOM`` (``stats[S_AUX]`` rows wanted) or a negative code of ``broadcast``; on any but
        ``DONE`` the first item has not run: call again after seeing to it.
    """
    up = kernels.update_params(uparams)
    timeout = up[0]
    cap = data.shape[1]
    code = DONE
    next_eid = meta[NEXT_EID]
    while meta[HELD] > 0 or cmeta[GROUPS] > 0:
        take_copy = cmeta[GROUPS] > 0
        s = 0
        if take_copy:
            s = calendar.first(rows, ints, links, cmeta)
            # At one time the copies (urgent) come before the instants.
            take_copy = meta[HELD] == 0 or rows[s, 0] <= at[heap[0]]
        if take_copy:
            t = rows[s, 0]
            if not _urgent_precedes(t, ints[s, 0] >> GROUP_BITS, limit_t, limit_p, limit_e):
                break
            start, count = ints[s, 1], ints[s, 2]
            if _no_room(topo, topo_meta, drops, cap * count):
                stats[S_AUX] = 2 * cap * count
                code = MORE_ROOM
                break
            logged = log_meta[columns.ON] != 0
            if logged and log_meta[columns.COUNT] + count > log.shape[1]:
                out[0] = count
                code = compiled.MORE_LOG
                break
            src = np.int64(rows[s, 1])
            full = False
            for r in range(count):
                if _table_full(ids, size, arena[start + r], src):
                    full = True
            if full:
                code = TABLE_FULL
                break
            pseq = np.int64(rows[s, 2])
            x, y, vx, vy, stamp = rows[s, 4], rows[s, 5], rows[s, 6], rows[s, 7], rows[s, 8]
            if logged:
                # Every robot listens here: each copy is delivered (Channel._deliver).
                packetlog.log_delivered(
                    log, log_meta, rows[s, 3], t, rows[s, 1], arena, start, count
                )
            # Released first (nothing is pushed before its receivers are read), so that the
            # next group's receiver is known: its rows are fetched while this one updates.
            calendar.pop(rows, ints, links, cmeta)
            if cmeta[GROUPS] > 0:
                j = arena[ints[calendar.first(rows, ints, links, cmeta), 1]]
                _prefetch_robot(
                    j, p, v, u, tstamp, odometer, snapshot, ids, tseq, data, size, clock, nbr,
                    nbr_count, times,
                )  # fmt: skip
            for r in range(count):
                i = arena[start + r]
                if r + 1 < count:
                    _prefetch_robot(
                        arena[start + r + 1], p, v, u, tstamp, odometer, snapshot, ids, tseq,
                        data, size, clock, nbr, nbr_count, times,
                    )  # fmt: skip
                kernels.store_one(ids, tseq, data, size, i, src, pseq, x, y, vx, vy, stamp)
                _update(
                    i, t, p, v, u, tstamp, odometer, snapshot, bounds, ids, tseq, data, size,
                    clock, drops, drop_times, nbr, nbr_count, times, up, work, topo, topo_meta,
                    stats,
                )  # fmt: skip
            stats[S_COPIES] += count
            stats[S_UPDATES] += count
            continue
        i = heap[0]
        t = at[i]
        if not _normal_precedes(t, eid[i], limit_t, limit_p, limit_e):
            break
        if _no_room(topo, topo_meta, drops, cap):
            stats[S_AUX] = 2 * cap
            code = MORE_ROOM
            break
        if jitter > 0.0 and jat[i] >= ju.shape[1]:
            stats[S_AUX] = i
            code = MORE_JITTER
            break
        x, y, vx, vy, stamp = beacons._beacon_state(i, t, p, v, u, tstamp, clock, ideal)
        code = compiled.broadcast(
            i, seq[i], t, x, y, vx, vy, stamp, t, next_eid, extra, bparams, t_ref, margin,
            bounds, indptr, indices, p, v, u, tstamp, range2, qids, qpos, qwork, rows, ints,
            links, arena, cmeta, loss_u, loss_at, delay_u, delay_at, out, log, log_meta,
        )  # fmt: skip
        if code < 0:
            break
        code = DONE
        stats[S_BEACONS] += 1
        stats[S_IN_RANGE] += out[0]
        stats[S_KEPT] += out[1]
        seq[i] += 1
        if t - times[i, 0] > timeout:
            # Heard nothing for longer than the timeout: it forgets the silent (Robot.run).
            _update(
                i, t, p, v, u, tstamp, odometer, snapshot, bounds, ids, tseq, data, size,
                clock, drops, drop_times, nbr, nbr_count, times, up, work, topo, topo_meta,
                stats,
            )  # fmt: skip
            stats[S_UPDATES] += 1
        at[i] = t + beacons._next_wait(i, base_period, jitter, clock, ju, jat)
        eid[i] = next_eid + 1
        next_eid += 2
        beacons._sift_down(at, eid, heap, where, meta[HELD], 0)
    meta[NEXT_EID] = next_eid
    return code


@njit(cache=True)
def _hold_all(at, eid, heap, where, meta, n):  # pragma: no cover - compiled
    """``beacons.hold`` of robots ``0 .. n - 1``, in that order."""
    for i in range(n):
        beacons.hold(at, eid, heap, where, meta, i)


class _MobileWake(simpy.Event):
    """The engine event at the first of the calendar's instants and copies, keyed as it."""


class MobileBeacons(Beacons):
    """Controlled robots' instants and their copies in compiled calls (the module docstring).

    Args:
        env: The SimPy environment (with ``engine.has_keys``).
        fleet: Shared state, tables, clocks and settings.
        channel: The radio, with its calendar and compiled broadcast (``Channel._fast``).
    """

    def __init__(self, env: simpy.Environment, fleet, channel: Channel):
        super().__init__(env, fleet, channel)
        self.active = True
        """Whether the robots' instants and the copies run here (false once handed over)."""
        self._wake_priority = NORMAL
        self._mstats = np.zeros(S_AUX + 1, dtype=np.int64)
        self._drop_times = np.zeros(len(fleet._drops))
        self._work: tuple[np.ndarray, ...] | None = None
        self._drawn = np.zeros(self.n, dtype=bool)
        """Robots whose first block of jitter draws ``_start`` took without its object."""

    def _start(self) -> Generator[simpy.Event, object, None]:
        # Beacons._start for every robot at once, when none has asked for its process: the
        # phases from each robot's first block of draws, the ids in robot order.
        if not all(robot.in_calendar for robot in self.robots):
            return (yield from super()._start())
        settings, env, n = self.fleet.settings, self.env, self.n
        periods = settings.period / self.fleet.clock[:n, 1]
        phases = np.zeros(n)
        if settings.jitter > 0:
            # The block each robot's first refill would draw; its object is made when needed
            # (_block), with the position the calendar has reached by then.
            for robot in self.robots:
                robot.rng.random(out=self.jitter_draws[robot.id])
            self.jitter_used[:] = 0
            self._drawn[:] = True
            phases = 0.0 + (periods - 0.0) * self.jitter_draws[:, 0]  # rng.uniform(0, period)
            self.jitter_used += 1
        self.at[:n] = env.now + phases
        first = self.keys.take()
        self.keys.skip(n - 1)
        self.eid[:n] = first + np.arange(n)
        _hold_all(self.at, self.eid, self.heap, self.where, self.meta, n)
        self._started = True
        self._schedule_wake()

    def _block(self, i: int) -> None:
        """Give robot ``i`` the block object of the draws ``_start`` took for it, if not yet."""
        if self._drawn[i] and self._blocks[i] is None:
            used = int(self.jitter_used[i])
            rng, row, position = (
                self.robots[i].rng,
                self.jitter_draws[i],
                self.jitter_used[i : i + 1],
            )
            self._blocks[i] = UniformBlock(rng, JITTER_DRAWS, row, position)
            self.jitter_used[i] = used

    def _refill(self, i: int) -> None:
        self._block(i)
        super()._refill(i)

    def _release_block(self, i: int) -> None:
        self._block(i)
        self._drawn[i] = False
        super()._release_block(i)

    def _first_key(self) -> tuple[float, int, int] | None:
        """The engine key of the first instant or copy held here, None if none."""
        key = None
        if self.meta[HELD]:
            i = int(self.heap[0])
            key = (float(self.at[i]), NORMAL, int(self.eid[i]))
        cal = self.channel._calendar
        if len(cal):
            arrival, order = cal.head()
            copy = (arrival, URGENT, order >> GROUP_BITS)
            if key is None or copy < key:
                key = copy
        return key

    def _schedule_wake(self) -> None:
        if not self.active:
            return
        key = self._first_key()
        if key is None:
            return
        value = (key[0], key[2])
        if self._wake is not None and self._wake.value == value:
            return
        wake = engine.triggered(_MobileWake(self.env), value)
        wake.callbacks.append(self._woken)
        self._wake, self._wake_priority = wake, key[1]
        self.keys.push(key[0], key[1], key[2], wake)

    def suits(self) -> bool:
        """Whether the robots and their copies may still run here (the module's coverage)."""
        channel, fleet = self.channel, self.fleet
        if channel._fast is None or channel.contention is not None or channel.mac is not None:
            return False
        if channel.impairments or channel.deferred:
            return False
        if not (channel._plain and channel._all_listening) or channel._sink_batch is None:
            return False
        if channel._sink_batch() is None or fleet.advertise is not None:
            return False
        return fleet.compiled and fleet.reacts

    def give_process(self, robot) -> simpy.Process:
        """Hand ``robot`` its process, and every other robot its own (``_hand_over``)."""
        if self.active:
            self._hand_over(robot)
        return super().give_process(robot)

    def _hand_over(self, asking=None) -> None:
        """Leave for the process path: robots get processes, copies the channel's wakes.

        A wake of ours keyed as a copy group becomes the channel's wake for it (one event
        per engine key); one keyed as a beacon instant goes to its robot (``_event_at``).
        """
        self.active = False
        channel = self.channel
        wake = self._wake
        if wake is not None and self._wake_priority == URGENT:
            self._wake = None
            wake.callbacks.remove(self._woken)
            wake.callbacks.append(channel._woken)
            channel._wakes.add(wake.value)
        for robot in self.robots:
            if robot is not asking:
                robot.leave_calendar()
        if len(channel._calendar):
            channel._wake_for_head()

    def _woken(self, event: simpy.Event) -> None:
        if event is not self._wake:
            return  # superseded
        self._wake = None
        if not self.suits():
            self._hand_over()
            return
        channel, keys = self.channel, self.keys
        # The channel's own wakes only bring copies, which are taken here.
        while type(keys.head()) is channel_module._Wake:
            channel._wakes.discard(keys.pop().value)
        limit = keys.next_key()
        first = keys.take()
        self.meta[NEXT_EID] = first
        while True:
            code = self._run(limit)
            self._account()
            if code == DONE:
                break
            self._prepare(code)
        # The engine's counter goes on after the ids taken here.
        keys.skip(int(self.meta[NEXT_EID]) - first - 1)
        self._schedule_wake()

    def _run(self, limit: tuple[float, int, int]) -> int:
        channel, fleet = self.channel, self.fleet
        index, cal, kin, tables = channel.index, channel._calendar, fleet.kin, fleet.tables
        loss, delay = channel._loss_draws, channel._delay_draws
        settings = fleet.settings
        if self._work is None or len(self._work[1]) != tables.data.shape[1]:
            # The update's work arrays, of the tables' capacity: run_mobile allocates nothing.
            # Made by the kernel's Python (numpy), which spares loading one more compiled call.
            scratch = getattr(kernels.update_scratch, "py_func", kernels.update_scratch)
            self._work = scratch(tables.data)
        return run_mobile(
            self.at, self.eid, self.heap, self.where, self.meta, self.seq, self.jitter_draws,
            self.jitter_used, settings.period, settings.jitter, fleet.clock, fleet.ideal_clocks,
            *limit, channel.extra_delay, channel._fast, index.t_ref, index.margin,
            index.bounds, index.indptr, index.indices, kin.p, kin.v, kin.u, kin.t,
            kin.odometer, index.range2, index.scratch_ids, index.scratch_pos,
            index.scratch_work, cal.rows, cal.ints, cal.links, cal.arena, cal.meta,
            loss.values, loss.position, delay.values, delay.position, channel._out,
            *channel.log_arrays, index.snapshot, tables.ids, tables.seq, tables.data, tables.size,
            fleet._drops, self._drop_times, fleet._nbr, fleet._nbr_count, fleet._times,
            fleet._params, self._work, *fleet.recorder.topology_log.arrays, self._mstats,
        )  # fmt: skip

    def _account(self) -> None:
        """Bring the counts, drops and topology rows of the last call to their owners."""
        channel, fleet, stats = self.channel, self.fleet, self._mstats
        beacons_sent, in_range, kept, copies, updates, events = stats[:S_AUX].tolist()
        stats[:S_AUX] = 0
        channel.broadcasts += beacons_sent
        counts = channel.counts
        counts[CopyStatus.OUT_OF_RANGE] += beacons_sent * (channel.n - 1) - in_range
        counts[CopyStatus.LOST] += in_range - kept
        counts[CopyStatus.IN_FLIGHT] += kept - copies
        counts[CopyStatus.DELIVERED] += copies
        fleet.updates += updates
        fleet.recorder.topology_events += events
        drops = fleet._drops
        count = int(drops[0, 0])
        if count:
            drops[0, 0] = 0
            if fleet.on_drop is not None:
                rows, times = drops[1 : 1 + count].tolist(), self._drop_times[1 : 1 + count]
                for (robot, sender, stamp), t in zip(rows, times.tolist(), strict=True):
                    fleet.on_drop(t, int(robot), int(sender), stamp)

    def _prepare(self, code: int) -> None:
        """Do what ``run_mobile`` asked for by returning ``code``."""
        channel, fleet = self.channel, self.fleet
        if code == MORE_JITTER:
            # Every held robot past half its block too: one return instead of one each.
            low = self.jitter_used >= JITTER_DRAWS // 2
            low &= self.where[: self.n] >= 0
            low[int(self._mstats[S_AUX])] = True
            for i in np.flatnonzero(low).tolist():
                self._refill(i)
        elif code == TABLE_FULL:
            fleet.tables.grow()
            fleet._fit_neighbour_store(fleet.tables.capacity)
            self._drop_times = np.zeros(len(fleet._drops))
        elif code == MORE_ROOM:
            # The drops of the last call are taken (_account); the topology log may need a
            # chunk.
            fleet.recorder.topology_log.reserve(int(self._mstats[S_AUX]))
        else:
            channel.prepare(code, float(self.at[self.heap[0]]))


def beacon_calendar(env: simpy.Environment, fleet, channel, trigger) -> Beacons | None:
    """The calendar for a scenario's robots: ``MobileBeacons``, ``Beacons`` or None.

    ``MobileBeacons`` for controlled robots it covers (the module docstring), else what
    ``robot.beacons.beacon_calendar`` gives (robots that only beacon), else None.
    """
    if trigger is None and fleet.reacts and fleet.compiled and fleet.advertise is None:
        if getattr(channel, "_fast", None) is not None:
            if channel.mac is None and engine.has_keys(env):
                return MobileBeacons(env, fleet, channel)
    return beacons.beacon_calendar(env, fleet, channel, trigger)


kernel_cache.follow(
    sys.modules[__name__],
    engine,
    jit,
    kernels,
    calendar,
    compiled,
    packetlog,
    columns,
    beacons,
    topology,
    *([sys.modules["asyncmsn.robot.prefetch"]] if jit.compiled() else []),
)
