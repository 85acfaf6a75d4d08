"""The figures show what the robots did: the graph in use, faults, energy, shared scales."""

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest

from asyncmsn import plots
from asyncmsn.geometry import delaunay_edges
from asyncmsn.recording.replay import split_edges
from asyncmsn.simulation import Simulation, default_coverage_box, run
from asyncmsn.testing import crash, msn_scenario
from tests.helpers import scenario


def _segments(ax, style) -> list[np.ndarray]:
    """The segments of every LineCollection of ``ax`` drawn in ``style``'s colour."""
    colour = matplotlib.colors.to_rgba(style["colors"])
    found = []
    for collection in ax.collections:
        if isinstance(collection, matplotlib.collections.LineCollection):
            colours = collection.get_edgecolor()
            if len(colours) and np.allclose(colours[0], colour):
                found += list(collection.get_segments())
    return found


def _sparse_pdt():
    # 20 robots spread over 600 m with a 150 m radio: the global DT has edges far longer
    # than anything a robot hears, pdt never uses them.
    return scenario(
        seed=3,
        robots={"count": 20, "placement": {"kind": "uniform", "box": [0, 0, 600, 600]}},
        neighbourhood={"kind": "pdt"},
        radio={"range": 150.0, "rate": 5.0, "jitter": 0.0, "loss": 0.0},
        logging={"interval": 0.5},
        duration=4.0,
    )


@pytest.fixture(scope="module")
def sparse():
    sim = Simulation(_sparse_pdt())
    return sim, sim.run()


def test_deployment_draws_the_edges_the_robots_use_not_the_global_dt(sparse):
    sim, result = sparse
    states, topology = result.tables["states"], result.tables["topology"]
    graph = plots.UsedGraph.of_run(result.config, topology)
    fig, ax = plt.subplots()
    end = float(states["t"].max())
    plots.draw_snapshot(ax, states, end, graph=graph)
    drawn = _segments(ax, plots.EDGE_STYLE) + _segments(ax, plots.ONE_SIDED_STYLE)
    plt.close(fig)
    lengths = [float(np.linalg.norm(a - b)) for a, b in drawn]
    assert drawn and max(lengths) <= 150.0 + 1e-9
    # The old figure (the DT of the final positions) has edges beyond the radio's range.
    final = result.final_positions
    dt = np.asarray(delaunay_edges(final)).reshape(-1, 2)
    assert np.linalg.norm(final[dt[:, 0]] - final[dt[:, 1]], axis=1).max() > 200.0
    # What is drawn is each robot's neighbour set at the end, replayed from the table.
    adjacency = np.zeros((20, 20), dtype=bool)
    for i, ids in enumerate(sim.fleet.neighbours):
        adjacency[i, np.asarray(ids, dtype=int)] = True
    mutual, one_sided = split_edges(adjacency, sim.kin.alive)
    replayed = graph.edges(math.inf, final, sim.kin.alive)
    assert np.array_equal(replayed[0], mutual) and np.array_equal(replayed[1], one_sided)


def test_one_sided_edges_are_dashed_and_mutual_ones_solid():
    # A one-sided pdt_knn graph: robot 0 ranks 1 among its closest, 1 does not rank 0.
    positions = np.array([[0.0, 0.0], [40.0, 0.0], [80.0, 0.0]])
    topology = pd.DataFrame(
        dict(
            t=[0.1, 0.1, 0.1],
            robot=[0, 1, 2],
            neighbour=[1, 2, 1],
            event=["gained", "gained", "gained"],
        )
    )
    graph = plots.UsedGraph(topology, "pdt_knn")
    mutual, one_sided = graph.edges(1.0, positions, np.ones(3, bool))
    assert mutual.tolist() == [[1, 2]] and one_sided.tolist() == [[0, 1]]
    fig, ax = plt.subplots()
    plots.draw_deployment(ax, positions, edges=mutual, one_sided=one_sided)
    dashed = _segments(ax, plots.ONE_SIDED_STYLE)
    solid = _segments(ax, plots.EDGE_STYLE)
    plt.close(fig)
    assert [s.tolist() for s in dashed] == [[[0.0, 0.0], [40.0, 0.0]]]
    assert [s.tolist() for s in solid] == [[[40.0, 0.0], [80.0, 0.0]]]
    # The mean edge is of that graph (40 m), not of the triangulation.
    assert plots.mean_edge_length(positions, edges=np.concatenate([mutual, one_sided])) == 40.0


def test_without_a_topology_table_only_dt_draws_a_triangulation():
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    alive = np.ones(4, bool)
    mutual, _ = plots.UsedGraph(None, "dt").edges(0.0, square, alive)
    assert len(mutual) == 5
    mutual, one_sided = plots.UsedGraph(None, "pdt").edges(0.0, square, alive)
    assert len(mutual) == len(one_sided) == 0
    assert plots.UsedGraph(None, "pdt").label() == "graph not logged"


def test_outcomes_judge_the_used_graph_from_its_first_complete_sample(sparse):
    _, result = sparse
    states, metrics = result.tables["states"], result.tables["metrics"]
    graph = plots.UsedGraph.of_run(result.config, result.tables["topology"])
    row = plots.run_outcomes(states, metrics, graph=graph)
    dt_row = plots.run_outcomes(states, metrics)
    # Springs only join robots in range: the used graph's mean edge is under the range,
    # the triangulation's (every robot joined to the far ones) far above it.
    assert row["final_mean_edge"] < 150.0 < dt_row["final_mean_edge"]
    # At t = 0 nobody has heard anyone: the initial graph is taken one beacon period later.
    assert graph.start(states["t"].unique()) == pytest.approx(0.5)
    assert np.isfinite(row["initial_mean_edge"])


@pytest.fixture(scope="module")
def crashed():
    return run(msn_scenario(8, [crash(robots=[2], at=6.0)], duration=12.0))


def test_time_series_mark_the_faults_and_start_at_the_first_informative_sample(crashed):
    states, metrics = crashed.tables["states"], crashed.tables["metrics"]
    assert metrics["total_energy"].iloc[0] == 0.0  # t = 0: no springs yet
    graph = plots.UsedGraph.of_run(crashed.config, crashed.tables["topology"])
    fig = plots.paper_figure(states, metrics, graph=graph, faults=crashed.tables["faults"])
    energy, coverage = fig.axes[-2], fig.axes[-1]
    for ax in (energy, coverage):
        marks = [line for line in ax.lines if line.get_xdata()[0] == 6.0]
        assert marks and all(line.get_linestyle() == ":" for line in marks)
        assert any(text.get_text() == "crash 2" for text in ax.texts)
    curves = [line for line in energy.lines if line.get_label() == "total energy"]
    first = float(np.asarray(curves[0].get_xdata())[0])
    assert first == float(metrics.loc[metrics["total_energy"] > 0, "t"].iloc[0]) > 0.0
    # No curve is drawn at the floor: the axis is the run's, not 1e-12.
    assert energy.get_ylim()[0] > 1e-6
    # Every map panel (deployments and trajectories) shares one scale.
    maps = fig.axes[:-2]
    assert len(maps) == 3 and len({(ax.get_xlim(), ax.get_ylim()) for ax in maps}) == 1
    assert not [ax for ax in fig.axes if not ax.has_data()]
    plt.close(fig)


def test_formation_figure_shades_the_swept_area_of_the_metric_and_draws_the_path():
    cfg = scenario(
        robots={
            "count": 3,
            "placement": {"kind": "explicit", "positions": [[0, 0], [40, 0], [20, 34.641]]},
        },
        controller={"reference": {"waypoints": [[0, 0], [60, 0]], "speed": 4.0, "start": 1.0}},
        radio={"rate": 5.0, "jitter": 0.0, "loss": 0.0},
        logging={"interval": 0.5},
        duration=12.0,
    )
    result = run(cfg)
    states, metrics = result.tables["states"], result.tables["metrics"]
    raster = plots.swept_raster(states, cfg.coverage.sensing_radius, cfg.coverage.swept_cell)
    assert raster.area == pytest.approx(result.summary["final_swept_area"], rel=1e-12)
    graph = plots.UsedGraph.of_run(cfg, result.tables["topology"])
    fig = plots.formation_figure(cfg, states, metrics, graph)
    ax = fig.axes[0]
    path = [line for line in ax.lines if line.get_label() == "reference path"]
    assert path and np.array_equal(np.column_stack(path[0].get_data()), [[0, 0], [60, 0]])
    (image,) = ax.images
    shaded = np.ma.count(image.get_array())
    assert shaded * cfg.coverage.swept_cell**2 == pytest.approx(raster.area)
    plt.close(fig)


def test_default_coverage_region_leaves_room_for_the_dispersal():
    # 50 robots in a 60 m square (the demo): the old default, the start padded by c, was
    # 140 m square and covered 100 % at once. The default holds a lattice of the 50 at c.
    rng = np.random.default_rng(0)
    start = rng.uniform(0, 60, size=(50, 2))
    box = default_coverage_box(start, 40.0, 30.0)
    side = math.sqrt(50 * math.sqrt(3) / 2) * 40.0 + 60.0
    assert box[2] - box[0] == pytest.approx(side) and box[3] - box[1] == pytest.approx(side)
    centre = (start.min(axis=0) + start.max(axis=0)) / 2
    assert np.allclose([(box[0] + box[2]) / 2, (box[1] + box[3]) / 2], centre)
    # A sparse start is held padded by c (a congregation shrinks within it).
    sparse = rng.uniform(0, 500, size=(50, 2))
    box = default_coverage_box(sparse, 40.0, 30.0)
    assert box[0] == pytest.approx(sparse[:, 0].min() - 40) and box[3] == pytest.approx(
        sparse[:, 1].max() + 40
    )


def test_summary_states_coverage_against_its_region():
    from asyncmsn.cli import _summary_lines

    cfg = scenario(
        robots={"count": 12, "placement": {"kind": "uniform", "box": [0, 0, 20, 20]}},
        radio={"rate": 5.0},
        duration=6.0,
    )
    summary = run(cfg).summary
    assert summary["coverage_region_source"] == "default"
    fraction = summary["final_coverage_area"] / summary["coverage_region_area"]
    assert summary["final_coverage_fraction"] == pytest.approx(fraction)
    assert 0.0 < fraction < 1.0  # not saturated by a region built from the start alone
    (line,) = [line for line in _summary_lines(summary) if line.startswith("coverage:")]
    assert f"{100 * fraction:.1f} %" in line and "default region" in line
    chosen = run(cfg.model_copy(update={"coverage": cfg.coverage.model_copy(
        update={"region": (-50.0, -50.0, 70.0, 70.0)})})).summary  # fmt: skip
    assert chosen["coverage_region_source"] == "coverage.region"
    assert chosen["coverage_region_area"] == pytest.approx(120.0**2)
