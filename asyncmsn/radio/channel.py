"""The broadcast channel: range, loss and latency, with every copy accounted for.

A broadcast is offered to every other robot. Each copy ends in exactly one status:

* ``out_of_range``: the receiver was farther than the range from the sender at send time;
* ``lost``: in range, dropped by the loss model;
* ``receiver_down``: arrived while the receiver could not listen (failed, or deaf);
* ``delivered``: handed to the receiver's ``receive`` at ``t_send + delay``;
* ``in_flight``: still travelling when the run ended;
* ``collided``: spoiled on the shared medium (overlap, or the receiver was transmitting); only
  with a MAC (``asyncmsn.radio.mac``);
* ``blocked``: in range and not lost, but cut by an active link fault (``impairments``: a
  partition, a jammed region, a loss burst; see ``asyncmsn.faults``).

Copies of a broadcast that share an arrival time are delivered together: one engine event's
worth (with a constant delay, the whole broadcast).

Same-instant order: arrivals are engine events of *urgent* priority, so at any instant every
copy due then has arrived before any robot acts or any sample is taken.

The calendar (without a MAC): copies in flight wait in ``radio.calendar``, keyed exactly as
their engine events would be, ``(arrival, URGENT, eid)``, the eid taken from the engine's
counter at send time. The engine holds one wake, keyed as the first of them; at a wake the
channel delivers, in order, the copies that come before the engine's next event. When the
receiver allows it (``sink_batch``: nothing but the compiled update reads or writes anything,
the time included), all of them in one call, each at its own arrival time, even ahead of
``env.now``: nothing happens between two engine events, so that cannot be seen; otherwise one
engine event's worth at a time, at its instant. For the common models the broadcast itself
is one compiled call (``radio.compiled``), its draws taken from blocks of the same streams
(``radio.draws``).

Deferred arrivals: when nothing reacts to an arrival (the controller is off, or robots update
only at their own beacon instants), arrivals need no engine event at all. They wait in the
calendar (with a MAC, a heap keyed by arrival time and scheduling order) and are applied, in
that order, by ``flush(t)`` just before anyone reads the tables at ``t``, all together when
only the tables take them (``sink_many``). By the rule above this gives exactly the tables
the event-driven delivery gives (tested bit for bit).

With a MAC (``mac``), ``broadcast`` hands the beacon to the access policy, which calls
``transmit`` when it goes on the air (at once for ALOHA, after backoff for CSMA, through engine
timeouts); range, loss and positions are then those at transmit time. ``broadcasts`` counts
transmissions, and ``mac_counts`` the beacons by fate (transmitted, dropped, abandoned,
waiting) and the busy assessments. Without a MAC the path is the original one. For robots that
only beacon from a calendar, the MAC under SINR reception runs compiled (``contention``,
``radio.contention``): its copies wait in a calendar of their own until ``flush``, and any
beacon through ``broadcast`` first hands its state back (``end_contention``).

Fast paths, each with the slow path it reproduces and the tests that prove it bit for bit:

* the calendar (``_hold``, ``_woken``; ``radio.calendar``) reproduces an engine event per
  arrival (``_schedule``, ``_arrive``): ``tests/test_fast_paths.py::``
  ``test_the_calendar_equals_an_engine_event_per_arrival``;
* ``_broadcast_compiled`` (``radio.compiled``) reproduces ``broadcast``'s generic path:
  ``tests/test_fast_paths.py::test_compiled_broadcast_equals_the_generic_one``;
* copies taken in one batch at a wake (``sink_batch``) reproduce one engine event's worth at
  a time: ``tests/test_fast_paths.py::test_copies_taken_in_batches_equal_one_instant_at_a_time``;
* deferred arrivals (``flush``) reproduce event-driven delivery:
  ``tests/test_radio.py::test_deferred_arrivals_equal_event_driven_delivery`` (with a MAC,
  ``tests/test_radio_models.py``; under SINR, ``tests/test_reception.py``, both
  ``test_deferred_arrivals_equal_event_driven_delivery...``); applied together
  (``sink_many``: ``_flush_batch``, ``_flush_sinr``, the calendar's ``take_due``) they
  reproduce one ``sink`` call per arrival:
  ``tests/test_fast_paths.py::test_deferred_copies_applied_together_equal_one_instant_at_a_time``;
* ``flush_early`` reproduces flushes by readers only:
  ``tests/test_fast_paths.py::test_early_flushes_apply_deferred_copies_in_the_same_order``.
* the compiled MAC (``contention``, ``radio.contention``) reproduces ``broadcast`` and
  ``transmit`` through the MAC's engine timeouts (see ``radio.contention``'s docstring for
  its tests in ``tests/test_fast_paths.py``).
* with a packet log (``radio.packetlog``), the paths above without a MAC log their copies in
  batches (``_log_arrivals``; the lost ones from the compiled broadcast), reproducing the
  generic path's appends one event at a time: ``tests/test_fast_paths.py::``
  ``test_the_packet_log_of_the_fast_paths_equals_the_generic_one``.
"""

from __future__ import annotations

import heapq
import itertools
from collections.abc import Callable
from typing import Protocol

import numpy as np
import simpy

from asyncmsn import engine, kernels
from asyncmsn.engine import URGENT
from asyncmsn.radio import compiled, contention
from asyncmsn.radio.calendar import COPIES, GROUP_BITS, Calendar
from asyncmsn.radio.delay import ConstantDelay, DelayModel
from asyncmsn.radio.draws import UniformBlock
from asyncmsn.radio.index import RangeIndex
from asyncmsn.radio.loss import LossModel
from asyncmsn.radio.mac import SPEED_OF_LIGHT, Aloha, Reception
from asyncmsn.radio.packet import STORED, Packet
from asyncmsn.radio.packetlog import OFF, STATUS_NAMES, CopyStatus, PacketLog

EARLY_FLUSH = 1 << 21
"""Deferred copies held before those already due are applied without waiting for a reader
(large batches let ``TableStore.deliver_many`` apply them robot by robot)."""
CONTENDED_EARLY_FLUSH = 1 << 15
"""``EARLY_FLUSH`` under the compiled MAC (``radio.contention``), or four copies per robot if
more. There every copy held keeps a calendar entry and a lock record, which a simulated second
of copies (2 MB of each at n = 1000) made a stream that pushed the medium's rows, the pair
cache and the BER memo out of the CPU's cache; in batches of this size the tables still take
the copies robot by robot (``robot.table.SORTED_FROM``). When copies are applied does not
change what they do (``flush_early``)."""


class Impairment(Protocol):
    """A link fault: which copies of a broadcast it blocks (``faults`` module)."""

    def blocks(self, src: int, receivers: np.ndarray, there: np.ndarray) -> np.ndarray:
        """Boolean mask over ``receivers`` (at positions ``there``, (m, 2), metres)."""
        ...


class _Wake(simpy.Event):
    """The engine event that brings the calendar's copies due at its key (``Channel``)."""


class Channel:
    """A shared broadcast medium over a ``RangeIndex``.

    Args:
        env: The SimPy environment; every delivery is an engine event.
        index: Range queries on true positions at send time.
        loss: Loss model, ``keep(src, receivers, a, b, t, rng)``.
        delay: Delay model, ``delay(a, b, rng)`` in seconds.
        loss_rng: Stream for loss draws.
        delay_rng: Stream for delay draws.
        log: Optional per-copy log; ``None`` keeps only the counts.
        mac: Access policy on a shared medium (``Aloha``, ``Csma``); ``None`` (default) for
            a medium without contention.
    """

    def __init__(
        self,
        env: simpy.Environment,
        index: RangeIndex,
        loss: LossModel,
        delay: DelayModel,
        loss_rng: np.random.Generator,
        delay_rng: np.random.Generator,
        log: PacketLog | None = None,
        mac: Aloha | None = None,
    ):
        self.env = env
        self.index = index
        self.loss = loss
        # A model that cannot lose a copy is skipped, draws and all (a model injected without
        # the attribute is assumed lossy).
        self._lossless = bool(getattr(loss, "lossless", False))
        self._fixed_delay = delay.value if isinstance(delay, ConstantDelay) else None
        self.delay = delay
        self.loss_rng = loss_rng
        self.delay_rng = delay_rng
        self.log = log
        n = len(index.kin)
        self.n = n
        self.listening = np.ones(n, dtype=bool)
        """Receivers that can take a copy now; change it through ``set_listening``."""
        self._all_listening = True
        self.sink: Callable[[Packet, np.ndarray], None] = lambda packet, receivers: None
        """Called with each packet and the receivers its copies reach at one instant."""
        self.counts = [0] * len(CopyStatus)
        self.deferred = False
        """Queue arrivals for ``flush`` instead of scheduling engine events."""
        self._pending: list[tuple[float, int, Packet, np.ndarray, list | None]] = []
        self._order = itertools.count()
        self.broadcasts = 0
        self.mac = mac
        self.medium = None if mac is None else mac.medium(n)
        # Copies need nothing one by one (no medium) while all robots listen; the packet log
        # takes them in batches (radio.packetlog).
        self._plain = self.medium is None
        # Under SINR reception deferred copies can be settled all at once (``_flush_sinr``).
        self._batch_fates = mac is not None and mac.sinr and log is None
        self.beacons = 0
        """Beacons offered to the MAC (with one, ``broadcasts`` counts transmissions)."""
        self.abandoned = 0
        """Beacons whose sender failed while they waited for the medium."""
        self.impairments: list[Impairment] = []
        """Active link faults; a copy any of them blocks ends as ``blocked``."""
        self.extra_delay = 0.0
        """Seconds added to every copy sent now (latency spikes)."""
        # Without a MAC, copies in flight wait in a calendar (radio.calendar) rather than as
        # an engine event or heap entry each; the engine holds one wake for its first copy.
        self._keys = engine.Keys(env) if engine.has_keys(env) else None
        self._calendar = Calendar() if mac is None and self._keys is not None else None
        self._packets: dict[int, Packet] = {}
        """The packet of each broadcast (by eid) that may still have copies in the calendar."""
        self._wakes: set[tuple[float, int]] = set()
        """Engine keys ``(time, eid)`` of the wakes in the engine's queue."""
        self._sink_batch: Callable[[], Callable | None] | None = None
        self._loss_draws = UniformBlock(loss_rng)
        self._delay_draws = UniformBlock(delay_rng)
        self._fast = None
        """``radio.compiled.broadcast``'s parameters when it can run the models, else None."""
        if self._calendar is not None and self._loss_draws.buffered:
            if self._delay_draws.buffered:
                self._fast = compiled.params_of(loss, delay)
        self._out = np.zeros(3, dtype=np.int64)
        self._early_flush = self.flush_at = EARLY_FLUSH
        self.contention = contention.for_channel(self) if mac is not None else None
        """The MAC in compiled code (``radio.contention``) while robots only beacon from a
        calendar (``robot.beacons``), else None; any beacon through ``broadcast`` ends it."""
        if self.contention is not None:
            self.early_flush = max(CONTENDED_EARLY_FLUSH, 4 * n)

    def next_order(self) -> int:
        """The scheduling order the next deferred arrival takes (not consumed)."""
        order = next(self._order)
        self._order = itertools.count(order)
        return order

    @property
    def batch_fates(self) -> bool:
        """Whether deferred copies under SINR reception are settled all at once (``sink_many``)."""
        return self._batch_fates

    def add_contention_counts(self, stats: np.ndarray) -> None:
        """Add the compiled MAC's counts (``radio.contention.S_*``) to the channel's and MAC's."""
        beacons, sent, out_of_range, lost, in_flight, busy, dropped, abandoned = stats[:8].tolist()
        self.beacons += beacons
        self.broadcasts += sent
        self.abandoned += abandoned
        self.mac.busy += busy
        self.mac.dropped += dropped
        counts = self.counts
        counts[CopyStatus.OUT_OF_RANGE] += out_of_range
        counts[CopyStatus.LOST] += lost
        counts[CopyStatus.IN_FLIGHT] += in_flight

    def end_contention(self) -> None:
        """Leave the compiled MAC for the slow path: its copies in flight join ``_pending``.

        Each group becomes the entry ``transmit`` would have queued (same arrival, order,
        receivers and medium codes); the draws taken ahead go back to their streams. The
        waiting MAC steps are the caller's (``robot.beacons.Beacons``).
        """
        state, self.contention = self.contention, None
        if state is None:
            return
        state.release()
        cal = state.calendar
        while len(cal):
            arrival, order, fields, packed = cal.take_group()
            receivers, codes = contention.unpack(packed)
            src, seq, *rest = fields.tolist()
            entry = (arrival, order, Packet(int(src), int(seq), *rest), receivers, codes)
            heapq.heappush(self._pending, entry)
        self._order = itertools.count(int(state.meta[contention.ORDER]))

    def set_listening(self, robot_id: int, listening: bool) -> None:
        """Let robot ``robot_id`` take copies or not (failures, deaf receivers)."""
        self.flush(self.env.now)
        self.listening[robot_id] = listening
        self._all_listening = bool(self.listening.all())

    def attach(
        self,
        sink: Callable[[Packet, np.ndarray], None],
        deferred: bool = False,
        sink_many: Callable[[np.ndarray, np.ndarray, np.ndarray], None] | None = None,
        sink_batch: Callable[[], Callable | None] | None = None,
    ) -> None:
        """Register ``sink(packet, receivers)``, called at every arrival instant.

        Args:
            sink: Receives each packet with the receivers its copies reach at one instant.
            deferred: The sink only stores what it gets, so arrivals may wait for ``flush``.
            sink_many: With ``deferred``, the same for many arrivals in order in one call,
                ``sink_many(fields, receivers, offsets)``: packet k's first ``STORED`` fields
                as floats in ``fields[k]``, its receivers ``receivers[offsets[k]:offsets[k+1]]``.
                ``flush`` uses it when nothing else must see each copy (no MAC, or one under
                SINR reception without a packet log, settled for the whole batch). Default
                none.
            sink_batch: Without ``deferred``: asked at each wake of the calendar, returns
                ``receive(times, fields, receivers)`` if copies may be handed over ahead of
                their own engine instants (copy k reaches ``receivers[k]`` at ``times[k]``;
                the receiver must then use no engine state, the time included), else None.
                With it, every copy due before the engine's next event is taken in one call.
                Used when there is no MAC. Default none.
        """
        self.sink = sink
        self.deferred = deferred
        self._sink_many = sink_many if deferred else None
        self._batch_fates = self._batch_fates and self._sink_many is not None
        self._sink_batch = None if deferred else sink_batch

    def flush(self, t: float, inclusive: bool = True) -> None:
        """Apply the deferred arrivals due by ``t`` (``inclusive``: at ``t`` too)."""
        if self._calendar is not None:
            if self.deferred:
                self._flush_calendar(t, inclusive)
            return
        if self.contention is not None:
            # Nothing is in _pending: any transmit from Python has ended the compiled MAC.
            self._flush_contended(t, inclusive)
            return
        pending = self._pending
        if not pending:
            return
        if self._sink_many is not None and self._plain and self._all_listening:
            self._flush_batch(t, inclusive)
            return
        if self._batch_fates and self._all_listening:
            self._flush_sinr(t, inclusive)
            return
        while pending and (pending[0][0] <= t if inclusive else pending[0][0] < t):
            arrival, _, packet, receivers, copies = heapq.heappop(pending)
            self._deliver(arrival, packet, receivers, copies)

    def _pop_due(self, t: float, inclusive: bool) -> list:
        """The pending arrivals due by ``t`` (at ``t`` too if ``inclusive``), in order."""
        pending, pop = self._pending, heapq.heappop
        due = []
        while pending and (pending[0][0] <= t if inclusive else pending[0][0] < t):
            due.append(pop(pending))
        return due

    def _flush_batch(self, t: float, inclusive: bool) -> None:
        # Every due arrival in one call of the sink, in the order _deliver would take them.
        batch = self._pop_due(t, inclusive)
        if not batch:
            return
        fields = np.array([entry[2][:STORED] for entry in batch], dtype=float)
        parts = [entry[3] for entry in batch]
        offsets = np.zeros(len(parts) + 1, dtype=np.int64)
        np.cumsum([len(part) for part in parts], out=offsets[1:])
        total = int(offsets[-1])
        self.counts[CopyStatus.IN_FLIGHT] -= total
        self.counts[CopyStatus.DELIVERED] += total
        receivers = np.concatenate(parts)
        if self.log is not None:
            arrivals = np.array([entry[0] for entry in batch])
            self._log_arrivals(fields, arrivals, receivers, offsets)
        self._sink_many(fields, receivers, offsets)

    def _flush_sinr(self, t: float, inclusive: bool) -> None:
        """``_flush_batch`` under SINR reception: the fates of every due copy in one call.

        The medium settles and draws copy by copy in the order given, so one call over the
        groups in delivery order is the per-group calls' result, draw for draw.
        """
        batch = self._pop_due(t, inclusive)
        if not batch:
            return
        sizes = np.array([len(entry[3]) for entry in batch], dtype=np.int64)
        receivers = np.concatenate([entry[3] for entry in batch])
        codes = np.concatenate([entry[4] for entry in batch])
        fields = np.array([entry[2][:STORED] for entry in batch], dtype=float)
        self._settle_due(fields, receivers, sizes, codes)

    def _flush_contended(self, t: float, inclusive: bool) -> None:
        """``_flush_sinr`` of the compiled MAC's copies (``radio.contention``).

        The same groups in the same order, from its calendar.
        """
        cal = self.contention.calendar
        first = cal.first_arrival()
        if first > t or (first == t and not inclusive):
            return
        fields, packed, offsets = cal.take_due(t, inclusive)
        receivers, codes = contention.unpack(packed)
        self._settle_due(fields, receivers, np.diff(offsets), codes)

    def _settle_due(
        self, fields: np.ndarray, receivers: np.ndarray, sizes: np.ndarray, codes: np.ndarray
    ) -> None:
        """Settle due groups under SINR reception and hand the survivors to ``sink_many``.

        Group k has packet fields ``fields[k]`` and the next ``sizes[k]`` of ``receivers``
        and medium ``codes``. Copies to a robot that does not listen, among those the medium
        lets through, end ``receiver_down`` (as ``_deliver``).
        """
        listening = None if self._all_listening else self.listening
        kept, offsets, (collided, lost, down, delivered) = self.medium.deliveries(
            codes, receivers, sizes, listening
        )
        counts = self.counts
        counts[CopyStatus.IN_FLIGHT] -= len(receivers)
        counts[CopyStatus.COLLIDED] += int(collided)
        counts[CopyStatus.LOST] += int(lost)
        counts[CopyStatus.RECEIVER_DOWN] += int(down)
        counts[CopyStatus.DELIVERED] += int(delivered)
        self._sink_many(fields, kept, offsets)

    def _flush_calendar(self, t: float, inclusive: bool) -> None:
        calendar = self._calendar
        first = calendar.first_arrival()
        if first > t or (first == t and not inclusive):
            return
        if self.fast_flush:
            arrivals, fields, receivers, offsets = calendar.take_due_arrivals(t, inclusive)
            if self.log is not None:
                self._log_arrivals(fields, arrivals, receivers, offsets)
            keep = self._arrived(receivers)
            if keep is not None:
                per_group = np.add.reduceat(keep.astype(np.int64), offsets[:-1])
                offsets = np.concatenate(([0], np.cumsum(per_group)))
                receivers = receivers[keep]
            self._sink_many(fields, receivers, offsets)
            return
        while len(calendar):
            first = calendar.first_arrival()
            if first > t or (first == t and not inclusive):
                return
            arrival, order, fields, receivers = calendar.take_group()
            self._deliver(arrival, self._packet(order, fields), receivers, None)

    def _packet(self, order: int, fields: np.ndarray) -> Packet:
        """The packet of a group of the calendar.

        As sent, or, sent by ``robot.beacons`` (which keeps no object), rebuilt from its
        stored fields: the very values it had.
        """
        packet = self._packets.get(order >> GROUP_BITS)
        if packet is None:
            src, seq, *rest = fields.tolist()
            packet = Packet(int(src), int(seq), *rest)
        return packet

    def _hold(self, delays: np.ndarray, packet: Packet, receivers: np.ndarray) -> None:
        """Put copies into the calendar: receiver ``receivers[k]`` after ``delays[k]`` s."""
        calendar = self._calendar
        eid = self._keys.take()
        before = calendar.head() if len(calendar) else None
        calendar.add(self.env.now, eid, delays, receivers, packet[:STORED])
        self._held(eid, packet, before != calendar.head())

    def _held(self, eid: int, packet: Packet, new_head: bool) -> None:
        # What follows putting a broadcast's copies into the calendar.
        packets, calendar = self._packets, self._calendar
        packets[eid] = packet
        if len(packets) > 2 * len(calendar) + 1024:
            live = set((calendar.orders() >> GROUP_BITS).tolist())
            self._packets = {e: p for e, p in packets.items() if e in live}
        if not self.deferred:
            if new_head:
                self._wake_for_head()
        elif calendar.meta[COPIES] > self.flush_at:
            self.flush_early(self.env.now)

    @property
    def early_flush(self) -> int:
        """Deferred copies held before those already due are applied (``EARLY_FLUSH``)."""
        return self._early_flush

    @early_flush.setter
    def early_flush(self, copies: int) -> None:
        self._early_flush = self.flush_at = copies

    @property
    def fast_flush(self) -> bool:
        """Whether applying deferred copies reads nothing but them (``sink_many`` applies)."""
        return self._sink_many is not None and self._plain

    def _arrived(self, receivers: np.ndarray) -> np.ndarray | None:
        """Account for copies taken from the calendar as they arrive, without a MAC or log.

        Copies to robots that do not listen end as ``receiver_down`` (listening changes only
        at an engine event, after a flush); the others are delivered.

        Returns:
            The mask of the copies delivered, or None when all are.
        """
        counts, total = self.counts, len(receivers)
        counts[CopyStatus.IN_FLIGHT] -= total
        if self._all_listening or not total:
            counts[CopyStatus.DELIVERED] += total
            return None
        keep = self.listening[receivers]
        delivered = int(np.count_nonzero(keep))
        counts[CopyStatus.RECEIVER_DOWN] += total - delivered
        counts[CopyStatus.DELIVERED] += delivered
        return keep

    @property
    def log_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """The packet log's ``(values, meta)`` for compiled code (``packetlog.OFF``: none)."""
        return OFF if self.log is None else self.log.arrays

    def _log_arrivals(self, fields, times, receivers, offsets) -> None:
        # Before _arrived: listening is as _deliver would read it at each copy's arrival.
        self.log.add_arrivals(
            fields, times, receivers, offsets, self.listening, self._all_listening
        )

    def flush_early(self, t: float) -> None:
        """Apply the deferred copies due before ``t`` (the time now or of what runs next).

        Any reader flushes first, and copies sent from now on arrive later, so the order in
        which copies are applied is unchanged; done only with the fast flush (nothing else is
        read). ``flush_at`` is then twice the copies still held, at least ``early_flush``.
        """
        if self.contention is not None:
            self._flush_contended(t, inclusive=False)
            self.flush_at = max(self._early_flush, 2 * self.contention.calendar.copies)
            return
        if self.fast_flush:
            self._flush_calendar(t, inclusive=False)
        self.flush_at = max(self._early_flush, 2 * self._calendar.copies)

    def _wake_for_head(self) -> None:
        """Make sure the engine holds a wake at the calendar's first copy, keyed as its event."""
        arrival, order = self._calendar.head()
        key = (arrival, order >> GROUP_BITS)
        if key in self._wakes:
            return
        self._wakes.add(key)
        wake = engine.triggered(_Wake(self.env), key)
        wake.callbacks.append(self._woken)
        self._keys.push(arrival, URGENT, key[1], wake)

    def _woken(self, event: simpy.Event) -> None:
        self._wakes.discard(event.value)
        env, calendar, keys = self.env, self._calendar, self._keys
        while len(calendar):
            # The engine's next event, our own wakes aside (they only bring copies).
            while type(keys.head()) is _Wake:
                self._wakes.discard(keys.pop().value)
            t, priority, eid = keys.next_key()
            take = None
            if self._sink_batch is not None and self._plain:
                take = self._sink_batch()
            if take is not None:
                times, fields, receivers = calendar.take_before(t, priority, eid)
                if self.log is not None:
                    self._log_arrivals(fields, times, receivers, None)
                keep = self._arrived(receivers)
                if keep is not None:
                    times, fields, receivers = times[keep], fields[keep], receivers[keep]
                if len(receivers):
                    take(times, fields, receivers)
                break
            # One engine event's worth of copies at a time, each at its own instant.
            arrival, order = calendar.head()
            if arrival != env.now or (arrival, URGENT, order >> GROUP_BITS) > (t, priority, eid):
                break
            arrival, order, fields, receivers = calendar.take_group()
            self._deliver(arrival, self._packet(order, fields), receivers, None)
        if len(calendar):
            self._wake_for_head()

    def after(self, delay: float, callback: Callable, *args) -> None:
        """Call ``callback(*args)`` after ``delay`` seconds, as a normal-priority timeout."""
        self.env.timeout(delay).callbacks.append(lambda _: callback(*args))

    def broadcast(self, packet: Packet) -> None:
        """Offer ``packet`` to every other robot at the current time (through the MAC if any)."""
        if self.mac is not None:
            self.end_contention()
            self.beacons += 1
            self.mac.access(self, packet)
            return
        self.broadcasts += 1
        if self._fast is not None and not self.impairments:
            self._broadcast_compiled(packet)
            return
        src = packet.src
        receivers, there = self.index.within_range(src, self.env.now)
        counts = self.counts
        counts[CopyStatus.OUT_OF_RANGE] += self.n - 1 - len(receivers)
        if len(receivers) == 0:
            return
        if self._fixed_delay is not None and self._lossless and not self.impairments:
            # Nothing to draw and one arrival for every copy: the benchmark's hot path.
            counts[CopyStatus.IN_FLIGHT] += len(receivers)
            self._schedule(self._fixed_delay + self.extra_delay, packet, receivers, None)
            return
        here = np.array([packet.x, packet.y])
        receivers, there = self._survivors(packet, here, receivers, there)
        if len(receivers) == 0:
            return
        self._delay_draws.release()
        delays = self.delay.delay(here, there, self.delay_rng)
        if self.extra_delay:
            delays = delays + self.extra_delay
        counts[CopyStatus.IN_FLIGHT] += len(receivers)
        self._schedule_all(delays, self.delay.constant, packet, receivers, None)

    def _broadcast_compiled(self, packet: Packet) -> None:
        """``broadcast`` in one compiled call (``radio.compiled``): same copies, same draws."""
        index, calendar, out = self.index, self._calendar, self._out
        kin, now, eid = index.kin, self.env.now, self._keys.take()
        loss, delay = self._loss_draws, self._delay_draws
        while True:
            code = compiled.broadcast(
                *packet[:STORED], now, eid, self.extra_delay, self._fast, index.t_ref,
                index.margin, index.bounds, index.indptr, index.indices, kin.p, kin.v, kin.u,
                kin.t, index.range2, index.scratch_ids, index.scratch_pos, index.scratch_work,
                calendar.rows, calendar.ints, calendar.links, calendar.arena, calendar.meta,
                loss.values, loss.position, delay.values, delay.position, out, *self.log_arrays,
            )  # fmt: skip
            if code >= 0:
                break
            self.prepare(code, now)
        in_range, kept, new_head = out.tolist()
        counts = self.counts
        counts[CopyStatus.OUT_OF_RANGE] += self.n - 1 - in_range
        counts[CopyStatus.LOST] += in_range - kept
        if kept:
            counts[CopyStatus.IN_FLIGHT] += kept
            self._held(eid, packet, new_head)

    def prepare(self, code: int, t: float) -> None:
        """Do what ``radio.compiled.broadcast`` asked for by returning ``code`` at time ``t``."""
        if code == compiled.REBUILD:
            self.index.refresh(t)
        elif code == compiled.GROW:
            self._calendar.reserve(int(self._out[0]), int(self._out[0]))
        elif code == compiled.MORE_LOSS_DRAWS:
            self._loss_draws.refill()
        elif code == compiled.MORE_LOG:
            self.log.reserve(int(self._out[0]))
        else:
            self._delay_draws.refill()

    def _survivors(
        self, packet: Packet, here: np.ndarray, receivers: np.ndarray, there: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The receivers (and positions) the loss model keeps and no link fault blocks.

        The copies dropped are counted, and logged when packets are.
        """
        if not self._lossless:
            self._loss_draws.release()
            kept = self.loss.keep(packet.src, receivers, here, there, self.env.now, self.loss_rng)
            receivers, there = self._drop(packet, receivers, there, kept, CopyStatus.LOST)
        for impairment in self.impairments:
            if len(receivers) == 0:
                break
            blocked = impairment.blocks(packet.src, receivers, there)
            receivers, there = self._drop(packet, receivers, there, ~blocked, CopyStatus.BLOCKED)
        return receivers, there

    def _shadowed(
        self, packet: Packet, here: np.ndarray, receivers: np.ndarray, there: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``_survivors`` for a shadowing loss model that also gives the copies' powers in dBm.

        The same draws decide the same copies (``LogDistanceShadowing.keep_with_power``).
        """
        shadowing = self.mac.reception.shadowing
        kept, power = shadowing.keep_with_power(here, there, self.loss_rng)
        power = power[kept]
        receivers, there = self._drop(packet, receivers, there, kept, CopyStatus.LOST)
        for impairment in self.impairments:
            if len(receivers) == 0:
                break
            clear = ~impairment.blocks(packet.src, receivers, there)
            power = power[clear]
            receivers, there = self._drop(packet, receivers, there, clear, CopyStatus.BLOCKED)
        return receivers, there, power

    def _drop(
        self,
        packet: Packet,
        receivers: np.ndarray,
        there: np.ndarray,
        kept: np.ndarray,
        status: CopyStatus,
    ) -> tuple[np.ndarray, np.ndarray]:
        n_dropped = len(receivers) - int(np.count_nonzero(kept))
        if n_dropped == 0:
            return receivers, there
        self.counts[status] += n_dropped
        if self.log is not None:
            dropped = receivers[~kept]
            self.log.add(packet.t_send, np.full(len(dropped), np.nan), packet.src, dropped, status)
        return receivers[kept], there[kept]

    def transmit(self, packet: Packet) -> None:
        """Put ``packet`` on the shared medium now (called by the MAC's access policy)."""
        now, src = self.env.now, packet.src
        kin = self.index.kin
        if not kin.alive[src]:
            self.abandoned += 1
            return
        self.broadcasts += 1
        # The sender may have moved while waiting: its true position now, not the packet's.
        x, y = kernels.state_at(src, now, kin.p, kin.v, kin.u, kin.t)[:2]
        here = np.array([x, y])
        receivers, there = self.index.within_range(src, now)
        counts = self.counts
        counts[CopyStatus.OUT_OF_RANGE] += self.n - 1 - len(receivers)
        mac = self.mac
        reception = mac.reception
        powers = None
        if len(receivers):
            if reception is not None and reception.shadowing is not None:
                receivers, there, powers = self._shadowed(packet, here, receivers, there)
            else:
                receivers, there = self._survivors(packet, here, receivers, there)
        m = len(receivers)
        prop = np.zeros(m)
        if m and mac.needs_distance:
            d = np.hypot(there[:, 0] - here[0], there[:, 1] - here[1])
            if mac.propagation:
                prop = d / SPEED_OF_LIGHT
            if powers is None and reception is not None:
                powers = reception.path_loss.rx_power_dbm(d)
            elif powers is None and mac.capture_threshold_db is not None:
                powers = np.asarray(mac.rx_power_dbm(d), dtype=float).tolist()
        # The sender's own transmission goes on the air even when nobody is in range.
        airtime = mac.airtime_of(packet)
        if reception is not None:
            # Compiled medium: arrays as they are.
            powers = np.zeros(0) if powers is None else powers
            copies = self.medium.transmit(src, now, airtime, receivers, now + prop, powers)
        else:
            powers = [0.0] * m if powers is None else powers
            starts = (now + prop).tolist()
            copies = self.medium.transmit(src, now, airtime, receivers.tolist(), starts, powers)
        if m == 0:
            return
        delays = prop + airtime + self.delay.delay(here, there, self.delay_rng)
        if self.extra_delay:
            delays = delays + self.extra_delay
        counts[CopyStatus.IN_FLIGHT] += m
        constant = self.delay.constant and not mac.propagation
        self._schedule_all(delays, constant, packet, receivers, copies)

    def _schedule_all(
        self,
        delays: np.ndarray,
        constant: bool,
        packet: Packet,
        receivers: np.ndarray,
        copies: list[Reception] | None,
    ) -> None:
        """One arrival per distinct delay, copies of equal delay together."""
        if self._calendar is not None:
            self._hold(delays, packet, receivers)
            return
        if constant or len(receivers) == 1:
            self._schedule(float(delays[0]), packet, receivers, copies)
            return
        order = np.argsort(delays, kind="stable")
        receivers = receivers[order]
        if copies is not None:
            copies = [copies[k] for k in order.tolist()]
        delays = delays[order].tolist()
        start = 0
        for stop in range(1, len(delays) + 1):
            if stop == len(delays) or delays[stop] != delays[start]:
                group = None if copies is None else copies[start:stop]
                self._schedule(delays[start], packet, receivers[start:stop], group)
                start = stop

    def _schedule(
        self, delay: float, packet: Packet, receivers: np.ndarray, copies: list[Reception] | None
    ) -> None:
        env = self.env
        if self._calendar is not None:
            self._hold(np.full(len(receivers), delay), packet, receivers)
            return
        if self.deferred:
            entry = (env.now + delay, next(self._order), packet, receivers, copies)
            heapq.heappush(self._pending, entry)
            return
        event = engine.triggered(simpy.Event(env), (packet, receivers, copies))
        event.callbacks.append(self._arrive)
        env.schedule(event, URGENT, delay)

    def _arrive(self, event: simpy.Event) -> None:
        packet, receivers, copies = event.value
        self._deliver(self.env.now, packet, receivers, copies)

    def _deliver(
        self, now: float, packet: Packet, receivers: np.ndarray, copies: list[Reception] | None
    ) -> None:
        counts = self.counts
        counts[CopyStatus.IN_FLIGHT] -= len(receivers)
        if self._plain and self._all_listening:
            # Straight to the receivers: the mobile case's hot path (one arrival per copy
            # under random latency).
            counts[CopyStatus.DELIVERED] += len(receivers)
            if self.log is not None:
                times = np.full(len(receivers), now)
                self.log.add(packet.t_send, times, packet.src, receivers, CopyStatus.DELIVERED)
            self.sink(packet, receivers)
            return
        if copies is not None:
            spoiled, faded = self.medium.fates(copies)
            for mask, status in ((spoiled, CopyStatus.COLLIDED), (faded, CopyStatus.LOST)):
                if mask.any():
                    gone = receivers[mask]
                    counts[status] += len(gone)
                    if self.log is not None:
                        times = np.full(len(gone), now)
                        self.log.add(packet.t_send, times, packet.src, gone, status)
            if spoiled.any() or faded.any():
                receivers = receivers[~(spoiled | faded)]
        listening = True if self._all_listening else self.listening[receivers]
        if listening is not True and not listening.all():
            down = receivers[~listening]
            counts[CopyStatus.RECEIVER_DOWN] += len(down)
            if self.log is not None:
                times = np.full(len(down), now)
                self.log.add(packet.t_send, times, packet.src, down, CopyStatus.RECEIVER_DOWN)
            receivers = receivers[listening]
        counts[CopyStatus.DELIVERED] += len(receivers)
        if self.log is not None and len(receivers):
            times = np.full(len(receivers), now)
            self.log.add(packet.t_send, times, packet.src, receivers, CopyStatus.DELIVERED)
        if len(receivers):
            self.sink(packet, receivers)

    def status_counts(self) -> dict[str, int]:
        """Copies by status so far; they add up to ``broadcasts × (n − 1)``."""
        return {name: int(count) for name, count in zip(STATUS_NAMES, self.counts, strict=True)}

    def mac_counts(self) -> dict[str, int]:
        """Beacons by fate at the MAC, and busy channel assessments.

        ``beacons`` = ``transmitted`` + ``dropped`` (too many busy assessments) + ``abandoned``
        (the sender failed while waiting) + ``waiting`` (still backing off at the end). Without
        a MAC every beacon is transmitted at once.
        """
        mac = self.mac
        offered = self.broadcasts if mac is None else self.beacons
        dropped = 0 if mac is None else mac.dropped
        return dict(
            beacons=offered,
            transmitted=self.broadcasts,
            dropped=dropped,
            abandoned=self.abandoned,
            waiting=offered - self.broadcasts - dropped - self.abandoned,
            busy=0 if mac is None else mac.busy,
        )
