import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from asyncmsn.radio.packet import Packet
from asyncmsn.robot.table import NeighbourTable


def packet(src, seq, t):
    return Packet(src, seq, t, float(src), float(seq), 0.0, 0.0)


def test_keeps_newest_per_sender_even_out_of_order():
    table = NeighbourTable(capacity=2)
    assert table.store(packet(3, 5, 1.0))
    assert not table.store(packet(3, 4, 0.8))  # older copy arriving late
    assert table.store(packet(3, 6, 1.2))
    assert len(table) == 1
    np.testing.assert_array_equal(table.get(3), [1.2, 3.0, 6.0, 0.0, 0.0])


@given(
    events=st.lists(st.tuples(st.integers(0, 20), st.integers(0, 50), st.booleans()), max_size=200)
)
def test_table_matches_a_dict_model(events):
    """Random stores and stale removals against a plain dict of the newest packet."""
    table, model = NeighbourTable(capacity=1), {}
    for t, (src, seq, prune) in enumerate(events):
        table.store(packet(src, seq, float(t)))
        if src not in model or seq > model[src].seq:
            model[src] = packet(src, seq, float(t))
        if prune:
            stale = float(t) - table.data[:, 0] > 5.0
            table.remove_rows(np.flatnonzero(stale))
            model = {k: p for k, p in model.items() if float(t) - p.t_send <= 5.0}
        assert sorted(table.ids.tolist()) == sorted(model)
        for src_id, pk in model.items():
            np.testing.assert_array_equal(table.get(src_id), pk[2:])
