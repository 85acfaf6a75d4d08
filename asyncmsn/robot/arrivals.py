"""Copies received one at a time, each at its own arrival time, in one compiled call.

The channel's calendar (``asyncmsn.radio.calendar``) may hand the fleet every copy due before
the engine's next event at once (``Fleet.receive_batch``); ``receive_copies`` takes them in
order, each as ``kernels.receive_and_update`` takes a copy at its instant. It calls kernels of
another file, so its cache follows that file (``asyncmsn.kernel_cache``).

Reproduces: one engine instant at a time (``Channel._woken`` taking one group, then
``Fleet.receive`` at its arrival time). Proved bit for bit by
``tests/test_fast_paths.py::test_copies_taken_in_batches_equal_one_instant_at_a_time``.
"""

from __future__ import annotations

import sys

import numpy as np

from asyncmsn import kernel_cache, kernels
from asyncmsn.jit import njit


@njit(cache=True)
def receive_copies(
    times, fields, receivers, start, p, v, u, stamp, snapshot, bounds, ids, seq, data, size,
    clock, drops, nbr, nbr_count, tms, params, out_int, out_sets, out_time, odometer,
):  # pragma: no cover - compiled  # fmt: skip
    """``receive_and_update`` for copies taken one at a time, each at its own arrival time.

    Copy ``q`` (from ``start``) brings the packet ``fields[q]`` (``Packet[:STORED]``) to
    ``receivers[q]`` at ``times[q]``: it is stored, then that robot is updated at ``times[q]``
    (``spring_update`` advances it there, its segment onto its ``odometer``). One engine event
    delivering a packet to several robots stores it in all their tables before updating any,
    but a robot's update reads and writes only its own table and state, so taking the copies
    one by one, in the same order, gives the same numbers. The q-th change of neighbour set is
    noted as in ``update_robots``, at time ``out_time[q]``.

    Returns:
        ``(stop, changes, full)``: copies ``start:stop`` are done. The call stops early after
        a copy whose update dropped stale rows (``drops`` must be reported at its time), when
        the change buffers are full, or before a copy whose table is full (``full``: grow the
        store and call again from ``stop``).
    """
    timeout, range2, k, c, kv, knn, gabriel, predict, amax, vmax = kernels.update_params(params)
    pos, chosen, rows, keep, dist2 = kernels.update_scratch(data)  # one set for the whole batch
    count = 0
    for q in range(start, receivers.shape[0]):
        if count == out_int.shape[1]:
            return q, count, False
        i = receivers[q]
        f = fields[q]
        if not kernels.store_one(
            ids, seq, data, size, i, np.int64(f[0]), np.int64(f[1]), f[3], f[4], f[5], f[6], f[7]
        ):
            return q, count, True
        t = times[q]
        m = kernels.spring_update(
            i, t, p, v, u, stamp, odometer, snapshot, bounds, ids, seq, data, size, clock,
            drops, tms, timeout, range2, k, c, kv, knn, gabriel, predict, amax, vmax, pos,
            chosen, rows, keep, dist2,
        )  # fmt: skip
        if kernels.note_set(i, chosen[:m], nbr, nbr_count, out_int, out_sets, count):
            out_time[count] = t
            count += 1
        if drops[0, 0] > 0:
            return q + 1, count, False
    return receivers.shape[0], count, False


kernel_cache.follow(sys.modules[__name__], kernels)
