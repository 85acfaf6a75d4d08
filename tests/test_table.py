import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from asyncmsn import kernels
from asyncmsn.radio.packet import Packet
from asyncmsn.robot.table import TableStore


def packet(src, seq, t):
    return Packet(src, seq, t, float(src), float(seq), 0.0, 0.0, t)


def test_keeps_newest_per_sender_even_out_of_order():
    store = TableStore(2, capacity=1)
    everyone = np.array([0, 1])
    store.deliver(everyone, packet(3, 5, 1.0))
    store.deliver(np.array([0]), packet(3, 4, 0.8))  # older copy arriving late
    store.deliver(np.array([1]), packet(3, 6, 1.2))
    store.deliver(everyone, packet(7, 0, 1.3))  # forces the store to grow
    assert store.capacity >= 2
    np.testing.assert_array_equal(store.get(0, 3), [1.0, 3.0, 5.0, 0.0, 0.0])
    np.testing.assert_array_equal(store.get(1, 3), [1.2, 3.0, 6.0, 0.0, 0.0])
    assert sorted(store.ids_of(0).tolist()) == [3, 7]
    assert store.get(0, 99) is None


@given(
    events=st.lists(
        st.tuples(st.integers(0, 20), st.integers(0, 50), st.integers(0, 2), st.booleans()),
        max_size=200,
    )
)
def test_store_matches_a_dict_model(events):
    """Random deliveries and stale removals against a plain dict of the newest packet."""
    n = 3
    store, model = TableStore(n, capacity=1), [{} for _ in range(n)]
    for t, (src, seq, dst, prune) in enumerate(events):
        store.deliver(np.array([dst]), packet(src, seq, float(t)))
        if src not in model[dst] or seq > model[dst][src].seq:
            model[dst][src] = packet(src, seq, float(t))
        if prune:
            for i in range(n):
                stale = float(t) - store.data_of(i)[:, 0] > 5.0
                store.remove_rows(i, np.flatnonzero(stale))
                model[i] = {k: p for k, p in model[i].items() if float(t) - p.t_send <= 5.0}
        for i in range(n):
            assert sorted(store.ids_of(i).tolist()) == sorted(model[i])
            for src_id, pk in model[i].items():
                np.testing.assert_array_equal(store.get(i, src_id), [pk.stamp, *pk[3:7]])


@given(
    events=st.lists(
        st.tuples(st.integers(0, 6), st.integers(0, 9), st.lists(st.integers(0, 3), max_size=4)),
        max_size=60,
    )
)
def test_batched_delivery_equals_one_packet_at_a_time(events):
    one, many = TableStore(4, capacity=1), TableStore(4, capacity=1)
    packets = [packet(src, seq, float(t)) for t, (src, seq, _) in enumerate(events)]
    receivers = [np.array(sorted(set(dst)), dtype=np.int64) for _, _, dst in events]
    for pk, dst in zip(packets, receivers, strict=True):
        one.deliver(dst, pk)
    if packets:
        fields = np.array([pk[:8] for pk in packets], dtype=float)
        offsets = np.cumsum([0] + [len(dst) for dst in receivers])
        many.deliver_many(fields, np.concatenate(receivers), offsets)
    np.testing.assert_array_equal(one.size, many.size)
    for name in ("ids", "seq", "data"):
        for i in range(4):
            rows = slice(0, one.size[i])
            np.testing.assert_array_equal(getattr(one, name)[i, rows], getattr(many, name)[i, rows])


@pytest.mark.parametrize("seed", [0, 1])
def test_applying_copies_robot_by_robot_gives_the_same_tables(seed):
    """``store_packets_by_receiver`` against ``store_packets``, through growth of the store."""
    rng = np.random.default_rng(seed)
    n, groups = 30, 400
    fields = rng.random((groups, 8))
    fields[:, 0] = rng.integers(0, n, groups)  # senders
    fields[:, 1] = rng.permutation(groups)  # sequence numbers, not in arrival order
    sizes = rng.integers(0, 9, groups)
    receivers = np.concatenate([rng.choice(n, size, replace=False) for size in sizes])
    offsets = np.concatenate(([0], np.cumsum(sizes)))
    tables = []
    for store in (kernels.store_packets, kernels.store_packets_by_receiver):
        table = TableStore(n, capacity=2)
        start = 0
        while True:
            args = (fields, receivers.astype(np.int64), offsets.astype(np.int64), start)
            start = store(table.ids, table.seq, table.data, table.size, *args)
            if start < 0:
                break
            table.grow()
        tables.append(table)
    a, b = tables
    assert a.capacity == b.capacity > 2
    for name in ("ids", "seq", "data", "size"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
