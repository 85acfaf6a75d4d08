"""CSMA-CA and ALOHA on the SINR medium in compiled code, for robots that only beacon.

The reference is the Python path: ``mac.Csma`` (or ``mac.Aloha``) waiting through engine
timeouts, ``Channel.transmit`` putting each frame on ``reception.SinrMedium`` and queueing its
copies for the deferred flush, ``Channel._flush_sinr`` settling them. ``step`` does what one
of those engine events does, with the same floating point operations and the same draws, on
the same arrays (the medium's tables, the channel's loss and delay blocks, the MAC's stream
through a ``draws.BackoffBlock``):

* ``START`` (the beacon instant, ``Csma.access``): NB = 0, draw the backoff; ``ASSESS`` (a
  backoff's end, ``Csma._assess``): sense; busy, back off again or drop; idle, ``TRANSMIT``
  after the turnaround. A step that must wait returns the instant and kind of its next step
  (``sched``): the caller (``robot.beacons.run_contended``) holds it under the engine id the
  slow path's timeout would take, so every step runs in the engine's order. ALOHA's
  ``START`` transmits at once.
* ``TRANSMIT`` (``Channel.transmit``): range query at the sender's true position now, one
  loss draw per copy in range, power by the path-loss model (with ``reception._alone`` of it,
  kept per candidate pair of the range index while both ends stay put: ``PAIR_*``), all
  copies of the frame on the medium in one call (``reception._put``), then the kept copies
  into an arrival calendar (``radio.calendar``) keyed ``(arrival, order)`` with ``order``
  the channel's scheduling counter, one group per distinct delay, exactly the entries the
  slow path pushes on ``Channel._pending``. A copy's medium code rides in the calendar with
  its receiver (``pack``), so no per-copy Python object exists.

The deferred flush takes the due groups in order and settles them in one call
(``Channel._settle_due``, shared with the slow path). Before any step runs, ``ready`` checks
that everything it may need is there (fresh range index, draws, room in the calendar, the
medium and the step slots); if not, it returns a code and nothing has changed, so the caller
can see to it and run the step again (``Contention.prepare``).

When anything outside the compiled path is needed (a fault, a link fault, a robot given a
process) the whole state goes back to the slow path at once, keys and draws intact
(``Contention.release``, ``robot.beacons.Beacons``). ``tests/test_fast_paths.py`` checks the
tables and the summary bit for bit against the slow path (loss, uniform delay, propagation,
faults).
"""

from __future__ import annotations

import math
import sys

import numpy as np

from asyncmsn import engine, jit, kernel_cache, kernels
from asyncmsn.jit import hypot, njit
from asyncmsn.radio import calendar, compiled, reception
from asyncmsn.radio.calendar import Calendar, fits, push
from asyncmsn.radio.compiled import P_KIND, P_LOW, P_SPAN, P_THRESHOLD, UNIFORM
from asyncmsn.radio.draws import BackoffBlock
from asyncmsn.radio.mac import SPEED_OF_LIGHT, Aloha, Csma
from asyncmsn.radio.packet import STORED
from asyncmsn.radio.propagation import FixedRss, LogDistance
from asyncmsn.radio.reception import SinrMedium, _alone, _busy, _put, _room

START, ASSESS, TRANSMIT = 0, 1, 2
"""Kinds of ``step``: a fresh beacon, the end of a backoff, the end of the turnaround."""
WIDEN, MORE_RECORDS, MORE_BACKOFF_DRAWS, MORE_SLOTS = -5, -6, -7, -8
"""``ready``'s codes besides ``radio.compiled``'s (-1 .. -4): a receiver's table of the
medium is full, its ring of lock records is, the backoff block is used up, no step slot is
free."""
(
    M_SLOT, M_TURNAROUND, M_MIN_BE, M_MAX_BE, M_MAX_NB, M_AIRTIME, M_PROPAGATION, M_CSMA,
    M_FIXED, M_TX, M_REF_LOSS, M_REF_D, M_EXPONENT, M_RSS, M_EXTRA, M_NOISE, M_LOCK,
    M_RX_TURNAROUND, M_BITRATE, M_CCA,
) = range(20)  # fmt: skip
"""Fields of ``step``'s ``mac`` parameters."""
S_BEACONS, S_BROADCASTS, S_OUT_OF_RANGE, S_LOST, S_IN_FLIGHT, S_BUSY, S_DROPPED = range(7)
S_ABANDONED, S_ROBOT = 7, 8
"""Fields of ``stats``: the channel's and the MAC's counts to add, and the robot whose
jitter block is used up."""
FREE, ORDER = 0, 1
"""Fields of the step slots' ``meta``: free slots, the channel's next scheduling order."""
PAIR_TAG, PAIR_MW, PAIR_GAIN = range(3)
"""Columns of the pair cache, one row per candidate pair of the range index (``indices``):
which position of the receiver it holds for (below; NaN: none), the power in mW, and the
gain of ``reception._alone`` of that power. Its rows for a sender hold for the sender's
position kept beside it (the ``senders`` rows); it clears them when the sender is elsewhere.
A receiver's position is kept where it was last seen (``seen``: x, y and how many times it
was seen somewhere new); a row holds for the receiver seen ``c`` times as tag ``c + 1``,
``+`` if the copy locks alone (``_alone``'s second value) and ``-`` if not. Only a position
the receiver has not left since the row was filled has the row's count, so a row that
holds is one the same two positions filled, as when each row kept the receiver's position
itself (40 bytes a row then, 24 now: the rows a beacon reads were its most missed lines).
While the range index's motion bounds are all 0 no robot has moved since its snapshot (the
index's own soundness rests on it: ``radio.index``), so nobody is looked up in ``seen``:
rows filled then have tag ±1 and still hold; the first time robots move, every receiver is
seen somewhere new (its count goes from 0 to 1, its tags to ±2). A new snapshot brings new
rows (``Contention.pairs_for``).
``tests/test_fast_paths.py::test_compiled_mac_pair_cache_follows_a_robot_that_moves``."""
CODE_SHIFT = 32
"""Bits of a packed calendar entry below the medium code (``pack``)."""


def pack(receivers: np.ndarray, codes: np.ndarray) -> np.ndarray:
    """One int64 per copy: its receiver in the low bits, its medium code + 2 above."""
    return receivers | ((codes + 2) << CODE_SHIFT)


def unpack(packed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(receivers, codes)`` of packed entries (``pack``)."""
    return packed & ((1 << CODE_SHIFT) - 1), (packed >> CODE_SHIFT) - 2


@njit(cache=True, inline="always")
def ready(kind, src, t, mac, params, medium, index, kin, draws, cal, slots):  # pragma: no cover
    """Check that a step of ``kind`` of ``src``'s beacon at ``t`` has all it may need.

    A step that may transmit (``TRANSMIT``; any under ALOHA or a zero turnaround) queries the
    robots in range (``index``'s scratch then holds them).

    Returns the number of robots in range (0 if not queried) or a negative code
    (``radio.compiled``'s, or ``WIDEN`` .. ``MORE_SLOTS``); nothing but scratch has changed.
    """
    backoff_u, backoff_at = draws[4], draws[5]
    if backoff_at[0] + int(mac[M_MAX_NB]) + 1 > backoff_u.shape[0]:
        return MORE_BACKOFF_DRAWS
    if slots[3][FREE] < 1:
        return MORE_SLOTS
    if kind != TRANSMIT and mac[M_CSMA] != 0.0 and mac[M_TURNAROUND] > 0.0:
        return 0
    t_ref, margin, bounds, indptr, indices, range2, ids, pos, arrive = index
    p, v, u, tstamp = kin[0], kin[1], kin[2], kin[3]
    rx, rec, rec_next = medium[0], medium[1], medium[2]
    loss_u, loss_at, delay_u, delay_at = draws[0], draws[1], draws[2], draws[3]
    arena, cmeta = cal[3], cal[4]
    m = kernels.query_range(
        src, t, t_ref, margin, bounds, indptr, indices, p, v, u, tstamp, range2, ids, pos
    )
    if m < 0:
        return compiled.REBUILD
    if not fits(arena, cmeta, m, m):
        return compiled.GROW
    if params[P_THRESHOLD] <= 1.0 and loss_at[0] + m > loss_u.shape[0]:
        return compiled.MORE_LOSS_DRAWS
    if params[P_KIND] == UNIFORM and delay_at[0] + m > delay_u.shape[0]:
        return compiled.MORE_DELAY_DRAWS
    # Copies start at t or later: room for them starting at t is room enough.
    for k in range(m):
        arrive[k] = t
    full = _room(ids, arrive, m, rx, rec, rec_next)
    if full >= 0:
        return WIDEN
    if full == -2:
        return MORE_RECORDS
    return m


@njit(cache=True, inline="always")
def transmit(fields, t, m, mac, params, medium, index, kin, draws, cal, slots, scratch, stats):
    # pragma: no cover - compiled
    """``Channel.transmit`` of the packet ``fields`` at ``t``, ``m`` robots in range (``ready``)."""
    bounds, indptr, indices, ids, pos, arrive = index[2:5] + index[6:9]
    p, v, u, tstamp, alive = kin
    rx, rec, rec_next, memo = medium
    loss_u, loss_at, delay_u, delay_at = draws[0], draws[1], draws[2], draws[3]
    codes, mw, delays, packed, work, gains, locks, pairs, senders, seen = scratch
    src = int(fields[0])
    if not alive[src]:
        stats[S_ABANDONED] += 1
        return
    stats[S_BROADCASTS] += 1
    x, y = kernels.state_at(src, t, p, v, u, tstamp)[:2]
    stats[S_OUT_OF_RANGE] += alive.shape[0] - 1 - m
    kept = m
    if m > 0 and params[P_THRESHOLD] <= 1.0:
        kept = 0
        start = loss_at[0]
        for q in range(m):
            if loss_u[start + q] < params[P_THRESHOLD]:
                ids[kept] = ids[q]
                pos[kept, 0] = pos[q, 0]
                pos[kept, 1] = pos[q, 1]
                kept += 1
        loss_at[0] = start + m
        stats[S_LOST] += m - kept
    airtime = mac[M_AIRTIME]
    propagation = mac[M_PROPAGATION] != 0.0
    # What a copy's power sets is a pure function of the two positions: kept per pair
    # (``pairs``), so robots that do not move compute it once.
    if not (senders[src, 0] == x and senders[src, 1] == y):
        for q in range(indptr[src], indptr[src + 1]):
            pairs[q, PAIR_TAG] = np.nan
        senders[src, 0] = x
        senders[src, 1] = y
    # No robot has moved since the range index's snapshot while its motion bounds are 0.
    still = bounds[0] == 0.0 and bounds[1] == 0.0 and bounds[2] == 0.0
    # The copies' slots among the sender's candidates (the range query keeps their order).
    slot = indptr[src]
    for k in range(kept):
        j = ids[k]
        if not still and not (seen[j, 0] == pos[k, 0] and seen[j, 1] == pos[k, 1]):
            seen[j, 0] = pos[k, 0]
            seen[j, 1] = pos[k, 1]
            seen[j, 2] += 1.0
        while indices[slot] != j:
            slot += 1
        tag = seen[j, 2] + 1.0
        cached = abs(pairs[slot, PAIR_TAG]) == tag
        d = hypot(pos[k, 0] - x, pos[k, 1] - y) if propagation or not cached else 0.0
        if not cached:
            if mac[M_FIXED] != 0.0:
                dbm = mac[M_RSS]
            else:
                ratio = max(d, mac[M_REF_D]) / mac[M_REF_D]
                dbm = mac[M_TX] - mac[M_REF_LOSS] - 10.0 * mac[M_EXPONENT] * math.log10(ratio)
            power = 10.0 ** (dbm / 10.0)  # reception.dbm_to_mw
            gain, alone = _alone(power, mac[M_NOISE], mac[M_LOCK], memo)
            pairs[slot, PAIR_TAG] = tag if alone else -tag
            pairs[slot, PAIR_MW] = power
            pairs[slot, PAIR_GAIN] = gain
        mw[k] = pairs[slot, PAIR_MW]
        gains[k] = pairs[slot, PAIR_GAIN]
        locks[k] = pairs[slot, PAIR_TAG] > 0.0
        prop = d / SPEED_OF_LIGHT if propagation else 0.0
        arrive[k] = t + prop
        delays[k] = prop + airtime
    _put(
        src, t, airtime, ids, arrive, mw, gains, locks, codes, kept, rx, rec, rec_next,
        mac[M_NOISE], mac[M_LOCK], mac[M_RX_TURNAROUND], mac[M_BITRATE], memo,
    )  # fmt: skip
    if kept == 0:
        return
    uniform = params[P_KIND] == UNIFORM
    start = delay_at[0]
    for k in range(kept):
        delay = params[P_LOW] + params[P_SPAN] * delay_u[start + k] if uniform else params[P_LOW]
        delays[k] = delays[k] + delay
        if mac[M_EXTRA] != 0.0:
            delays[k] = delays[k] + mac[M_EXTRA]
        packed[k] = ids[k] | ((codes[k] + 2) << CODE_SHIFT)
        work[k] = k
    if uniform:
        delay_at[0] = start + kept
    stats[S_IN_FLIGHT] += kept
    meta = slots[3]
    if not uniform and not propagation:
        # One delay: one group, the copies in receiver order.
        _push(cal, t + delays[0], meta[ORDER], fields, packed, work, 0, kept)
        meta[ORDER] += 1
        return
    # A stable insertion sort of the delays (as numpy's stable argsort), a group per value.
    for q in range(1, kept):
        r = work[q]
        j = q - 1
        while j >= 0 and delays[work[j]] > delays[r]:
            work[j + 1] = work[j]
            j -= 1
        work[j + 1] = r
    lo = 0
    for q in range(1, kept + 1):
        if q == kept or delays[work[q]] != delays[work[lo]]:
            _push(cal, t + delays[work[lo]], meta[ORDER], fields, packed, work, lo, q)
            meta[ORDER] += 1
            lo = q


@njit(cache=True, inline="always")
def _push(cal, arrival, order, fields, packed, rank, lo, hi):  # pragma: no cover - compiled
    rows, ints, links, arena, cmeta = cal
    push(
        rows, ints, links, arena, cmeta, arrival, order, fields[0], fields[1], fields[2],
        fields[3], fields[4], fields[5], fields[6], fields[7], packed, rank, lo, hi,
    )  # fmt: skip


@njit(cache=True, inline="always")
def step(kind, nb, fields, t, m, mac, params, medium, index, kin, draws, cal, slots, scratch,
         stats, sched):  # fmt: skip
    # pragma: no cover - compiled
    """Run one engine event's worth of the access policy for the packet ``fields`` at ``t``.

    ``kind`` is ``START``, ``ASSESS`` (with NB = ``nb``) or ``TRANSMIT``; ``m`` is what
    ``ready`` returned for it. Returns 1 when the beacon waits for a timeout, its instant,
    kind and NB then in ``sched``, else 0 (sent, dropped or abandoned).
    """
    send = kind == TRANSMIT or (kind == START and mac[M_CSMA] == 0.0)
    if not send:
        send = _contend(kind == START, nb, fields, t, mac, medium, draws, stats, sched)
    if send:
        # One call site: the inlined transmit appears once in the caller.
        transmit(fields, t, m, mac, params, medium, index, kin, draws, cal, slots, scratch, stats)
    return 0 if send else int(sched[3])


@njit(cache=True, inline="always")
def _contend(draw, nb, fields, t, mac, medium, draws, stats, sched):  # pragma: no cover
    """CSMA-CA from a fresh beacon (``draw``) or a backoff's end with NB = ``nb``.

    Returns True to transmit now; else ``sched[3]`` is 1 when a step waits (its instant,
    kind and NB in ``sched[:3]``), 0 when the beacon was dropped.
    """
    rx = medium[0]
    backoff_u, backoff_at = draws[4], draws[5]
    src = int(fields[0])
    sched[3] = 1
    while True:
        if draw:
            exponent = min(int(mac[M_MIN_BE]) + nb, int(mac[M_MAX_BE]))
            slots = 0
            if exponent > 0:
                # rng.integers(2**exponent): the top bits of one 32-bit word (draws.BackoffBlock).
                slots = backoff_u[backoff_at[0]] >> (32 - exponent)
                backoff_at[0] += 1
            if slots:
                sched[0] = t + slots * mac[M_SLOT]
                sched[1] = ASSESS
                sched[2] = nb
                return False
        draw = True
        if _busy(src, t, rx, mac[M_CCA]):
            stats[S_BUSY] += 1
            if nb >= int(mac[M_MAX_NB]):
                stats[S_DROPPED] += 1
                sched[3] = 0
                return False
            nb += 1
            continue
        if mac[M_TURNAROUND] > 0.0:
            sched[0] = t + mac[M_TURNAROUND]
            sched[1] = TRANSMIT
            sched[2] = nb
            return False
        return True


class Contention:
    """The compiled access policy's state beside a channel (``for_channel`` builds it).

    Args:
        channel: The channel (``radio.channel.Channel``) whose MAC, medium, index and draw
            blocks it works on.
        params: ``radio.compiled.params_of`` of the channel's loss and delay models.
        capacity: Initial step slots (beacons waiting for a timeout); grows by doubling.
            Default 256.
    """

    def __init__(self, channel, params: np.ndarray, capacity: int = 256):
        self.channel = channel
        mac, reception = channel.mac, channel.mac.reception
        medium: SinrMedium = channel.medium
        csma = isinstance(mac, Csma)
        path_loss = reception.path_loss
        fixed = isinstance(path_loss, FixedRss)
        values = np.zeros(20)
        values[M_SLOT] = mac.slot if csma else 0.0
        values[M_TURNAROUND] = mac.turnaround if csma else 0.0
        values[M_MIN_BE] = mac.min_exponent if csma else 0
        values[M_MAX_BE] = mac.max_exponent if csma else 0
        values[M_MAX_NB] = mac.max_backoffs if csma else 0
        values[M_AIRTIME] = mac.airtime
        values[M_PROPAGATION] = float(mac.propagation)
        values[M_CSMA] = float(csma)
        values[M_FIXED] = float(fixed)
        if fixed:
            values[M_RSS] = path_loss.rss_dbm
        else:
            values[M_TX] = path_loss.tx_power_dbm
            values[M_REF_LOSS] = path_loss.reference_loss_db
            values[M_REF_D] = path_loss.reference_distance
            values[M_EXPONENT] = path_loss.exponent
        values[M_NOISE] = medium.noise
        values[M_LOCK] = medium.lock_threshold_db
        values[M_RX_TURNAROUND] = medium.rx_turnaround
        values[M_BITRATE] = medium.bitrate
        values[M_CCA] = medium.cca
        self.mac = values
        """``step``'s MAC, power and medium parameters (``M_*``)."""
        self.params = params
        self.backoff = BackoffBlock(mac.rng) if csma else None
        """The backoff draws (CSMA only)."""
        self.calendar = Calendar()
        """The copies in flight, with their medium codes (``pack``)."""
        self.fields = np.zeros((capacity, STORED))
        """The packet of each step slot."""
        self.kinds = np.zeros((capacity, 2), dtype=np.int64)
        """The kind and NB of each step slot's next step."""
        self.free = np.arange(capacity - 1, -1, -1, dtype=np.int64)
        self.meta = np.array([capacity, channel.next_order()], dtype=np.int64)
        # The waiting steps, a heap of slots of their own by engine key (at, eid): a dozen or
        # so at a time, against the beacon calendar's heap of every robot.
        self.at = np.zeros(capacity)
        """The instant each waiting slot's step runs, seconds."""
        self.eid = np.zeros(capacity, dtype=np.int64)
        """The engine id its timeout would take."""
        self.heap = np.zeros(capacity, dtype=np.int64)
        self.where = np.full(capacity, -1, dtype=np.int64)
        self.held = np.zeros(1, dtype=np.int64)
        """Slots in the heap (``robot.beacons.HELD``)."""
        n = channel.n
        self.scratch = (
            np.zeros(n, dtype=np.int64),  # medium codes
            np.zeros(n),  # powers in mW
            np.zeros(n),  # delays
            np.zeros(n, dtype=np.int64),  # packed receivers
            np.zeros(n, dtype=np.int64),  # rank of the delays
            np.zeros(n),  # reception._alone's gains
            np.zeros(n, dtype=np.bool_),  # and whether the copies lock alone
        )
        self._pairs_of = None
        self.pairs = np.zeros((0, 3))
        """The pair cache (``PAIR_*``), rows as the range index's candidates (``pairs_for``)."""
        self.senders = np.zeros((0, 2))
        """The sender position each robot's rows of ``pairs`` hold for."""
        self.seen = np.zeros((0, 3))
        """Where each robot was last seen as a receiver, and how many times somewhere new."""
        self.arrive = np.zeros(n)
        self.stats = np.zeros(9, dtype=np.int64)
        self.sched = np.zeros(4)
        self.packet = np.zeros(STORED)
        if csma:
            self.backoff.refill()
            self._backoff = (self.backoff.values, self.backoff.position)
        else:  # ALOHA draws nothing: one word that is never used
            self._backoff = (np.zeros(1, dtype=np.int64), np.zeros(1, dtype=np.int64))

    @property
    def capacity(self) -> int:
        """Step slots (free or not)."""
        return len(self.fields)

    def pairs_for(self, indices: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(pairs, senders, seen)`` for the range index's candidates ``indices`` (new ones)."""
        if self._pairs_of is not indices:
            self._pairs_of = indices
            self.pairs = np.full((len(indices), 3), np.nan)
            self.senders = np.full((self.channel.n, 2), np.nan)
            self.seen = np.full((self.channel.n, 3), np.nan)
            self.seen[:, 2] = 0.0
        return self.pairs, self.senders, self.seen

    def args(self) -> tuple:
        """``step``'s arguments from ``mac`` to ``scratch``, current arrays."""
        ch, medium = self.channel, self.channel.medium
        index, kin, cal = ch.index, ch.index.kin, self.calendar
        self.mac[M_EXTRA] = ch.extra_delay
        loss, delay = ch._loss_draws, ch._delay_draws
        return (
            self.mac,
            self.params,
            (medium.rx, medium.rec, medium.rec_next, medium.memo),
            (index.t_ref, index.margin, index.bounds, index.indptr, index.indices, index.range2,
             index.scratch_ids, index.scratch_pos, self.arrive),
            (kin.p, kin.v, kin.u, kin.t, kin.alive),
            (loss.values, loss.position, delay.values, delay.position, *self._backoff),
            (cal.rows, cal.ints, cal.links, cal.arena, cal.meta),
            (self.fields, self.kinds, self.free, self.meta, self.at, self.eid, self.heap,
             self.where, self.held),
            (*self.scratch, *self.pairs_for(index.indices)),
        )  # fmt: skip

    def prepare(self, code: int, t: float) -> None:
        """Do what ``ready`` asked for by returning ``code`` at time ``t`` (not ``MORE_SLOTS``)."""
        medium = self.channel.medium
        if code == WIDEN:
            medium._widen()
        elif code == MORE_RECORDS:
            medium._grow_records()
        elif code == MORE_BACKOFF_DRAWS:
            self.backoff.refill()
        elif code == compiled.GROW:
            self.calendar.reserve(self.channel.n, self.channel.n)
        else:
            self.channel.prepare(code, t)

    def head(self) -> tuple[float, int] | None:
        """Engine key ``(time, eid)`` of the first waiting step, None if none waits."""
        if not self.held[0]:
            return None
        s = int(self.heap[0])
        return float(self.at[s]), int(self.eid[s])

    def take_waiting(self) -> list[tuple[int, float, int]]:
        """Every waiting step as ``(slot, time, eid)``, its slot freed (for the slow path)."""
        waiting = []
        for s in self.heap[: int(self.held[0])].tolist():
            waiting.append((s, float(self.at[s]), int(self.eid[s])))
            self.where[s] = -1
            self.free[self.meta[FREE]] = s
            self.meta[FREE] += 1
        self.held[0] = 0
        return waiting

    def grow(self) -> None:
        """Double the step slots."""
        old = self.capacity
        for name in ("fields", "kinds", "at", "eid", "heap"):
            value = getattr(self, name)
            setattr(self, name, np.concatenate([value, np.zeros_like(value)]))
        self.where = np.concatenate([self.where, np.full(old, -1, dtype=np.int64)])
        free = int(self.meta[FREE])
        stack = np.zeros(2 * old, dtype=np.int64)
        stack[:free] = self.free[:free]
        stack[free : free + old] = np.arange(2 * old - 1, old - 1, -1)
        self.free = stack
        self.meta[FREE] = free + old

    def take_stats(self) -> np.ndarray:
        """The counts gathered since the last call (``S_*``), then zeroed."""
        stats = self.stats.copy()
        self.stats[:] = 0
        return stats

    def release(self) -> None:
        """Give the draws taken ahead back to their streams (the slow path takes over)."""
        ch = self.channel
        ch._loss_draws.release()
        ch._delay_draws.release()
        if self.backoff is not None:
            self.backoff.release()


def for_channel(channel) -> Contention | None:
    """The compiled access policy for ``channel``, or None when only the slow path applies.

    It applies to ``Csma`` and ``Aloha`` under SINR reception with a ``LogDistance`` or
    ``FixedRss`` path loss and no shadowing model, loss and delay models ``radio.compiled``
    runs, no packet log, on a SimPy engine (its keys are used as in ``radio.calendar``).
    """
    mac = channel.mac
    if type(mac) not in (Csma, Aloha) or mac.reception is None or channel.log is not None:
        return None
    reception_ = mac.reception
    if reception_.shadowing is not None or type(reception_.path_loss) not in (
        LogDistance,
        FixedRss,
    ):
        return None
    if type(mac) is Csma and mac.max_exponent > 32:
        return None
    if not (channel._loss_draws.buffered and channel._delay_draws.buffered):
        return None
    if not engine.has_keys(channel.env):
        return None
    params = compiled.params_of(channel.loss, channel.delay)
    return None if params is None else Contention(channel, params)


kernel_cache.follow(sys.modules[__name__], jit, kernels, calendar, compiled, reception)
