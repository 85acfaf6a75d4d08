"""The neighbour sets robots build from their tables, against the global geometry.

With synchronous beacons, no loss and no latency, every robot has heard every robot in range
by the end of t = 0 (before anyone has moved), so its neighbours must be exactly what the
geometry of the initial positions says.
"""

import numpy as np
import pytest

from asyncmsn.geometry import delaunay_edges, gabriel_edges
from asyncmsn.simulation import Simulation
from tests.helpers import scenario


def neighbours_after_first_round(kind, seed=3, n=25, radio_range=1000.0, knn=6):
    # Each robot's own selection, before any consistency filter (pdt_knn's default).
    consistency = None if kind == "dt" else "none"
    cfg = scenario(
        seed=seed,
        robots={"count": n, "placement": {"kind": "uniform", "box": [0, 0, 120, 120]}},
        neighbourhood={"kind": kind, "knn": knn, "consistency": consistency},
        radio={"rate": 1.0, "jitter": 0.0, "latency": 0.0, "loss": 0.0, "range": radio_range},
        duration=0.5,
    )
    sim = Simulation(cfg)
    sim.env.run(until=1e-9)
    return sim.initial_positions, sim.fleet.neighbours


def adjacency(edges, n):
    sets = [set() for _ in range(n)]
    for i, j in edges.tolist():
        sets[i].add(j)
        sets[j].add(i)
    return sets


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_pdt_neighbours_are_the_gabriel_graph(seed):
    positions, neighbours = neighbours_after_first_round("pdt", seed)
    expected = adjacency(gabriel_edges(positions), len(positions))
    assert [set(ids.tolist()) for ids in neighbours] == expected


@pytest.mark.parametrize("kind", ["local_dt", "dt"])
def test_local_and_oracle_dt_are_the_delaunay_graph_with_full_visibility(kind):
    positions, neighbours = neighbours_after_first_round(kind)
    expected = adjacency(delaunay_edges(positions), len(positions))
    assert [set(ids.tolist()) for ids in neighbours] == expected


def test_all_in_range_is_the_disc_graph():
    radio_range = 40.0
    positions, neighbours = neighbours_after_first_round("all_in_range", radio_range=radio_range)
    for i, ids in enumerate(neighbours):
        d = np.linalg.norm(positions - positions[i], axis=1)
        expected = {j for j in np.flatnonzero(d <= radio_range).tolist() if j != i}
        assert set(ids.tolist()) == expected
    assert 0 < sum(map(len, neighbours)) < len(positions) * (len(positions) - 1)


def test_pdt_knn_is_gabriel_over_the_nearest_k():
    positions, neighbours = neighbours_after_first_round("pdt_knn", knn=4)
    for i, ids in enumerate(neighbours):
        d = np.linalg.norm(positions - positions[i], axis=1)
        d[i] = np.inf
        nearest = np.argsort(d, kind="stable")[:4]
        expected = {
            int(j)
            for j in nearest
            if not any(
                np.dot(positions[k] - positions[i], positions[k] - positions[j]) < 0
                for k in nearest
                if k != j
            )
        }
        assert set(ids.tolist()) == expected


def test_limited_range_pdt_tests_only_the_robots_in_range():
    """The Gabriel test runs over what the robot can hear, not over the whole swarm."""
    positions, neighbours = neighbours_after_first_round("pdt", radio_range=45.0)
    for i, ids in enumerate(neighbours):
        d = np.linalg.norm(positions - positions[i], axis=1)
        visible = [j for j in range(len(positions)) if j != i and d[j] <= 45.0]
        expected = {
            j
            for j in visible
            if not any(
                np.dot(positions[k] - positions[i], positions[k] - positions[j]) < 0
                for k in visible
                if k != j
            )
        }
        assert set(ids.tolist()) == expected
