"""Compiled inner loops of a robot update (numba), one small kernel per concept.

Each kernel mirrors a reference in plain numpy elsewhere in the package (named in its
docstring) with the same floating-point operations in the same order. They are compiled on
first use and cached on disk.

Proved against their references by ``tests/test_kernels.py``,
``tests/test_controllers.py::test_compiled_cell_agrees_with_the_numpy_references`` and, as the
fleet's compiled update against its generic one, by
``tests/test_simulation.py::test_compiled_update_equals_generic_path_bit_for_bit``.
"""

from __future__ import annotations

import math
import sys

import numpy as np

from asyncmsn import jit, kernel_cache
from asyncmsn.geometry import GABRIEL_RTOL
from asyncmsn.jit import hypot, njit

_GOLDEN_ANGLE = math.pi * (3.0 - math.sqrt(5.0))
COINCIDENT = 1e-9
"""Distance in metres below which two robots count as coincident."""


@njit(cache=True)
def local_time(i, t, clock):  # pragma: no cover - compiled
    """Robot ``i``'s clock reading at true time ``t``: ``offset + rate t`` (``clock[i]``)."""
    return clock[i, 0] + clock[i, 1] * t


@njit(cache=True)
def table_positions(data, now, predict):  # pragma: no cover - compiled
    """Where a table says its senders are: as sent, or dead-reckoned to ``now``.

    Args:
        data: Table rows ``(stamp, x, y, vx, vy)``, shape (m, 5).
        now: The reader's clock, seconds (ages are ``now - stamp``).
        predict: Extrapolate each position by its velocity times its age.

    Returns:
        Positions, shape (m, 2), metres.
    """
    m = data.shape[0]
    pos = np.empty((m, 2))
    for r in range(m):
        pos[r, 0], pos[r, 1] = row_position(data, r, now, predict)
    return pos


@njit(cache=True)
def row_position(data, r, now, predict):  # pragma: no cover - compiled
    """Where table row ``r`` says its sender is (``table_positions`` of one row), metres."""
    if predict:
        age = now - data[r, 0]
        return data[r, 1] + age * data[r, 3], data[r, 2] + age * data[r, 4]
    return data[r, 1], data[r, 2]


@njit(cache=True)
def usable_rows(data, pos, now, timeout, ox, oy, range2):  # pragma: no cover - compiled
    """Fresh table rows, and fresh rows within range of ``(ox, oy)``.

    Args:
        data: Table rows ``(stamp, x, y, vx, vy)``, shape (m, 5).
        pos: The senders' positions as the reader takes them (``table_positions``), (m, 2).
        now: The reader's clock, seconds.
        timeout: Largest usable age, seconds.
        ox: Robot's own x, metres.
        oy: Robot's own y, metres.
        range2: Squared range, m².

    Returns:
        ``(fresh, usable)`` boolean arrays of length m.
    """
    m = data.shape[0]
    fresh = np.empty(m, dtype=np.bool_)
    usable = np.empty(m, dtype=np.bool_)
    for r in range(m):
        fresh[r] = now - data[r, 0] <= timeout
        dx = pos[r, 0] - ox
        dy = pos[r, 1] - oy
        usable[r] = fresh[r] and dx * dx + dy * dy <= range2
    return fresh, usable


@njit(cache=True)
def gabriel_keep(cx, cy, pos):  # pragma: no cover - compiled
    """Local Gabriel test; the compiled twin of ``geometry.gabriel_mask``.

    Entry j is True iff no other row k has ``(P_k - c)·(P_k - P_j) < -RTOL |P_j - c|²``.
    """
    keep = np.empty(pos.shape[0], dtype=np.bool_)
    gabriel_keep_into(cx, cy, pos, pos.shape[0], keep)
    return keep


@njit(cache=True)
def gabriel_keep_into(cx, cy, pos, m, keep):  # pragma: no cover - compiled
    """``gabriel_keep`` of the first ``m`` rows of ``pos`` into ``keep[:m]`` (no allocation)."""
    for j in range(m):
        keep[j] = True
        ajx = pos[j, 0] - cx
        ajy = pos[j, 1] - cy
        limit = -GABRIEL_RTOL * (ajx * ajx + ajy * ajy)
        for k in range(m):
            if k == j:
                continue
            akx = pos[k, 0] - cx
            aky = pos[k, 1] - cy
            depth = akx * (pos[k, 0] - pos[j, 0]) + aky * (pos[k, 1] - pos[j, 1])
            if depth < limit:
                keep[j] = False
                break


@njit(cache=True)
def pair_direction(own_id, ox, oy, other, qx, qy):  # pragma: no cover - compiled
    """Distance from ``(qx, qy)`` to the robot at ``(ox, oy)`` and the unit vector towards it.

    A coincident pair (closer than ``COINCIDENT``) gets the id-derived direction of
    ``control.spring.tie_break_directions`` instead, opposite for the two robots.

    Returns:
        ``(d, ex, ey)``: metres and the unit vector.
    """
    dx = ox - qx
    dy = oy - qy
    d = math.sqrt(dx * dx + dy * dy)
    if d >= COINCIDENT:
        return d, dx / d, dy / d
    low = min(own_id, other)
    high = max(own_id, other)
    angle = _GOLDEN_ANGLE * (low * 7919 + high)
    sign = 1.0 if own_id < other else -1.0
    return d, sign * math.cos(angle), sign * math.sin(angle)


@njit(cache=True)
def spring_force(own_id, ox, oy, ids, pos, k, c):  # pragma: no cover - compiled
    """``F_i`` of eq. 5, ``Σ_j k (d - c) ê_ij``; compiled twin of ``SpringLaw`` (numpy).

    Coincident pairs use the id-derived direction of ``control.spring.tie_break_directions``.
    """
    fx = 0.0
    fy = 0.0
    for r in range(ids.shape[0]):
        d, ex, ey = pair_direction(own_id, ox, oy, ids[r], pos[r, 0], pos[r, 1])
        w = k * (d - c)
        fx += w * ex
        fy += w * ey
    return fx, fy


@njit(cache=True)
def arc_length(vx, vy, ux, uy, tau):  # pragma: no cover - compiled
    """Length in metres of ``p + v s + u s²/2`` for ``s`` in ``[0, tau]``.

    The closed form and why it is written so are in ``asyncmsn.robot.odometry``; it lives
    here so that ``advance``, inlined in the fused kernels, can keep the odometer.

    Args:
        vx: Velocity at the start of the segment, x component, m/s.
        vy: Velocity at the start, y component, m/s.
        ux: Held input (acceleration), x component, m/s².
        uy: Held input, y component, m/s².
        tau: Duration of the segment, seconds (non-negative).
    """
    a = hypot(ux, uy)
    if a == 0.0:
        return hypot(vx, vy) * tau
    w0 = (vx * ux + vy * uy) / a
    n = abs(vx * uy - vy * ux) / a
    w1 = w0 + a * tau
    s0 = hypot(w0, n)
    s1 = hypot(w1, n)
    total = s0 + s1
    if total == 0.0:
        return 0.0
    w = w0 + w1
    length = 0.25 * tau * (total + w * w / total)
    if n == 0.0:
        return length
    if w0 > 0.0 or w1 < 0.0:
        # Divided through by s1 (>= |w1|, > 0), so that the products cannot underflow to 0/0.
        spread = math.asinh(a * tau * ((w0 + w1) / s1) / ((w1 / s1) * s0 + w0))
    else:
        spread = math.asinh(w1 / n) - math.asinh(w0 / n)
    return length + 0.5 * n * n * spread / a


@njit(cache=True)
def advance(i, t, p, v, u, stamp, odometer):  # pragma: no cover - compiled
    """Move robot ``i`` to time ``t`` under its held input; twin of ``Kinematics.advance``.

    The segment's exact length (``arc_length``) goes to ``odometer[i]``, metres, first.
    """
    tau = t - stamp[i]
    if tau != 0.0:
        odometer[i] += arc_length(v[i, 0], v[i, 1], u[i, 0], u[i, 1], tau)
        for axis in range(2):
            p[i, axis] += tau * (v[i, axis] + 0.5 * tau * u[i, axis])
            v[i, axis] += tau * u[i, axis]
        stamp[i] = t


@njit(cache=True)
def note_change(i, p, v, u, snapshot, bounds):  # pragma: no cover - compiled
    """Raise the range index's motion bounds ``(max_disp, max_speed, max_accel)`` for robot i.

    Twin of ``RangeIndex.note_change``; ``p, v, u`` must be at the robot's current stamp. Each
    bound is ``max(bound, hypot(x, y))`` (``jit.hypot``), its ``hypot`` left out when it
    cannot raise the bound (``_raise_bound``); so most updates, a robot's being rarely the
    fleet's largest, take no ``hypot`` here.
    """
    _raise_bound(bounds, 0, p[i, 0] - snapshot[i, 0], p[i, 1] - snapshot[i, 1])
    _raise_bound(bounds, 1, v[i, 0], v[i, 1])
    _raise_bound(bounds, 2, u[i, 0], u[i, 1])


@njit(cache=True)
def _raise_bound(bounds, k, x, y):  # pragma: no cover - compiled
    """``bounds[k] = max(bounds[k], hypot(x, y))``, skipping ``hypot`` when it is below.

    With ``s = x * x + y * y`` (each operation within half an ulp, ``ε = 2^-53``) and ``b =
    bounds[k]``, ``s < b * b * (1 - 1e-12)`` gives ``x² + y² < b² (1 - 1e-12 + 5ε)``, so the
    exact ``hypot`` is below ``b (1 - 4e-13)`` and the library's (within an ulp; any within a
    thousand would do) below ``b``: the maximum is ``b`` either way. The test asks for
    ``1e-100 < b < 1e100``, so that ``b * b`` is far from underflow and overflow (else, and for
    NaN, ``hypot`` is taken).
    """
    b = bounds[k]
    if 1e-100 < b < 1e100 and x * x + y * y < b * b * (1.0 - 1e-12):
        return
    bounds[k] = max(b, hypot(x, y))


@njit(cache=True)
def limit_input(i, v, u, amax, vmax):  # pragma: no cover - compiled
    """Apply the actuator limits to robot ``i``'s new input; return its time to saturation.

    ``|u|`` is clipped to ``amax`` (m/s²). With a speed limit ``vmax`` (m/s): a robot already
    at the limit keeps only the part of ``u`` that does not push its speed higher (the outward
    radial part is dropped; if what is left would still raise the speed at once, ``u`` is
    zero); otherwise the returned time is when ``|v + u τ|`` reaches ``vmax``, at which the
    caller must switch the input off (the robot then cruises). ``inf`` limits are no limits.

    Returns:
        Seconds until the speed reaches ``vmax`` under the (limited) input, ``inf`` if never.
    """
    ux = u[i, 0]
    uy = u[i, 1]
    norm = math.sqrt(ux * ux + uy * uy)
    if norm > amax:
        ux *= amax / norm
        uy *= amax / norm
    tau = math.inf
    if vmax < math.inf:
        vx = v[i, 0]
        vy = v[i, 1]
        speed2 = vx * vx + vy * vy
        if speed2 >= vmax * vmax * (1.0 - 1e-12):
            push = ux * vx + uy * vy
            if push > 0.0:
                ux -= push / speed2 * vx
                uy -= push / speed2 * vy
            a = ux * ux + uy * uy
            b = 2.0 * (ux * vx + uy * vy)
            if a > 0.0 and b >= -1e-12 * math.sqrt(a * speed2):
                ux = 0.0
                uy = 0.0
            elif a > 0.0:
                tau = -b / a
        else:
            a = ux * ux + uy * uy
            if a > 0.0:
                b = 2.0 * (ux * vx + uy * vy)
                c = speed2 - vmax * vmax
                # The positive root of a τ² + b τ + c = 0 (c < 0), without cancellation.
                q = -0.5 * (b + math.copysign(math.sqrt(b * b - 4.0 * a * c), b))
                tau = max(q / a, c / q)
    u[i, 0] = ux
    u[i, 1] = uy
    return tau


@njit(cache=True)
def nearest(ox, oy, pos, ids, count):  # pragma: no cover - compiled
    """Rows of the ``count`` candidates closest to ``(ox, oy)`` (ties by id), in row order."""
    m = pos.shape[0]
    taken = np.empty(m, dtype=np.bool_)
    nearest_into(ox, oy, pos, ids, m, count, np.empty(m), taken)
    return np.flatnonzero(taken)


@njit(cache=True)
def nearest_into(ox, oy, pos, ids, m, count, dist2, taken):  # pragma: no cover - compiled
    """``nearest`` of the first ``m`` rows as a mask ``taken[:m]``; ``dist2`` is work room.

    It allocates nothing (``robot.mobile.run_mobile`` runs without numba's reference counting).
    """
    for r in range(m):
        dx = pos[r, 0] - ox
        dy = pos[r, 1] - oy
        dist2[r] = dx * dx + dy * dy
        taken[r] = False
    for _ in range(min(count, m)):
        best = -1
        for r in range(m):
            if taken[r]:
                continue
            if (
                best < 0
                or dist2[r] < dist2[best]
                or (dist2[r] == dist2[best] and ids[r] < ids[best])
            ):
                best = r
        taken[best] = True


@njit(cache=True)
def same_ids(a, b):  # pragma: no cover - compiled
    """Whether two id arrays are equal element by element."""
    if a.shape[0] != b.shape[0]:
        return False
    for r in range(a.shape[0]):
        if a[r] != b[r]:
            return False
    return True


@njit(cache=True)
def store_one(ids, seq, data, size, i, src, pseq, x, y, vx, vy, stamp):  # pragma: no cover
    """Write one packet into robot ``i``'s table (see ``store_packet``).

    Returns:
        False if the table is full and holds no row of ``src`` (nothing was written).
    """
    m = size[i]
    row = -1
    for r in range(m):
        if ids[i, r] == src:
            row = r
            break
    if row < 0:
        if m == ids.shape[1]:
            return False
        row = m
        size[i] = m + 1
        ids[i, row] = src
    elif pseq <= seq[i, row]:
        return True
    seq[i, row] = pseq
    data[i, row, 0] = stamp
    data[i, row, 1] = x
    data[i, row, 2] = y
    data[i, row, 3] = vx
    data[i, row, 4] = vy
    return True


@njit(cache=True)
def store_packet(
    ids, seq, data, size, receivers, start, src, pseq, t_send, x, y, vx, vy, stamp
):  # pragma: no cover - compiled
    """Write one packet into the tables of ``receivers[start:]`` (see ``robot.table``).

    A receiver already holding an equal or newer sequence number from ``src`` keeps it. The
    row keeps the sender's ``stamp``, not the true ``t_send``: a robot knows only the former.

    Returns:
        -1 when done, else the position in ``receivers`` whose table is full (the caller
        grows the store and calls again from there).
    """
    for q in range(start, receivers.shape[0]):
        if not store_one(ids, seq, data, size, receivers[q], src, pseq, x, y, vx, vy, stamp):
            return q
    return -1


@njit(cache=True)
def store_packets(ids, seq, data, size, fields, receivers, offsets, start):  # pragma: no cover
    """``store_packet`` for many packets, in order, from receiver position ``start``.

    Packet k, ``fields[k] = (src, seq, t_send, x, y, vx, vy, stamp)``, goes to
    ``receivers[offsets[k]:offsets[k + 1]]``.

    Returns:
        -1 when done, else the receiver position whose table is full (grow and call again).
    """
    first = 0
    while offsets[first + 1] <= start:
        first += 1
    for k in range(first, fields.shape[0]):
        lo = max(offsets[k], start)
        full = store_packet(
            ids, seq, data, size, receivers[: offsets[k + 1]], lo, np.int64(fields[k, 0]),
            np.int64(fields[k, 1]), fields[k, 2], fields[k, 3], fields[k, 4], fields[k, 5],
            fields[k, 6], fields[k, 7],
        )  # fmt: skip
        if full >= 0:
            return full
    return -1


@njit(cache=True)
def store_packets_by_receiver(
    ids, seq, data, size, fields, receivers, offsets, start
):  # pragma: no cover - compiled  # fmt: skip
    """``store_packets`` applied robot by robot: the same tables, fetched once per robot.

    A robot's table depends only on the copies it gets, in their order; copies to different
    robots commute. So the copies are sorted by receiver (a stable counting sort, each
    robot's copies keeping their order) and applied in that order, each as ``store_one``
    applies it. The rows of the robot at hand are found through a direct map from sender to
    row (``where``, which every robot's copies leave as they found it: all ``-1``) rather than
    by scanning its table, and its size is kept in a register; so each copy costs a lookup
    and, when it is newer, one row's writes. Senders are robot ids, below ``size.shape[0]``.

    Returns:
        -1 when done, else the position in the sorted order whose table is full (grow and
        call again from there).
    """
    n = size.shape[0]
    first = np.zeros(n + 1, dtype=np.int64)
    for q in range(receivers.shape[0]):
        first[receivers[q] + 1] += 1
    for r in range(n):
        first[r + 1] += first[r]
    fill = first[:n].copy()
    packet = np.empty(receivers.shape[0], dtype=np.int64)
    for k in range(fields.shape[0]):
        for q in range(offsets[k], offsets[k + 1]):
            r = receivers[q]
            packet[fill[r]] = k
            fill[r] += 1
    capacity = ids.shape[1]
    where = np.full(n, -1, dtype=np.int64)
    full = -1
    for r in range(n):
        lo = max(first[r], start)
        if lo >= first[r + 1]:
            continue
        m = size[r]
        for row in range(m):
            where[ids[r, row]] = row
        for s in range(lo, first[r + 1]):
            k = packet[s]
            src = np.int64(fields[k, 0])
            pseq = np.int64(fields[k, 1])
            row = where[src]
            if row < 0:
                if m == capacity:
                    full = s
                    break
                row = m
                m += 1
                ids[r, row] = src
                where[src] = row
            elif pseq <= seq[r, row]:
                continue
            seq[r, row] = pseq
            data[r, row, 0] = fields[k, 7]
            data[r, row, 1] = fields[k, 3]
            data[r, row, 2] = fields[k, 4]
            data[r, row, 3] = fields[k, 5]
            data[r, row, 4] = fields[k, 6]
        size[r] = m
        for row in range(m):
            where[ids[r, row]] = -1
        if full >= 0:
            return full
    return -1


@njit(cache=True)
def remove_rows(i, rows, ids, seq, data, size):  # pragma: no cover - compiled
    """Drop ``rows`` (ascending) of robot ``i``'s table by moving its last row into each hole."""
    for q in range(rows.shape[0] - 1, -1, -1):
        row = rows[q]
        last = size[i] - 1
        if row != last:
            ids[i, row] = ids[i, last]
            seq[i, row] = seq[i, last]
            for col in range(data.shape[2]):
                data[i, row, col] = data[i, last, col]
        size[i] = last


@njit(cache=True)
def update_scratch(data):  # pragma: no cover - compiled
    """Work arrays ``(pos, chosen, rows, keep, dist2)`` of ``spring_update`` for ``data``'s tables.

    One set serves any number of updates (an update allocates nothing).
    """
    capacity = data.shape[1]
    return (
        np.empty((capacity, 2)),
        np.empty(capacity, dtype=np.int64),
        np.empty(capacity, dtype=np.int64),
        np.empty(capacity, dtype=np.bool_),
        np.empty(capacity),
    )


@njit(cache=True)
def spring_update(
    i, t, p, v, u, stamp, odometer, snapshot, bounds, ids, seq, data, size, clock, drops,
    times, timeout, range2, k, c, kv, knn, gabriel, predict, amax, vmax, pos, chosen, rows, keep,
    dist2,
):  # pragma: no cover - compiled  # fmt: skip
    """One whole robot update of the spring law over a (partial) Delaunay neighbourhood.

    Advances robot ``i`` to ``t`` (its segment's length onto ``odometer[i]``), keeps its fresh
    table rows within range (ages by its own ``clock``; positions dead-reckoned with
    ``predict``), optionally the ``knn`` nearest of them (``knn <= 0``: all), optionally
    Gabriel-tests them (``gabriel``), sets the held input ``u_i`` of eq. 4, raises the range
    index's motion bounds and drops the stale rows, noting each dropped sender in ``drops``
    (see ``note_drops``). It composes the kernels above in the order of the generic path of
    ``Fleet.update``, so both give the same numbers; ``pos, chosen, rows, keep, dist2`` are
    work arrays of the table capacity (``update_scratch``), so an update allocates nothing (and
    runs without numba's reference counting in ``robot.mobile.run_mobile``).

    Returns:
        ``m``: the chosen neighbour ids are ``chosen[:m]``, sorted.
    """
    advance(i, t, p, v, u, stamp, odometer)
    ox = p[i, 0]
    oy = p[i, 1]
    table = data[i]
    now = local_time(i, t, clock)
    used = 0
    stale = 0
    # usable_rows over table_positions, keeping the usable rows' positions and ids in order.
    for r in range(size[i]):
        fresh = now - table[r, 0] <= timeout
        x, y = row_position(table, r, now, predict)
        dx = x - ox
        dy = y - oy
        if fresh and dx * dx + dy * dy <= range2:
            pos[used, 0] = x
            pos[used, 1] = y
            chosen[used] = ids[i, r]
            used += 1
        elif not fresh:
            rows[stale] = r
            stale += 1
    if knn > 0 and used > knn:
        nearest_into(ox, oy, pos, chosen, used, knn, dist2, keep)
        picked = 0
        for a in range(used):  # in row order, as nearest's rows: moving rows down is safe
            if keep[a]:
                pos[picked, 0], pos[picked, 1], chosen[picked] = pos[a, 0], pos[a, 1], chosen[a]
                picked += 1
        used = picked
    if gabriel and used > 1:
        gabriel_keep_into(ox, oy, pos, used, keep)
        kept = 0
        for a in range(used):
            if keep[a]:
                pos[kept, 0], pos[kept, 1], chosen[kept] = pos[a, 0], pos[a, 1], chosen[a]
                kept += 1
        used = kept
    fx, fy = spring_force(i, ox, oy, chosen[:used], pos[:used], k, c)
    u[i, 0] = -fx - kv * v[i, 0]
    u[i, 1] = -fy - kv * v[i, 1]
    times[i, 0] = t
    times[i, 1] = limit_input(i, v, u, amax, vmax)
    note_change(i, p, v, u, snapshot, bounds)
    if stale:
        # note_drops(i, ids[i, gone], table[gone, 0], drops), without the two new arrays.
        for q in range(stale):
            row = np.int64(drops[0, 0]) + 1
            drops[row, 0] = i
            drops[row, 1] = ids[i, rows[q]]
            drops[row, 2] = table[rows[q], 0]
            drops[0, 0] += 1
        remove_rows(i, rows[:stale], ids, seq, data, size)
    sort_ids(chosen, used)
    return used


@njit(cache=True)
def sort_ids(ids, m):  # pragma: no cover - compiled
    """Sort ``ids[:m]`` (distinct) in place by insertion: what ``np.sort`` gives, for short m."""
    for a in range(1, m):
        x = ids[a]
        b = a - 1
        while b >= 0 and ids[b] > x:
            ids[b + 1] = ids[b]
            b -= 1
        ids[b + 1] = x


@njit(cache=True)
def note_drops(i, senders, stamps, drops):  # pragma: no cover - compiled
    """Append ``(i, sender, stamp)`` rows to ``drops`` (float); row 0 holds the count.

    ``stamp`` is that of the forgotten packet. Whoever reads the rows (failure detection)
    resets the count; the buffer holds the most one compiled call can drop.
    """
    for q in range(senders.shape[0]):
        row = np.int64(drops[0, 0]) + 1
        drops[row, 0] = i
        drops[row, 1] = senders[q]
        drops[row, 2] = stamps[q]
        drops[0, 0] += 1


@njit(cache=True)
def state_at(i, t, p, v, u, stamp):  # pragma: no cover - compiled
    """``(x, y, vx, vy)`` of robot ``i`` at ``t``; twin of ``Kinematics.positions_at``."""
    tau = t - stamp[i]
    return (
        p[i, 0] + tau * (v[i, 0] + 0.5 * tau * u[i, 0]),
        p[i, 1] + tau * (v[i, 1] + 0.5 * tau * u[i, 1]),
        v[i, 0] + tau * u[i, 0],
        v[i, 1] + tau * u[i, 1],
    )


# Parameters of the fused update, packed into one float array: each array or scalar argument
# costs the compiled call about 0.1 µs to unbox, which adds up at millions of updates.
P_TIMEOUT, P_RANGE2, P_K, P_C, P_KV, P_KNN, P_GABRIEL, P_PREDICT, P_AMAX, P_VMAX = range(10)


@njit(cache=True)
def update_params(params):  # pragma: no cover - compiled
    """``spring_update``'s settings from the packed ``params`` (``P_*``), in its order."""
    return (
        params[P_TIMEOUT], params[P_RANGE2], params[P_K], params[P_C], params[P_KV],
        np.int64(params[P_KNN]), params[P_GABRIEL] != 0.0, params[P_PREDICT] != 0.0,
        params[P_AMAX], params[P_VMAX],
    )  # fmt: skip


@njit(cache=True)
def update_robots(
    robots, t, p, v, u, stamp, odometer, snapshot, bounds, ids, seq, data, size, clock, drops,
    nbr, nbr_count, times, params, out_int, out_sets,
):  # pragma: no cover - compiled  # fmt: skip
    """``spring_update`` for each of ``robots`` in order, noting whose neighbours changed.

    Each robot's new set is compared with ``nbr[i, :nbr_count[i]]`` and written there when it
    changed; ``times[i]`` gets the update's time and the time to speed saturation
    (``limit_input``). Results go to caller-owned buffers (returning
    arrays from a compiled call costs more than the update): for the q-th changed robot,
    ``out_int[0, q]`` is its id, ``out_sets[0, q, :out_int[1, q]]`` its old set and
    ``out_sets[1, q, :out_int[2, q]]`` its new one.

    Returns:
        The number of robots whose neighbour set changed.
    """
    timeout, range2, k, c, kv, knn, gabriel, predict, amax, vmax = update_params(params)
    pos, chosen, rows, keep, dist2 = update_scratch(data)
    count = 0
    for q in range(robots.shape[0]):
        i = robots[q]
        m = spring_update(
            i, t, p, v, u, stamp, odometer, snapshot, bounds, ids, seq, data, size, clock,
            drops, times, timeout, range2, k, c, kv, knn, gabriel, predict, amax, vmax, pos,
            chosen, rows, keep, dist2,
        )  # fmt: skip
        count += note_set(i, chosen[:m], nbr, nbr_count, out_int, out_sets, count)
    return count


@njit(cache=True)
def note_set(i, chosen, nbr, nbr_count, out_int, out_sets, count):  # pragma: no cover
    """Hold ``chosen`` as robot ``i``'s neighbour set; if it changed, note it as change ``count``.

    Returns:
        1 if the set changed (the change is in ``out_int[:, count]``, ``out_sets[:, count]``
        as ``update_robots`` describes), else 0.
    """
    before = nbr_count[i]
    if same_ids(chosen, nbr[i, :before]):
        return 0
    after = chosen.shape[0]
    out_int[0, count] = i
    out_int[1, count] = before
    out_int[2, count] = after
    out_sets[0, count, :before] = nbr[i, :before]
    out_sets[1, count, :after] = chosen
    nbr[i, :after] = chosen
    nbr_count[i] = after
    return 1


@njit(cache=True)
def receive_and_update(
    receivers, src, pseq, t_send, x, y, vx, vy, pstamp, t, p, v, u, stamp, odometer, snapshot,
    bounds, ids, seq, data, size, clock, drops, nbr, nbr_count, times, params, out_int,
    out_sets,
):  # pragma: no cover - compiled  # fmt: skip
    """Store the packet ``(src, pseq, t_send, x, y, vx, vy, pstamp)``, update every receiver.

    Returns:
        ``-1 - q`` if the table of ``receivers[q]`` is full (nothing else was done: grow the
        store and call again), else what ``update_robots`` returns.
    """
    full_at = store_packet(
        ids, seq, data, size, receivers, 0, src, pseq, t_send, x, y, vx, vy, pstamp
    )  # fmt: skip
    if full_at >= 0:
        return -1 - full_at
    return update_robots(
        receivers, t, p, v, u, stamp, odometer, snapshot, bounds, ids, seq, data, size, clock,
        drops, nbr, nbr_count, times, params, out_int, out_sets,
    )  # fmt: skip


@njit(cache=True)
def hold_robots(
    robots, t, p, v, u, stamp, odometer, snapshot, bounds, ids, data, size, clock, nbr,
    nbr_count, times, params,
):  # pragma: no cover - compiled  # fmt: skip
    """Re-evaluate eq. 4 from each robot's own current state and its held neighbour set.

    The inner control loop of the ``neighbours`` and ``predict`` holds: robot ``i`` keeps the
    neighbours it chose at its last update, takes their positions from its table (as sent, or
    dead-reckoned to now with ``predict``), leaves out those older than the timeout, and
    recomputes ``u_i`` with its own position and velocity now. Nothing is selected, recorded
    or removed here; that happens at updates.
    """
    timeout = params[P_TIMEOUT]
    k = params[P_K]
    c = params[P_C]
    kv = params[P_KV]
    predict = params[P_PREDICT] != 0.0
    amax = params[P_AMAX]
    vmax = params[P_VMAX]
    for q in range(robots.shape[0]):
        i = robots[q]
        advance(i, t, p, v, u, stamp, odometer)
        now = local_time(i, t, clock)
        count = nbr_count[i]
        chosen = np.empty(count, dtype=np.int64)
        pos = np.empty((count, 2))
        used = 0
        for a in range(count):
            j = nbr[i, a]
            row = -1
            for r in range(size[i]):
                if ids[i, r] == j:
                    row = r
                    break
            if row < 0:
                continue
            age = now - data[i, row, 0]
            if age > timeout:
                continue
            chosen[used] = j
            pos[used, 0] = data[i, row, 1]
            pos[used, 1] = data[i, row, 2]
            if predict:
                pos[used, 0] += age * data[i, row, 3]
                pos[used, 1] += age * data[i, row, 4]
            used += 1
        fx, fy = spring_force(i, p[i, 0], p[i, 1], chosen[:used], pos[:used], k, c)
        u[i, 0] = -fx - kv * v[i, 0]
        u[i, 1] = -fy - kv * v[i, 1]
        times[i, 1] = limit_input(i, v, u, amax, vmax)
        note_change(i, p, v, u, snapshot, bounds)


@njit(cache=True)
def query_range(
    i, t, t_ref, margin, bounds, indptr, indices, p, v, u, stamp, range2, out_ids, out_pos
):  # pragma: no cover - compiled  # fmt: skip
    """``in_range_of`` over robot ``i``'s snapshot candidates, if the snapshot still holds.

    Returns:
        ``-1`` when the displacement bound ``D + S τ + A τ² / 2`` (``bounds``, ``τ = t -
        t_ref``) exceeds ``margin`` (the caller retakes the snapshot and asks again), else
        what ``in_range_of`` returns.
    """
    tau = t - t_ref
    if bounds[0] + tau * (bounds[1] + 0.5 * tau * bounds[2]) > margin:
        return -1
    candidates = indices[indptr[i] : indptr[i + 1]]
    return in_range_of(i, t, p, v, u, stamp, candidates, range2, out_ids, out_pos)


@njit(cache=True)
def in_range_of(i, t, p, v, u, stamp, candidates, range2, out_ids, out_pos):  # pragma: no cover
    """Candidates within range of robot ``i`` at ``t`` and their positions then.

    Twin of evaluating ``Kinematics.positions_at`` and filtering by squared distance. Writes
    ids to ``out_ids[:m]`` and positions to ``out_pos[:m]``.

    Returns:
        ``m``, the number of robots in range.
    """
    tau = t - stamp[i]
    ox = p[i, 0] + tau * (v[i, 0] + 0.5 * tau * u[i, 0])
    oy = p[i, 1] + tau * (v[i, 1] + 0.5 * tau * u[i, 1])
    count = 0
    for q in range(candidates.shape[0]):
        j = candidates[q]
        tau = t - stamp[j]
        x = p[j, 0] + tau * (v[j, 0] + 0.5 * tau * u[j, 0])
        y = p[j, 1] + tau * (v[j, 1] + 0.5 * tau * u[j, 1])
        dx = x - ox
        dy = y - oy
        if dx * dx + dy * dy <= range2:
            out_ids[count] = j
            out_pos[count, 0] = x
            out_pos[count, 1] = y
            count += 1
    return count


# hypot is asyncmsn.jit's: numba's cache must follow that file too.
kernel_cache.follow(sys.modules[__name__], jit)
