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

Copies that share an arrival time are delivered together; with a constant delay a whole
broadcast costs one engine event, whatever the number of receivers.

Same-instant order: arrivals are engine events of *urgent* priority, so at any instant every
copy due then has arrived before any robot acts or any sample is taken.

Deferred arrivals: when nothing reacts to an arrival (the controller is off, or robots update
only at their own beacon instants), arrivals need no engine event at all. They wait in a heap
keyed by (arrival time, scheduling order) and are applied, in that order, by ``flush(t)`` just
before anyone reads the tables at ``t``. By the rule above this gives exactly the tables the
event-driven delivery gives (tested bit for bit); it halves the events of a broadcast.

With a MAC (``mac``), ``broadcast`` hands the beacon to the access policy, which calls
``transmit`` when it goes on the air (at once for ALOHA, after backoff for CSMA, through engine
timeouts); range, loss and positions are then those at transmit time. ``broadcasts`` counts
transmissions, and ``mac_counts`` the beacons by fate (transmitted, dropped, abandoned,
waiting) and the busy assessments. Without a MAC the path is the original one.
"""

from __future__ import annotations

import heapq
import itertools
from collections.abc import Callable
from enum import IntEnum
from typing import Protocol

import numpy as np
import simpy
from simpy.core import URGENT

from asyncmsn import kernels
from asyncmsn.radio.delay import ConstantDelay, DelayModel
from asyncmsn.radio.index import RangeIndex
from asyncmsn.radio.loss import LossModel
from asyncmsn.radio.mac import SPEED_OF_LIGHT, Aloha, Medium, Reception
from asyncmsn.radio.packet import STORED, Packet


class CopyStatus(IntEnum):
    """Fate of one copy of a broadcast; the codes are stored in ``packets.parquet``."""

    DELIVERED = 0
    LOST = 1
    OUT_OF_RANGE = 2
    RECEIVER_DOWN = 3
    IN_FLIGHT = 4
    COLLIDED = 5
    BLOCKED = 6


STATUS_NAMES = [status.name.lower() for status in CopyStatus]


class PacketLog:
    """Opt-in per-copy log, appended as arrays per event and built into a table once."""

    def __init__(self):
        self.chunks: list[tuple[float, np.ndarray, int, np.ndarray, int]] = []

    def add(self, t_send: float, t_recv: np.ndarray, src: int, dst: np.ndarray, status: int):
        """Record copies from one sender that share a send time and a status."""
        self.chunks.append((t_send, np.asarray(t_recv, dtype=float), src, dst, status))

    def columns(self) -> dict[str, np.ndarray]:
        """The log as column arrays ``t_send, t_recv, src, dst, status``."""
        sizes = np.array([len(chunk[3]) for chunk in self.chunks], dtype=np.intp)

        def repeat(field: int, dtype) -> np.ndarray:
            values = np.array([chunk[field] for chunk in self.chunks], dtype=dtype)
            return np.repeat(values, sizes)

        if not self.chunks:
            empty_f, empty_i = np.zeros(0), np.zeros(0, dtype=np.int64)
            return dict(t_send=empty_f, t_recv=empty_f, src=empty_i, dst=empty_i, status=empty_i)
        return dict(
            t_send=repeat(0, float),
            t_recv=np.concatenate([chunk[1] for chunk in self.chunks]),
            src=repeat(2, np.int64),
            dst=np.concatenate([chunk[3] for chunk in self.chunks]).astype(np.int64),
            status=repeat(4, np.int64),
        )


class Impairment(Protocol):
    """A link fault: which copies of a broadcast it blocks (``faults`` module)."""

    def blocks(self, src: int, receivers: np.ndarray, there: np.ndarray) -> np.ndarray:
        """Boolean mask over ``receivers`` (at positions ``there``, (m, 2), metres)."""
        ...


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
        self.medium = None if mac is None else Medium(n, mac.capture_threshold_db)
        # Copies need nothing one by one (no medium, no packet log) while all robots listen.
        self._plain = self.medium is None and log is None
        self.beacons = 0
        """Beacons offered to the MAC (with one, ``broadcasts`` counts transmissions)."""
        self.abandoned = 0
        """Beacons whose sender failed while they waited for the medium."""
        self.impairments: list[Impairment] = []
        """Active link faults; a copy any of them blocks ends as ``blocked``."""
        self.extra_delay = 0.0
        """Seconds added to every copy sent now (latency spikes)."""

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
    ) -> None:
        """Register ``sink(packet, receivers)``, called at every arrival instant.

        Args:
            sink: Receives each packet with the receivers its copies reach at one instant.
            deferred: The sink only stores what it gets, so arrivals may wait for ``flush``.
            sink_many: With ``deferred``, the same for many arrivals in order in one call,
                ``sink_many(fields, receivers, offsets)``: packet k's first ``STORED`` fields
                as floats in ``fields[k]``, its receivers ``receivers[offsets[k]:offsets[k+1]]``.
                ``flush`` uses it when nothing else must see each copy (no MAC, no packet log,
                every robot listening). Default none.
        """
        self.sink = sink
        self.deferred = deferred
        self._sink_many = sink_many if deferred else None

    def flush(self, t: float, inclusive: bool = True) -> None:
        """Apply the deferred arrivals due by ``t`` (``inclusive``: at ``t`` too)."""
        pending = self._pending
        if not pending:
            return
        if self._sink_many is not None and self._plain and self._all_listening:
            self._flush_batch(t, inclusive)
            return
        while pending and (pending[0][0] <= t if inclusive else pending[0][0] < t):
            arrival, _, packet, receivers, copies = heapq.heappop(pending)
            self._deliver(arrival, packet, receivers, copies)

    def _flush_batch(self, t: float, inclusive: bool) -> None:
        # Every due arrival in one call of the sink, in the order _deliver would take them.
        pending, pop = self._pending, heapq.heappop
        batch = []
        while pending and (pending[0][0] <= t if inclusive else pending[0][0] < t):
            batch.append(pop(pending))
        if not batch:
            return
        fields = np.array([entry[2][:STORED] for entry in batch], dtype=float)
        parts = [entry[3] for entry in batch]
        offsets = np.zeros(len(parts) + 1, dtype=np.int64)
        np.cumsum([len(part) for part in parts], out=offsets[1:])
        total = int(offsets[-1])
        self.counts[CopyStatus.IN_FLIGHT] -= total
        self.counts[CopyStatus.DELIVERED] += total
        self._sink_many(fields, np.concatenate(parts), offsets)

    def after(self, delay: float, callback: Callable, *args) -> None:
        """Call ``callback(*args)`` after ``delay`` seconds, as a normal-priority timeout."""
        self.env.timeout(delay).callbacks.append(lambda _: callback(*args))

    def broadcast(self, packet: Packet) -> None:
        """Offer ``packet`` to every other robot at the current time (through the MAC if any)."""
        if self.mac is not None:
            self.beacons += 1
            self.mac.access(self, packet)
            return
        self.broadcasts += 1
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
        delays = self.delay.delay(here, there, self.delay_rng)
        if self.extra_delay:
            delays = delays + self.extra_delay
        counts[CopyStatus.IN_FLIGHT] += len(receivers)
        self._schedule_all(delays, self.delay.constant, packet, receivers, None)

    def _survivors(
        self, packet: Packet, here: np.ndarray, receivers: np.ndarray, there: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The receivers (and positions) the loss model keeps and no link fault blocks.

        The copies dropped are counted, and logged when packets are.
        """
        if not self._lossless:
            kept = self.loss.keep(packet.src, receivers, here, there, self.env.now, self.loss_rng)
            receivers, there = self._drop(packet, receivers, there, kept, CopyStatus.LOST)
        for impairment in self.impairments:
            if len(receivers) == 0:
                break
            blocked = impairment.blocks(packet.src, receivers, there)
            receivers, there = self._drop(packet, receivers, there, ~blocked, CopyStatus.BLOCKED)
        return receivers, there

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
        if len(receivers):
            receivers, there = self._survivors(packet, here, receivers, there)
        mac, m = self.mac, len(receivers)
        prop = np.zeros(m)
        powers = [0.0] * m
        if m and mac.needs_distance:
            d = np.hypot(there[:, 0] - here[0], there[:, 1] - here[1])
            if mac.propagation:
                prop = d / SPEED_OF_LIGHT
            if mac.capture_threshold_db is not None:
                powers = np.asarray(mac.rx_power_dbm(d), dtype=float).tolist()
        # The sender's own transmission goes on the air even when nobody is in range.
        airtime = mac.airtime_of(packet)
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
        if self.deferred:
            entry = (env.now + delay, next(self._order), packet, receivers, copies)
            heapq.heappush(self._pending, entry)
            return
        event = simpy.Event(env)
        event._ok = True
        event._value = (packet, receivers, copies)
        event.callbacks.append(self._arrive)
        env.schedule(event, URGENT, delay)

    def _arrive(self, event: simpy.Event) -> None:
        packet, receivers, copies = event._value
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
            self.sink(packet, receivers)
            return
        if copies is not None:
            spoiled = self.medium.lost(copies)
            if spoiled.any():
                collided = receivers[spoiled]
                counts[CopyStatus.COLLIDED] += len(collided)
                if self.log is not None:
                    times = np.full(len(collided), now)
                    self.log.add(packet.t_send, times, packet.src, collided, CopyStatus.COLLIDED)
                receivers = receivers[~spoiled]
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
