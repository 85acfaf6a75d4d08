"""Rows of a log kept in float column chunks that never move, written from compiled code.

A log with many rows a run (a copy per packet, a neighbour gained or lost) would cost a
Python object per row if appended as tuples. ``ColumnLog`` holds them in ``(width, size)``
float arrays instead: the current chunk ``values`` with its row count in ``meta[COUNT]``, and
the full chunks before it. Compiled writers take ``(values, meta)``, write rows and move the
count on; when the chunk lacks room they return and the caller ``reserve``s a new one (a
chunk never grows: that would copy every row and touch twice the memory). Ids and codes are
small integers, exact as floats. The rows come back once, as columns, at the end.

Used by the packet log (``radio.packetlog``) and the topology log (``recording.recorder``).
"""

from __future__ import annotations

import numpy as np

COUNT, ON = 0, 1
"""Fields of ``ColumnLog.meta``: rows in the current chunk; 1 when the log is kept."""
CHUNK = 1 << 22
"""Rows of every chunk after the first (a larger batch gets one its size). Memory a chunk
does not use is never touched, so costs nothing; fewer chunks spare joining them at the end."""


class ColumnLog:
    """Rows of ``width`` floats in chunks (see the module docstring).

    Args:
        width: Floats per row.
        capacity: Rows of the first chunk; each next one has ``CHUNK`` rows, or as many
            as a batch needs. Default 4096.
    """

    def __init__(self, width: int, capacity: int = 4096):
        self.width = width
        self.values = np.empty((width, capacity))
        """The current chunk: its rows are ``values[:, :meta[COUNT]]``."""
        self.meta = np.array([0, 1], dtype=np.int64)
        self._full: list[np.ndarray] = []
        self._full_rows = 0

    def __len__(self) -> int:
        """Rows held."""
        return self._full_rows + int(self.meta[COUNT])

    @property
    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """``(values, meta)`` of the current chunk for compiled writers (again after growing)."""
        return self.values, self.meta

    def reserve(self, rows: int) -> None:
        """Make room for ``rows`` more rows in the current chunk (else start a new one)."""
        count = int(self.meta[COUNT])
        capacity = self.values.shape[1]
        if count + rows <= capacity:
            return
        if count:
            self._full.append(self.values[:, :count])
            self._full_rows += count
        # A chunk's pages are only touched as its rows are written.
        size = max(rows, CHUNK)
        self.values = np.empty((self.width, size))
        self.meta[COUNT] = 0

    def append(self, count: int, *columns) -> None:
        """Add ``count`` rows from Python: a value or ``count`` values per column."""
        if count == 0:
            return
        self.reserve(count)
        at = int(self.meta[COUNT])
        rows = self.values[:, at : at + count]
        for k, column in enumerate(columns):
            rows[k] = column
        self.meta[COUNT] = at + count

    def rows(self) -> np.ndarray:
        """Every row, ``(width, len(self))``, in the order written."""
        parts = [*self._full, self.values[:, : self.meta[COUNT]]]
        return parts[0] if len(parts) == 1 else np.concatenate(parts, axis=1)
