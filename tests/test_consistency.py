"""Mutual consistency of local neighbourhoods (the paper's Section II-B)."""

import numpy as np
import pytest

from asyncmsn.radio.packet import Packet, listed_bytes
from asyncmsn.simulation import Simulation
from tests.helpers import scenario


def nearly_static(consistency: str, kind: str = "pdt"):
    # A tiny gain keeps the robots where they are, so the graphs are those of the start.
    return scenario(
        seed=11,
        robots={"count": 40, "placement": {"kind": "uniform", "box": [0, 0, 200, 200]}},
        controller={"k": 1e-9, "kv": 1.0},
        neighbourhood={"kind": kind, "consistency": consistency},
        radio={"rate": 5.0, "range": 45.0, "jitter": 0.3, "loss": 0.0},
        duration=3.0,
    )


def directed_edges(sim: Simulation) -> set[tuple[int, int]]:
    return {(i, int(j)) for i, ids in enumerate(sim.fleet.neighbours) for j in ids}


def test_range_limited_gabriel_edges_are_consistent_by_geometry():
    # A witness inside the circle on diameter ij is closer to both i and j than |ij| <= range,
    # so both ends know it: the paper's PDT needs no consistency round.
    plain = Simulation(nearly_static("none", "pdt"))
    plain.run()
    edges = directed_edges(plain)
    assert edges and all((j, i) in edges for i, j in edges)


@pytest.mark.parametrize("kind", ["local_dt", "pdt_knn"])
def test_mutual_filter_leaves_exactly_the_symmetric_candidate_edges(kind):
    plain = Simulation(nearly_static("none", kind))
    plain.run()
    edges = directed_edges(plain)
    asymmetric = {(i, j) for i, j in edges if (j, i) not in edges}
    assert asymmetric, "the scenario must produce inconsistent edges to be a test"

    mutual = Simulation(nearly_static("mutual", kind))
    mutual.run()
    kept = directed_edges(mutual)
    assert all((j, i) in kept for i, j in kept)
    # What survives is what both ends select: the symmetric part of the unfiltered graph.
    assert kept == edges - asymmetric


def test_beacons_carry_the_candidate_list_and_its_cost():
    sim = Simulation(nearly_static("mutual", "local_dt"))
    strategy, broadcast = sim.neighbourhood, sim.channel.broadcast
    mismatches, listed = [], 0

    def spy(packet):
        nonlocal listed
        listed += len(packet.listed)
        if packet.listed != strategy.advertise(packet.src):
            mismatches.append(packet)
        broadcast(packet)

    sim.channel.broadcast = spy
    sim.run()
    assert listed > 0 and not mismatches
    for i in range(40):
        assert set(sim.fleet.neighbours_of(i).tolist()) <= set(strategy.advertise(i))
    assert listed_bytes(Packet(0, 0, 0.0, 0, 0, 0, 0, 0.0, (3, 4, 9))) == 1 + 4 * 3
    assert listed_bytes(Packet(0, 0, 0.0, 0, 0, 0, 0, 0.0)) == 0


def test_consistency_with_the_oracle_is_a_config_error():
    with pytest.raises(ValueError, match="consistent already"):
        scenario(neighbourhood={"kind": "dt", "consistency": "mutual"})


def test_mutual_deployment_still_converges():
    cfg = scenario(
        seed=2,
        robots={"count": 12, "placement": {"kind": "uniform", "box": [0, 0, 50, 50]}},
        neighbourhood={"kind": "pdt", "consistency": "mutual"},
        radio={"rate": 10.0, "range": 150.0},
        duration=60.0,
    )
    result = Simulation(cfg).run()
    assert result.summary["verdict"] == "converged"
    assert np.isfinite(result.summary["final_total_energy"])


def test_pdt_knn_defaults_to_the_mutual_elimination_and_a_sweep_keeps_it():
    from asyncmsn.experiments import expand

    assert scenario(neighbourhood={"kind": "pdt_knn"}).neighbourhood.consistency_in_use == "mutual"
    for kind in ("pdt", "local_dt", "dt", "all_in_range"):
        assert scenario(neighbourhood={"kind": kind}).neighbourhood.consistency_in_use == "none"
    explicit = scenario(neighbourhood={"kind": "pdt_knn", "consistency": "none"})
    assert explicit.neighbourhood.consistency_in_use == "none"
    # A base of another kind swept to pdt_knn gets pdt_knn's default, not the base's.
    (swept,) = expand(scenario(neighbourhood={"kind": "pdt"}), {"neighbourhood.kind": ["pdt_knn"]})
    assert swept.neighbourhood.consistency_in_use == "mutual"
    # And every edge the default pdt_knn keeps is used by both its ends.
    sim = Simulation(nearly_static(None, "pdt_knn"))
    sim.run()
    edges = directed_edges(sim)
    assert edges and all((j, i) in edges for i, j in edges)
