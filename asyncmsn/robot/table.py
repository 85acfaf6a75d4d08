"""Every robot's neighbour table, held in one set of arrays.

Row ``r`` of robot ``i`` is the newest packet heard from sender ``ids[i, r]``: its sequence
number ``seq[i, r]`` and ``data[i, r] = (stamp, x, y, vx, vy)``, ``stamp`` being the send
time on the sender's clock; robot ``i`` has ``size[i]``
rows. A broadcast writes its copies into all receivers' rows in one compiled call, with no
per-copy object; a robot finds a sender's row by scanning its own (short) table, except in a
large batch, applied robot by robot through a map from sender to row
(``kernels.store_packets_by_receiver``). Stale rows are removed by moving the last row into the
hole. Capacity doubles when a table fills.
"""

from __future__ import annotations

import numpy as np

from asyncmsn import kernels
from asyncmsn.radio.packet import STORED, Packet

COLUMNS = ("stamp", "x", "y", "vx", "vy")
SORTED_FROM = 1 << 14
"""Copies in a ``deliver_many`` batch (and at least one per robot) from which they are
applied robot by robot."""


class TableStore:
    """Latest packet per sender, for every robot.

    Args:
        n: Number of robots.
        capacity: Initial rows per robot; grows by doubling. Default 16.
    """

    def __init__(self, n: int, capacity: int = 16):
        self.ids = np.zeros((n, capacity), dtype=np.int64)
        self.seq = np.zeros((n, capacity), dtype=np.int64)
        self.data = np.zeros((n, capacity, len(COLUMNS)))
        self.size = np.zeros(n, dtype=np.int64)

    def __len__(self) -> int:
        return len(self.size)

    @property
    def capacity(self) -> int:
        """Rows available per robot before the next doubling."""
        return self.ids.shape[1]

    def ids_of(self, i: int) -> np.ndarray:
        """Senders in robot ``i``'s table, one per row (a view)."""
        return self.ids[i, : self.size[i]]

    def data_of(self, i: int) -> np.ndarray:
        """Robot ``i``'s rows ``(stamp, x, y, vx, vy)`` (a view)."""
        return self.data[i, : self.size[i]]

    def get(self, i: int, sender: int) -> np.ndarray | None:
        """Robot ``i``'s row for ``sender`` (a copy), or ``None`` if it holds none."""
        rows = np.flatnonzero(self.ids_of(i) == sender)
        return self.data[i, rows[0]].copy() if len(rows) else None

    def deliver(self, receivers: np.ndarray, packet: Packet) -> None:
        """Store ``packet`` in every receiver's table unless it holds a newer one."""
        start = 0
        while True:
            start = kernels.store_packet(
                self.ids, self.seq, self.data, self.size, receivers, start, *packet[:STORED]
            )
            if start < 0:
                return
            self.grow()

    def deliver_many(self, fields: np.ndarray, receivers: np.ndarray, offsets: np.ndarray) -> None:
        """``deliver`` for many packets in order, in one compiled call.

        Packet ``k``'s stored fields (``Packet[:STORED]`` as floats) are ``fields[k]`` and its
        receivers ``receivers[offsets[k]:offsets[k+1]]`` (``kernels.store_packets``).
        Reproduces ``deliver`` packet by packet (``tests/test_table.py``:
        ``test_batched_delivery_equals_one_packet_at_a_time``,
        ``test_applying_copies_robot_by_robot_gives_the_same_tables``).
        """
        # Copies to different robots commute: a large batch is applied robot by robot, each
        # table then fetched once for all its copies rather than once per copy.
        store = kernels.store_packets
        if len(receivers) >= max(SORTED_FROM, len(self.size)):
            store = kernels.store_packets_by_receiver
        start = 0
        while True:
            start = store(
                self.ids, self.seq, self.data, self.size, fields, receivers, offsets, start
            )
            if start < 0:
                return
            self.grow()

    def grow(self) -> None:
        """Double the rows available per robot."""
        n, capacity = self.ids.shape
        for name in ("ids", "seq", "data"):
            old = getattr(self, name)
            new = np.zeros((n, 2 * capacity, *old.shape[2:]), dtype=old.dtype)
            new[:, :capacity] = old
            setattr(self, name, new)

    def remove_rows(self, i: int, rows: np.ndarray) -> None:
        """Drop rows ``rows`` (ascending indices) of robot ``i``'s table."""
        kernels.remove_rows(i, rows, self.ids, self.seq, self.data, self.size)

    def clear(self, i: int) -> None:
        """Forget everything robot ``i`` heard (a reboot)."""
        self.size[i] = 0

    def ages(self, now: np.ndarray, robots: np.ndarray) -> np.ndarray:
        """Ages in seconds of every row of the given robots, as each computes them.

        Args:
            now: Each robot's clock reading, indexed by robot id (length n), seconds.
            robots: Whose rows, in this order.
        """
        # Row by row, robots in the given order: the rows of robot i are data[i, :size[i]].
        held = np.arange(self.capacity) < self.size[robots][:, None]
        return (now[robots][:, None] - self.data[robots, :, 0])[held]
