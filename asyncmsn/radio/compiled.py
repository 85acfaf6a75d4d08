"""The channel's broadcast in one compiled call: range query, loss, delays, the calendar.

For the common models (no loss or independent loss; a constant or uniform delay; no link
fault, no MAC) a broadcast needs nothing from Python per copy; the copies lost go into the
packet log, when one is kept, from here too. ``broadcast`` does what ``Channel.broadcast``
does with them, in the same order and with the same floating point operations: the receivers
in range at send time (``kernels.query_range``), one loss draw per receiver in range (kept
when ``u < 1 - p``, as ``IndependentLoss.keep``), one delay per kept copy (``low + (high -
low) u`` as ``numpy.random.Generator.uniform``, plus the extra delay when there is one) and
every kept copy into the calendar (``calendar.push_copies``). The draws come from
``UniformBlock``s of the channel's loss and delay streams, so they are the very numbers the
generic path draws.

Reproduces: ``Channel.broadcast``'s generic path (``RangeIndex.within_range``, the loss and
delay models, ``Channel._schedule_all``). Proved bit for bit by
``tests/test_fast_paths.py::test_compiled_broadcast_equals_the_generic_one`` (and, as the
beacon calendar's broadcast, by its tests there).
"""

from __future__ import annotations

import sys

import numpy as np

from asyncmsn import kernel_cache, kernels
from asyncmsn.jit import njit
from asyncmsn.radio import calendar, packetlog
from asyncmsn.radio.calendar import GROUP_BITS, GROUPS, first, fits, push
from asyncmsn.radio.delay import ConstantDelay, UniformDelay
from asyncmsn.radio.loss import IndependentLoss, NoLoss
from asyncmsn.recording import columns

CONSTANT, UNIFORM = 0, 1
"""Delay kinds of ``broadcast`` (``params[1]``)."""
P_THRESHOLD, P_KIND, P_LOW, P_SPAN = range(4)
"""Fields of ``broadcast``'s ``params``: a copy in range is kept when its draw is below the
threshold (above 1: no loss, no draw); the delay is ``low`` (constant) or ``low + span u``."""
REBUILD, GROW, MORE_LOSS_DRAWS, MORE_DELAY_DRAWS, MORE_LOG = -1, -2, -3, -4, -5
"""What ``broadcast`` returns when it did nothing and needs the caller first: a fresh range
index snapshot, room in the calendar for ``out[0]`` copies (``Calendar.reserve``, which
compacts the arena or grows it: the broadcast itself allocates nothing, see
``calendar.fits``), a fresh block of draws, or room in the packet log for ``out[0]`` rows."""
LOST = float(packetlog.CopyStatus.LOST)
NO_LOSS = 2.0
"""``params[P_THRESHOLD]`` of a channel that loses nothing."""


@njit(cache=True)
def broadcast(
    src, seq, t_send, x, y, vx, vy, stamp, now, eid, extra, params, t_ref, margin, bounds,
    indptr, indices, p, v, u, tstamp, range2, ids, pos, work, rows, ints, links, arena, meta,
    loss_u, loss_at, delay_u, delay_at, out, log, log_meta,
):  # pragma: no cover - compiled  # fmt: skip
    """Send the packet ``(src, seq, t_send, x, y, vx, vy, stamp)`` at ``now`` (seconds).

    The broadcast takes engine id ``eid`` (see ``radio.calendar``); ``extra`` seconds are added
    to every delay (latency spikes; 0 for none); ``params`` are ``(threshold, kind, low,
    span)`` (``P_*``). ``t_ref`` .. ``pos`` are the range query's arguments
    (``kernels.query_range``), ``pos`` then holding the delays and ``work`` (room for one
    broadcast's receivers) their rank; ``rows`` .. ``meta`` are the calendar's arrays;
    ``loss_u, loss_at`` and ``delay_u, delay_at`` the draws and positions of the loss and
    delay blocks. ``out`` receives ``(copies in range, copies kept, 1 if the calendar's
    first group is now one of this broadcast's, else 0)``. ``log, log_meta`` are the packet
    log's arrays (``radio.packetlog``; ``packetlog.OFF`` when none is kept): each copy lost
    is a row there, ``t_recv`` NaN, in receiver order, as ``Channel._drop`` logs it.

    Returns:
        The number of copies kept (>= 0), or one of the negative codes (nothing was done).
    """
    m = kernels.query_range(
        src, now, t_ref, margin, bounds, indptr, indices, p, v, u, tstamp, range2, ids, pos
    )
    if m < 0:
        return REBUILD
    out[0] = m
    out[1] = 0
    out[2] = 0
    if m == 0:
        return 0
    if not fits(arena, meta, m, m):
        return GROW
    threshold = params[P_THRESHOLD]
    lossy = threshold <= 1.0
    uniform = params[P_KIND] == UNIFORM
    if lossy and loss_at[0] + m > loss_u.shape[0]:
        return MORE_LOSS_DRAWS
    if uniform and delay_at[0] + m > delay_u.shape[0]:
        return MORE_DELAY_DRAWS
    logged = lossy and log_meta[columns.ON] != 0
    if logged and log_meta[columns.COUNT] + m > log.shape[1]:
        return MORE_LOG
    kept = 0
    if lossy:
        start = loss_at[0]
        row = log_meta[columns.COUNT]
        for q in range(m):
            if loss_u[start + q] < threshold:
                ids[kept] = ids[q]
                kept += 1
            elif logged:
                log[packetlog.T_SEND, row] = t_send
                log[packetlog.T_RECV, row] = np.nan
                log[packetlog.SRC, row] = src
                log[packetlog.DST, row] = ids[q]
                log[packetlog.STATUS, row] = LOST
                row += 1
        loss_at[0] = start + m
        if logged:
            log_meta[columns.COUNT] = row
    else:
        kept = m
    out[1] = kept
    if kept == 0:
        return 0
    empty = meta[GROUPS] == 0
    was_first = 0 if empty else first(rows, ints, links, meta)
    if not uniform:
        # One delay, one group, in receiver order.
        arrival = now + (params[P_LOW] + extra)
        push(
            rows, ints, links, arena, meta, arrival, eid << GROUP_BITS, src, seq, t_send, x, y,
            vx, vy, stamp, ids, None, 0, kept,
        )  # fmt: skip
    else:
        # Delays in pos[:, 0] (the positions are not needed any more), ranked by a stable
        # insertion sort in work: copies of equal delay keep their receiver order.
        start = delay_at[0]
        low = params[P_LOW]
        span = params[P_SPAN]
        for q in range(kept):
            d = low + span * delay_u[start + q]
            if extra != 0.0:
                d = d + extra
            pos[q, 0] = d
            work[q] = q
        delay_at[0] = start + kept
        for q in range(1, kept):
            r = work[q]
            j = q - 1
            while j >= 0 and pos[work[j], 0] > pos[r, 0]:
                work[j + 1] = work[j]
                j -= 1
            work[j + 1] = r
        lo = 0
        group = 0
        for q in range(1, kept + 1):
            if q == kept or pos[work[q], 0] != pos[work[lo], 0]:
                push(
                    rows, ints, links, arena, meta, now + pos[work[lo], 0],
                    (eid << GROUP_BITS) | group, src, seq, t_send, x, y, vx, vy, stamp, ids,
                    work, lo, q,
                )  # fmt: skip
                group += 1
                lo = q
    # The first slot changed iff a new group went first.
    if empty or first(rows, ints, links, meta) != was_first:
        out[2] = 1
    return kept


def params_of(loss, delay) -> np.ndarray | None:
    """``broadcast``'s ``params`` for these models, or ``None`` if it cannot run them."""
    if type(loss) is NoLoss or (type(loss) is IndependentLoss and loss.lossless):
        threshold = NO_LOSS
    elif type(loss) is IndependentLoss:
        threshold = 1.0 - loss.p  # as IndependentLoss._threshold
    else:
        return None
    if type(delay) is ConstantDelay:
        kind, low, span = CONSTANT, delay.value, 0.0
    elif type(delay) is UniformDelay:
        kind, low, span = UNIFORM, delay.low, delay.high - delay.low
    else:
        return None
    return np.array([threshold, kind, low, span], dtype=float)


kernel_cache.follow(sys.modules[__name__], kernels, calendar, packetlog, columns)
