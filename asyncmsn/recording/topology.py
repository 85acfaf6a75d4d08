"""The topology log's rows and the compiled writers of changes of neighbour set.

A row ``(t, robot, neighbour, event)`` of the log's chunks (``recording.columns``) says that
``robot`` gained (``event`` 0) or lost (1) ``neighbour`` at ``t``. ``record_change`` and
``record_changes`` write the rows of one change or of many into the log's current chunk
``(values, meta)``: the recorder (``Recorder.topology_change(s)``) and the compiled mobile path
(``robot.mobile``) write through them, straight into the same chunks. The rows are written
only while the log is kept (``meta[ON]``); the events are counted either way.
"""

from __future__ import annotations

import sys

from asyncmsn import kernel_cache
from asyncmsn.jit import njit
from asyncmsn.recording import columns
from asyncmsn.recording.columns import COUNT, ON

T, ROBOT, NEIGHBOUR, EVENT = range(4)
"""Rows of the topology log's chunks (``recording.columns``)."""
EVENTS = ["gained", "lost"]
"""The ``event`` codes' names, in code order."""


@njit(cache=True)
def differences(values, at, on, t, robot, old, new):  # pragma: no cover - compiled
    """Rows for one change ``old -> new`` (sorted ids) from row ``at``: gained, then lost.

    Written only when ``on``; returns the row after them (counted either way). The caller
    sees that ``values`` has room for ``len(old) + len(new)`` rows from ``at``.
    """
    for side in range(2):
        a, b = (new, old) if side == 0 else (old, new)
        q = 0
        for r in range(a.shape[0]):
            while q < b.shape[0] and b[q] < a[r]:
                q += 1
            if q >= b.shape[0] or b[q] != a[r]:
                if on:
                    values[T, at] = t
                    values[ROBOT, at] = robot
                    values[NEIGHBOUR, at] = a[r]
                    values[EVENT, at] = side
                at += 1
    return at


@njit(cache=True)
def record_changes(values, meta, times, robots, sizes, sets, count):  # pragma: no cover
    """Log ``count`` neighbour set changes (``Recorder.topology_changes``' arguments) in order.

    Returns the rows they make (the topological events), or -1 without writing anything if
    the chunk may lack room for them (at most ``sizes[:, :count].sum()`` rows).
    """
    on = meta[ON] != 0
    start = meta[COUNT]
    if on:
        bound = 0
        for q in range(count):
            bound += sizes[0, q] + sizes[1, q]
        if start + bound > values.shape[1]:
            return -1
    at = start
    for q in range(count):
        old = sets[0, q, : sizes[0, q]]
        new = sets[1, q, : sizes[1, q]]
        at = differences(values, at, on, times[q], robots[q], old, new)
    if on:
        meta[COUNT] = at
    return at - start


@njit(cache=True)
def record_change(values, meta, t, robot, old, new):  # pragma: no cover - compiled
    """``record_changes`` of one change (room checked the same way)."""
    on = meta[ON] != 0
    start = meta[COUNT]
    if on and start + old.shape[0] + new.shape[0] > values.shape[1]:
        return -1
    at = differences(values, start, on, t, robot, old, new)
    if on:
        meta[COUNT] = at
    return at - start


# The chunk fields (COUNT, ON) are compiled into the writers as constants.
kernel_cache.follow(sys.modules[__name__], columns)
