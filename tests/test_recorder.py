"""Recorder.topology_changes (one compiled call for a batch) against topology_change."""

import numpy as np
import pytest

from asyncmsn.recording.recorder import Recorder


@pytest.mark.parametrize("seed, count", [(0, 40), (1, 40), (2, 40), (3, 1), (4, 2), (5, 1)])
def test_batched_changes_record_what_one_by_one_records(seed, count):
    rng = np.random.default_rng(seed)
    width = 12
    sizes = np.zeros((2, count + 3), dtype=np.int64)  # buffers wider than the changes
    sets = np.full((2, count + 3, width), -1, dtype=np.int64)
    for q in range(count):
        for side in range(2):
            m = int(rng.integers(0, width + 1))
            sizes[side, q] = m
            sets[side, q, :m] = np.sort(rng.choice(30, size=m, replace=False))
    times = np.sort(rng.uniform(0, 5, count)).tolist()
    robots = rng.integers(0, 50, count).tolist()
    one, many = Recorder(), Recorder()
    for q in range(count):
        old, new = sets[0, q, : sizes[0, q]], sets[1, q, : sizes[1, q]]
        one.topology_change(times[q], robots[q], old.copy(), new.copy())
    many.topology_changes(times, robots, sizes, sets)
    assert many.topology_events == one.topology_events
    assert one.topology_events > 0 or count == 1
    assert many.topology_table().equals(one.topology_table())
    assert len(one.topology_table()) == one.topology_events
    # Against sets: per change its gained neighbours, then its lost ones, each ascending.
    expected = []
    for q in range(count):
        old, new = set(sets[0, q, : sizes[0, q]].tolist()), set(sets[1, q, : sizes[1, q]].tolist())
        expected += [(times[q], robots[q], j, "gained") for j in sorted(new - old)]
        expected += [(times[q], robots[q], j, "lost") for j in sorted(old - new)]
    table = many.topology_table()
    assert list(table.itertuples(index=False, name=None)) == expected
    assert [str(dtype) for dtype in table.dtypes] == ["float64", "int64", "int64", "category"]


def test_no_changes_and_no_log():
    empty = np.zeros((2, 4), dtype=np.int64), np.zeros((2, 4, 3), dtype=np.int64)
    recorder = Recorder(log_topology=False)
    recorder.topology_changes([], [], *empty)
    sizes = np.array([[2], [1]], dtype=np.int64)
    sets = np.array([[[1, 4, 0]], [[4, 0, 0]]], dtype=np.int64)
    recorder.topology_changes([1.0], [3], sizes, sets)
    assert recorder.topology_events == 1 and len(recorder.topology_table()) == 0


@pytest.mark.parametrize("seed", range(4))
def test_packet_table_order_is_lexsort_by_send_time_sender_receiver(seed):
    """``packetlog.table_order`` against ``np.lexsort``, ties kept in recorded order."""
    from asyncmsn.radio.packetlog import table_order

    rng = np.random.default_rng(seed)
    m = 5000
    # Few send times and ids, so that runs are long (past the insertion sort) and rows tie.
    t_send = rng.integers(0, 40 if seed % 2 else 3, m) * 0.1
    src = rng.integers(0, 30, m).astype(float)
    dst = rng.integers(0, 30, m).astype(float)
    expected = np.lexsort((dst, src, t_send))
    np.testing.assert_array_equal(table_order(t_send, src, dst), expected)


def test_packet_log_chunks_keep_every_row_in_order(monkeypatch):
    from asyncmsn.radio.packetlog import PacketLog
    from asyncmsn.recording import columns as column_log

    monkeypatch.setattr(column_log, "CHUNK", 8)
    log = PacketLog(capacity=4)
    expected = []
    for k in range(50):
        dst = np.arange(k % 7)
        log.add(float(k), np.full(len(dst), k + 0.5), k % 5, dst, k % 3)
        expected += [(float(k), k + 0.5, k % 5, int(d), k % 3) for d in dst]
    assert len(log) == len(expected) and len(log._full) > 1
    columns = log.columns()
    rows = list(zip(*(columns[name].tolist() for name in columns), strict=True))
    assert rows == expected
    table = log.table_columns()
    order = np.lexsort((columns["dst"], columns["src"], columns["t_send"]))
    for name in columns:
        np.testing.assert_array_equal(table[name], columns[name][order])
    assert table["src"].dtype == np.int64 and table["status"].dtype == np.int8
    # The table is built in the log's own memory, once: asked again, the same columns.
    assert log.table_columns() is table
    with pytest.raises(RuntimeError):
        log.add(99.0, [99.5], 0, np.arange(1), 0)


@pytest.mark.parametrize("rows", [0, 1, 4096, 5000])
def test_packet_table_from_one_chunk_whole_or_in_part(rows):
    """The first chunk full, part full or empty: the table is the rows, sorted."""
    from asyncmsn.radio.packetlog import PacketLog

    rng = np.random.default_rng(rows)
    log = PacketLog()
    t_send = np.round(rng.uniform(0, 3, rows), 1)
    src, dst = rng.integers(0, 50, rows), rng.integers(0, 50, rows)
    for k in range(rows):
        log.add(float(t_send[k]), [float(k)], int(src[k]), dst[k : k + 1], k % 7)
    table = log.table_columns()
    order = np.lexsort((dst, src, t_send))
    np.testing.assert_array_equal(table["t_send"], t_send[order])
    np.testing.assert_array_equal(table["t_recv"], np.arange(rows, dtype=float)[order])
    np.testing.assert_array_equal(table["dst"], dst[order])
    np.testing.assert_array_equal(table["status"], (np.arange(rows) % 7)[order])
