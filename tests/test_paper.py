"""The paper's experiments (``configs/paper``): each config's qualitative claim holds.

The dispersal / congregation claims are checked on shortened runs by the reproduce notebook
(tests/test_examples.py); here the claims that need the full run or the world.
"""

from pathlib import Path

import numpy as np
import pytest

from asyncmsn.config import load_config
from asyncmsn.geometry.coverage import mean_centroid_distance, network_region
from asyncmsn.metrics import used_edges
from asyncmsn.simulation import Simulation
from asyncmsn.world.world import World

PAPER = Path(__file__).resolve().parents[1] / "configs" / "paper"


def _paper(name: str, **overrides):
    cfg = load_config(PAPER / f"{name}.yaml")
    return cfg.model_copy(update=overrides) if overrides else cfg


def _fig09_starts():
    """The Fig. 9 study's runs (a sweep file): ``{(kind, seed): config}``."""
    from asyncmsn.experiments.sweepfile import load_sweep

    study = load_sweep(PAPER / "fig09_seven_robots.yaml")
    return {(p.config.neighbourhood.kind, p.config.seed): p.config for p in study.points}


def _connected(n_alive_ids, edges) -> bool:
    import networkx as nx

    graph = nx.Graph()
    graph.add_nodes_from(n_alive_ids)
    graph.add_edges_from(map(tuple, edges))
    return nx.is_connected(graph)


def test_corridor_robots_stay_inside_pass_no_wall_and_spread_along_it():
    cfg = _paper("fig13_corridor", duration=60.0)
    result = Simulation(cfg).run()
    states = result.tables["states"]
    world = World.from_config(cfg.world)
    assert world.free(states[["x", "y"]].to_numpy()).all()
    first, last = states[states.t == 0], states[states.t == states.t.max()]
    assert np.ptp(last.x) > 1.8 * np.ptp(first.x)
    # Sliding along a wall is allowed, passing it is not: the robots that touched one did
    # so from the inside (all samples are inside, checked above), and every touch counted.
    assert result.summary["wall_contacts"] >= result.summary["robots_that_touched_walls"]


@pytest.mark.slow
def test_corridor_full_run_spreads_along_the_corridor_and_comes_to_rest():
    cfg = _paper("fig13_corridor")
    result = Simulation(cfg).run()
    states = result.tables["states"]
    assert World.from_config(cfg.world).free(states[["x", "y"]].to_numpy()).all()
    last = states[states.t == states.t.max()]
    assert np.ptp(last.x) > 2.5 * np.ptp(states[states.t == 0].x)
    # At 150 s (the old duration) the robots were still spreading; the run lasts until
    # they are at rest, with time to spare.
    at_rest = result.summary["time_to_converge"]
    assert at_rest is not None and at_rest < 0.9 * cfg.duration


def _centroid_path(cfg):
    states = Simulation(cfg).run().tables["states"]
    return states.groupby("t")[["x", "y"]].mean()


@pytest.mark.slow
def test_pdt_knn_one_sided_springs_drift_and_the_default_comes_to_rest():
    # Fig. 11 (d): a one-sided spring pushes one end only, so the springs' forces no longer
    # sum to zero and the centroid, which damping alone would hold still, wanders. The
    # mutual elimination (pdt_knn's default) keeps only edges both ends use.
    cfg = _paper("fig11_disperse_pdt_knn", duration=120.0)
    assert cfg.neighbourhood.consistency_in_use == "mutual"
    one_sided = cfg.neighbourhood.model_copy(update={"consistency": "none"})
    drifting = _centroid_path(cfg.model_copy(update={"neighbourhood": one_sided}))
    default = _centroid_path(cfg)

    def moved(path, t0, t1):
        return float(np.linalg.norm(path.loc[t1] - path.loc[t0]))

    # Measured: 0.80, 0.39, 1.77 m over 30-60, 60-90, 90-120 s one-sided; 0.01 m and then
    # 1e-14 m with the default (at rest from 101 s).
    assert min(moved(drifting, 30, 60), moved(drifting, 90, 120)) > 0.3
    assert moved(default, 30, 60) < 0.05 and moved(default, 90, 120) < 1e-6


def test_relaxed_dispersal_is_nearly_centroidal():
    # Fig. 11 with pdt, full length: the network at rest covers its region almost like a
    # centroidal Voronoi configuration; its region is its hull grown by half the spacing.
    cfg = _paper("fig11_disperse_pdt")
    result = Simulation(cfg).run()
    assert result.summary["verdict"] == "converged"
    final = result.final_positions
    c = cfg.controller.c
    distance = mean_centroid_distance(final, network_region(final, c / 2))
    assert distance < 0.1 * c
    # The start is far from it: the claim is about the deployment, not the metric.
    start = result.initial_positions
    assert mean_centroid_distance(start, network_region(start, c / 2)) > 2 * distance


def test_after_crashes_nobody_keeps_a_crashed_neighbour_and_the_survivors_reconnect():
    cfg = _paper("fig14_failures")
    sim = Simulation(cfg)
    result = sim.run()
    timeout = cfg.radio.neighbour_timeout_seconds
    period = 1.0 / cfg.radio.rate
    topology = result.tables["topology"]
    crashed = {r for f in cfg.faults for r in f.robots}
    for fault in cfg.faults:
        for wreck in fault.robots:
            edges = topology[topology.neighbour == wreck]
            before, after = edges[edges.t <= fault.at], edges[edges.t > fault.at]
            # Nobody gains the wreck after it crashed...
            assert not (after.event == "gained").any()
            # ...and every survivor that had it loses it within the timeout (plus the period
            # at which a robot that hears nothing checks its table).
            last_event = before.groupby("robot").event.last()
            had_it = set(last_event[last_event == "gained"].index) - crashed
            lost = after[after.event == "lost"]
            assert set(lost.robot) >= had_it
            assert (lost.t <= fault.at + timeout + period + 1e-9).all()
    for i in np.flatnonzero(sim.kin.alive):
        assert not set(sim.fleet.neighbours_of(i).tolist()) & crashed
        assert not set(sim.fleet.tables.ids_of(i).tolist()) & crashed
    alive = np.flatnonzero(sim.kin.alive)
    assert _connected(alive.tolist(), used_edges(sim.fleet.neighbours, sim.kin.alive))


def test_seven_robots_relax_their_springs_towards_c():
    # Fig. 9: from a random start closer than c, every Delaunay edge relaxes towards c and
    # the group comes to rest covering more than at the start.
    from asyncmsn.plots import UsedGraph, run_outcomes

    cfg = _fig09_starts()[("dt", 9)]
    result = Simulation(cfg).run()
    graph = UsedGraph.of_run(cfg, result.tables["topology"])
    outcomes = run_outcomes(result.tables["states"], result.tables["metrics"], graph=graph)
    c = cfg.controller.c
    assert result.summary["verdict"] == "converged"
    assert abs(outcomes["final_mean_edge"] - c) < 0.05 * c
    assert abs(outcomes["initial_mean_edge"] - c) > 0.2 * c
    assert outcomes["final_coverage"] > 1.5 * outcomes["initial_coverage"]


@pytest.mark.slow
def test_gabriel_edges_free_random_starts_from_the_frustrated_minima_of_dt():
    # The reference implementation's figures (k = 0.25, c = 40, seven robots): with dt the
    # long convex-hull edges often leave the group in a frustrated local minimum at rest
    # (energy 12.9 or 86.6); with pdt 17 of 20 random starts reach energy 0, every edge at c.
    starts = _fig09_starts()
    assert sorted(starts) == [(kind, seed) for kind in ("dt", "pdt") for seed in range(20)]
    c = starts[("dt", 0)].controller.c
    zero, frustrated = {}, {}
    for kind in ("dt", "pdt"):
        energies = []
        for seed in range(20):
            result = Simulation(starts[(kind, seed)]).run()
            assert result.summary["verdict"] == "converged"  # at rest, minimum or not
            energy = result.summary["final_potential_energy"]
            if energy < 1e-3:
                p, edges = result.final_positions, result.final_edges
                lengths = np.linalg.norm(p[edges[:, 0]] - p[edges[:, 1]], axis=1)
                assert np.abs(lengths - c).max() < 1e-2
            energies.append(energy)
        energies = np.array(energies)
        zero[kind] = int((energies < 1e-3).sum())
        frustrated[kind] = energies[energies >= 1e-3]
    assert zero["pdt"] >= 15  # the reference: 17 of 20
    assert zero["dt"] <= 10 and len(frustrated["dt"]) >= 10  # "often"
    # The frustrated minima are the reference's two.
    for energy in (*frustrated["dt"], *frustrated["pdt"]):
        assert min(abs(energy - 12.9), abs(energy - 86.6)) < 0.05, energy
