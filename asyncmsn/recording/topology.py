"""The topology log's rows and the compiled writer of one change of neighbour set.

A row ``(t, robot, neighbour, event)`` of the log's chunks (``recording.columns``) says that
``robot`` gained (``event`` 0) or lost (1) ``neighbour`` at ``t``. ``differences`` writes the
rows of one change: the recorder's batches (``Recorder.topology_change(s)``) and the compiled
mobile path (``robot.mobile``) write through it, straight into the same chunks.
"""

from __future__ import annotations

from asyncmsn.jit import njit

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
