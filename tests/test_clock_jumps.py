"""A clock that jumps by more than the neighbour timeout, and the graph both ends agree on."""

import numpy as np
import pytest

from asyncmsn.metrics import mutual_edges, used_edges
from asyncmsn.recovery import result_recovery
from asyncmsn.simulation import Simulation
from asyncmsn.testing import assert_reconnects
from tests.helpers import explicit

TIMEOUT, JUMP_AT = 1.0, 5.0
# Seven robots at spring rest length: a hexagon of 40 m around a centre robot 3.
ANGLES = np.pi / 3 * np.arange(6)
HEXAGON = np.vstack([40.0 * np.c_[np.cos(ANGLES), np.sin(ANGLES)][:3], [[0.0, 0.0]],
                     40.0 * np.c_[np.cos(ANGLES), np.sin(ANGLES)][3:]])  # fmt: skip


def network(faults, duration=12.0):
    return explicit(
        HEXAGON.tolist(),
        controller={"k": 0.25, "c": 40.0, "kv": 1.0},
        neighbourhood={"kind": "pdt"},
        radio={"range": 100.0, "rate": 10.0, "loss": 0.0, "latency": 0.002,
               "neighbour_timeout": TIMEOUT},
        duration=duration,
        logging={"interval": 0.25, "topology": True},
        coverage={"enabled": False},
        faults=faults,
    )  # fmt: skip


def jumped(jump):
    sim = Simulation(network([{"kind": "clock_skew", "robots": [3], "at": JUMP_AT, "jump": jump}]))
    return sim, sim.run()


@pytest.mark.parametrize("jump", [-3.0, 3.0], ids=["backward", "forward"])
def test_a_robot_whose_clock_jumps_past_the_timeout_stays_a_neighbour_and_is_reported(jump):
    sim, result = jumped(jump)
    # Robot 3 is the centre: everyone's neighbour before the jump, and still at the end.
    final = mutual_edges(sim.fleet.neighbours, sim.kin.alive)
    centre = {int(j) for i, j in final if i == 3} | {int(i) for i, j in final if j == 3}
    assert centre == {0, 1, 2, 4, 5, 6}
    # Nobody forgot it for good: every 'lost' of robot 3 after the jump is followed by a gain.
    topology = result.tables["topology"]
    after = topology[topology["t"] > JUMP_AT]
    lost = after[(after["event"] == "lost") & ((after["robot"] == 3) | (after["neighbour"] == 3))]
    assert not len(lost) or lost["t"].max() < JUMP_AT + 2 * TIMEOUT
    # The inconsistency is reported, once per pair, with the apparent age on the receiver.
    faults = result.tables["faults"]
    seen = faults[(faults["event"] == "detected") & (faults["kind"] == "clock_skew")]
    pairs = set(zip(seen["robot"], seen["detector"], strict=True))
    assert len(pairs) == len(seen)
    heard_by_others = seen[seen["robot"] == 3]
    assert set(heard_by_others["detector"]) == {0, 1, 2, 4, 5, 6}
    assert (np.sign(heard_by_others["age"]) == -np.sign(jump)).all()
    assert (np.abs(np.abs(heard_by_others["age"]) - abs(jump)) < 0.2).all()
    assert (heard_by_others["delay"] >= 0).all() and (heard_by_others["delay"] < 0.2).all()
    assert result.summary["fault_detections"] == len(seen)
    # Connected on the mutual graph from shortly after the jump to the end.
    metrics = result.tables["metrics"]
    late = metrics[metrics["t"] >= JUMP_AT + TIMEOUT + 0.2]
    assert (late["n_components"] == 1).all()
    assert_reconnects(result, within=TIMEOUT + 0.5)
    row = result_recovery(result).iloc[0]
    assert row["reconnected"]


def test_a_jump_within_the_timeout_is_not_reported():
    _, result = jumped(0.3)
    faults = result.tables["faults"]
    assert not (faults["event"] == "detected").any()


def test_connectivity_is_judged_on_the_edges_both_ends_use():
    # A muted robot still hears and keeps everyone; the others time it out.
    mute = {"kind": "mute", "robots": [0], "at": 2.0, "duration": 5.0}
    sim = Simulation(network([mute], duration=10.0))
    result = sim.run()
    metrics = result.tables["metrics"]
    during = metrics[(metrics["t"] >= 2.0 + TIMEOUT + 0.2) & (metrics["t"] < 7.0)]
    assert (during["n_components"] == 2).all()
    assert (during["n_edges"] > during["n_mutual_edges"]).all()
    with pytest.raises(AssertionError, match="n_components"):
        assert_reconnects(result, within=1.0, after=2.0 + TIMEOUT)
    recovered = metrics[metrics["t"] >= 7.0 + 2 * TIMEOUT]
    assert (recovered["n_components"] == 1).all()


def test_mutual_edges_are_the_pairs_each_end_lists():
    rng = np.random.default_rng(4)
    n = 30
    sets = [np.sort(rng.choice(n, size=rng.integers(0, 8), replace=False)) for _ in range(n)]
    alive = rng.random(n) > 0.1
    listed = {(i, int(j)) for i in range(n) for j in sets[i] if i != j and alive[i] and alive[j]}
    expected = sorted({(min(a, b), max(a, b)) for a, b in listed if (b, a) in listed})
    assert [tuple(e) for e in mutual_edges(sets, alive).tolist()] == expected
    union = sorted({(min(a, b), max(a, b)) for a, b in listed})
    assert [tuple(e) for e in used_edges(sets, alive).tolist()] == union


def test_edges_from_padded_rows_equal_those_from_one_array_per_robot():
    from asyncmsn.metrics import _runs

    rng = np.random.default_rng(7)
    for n in (1, 30, 300):
        counts = rng.integers(0, 9, size=n)
        counts[0] = 0
        ids = np.zeros((n, 12), dtype=np.int64)
        for i in range(n):
            ids[i, : counts[i]] = np.sort(rng.choice(n, size=min(counts[i], n), replace=False))
        counts = np.minimum(counts, n)
        sets = [ids[i, : counts[i]] for i in range(n)]
        alive = rng.random(n) > 0.1
        for edges in (used_edges, mutual_edges):
            listed, padded = edges(sets, alive), edges((ids, counts), alive)
            assert padded.dtype == listed.dtype and padded.shape == listed.shape
            assert np.array_equal(padded, listed)
        keys = rng.integers(0, 50, size=rng.integers(0, 200))
        for got, expected in zip(_runs(keys), np.unique(keys, return_counts=True), strict=True):
            assert np.array_equal(got, expected) and got.dtype == expected.dtype
    empty = np.zeros((3, 4), dtype=np.int64), np.zeros(3, dtype=np.int64)
    assert used_edges(empty, np.ones(3, dtype=bool)).shape == (0, 2)
