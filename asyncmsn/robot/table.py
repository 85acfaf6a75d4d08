"""A robot's neighbour table: the newest packet per sender, stored as rows of an array.

Rows hold ``(t_send, x, y, vx, vy)``; a dict maps sender id to row. Storing a packet writes
one row in place, and an update reads the table as array views, with no per-copy object.
Rows of senders gone stale are removed by moving the last row into the hole.
"""

from __future__ import annotations

import numpy as np

from asyncmsn.radio.packet import Packet

COLUMNS = ("t_send", "x", "y", "vx", "vy")


class NeighbourTable:
    """Latest packet per sender.

    Args:
        capacity: Initial number of rows; grows by doubling. Default 16.
    """

    __slots__ = ("_data", "_ids", "_seq", "_slot", "size")

    def __init__(self, capacity: int = 16):
        self._slot: dict[int, int] = {}
        self._ids = np.zeros(capacity, dtype=np.intp)
        self._seq = np.zeros(capacity, dtype=np.int64)
        self._data = np.zeros((capacity, len(COLUMNS)))
        self.size = 0

    def __len__(self) -> int:
        return self.size

    def __contains__(self, sender: int) -> bool:
        return sender in self._slot

    def store(self, packet: Packet) -> bool:
        """Keep ``packet`` unless a newer one from the same sender is already held.

        Returns:
            True if the table changed.
        """
        row = self._slot.get(packet.src)
        if row is None:
            row = self.size
            if row == len(self._ids):
                self._grow()
            self._slot[packet.src] = row
            self._ids[row] = packet.src
            self.size += 1
        elif packet.seq <= self._seq[row]:
            return False
        self._seq[row] = packet.seq
        self._data[row] = packet[2:]
        return True

    def _grow(self) -> None:
        capacity = 2 * len(self._ids)
        self._ids = np.resize(self._ids, capacity)
        self._seq = np.resize(self._seq, capacity)
        data = np.zeros((capacity, len(COLUMNS)))
        data[: self.size] = self._data[: self.size]
        self._data = data

    @property
    def ids(self) -> np.ndarray:
        """Sender ids, one per row (a view)."""
        return self._ids[: self.size]

    @property
    def data(self) -> np.ndarray:
        """Rows ``(t_send, x, y, vx, vy)`` (a view)."""
        return self._data[: self.size]

    def remove_rows(self, rows: np.ndarray) -> None:
        """Drop the given rows (indices into the current rows, ascending)."""
        for row in rows[::-1].tolist():
            last = self.size - 1
            del self._slot[int(self._ids[row])]
            if row != last:
                moved = int(self._ids[last])
                self._ids[row] = moved
                self._seq[row] = self._seq[last]
                self._data[row] = self._data[last]
                self._slot[moved] = row
            self.size = last

    def clear(self) -> None:
        """Forget everything (a reboot)."""
        self._slot.clear()
        self.size = 0

    def get(self, sender: int) -> np.ndarray | None:
        """The row of ``sender`` as ``(t_send, x, y, vx, vy)``, or ``None``."""
        row = self._slot.get(sender)
        return None if row is None else self._data[row].copy()
