"""Copies in flight, held in arrays in the order the engine would deliver them.

Every copy the channel schedules waits in the calendar until it arrives. Copies of one
broadcast that share a delay form a group: what one engine event would deliver together. A
group is a slot: ``rows[s] = (arrival, src, seq, t_send, x, y, vx, vy, stamp)`` (floats),
``ints[s] = (order, first, count)``, its receivers, ascending, being
``arena[first:first + count]``. The groups are ordered by ``(arrival, order)`` in two parts:
a run of slots in that order (``links[2]``, a ring), which takes every group that comes after
the run's last (with a constant delay, all of them: pushing and taking are then O(1) and walk
memory in order), and a binary heap of slots (``links[0]``) for the others; the first group
is the earlier of the run's first and the heap's top. ``links[1]`` is the stack of free slots.
Beside each heap position its slot's key: the arrival in ``links[3]`` (the float64's bits, read
through a float view) and the order in ``links[4]``, so that sifting compares keys that lie
together rather than rows scattered over the slots (a pop and a push in a heap of 1100 groups:
about 125 ns against 155; ``robot.mobile.run_mobile`` 2-7 % less per update at n = 10 000).

``order`` is ``eid << GROUP_BITS | rank``: ``eid`` is an id taken from the SimPy engine's event
counter when the broadcast is sent, exactly as scheduling an engine event for it would take
one, and ``rank`` that of the group's delay among the broadcast's distinct delays. So groups
come out in the order their engine events would have run: by arrival time, then in the order
they were scheduled. A group's engine key would have been ``(arrival, URGENT, eid)``;
``pop_before`` compares it with the key of the engine's next event, so the channel can take
every copy due before anything else happens in one go.

``meta = (groups held, free slots, arena top, copies held, groups in the heap, start of the
run, groups in the run)``. The arena is used from the bottom up and compacted when its top
reaches the end. The functions work on caller-owned arrays in compiled code; ``Calendar``
owns them and grows them by doubling.

Reproduces: an engine event per group of copies (``Channel._schedule`` through
``env.schedule``, delivered by ``Channel._arrive``), or, for deferred arrivals, the channel's
heap ``Channel._pending``; the keys rest on ``asyncmsn.engine``'s contract. Proved by
``tests/test_calendar.py`` (order through growth against sorted keys, ``pop_before`` against
brute force) and, whole runs bit for bit, by
``tests/test_fast_paths.py::test_the_calendar_equals_an_engine_event_per_arrival``.
"""

from __future__ import annotations

import numpy as np

from asyncmsn.jit import njit
from asyncmsn.radio.packet import STORED

GROUP_BITS = 20
"""Low bits of ``order`` holding the rank of a group's delay within its broadcast."""
MAX_GROUPS = 1 << GROUP_BITS
"""Distinct delays one broadcast may have in the calendar."""
WIDTH = 1 + STORED
"""Floats per row: the arrival time, then the packet's stored fields."""
GROUPS, FREE, TOP, COPIES, HEAPED, RUN_START, RUN = range(7)
"""Fields of ``meta``."""


@njit(cache=True)
def _before(rows, ints, a, b):  # pragma: no cover - compiled
    """Whether group slot ``a`` comes before slot ``b`` (keys are unique)."""
    if rows[a, 0] != rows[b, 0]:
        return rows[a, 0] < rows[b, 0]
    return ints[a, 0] < ints[b, 0]


@njit(cache=True)
def _key_before(times, orders, a, b):  # pragma: no cover - compiled
    """Whether heap position ``a`` comes before position ``b`` (``_before`` of their slots)."""
    if times[a] != times[b]:
        return times[a] < times[b]
    return orders[a] < orders[b]


@njit(cache=True)
def held_slots(links, meta):  # pragma: no cover - compiled
    """The slots of every group held, heap first, then the run in order."""
    heaped, run, capacity = meta[HEAPED], meta[RUN], links.shape[1]
    slots = np.empty(heaped + run, dtype=np.int64)
    slots[:heaped] = links[0, :heaped]
    for q in range(run):
        slots[heaped + q] = links[2, (meta[RUN_START] + q) % capacity]
    return slots


@njit(cache=True)
def first(rows, ints, links, meta):  # pragma: no cover - compiled
    """The slot of the first group (the calendar must not be empty)."""
    if meta[RUN] == 0:
        return links[0, 0]
    run_first = links[2, meta[RUN_START]]
    if meta[HEAPED] == 0 or _before(rows, ints, run_first, links[0, 0]):
        return run_first
    return links[0, 0]


@njit(cache=True)
def fits(arena, meta, groups, copies):  # pragma: no cover - compiled
    """Whether ``groups`` more groups of ``copies`` receivers in all fit as things are.

    ``room`` without compacting the arena: it allocates nothing, so compiled code that runs
    without numba's reference counting may call it (``robot.beacons.run_contended``, and
    ``radio.compiled.broadcast`` for ``robot.mobile.run_mobile``: the caller's ``reserve``
    compacts or grows).
    """
    return meta[FREE] >= groups and meta[TOP] + copies <= arena.shape[0]


@njit(cache=True)
def room(ints, links, arena, meta, groups, copies):  # pragma: no cover - compiled
    """Whether ``groups`` more groups of ``copies`` receivers in all fit (compacting the arena).

    False: nothing fits until the caller grows the arrays.
    """
    if meta[FREE] < groups:
        return False
    if meta[TOP] + copies <= arena.shape[0]:
        return True
    # Compacting sorts the groups held: only while they take at most a quarter of the arena,
    # so that the pushes until the next one (at least three times as many copies) pay for it;
    # else the caller grows the arena. (At three quarters, compacting every few hundred
    # copies was a fifth of the mobile benchmark's compiled call.)
    if 4 * (meta[COPIES] + copies) > arena.shape[0]:
        return False
    # Move every held group's receivers down, in the order they lie, to the bottom.
    held = meta[GROUPS]
    slots = held_slots(links, meta)
    firsts = np.empty(held, dtype=np.int64)
    for q in range(held):
        firsts[q] = ints[slots[q], 1]
    top = 0
    for q in np.argsort(firsts):
        s = slots[q]
        start, count = ints[s, 1], ints[s, 2]
        for r in range(count):
            arena[top + r] = arena[start + r]
        ints[s, 1] = top
        top += count
    meta[TOP] = top
    return True


@njit(cache=True)
def push(
    rows, ints, links, arena, meta, arrival, order, src, seq, t_send, x, y, vx, vy, stamp,
    receivers, rank, lo, hi,
):  # pragma: no cover - compiled  # fmt: skip
    """Hold one group (the caller has made ``room``).

    The packet ``(src, .., stamp)`` goes to ``receivers[rank[lo:hi]]`` (``rank`` None:
    ``receivers[lo:hi]``) at ``arrival``.
    """
    meta[FREE] -= 1
    s = links[1, meta[FREE]]
    rows[s, 0] = arrival
    rows[s, 1] = src
    rows[s, 2] = seq
    rows[s, 3] = t_send
    rows[s, 4] = x
    rows[s, 5] = y
    rows[s, 6] = vx
    rows[s, 7] = vy
    rows[s, 8] = stamp
    top = meta[TOP]
    for q in range(lo, hi):
        arena[top + q - lo] = receivers[q] if rank is None else receivers[rank[q]]
    count = hi - lo
    ints[s, 0] = order
    ints[s, 1] = top
    ints[s, 2] = count
    meta[TOP] = top + count
    meta[COPIES] += count
    meta[GROUPS] += 1
    capacity = links.shape[1]
    run = meta[RUN]
    if run == 0 or _before(rows, ints, links[2, (meta[RUN_START] + run - 1) % capacity], s):
        links[2, (meta[RUN_START] + run) % capacity] = s
        meta[RUN] = run + 1
        return
    heap, orders, times = links[0], links[4], links[3].view(np.float64)
    j = meta[HEAPED]
    meta[HEAPED] = j + 1
    while j > 0:
        parent = (j - 1) // 2
        # _before(rows, ints, s, heap[parent]), from the keys beside the heap.
        if times[parent] != arrival:
            if not arrival < times[parent]:
                break
        elif not order < orders[parent]:
            break
        heap[j] = heap[parent]
        times[j] = times[parent]
        orders[j] = orders[parent]
        j = parent
    heap[j] = s
    times[j] = arrival
    orders[j] = order


@njit(cache=True)
def pop(rows, ints, links, meta):  # pragma: no cover - compiled
    """Release the first group (the caller has read it)."""
    s = first(rows, ints, links, meta)
    links[1, meta[FREE]] = s
    meta[FREE] += 1
    meta[COPIES] -= ints[s, 2]
    meta[GROUPS] -= 1
    if meta[GROUPS] == 0:
        meta[TOP] = 0
    if meta[RUN] > 0 and links[2, meta[RUN_START]] == s:
        meta[RUN_START] = (meta[RUN_START] + 1) % links.shape[1]
        meta[RUN] -= 1
        return
    heap, orders, times = links[0], links[4], links[3].view(np.float64)
    last = meta[HEAPED] - 1
    meta[HEAPED] = last
    if last == 0:
        return
    moved, moved_t, moved_o = heap[last], times[last], orders[last]
    j = 0
    while True:
        child = 2 * j + 1
        if child >= last:
            break
        if child + 1 < last and _key_before(times, orders, child + 1, child):
            child += 1
        if times[child] != moved_t:
            if not times[child] < moved_t:
                break
        elif not orders[child] < moved_o:
            break
        heap[j] = heap[child]
        times[j] = times[child]
        orders[j] = orders[child]
        j = child
    heap[j] = moved
    times[j] = moved_t
    orders[j] = moved_o


@njit(cache=True)
def push_groups(
    rows, ints, links, arena, meta, now, eid, delays, receivers, fields
):  # pragma: no cover
    """Hold a broadcast's copies: receiver ``receivers[k]`` arrives at ``now + delays[k]``.

    Copies of equal delay form one group, ranked by delay; within a group the receivers keep
    their order. The caller has made ``room`` for ``len(receivers)`` groups and copies.
    """
    m = receivers.shape[0]
    rank = np.argsort(delays, kind="mergesort")
    start = 0
    group = 0
    for q in range(1, m + 1):
        if q == m or delays[rank[q]] != delays[rank[start]]:
            arrival = now + delays[rank[start]]
            order = (eid << GROUP_BITS) | group
            push(
                rows, ints, links, arena, meta, arrival, order, fields[0], fields[1], fields[2],
                fields[3], fields[4], fields[5], fields[6], fields[7], receivers, rank, start, q,
            )  # fmt: skip
            group += 1
            start = q


@njit(cache=True)
def _precedes(rows, ints, s, t, priority, eid):  # pragma: no cover - compiled
    # Whether group s's engine key (arrival, URGENT = 0, its eid) is below (t, priority, eid).
    arrival = rows[s, 0]
    if arrival != t:
        return arrival < t
    if priority != 0:
        return True
    return (ints[s, 0] >> GROUP_BITS) < eid


@njit(cache=True)
def pop_before(
    rows, ints, links, arena, meta, t, priority, eid, times, fields, receivers
):  # pragma: no cover - compiled  # fmt: skip
    """Take, in order, every copy whose engine key precedes ``(t, priority, eid)``.

    Copy k's arrival time goes to ``times[k]``, its packet's fields to ``fields[k]`` and its
    receiver to ``receivers[k]`` (each with room for every copy held).

    Returns:
        How many copies were taken.
    """
    count = 0
    while meta[GROUPS] > 0 and _precedes(
        rows, ints, first(rows, ints, links, meta), t, priority, eid
    ):
        s = first(rows, ints, links, meta)
        start = ints[s, 1]
        for r in range(ints[s, 2]):
            times[count] = rows[s, 0]
            for col in range(fields.shape[1]):
                fields[count, col] = rows[s, 1 + col]
            receivers[count] = arena[start + r]
            count += 1
        pop(rows, ints, links, meta)
    return count


@njit(cache=True)
def pop_due(
    rows, ints, links, arena, meta, t, inclusive, fields, receivers, offsets, arrivals
):  # pragma: no cover - compiled  # fmt: skip
    """Take, in order, every group arriving by ``t`` (``inclusive``: at ``t`` too).

    Group k's packet fields go to ``fields[k]``, its receivers to
    ``receivers[offsets[k]:offsets[k + 1]]``, its arrival time to ``arrivals[k]``.

    Returns:
        How many groups were taken.
    """
    k = 0
    offsets[0] = 0
    while meta[GROUPS] > 0:
        s = first(rows, ints, links, meta)
        if not (rows[s, 0] <= t if inclusive else rows[s, 0] < t):
            break
        for col in range(fields.shape[1]):
            fields[k, col] = rows[s, 1 + col]
        arrivals[k] = rows[s, 0]
        start, count = ints[s, 1], ints[s, 2]
        at = offsets[k]
        receivers[at : at + count] = arena[start : start + count]
        offsets[k + 1] = at + count
        k += 1
        pop(rows, ints, links, meta)
    return k


@njit(cache=True)
def pop_group(rows, ints, links, arena, meta, receivers):  # pragma: no cover - compiled
    """Take the first group; its receivers go to ``receivers``.

    Returns:
        How many receivers it had.
    """
    s = first(rows, ints, links, meta)
    start, count = ints[s, 1], ints[s, 2]
    receivers[:count] = arena[start : start + count]
    pop(rows, ints, links, meta)
    return count


class Calendar:
    """The copies in flight, first to arrive first.

    Args:
        capacity: Initial number of groups (and copies) it can hold; grows by doubling.
            Default 256.
    """

    def __init__(self, capacity: int = 256):
        self.rows = np.zeros((capacity, WIDTH))
        self.ints = np.zeros((capacity, 3), dtype=np.int64)
        self.links = np.zeros((5, capacity), dtype=np.int64)
        self.links[1] = np.arange(capacity)[::-1]
        self.arena = np.zeros(capacity, dtype=np.int64)
        self.meta = np.array([0, capacity, 0, 0, 0, 0, 0], dtype=np.int64)

    def __len__(self) -> int:
        """Groups held."""
        return int(self.meta[GROUPS])

    @property
    def copies(self) -> int:
        """Copies held."""
        return int(self.meta[COPIES])

    def reserve(self, groups: int, copies: int) -> None:
        """Make room for ``groups`` more groups of ``copies`` receivers in all."""
        while not room(self.ints, self.links, self.arena, self.meta, groups, copies):
            if self.meta[FREE] < groups:
                self._more_slots()
            else:
                arena = np.zeros(2 * len(self.arena), dtype=np.int64)
                arena[: len(self.arena)] = self.arena
                self.arena = arena

    def _more_slots(self) -> None:
        old = len(self.rows)
        rows = np.zeros((2 * old, WIDTH))
        ints = np.zeros((2 * old, 3), dtype=np.int64)
        links = np.zeros((5, 2 * old), dtype=np.int64)
        rows[:old], ints[:old] = self.rows, self.ints
        heaped, free = int(self.meta[HEAPED]), int(self.meta[FREE])
        run, start = int(self.meta[RUN]), int(self.meta[RUN_START])
        links[0, :heaped] = self.links[0, :heaped]
        links[3:, :heaped] = self.links[3:, :heaped]
        links[1, :free] = self.links[1, :free]
        links[1, free : free + old] = np.arange(2 * old - 1, old - 1, -1)
        links[2, :run] = np.roll(self.links[2], -start)[:run]
        self.rows, self.ints, self.links = rows, ints, links
        self.meta[FREE] = free + old
        self.meta[RUN_START] = 0

    def head(self) -> tuple[float, int]:
        """``(arrival, order)`` of the first group (the calendar must not be empty)."""
        s = first(self.rows, self.ints, self.links, self.meta)
        return float(self.rows[s, 0]), int(self.ints[s, 0])

    def first_arrival(self) -> float:
        """Arrival time of the first copy (``inf`` when empty)."""
        if not self.meta[GROUPS]:
            return float("inf")
        return self.rows[first(self.rows, self.ints, self.links, self.meta), 0]

    def add(self, now: float, eid: int, delays: np.ndarray, receivers: np.ndarray, fields):
        """Hold the copies of one broadcast (``push_groups``); ``fields`` as ``Packet[:STORED]``."""
        m = len(receivers)
        if m > MAX_GROUPS:
            raise ValueError(f"a broadcast may have at most {MAX_GROUPS} distinct delays")
        self.reserve(m, m)
        push_groups(
            self.rows, self.ints, self.links, self.arena, self.meta, now, eid,
            np.asarray(delays, dtype=float), receivers, np.asarray(fields, dtype=float),
        )  # fmt: skip

    def take_before(self, t: float, priority: int, eid: int):
        """``(times, fields, receivers)`` of the copies before engine key ``(t, priority, eid)``."""
        size = self.copies
        times, fields = np.empty(size), np.empty((size, STORED))
        receivers = np.empty(size, dtype=np.int64)
        count = pop_before(
            self.rows, self.ints, self.links, self.arena, self.meta, t, priority, eid, times,
            fields, receivers,
        )  # fmt: skip
        return times[:count], fields[:count], receivers[:count]

    def take_due(self, t: float, inclusive: bool):
        """``(fields, receivers, offsets)`` of the groups arriving by ``t`` (as ``pop_due``)."""
        return self.take_due_arrivals(t, inclusive)[1:]

    def take_due_arrivals(self, t: float, inclusive: bool):
        """``take_due`` with the groups' arrival times first: ``(arrivals, fields, ..)``."""
        groups, size = len(self), self.copies
        fields = np.empty((groups, STORED))
        receivers = np.empty(size, dtype=np.int64)
        offsets = np.empty(groups + 1, dtype=np.int64)
        arrivals = np.empty(groups)
        k = pop_due(
            self.rows, self.ints, self.links, self.arena, self.meta, t, inclusive, fields,
            receivers, offsets, arrivals,
        )  # fmt: skip
        return arrivals[:k], fields[:k], receivers[: offsets[k]], offsets[: k + 1]

    def take_group(self) -> tuple[float, int, np.ndarray, np.ndarray]:
        """``(arrival, order, fields, receivers)`` of the first group."""
        arrival, order = self.head()
        fields = self.rows[first(self.rows, self.ints, self.links, self.meta), 1:].copy()
        receivers = np.empty(self.copies, dtype=np.int64)
        count = pop_group(self.rows, self.ints, self.links, self.arena, self.meta, receivers)
        return arrival, order, fields, receivers[:count]

    def orders(self) -> np.ndarray:
        """The order keys of every group held (any order)."""
        return self.ints[held_slots(self.links, self.meta), 0]
