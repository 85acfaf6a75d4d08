"""The opt-in per-copy log (``logging.packets``): one row per copy, held in column arrays.

Every copy that ends in a status other than ``out_of_range`` or ``in_flight`` is one row
``(t_send, t_recv, src, dst, status)``: ``t_recv`` is the arrival time (``NaN`` for a copy
lost or blocked at send time). The rows live in float column chunks
(``recording.columns.ColumnLog``); they are written from compiled code
(``radio.compiled.broadcast`` for copies lost at send time, ``record_arrivals`` for copies
taken from the calendar), or by ``PacketLog.add`` from Python, and the table is built once at
the end (``Recorder.packets_table``), its rows ordered by ``(t_send, src, dst)`` in the log's
own memory. So logging a copy costs a few stores, not a Python object, and the fast paths run
with the log on.

Reproduces: the per-event appends of the generic path (``Channel._drop``, ``Channel._deliver``).
Proved bit for bit, the packets table of the fast paths with the log on against the generic
SimPy process path, by ``tests/test_fast_paths.py::``
``test_the_packet_log_of_the_fast_paths_equals_the_generic_one``.
"""

from __future__ import annotations

import sys
from enum import IntEnum

import numpy as np

from asyncmsn import kernel_cache
from asyncmsn.jit import njit
from asyncmsn.radio.packet import Packet
from asyncmsn.recording import columns
from asyncmsn.recording.columns import COUNT, ON, ColumnLog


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

T_SEND, T_RECV, SRC, DST, STATUS = range(5)
"""Rows of ``PacketLog.values`` (one column of the table each)."""
COLUMNS = 5
PACKET_SRC, PACKET_T_SEND = Packet._fields.index("src"), Packet._fields.index("t_send")
"""Where a packet's stored fields (``Packet[:STORED]``) hold its sender and send time."""
_DELIVERED, _RECEIVER_DOWN = float(CopyStatus.DELIVERED), float(CopyStatus.RECEIVER_DOWN)


@njit(cache=True)
def log_delivered(values, meta, t_send, t_recv, src, receivers, start, count):  # pragma: no cover
    """Log ``count`` copies of one packet delivered at ``receivers[start:start + count]``.

    The packet was sent by ``src`` at ``t_send`` and arrived at ``t_recv`` (seconds): the rows
    ``record_arrivals`` writes for a group whose receivers all listen. The caller has made
    room.
    """
    at = meta[COUNT]
    for q in range(start, start + count):
        values[T_SEND, at] = t_send
        values[T_RECV, at] = t_recv
        values[SRC, at] = src
        values[DST, at] = receivers[q]
        values[STATUS, at] = _DELIVERED
        at += 1
    meta[COUNT] = at


@njit(cache=True)
def record_arrivals(
    values, meta, fields, times, receivers, offsets, listening, all_listening
):  # pragma: no cover - compiled  # fmt: skip
    """Log copies taken from the calendar as they arrive, in order.

    Group k is the packet ``fields[k]`` (``src`` in column 0, ``t_send`` in column 2) arriving
    at ``times[k]`` at ``receivers[offsets[k]:offsets[k + 1]]`` (``offsets`` None: one copy,
    ``receivers[k]``, per group). A copy ends ``delivered``, or ``receiver_down`` if its
    receiver does not listen (``all_listening`` false and ``listening[dst]`` false), as
    ``Channel._deliver`` logs it. The caller has made room (``PacketLog.reserve``).
    """
    for k in range(fields.shape[0]):
        if offsets is None:
            lo, hi = k, k + 1
        else:
            lo, hi = offsets[k], offsets[k + 1]
        first = meta[COUNT]
        log_delivered(
            values, meta, fields[k, PACKET_T_SEND], times[k], fields[k, PACKET_SRC], receivers,
            lo, hi - lo,
        )  # fmt: skip
        if not all_listening:
            for q in range(lo, hi):
                if not listening[receivers[q]]:
                    values[STATUS, first + q - lo] = _RECEIVER_DOWN


@njit(cache=True)
def _order_runs(order, t_send, src, dst):  # pragma: no cover - compiled
    """Order each run of equal ``t_send`` in ``order`` by ``(src, dst)``, stably, in place."""
    m = order.shape[0]
    width = 1.0
    for q in range(m):
        width = max(width, dst[q] + 1.0)
    lo = 0
    while lo < m:
        hi = lo + 1
        while hi < m and t_send[order[hi]] == t_send[order[lo]]:
            hi += 1
        if hi - lo > 16:
            # Exact as a float while src * width < 2**53.
            keys = np.empty(hi - lo)
            for q in range(lo, hi):
                keys[q - lo] = src[order[q]] * width + dst[order[q]]
            ranked = order[lo:hi][np.argsort(keys, kind="mergesort")]
            order[lo:hi] = ranked
        else:
            # Insertion sort: stable, and the runs are mostly one broadcast's copies.
            for q in range(lo + 1, hi):
                r = order[q]
                j = q - 1
                while j >= lo and (
                    src[order[j]] > src[r] or (src[order[j]] == src[r] and dst[order[j]] > dst[r])
                ):
                    order[j + 1] = order[j]
                    j -= 1
                order[j + 1] = r
        lo = hi


def table_order(t_send: np.ndarray, src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """The permutation sorting rows by ``(t_send, src, dst)``, ties in recorded order.

    ``np.lexsort((dst, src, t_send))``, faster: a stable sort by ``t_send`` (numpy's timsort,
    quick on rows recorded nearly in send order), then each run of one send time by sender
    and receiver (``tests/test_recorder.py`` checks it against ``np.lexsort``).
    """
    order = np.argsort(t_send, kind="stable")
    _order_runs(order, t_send, src, dst)
    return order


@njit(cache=True)
def _permute(rows, m, order, ints, codes):  # pragma: no cover - compiled
    """Put ``rows[:, order]`` in place of ``rows[:, :m]``; ids into ``ints``, codes into ``codes``.

    ``ints`` are int64 views of the ``SRC`` and ``DST`` rows, ``codes`` an int8 view of the
    ``STATUS`` row: each value lands at or before where it is read, in a row already
    permuted, so the memory the rows hold (already touched) serves the table too.
    """
    scratch = np.empty(m)
    for k in range(rows.shape[0]):
        for q in range(m):
            scratch[q] = rows[k, order[q]]
        if k == SRC or k == DST:
            row = k - SRC
            for q in range(m):
                ints[row, q] = np.int64(scratch[q])
        elif k == STATUS:
            for q in range(m):
                codes[q] = np.int8(scratch[q])
        else:
            rows[k, :m] = scratch


OFF = (np.zeros((COLUMNS, 0)), np.zeros(2, dtype=np.int64))
"""``(values, meta)`` to hand compiled code when no log is kept (``meta[columns.ON]`` 0)."""


class PacketLog(ColumnLog):
    """The per-copy log, rows ``T_SEND`` .. ``STATUS`` (see the module docstring).

    Args:
        capacity: Rows of the first chunk (``recording.columns.ColumnLog``). Default 4096.
    """

    def __init__(self, capacity: int = 4096):
        super().__init__(COLUMNS, capacity)
        self._table: dict[str, np.ndarray] | None = None

    def reserve(self, rows: int) -> None:
        """``ColumnLog.reserve``; refused once the table is built (``table_columns``)."""
        if self._table is not None:
            raise RuntimeError("the packet log's table is built: it takes no more rows")
        super().reserve(rows)

    def add(self, t_send: float, t_recv, src: int, dst: np.ndarray, status: int) -> None:
        """Record copies from one sender that share a send time and a status.

        ``t_recv`` is one time per copy (``NaN`` for none), ``dst`` their receivers.
        """
        self.append(len(dst), t_send, t_recv, src, dst, status)

    def add_arrivals(
        self,
        fields: np.ndarray,
        times: np.ndarray,
        receivers: np.ndarray,
        offsets: np.ndarray | None,
        listening: np.ndarray,
        all_listening: bool,
    ) -> None:
        """``record_arrivals`` of copies taken from the calendar (its arguments)."""
        if len(receivers) == 0:
            return
        self.reserve(len(receivers))
        record_arrivals(
            self.values, self.meta, fields, times, receivers, offsets, listening, all_listening
        )

    def table_columns(self) -> dict[str, np.ndarray]:
        """``columns`` with the rows ordered by ``(t_send, src, dst)`` (``table_order``).

        ``status`` comes as ``int8`` codes. The columns are views of the log's own memory,
        which this reorders (a fresh table's memory costs a run its page faults): the log
        takes no more rows afterwards, and asking again gives the same columns.
        """
        if self._table is None:
            # The one chunk whole, or every chunk's rows in a new array: C-contiguous either
            # way, so the compiled calls see one type (a second would be loaded per run).
            rows, m = (self.rows() if self._full else self.values), len(self)
            order = table_order(rows[T_SEND, :m], rows[SRC, :m], rows[DST, :m])
            ints = rows[SRC : DST + 1].view(np.int64)
            codes = rows[STATUS].view(np.int8)
            _permute(rows, m, order, ints, codes)
            self._table = dict(
                t_send=rows[T_SEND, :m],
                t_recv=rows[T_RECV, :m],
                src=ints[0, :m],
                dst=ints[1, :m],
                status=codes[:m],
            )
            self.meta[ON] = 0
        return self._table

    def columns(self) -> dict[str, np.ndarray]:
        """The log as column arrays ``t_send, t_recv, src, dst, status``, in recorded order.

        Raises:
            RuntimeError: Once the table is built (``table_columns`` reorders the rows).
        """
        if self._table is not None:
            raise RuntimeError("the packet log's rows are the table's now: see table_columns")
        rows = self.rows()
        return dict(
            t_send=rows[T_SEND].copy(),
            t_recv=rows[T_RECV].copy(),
            src=rows[SRC].astype(np.int64),
            dst=rows[DST].astype(np.int64),
            status=rows[STATUS].astype(np.int64),
        )


kernel_cache.follow(sys.modules[__name__], columns)
