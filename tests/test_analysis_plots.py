"""The analysis helpers of asyncmsn.plots: outcomes against known answers, figures drawn."""

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest

from asyncmsn import plots
from asyncmsn.simulation import run
from asyncmsn.testing import crash, msn_scenario


def _states(frames):
    rows = [
        dict(t=t, robot=i, x=x, y=y, alive=alive)
        for t, points, alive_mask in frames
        for i, ((x, y), alive) in enumerate(zip(points, alive_mask, strict=True))
    ]
    return pd.DataFrame(rows)


def test_mean_edge_length_of_a_triangle_and_a_square():
    triangle = np.array([[0.0, 0.0], [40.0, 0.0], [20.0, 20.0 * math.sqrt(3)]])
    assert plots.mean_edge_length(triangle) == pytest.approx(40.0)
    # A unit square has 4 sides and one diagonal in its Delaunay triangulation.
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    assert plots.mean_edge_length(square) == pytest.approx((4 + math.sqrt(2)) / 5)
    # Stopped robots are left out; fewer than two running robots have no edges.
    assert math.isnan(plots.mean_edge_length(triangle, alive=[True, False, False]))
    assert plots.mean_edge_length(triangle, alive=[True, True, False]) == pytest.approx(40.0)


def test_time_to_converge_is_the_start_of_the_final_rest():
    metrics = pd.DataFrame({"t": [0, 1, 2, 3, 4, 5], "max_speed": [0, 1, 0.01, 1, 0.01, 0.0]})
    assert plots.time_to_converge(metrics) == 4.0
    assert plots.time_to_converge(metrics, speed_tol=2.0) == 0.0
    moving = metrics.assign(max_speed=[0, 0, 0, 0, 0, 1.0])
    assert math.isnan(plots.time_to_converge(moving))
    assert math.isnan(plots.time_to_converge(metrics.iloc[:0]))


def test_run_outcomes_of_hand_made_tables():
    start = np.array([[0.0, 0.0], [10.0, 0.0], [5.0, 5.0]])
    end = np.array([[0.0, 0.0], [40.0, 0.0], [20.0, 20.0 * math.sqrt(3)]])
    states = _states([(0.0, start, [True] * 3), (10.0, end, [True] * 3)])
    metrics = pd.DataFrame(
        {
            "t": [0.0, 10.0],
            "total_energy": [5.0, 0.5],
            "max_speed": [1.0, 0.0],
            "coverage_area": [100.0, 300.0],
        }
    )
    row = plots.run_outcomes(states, metrics)
    assert row["final_mean_edge"] == pytest.approx(40.0)
    assert row["initial_mean_edge"] < row["final_mean_edge"]
    assert row["final_energy"] == 0.5
    assert (row["initial_coverage"], row["final_coverage"]) == (100.0, 300.0)
    assert row["time_to_converge"] == 10.0


@pytest.fixture(scope="module")
def crashed_run():
    cfg = msn_scenario(8, [crash(robots=[2], at=6.0)], duration=12.0)
    return run(cfg)


def test_paper_figure_draws_every_panel(crashed_run, tmp_path):
    states, metrics = crashed_run.tables["states"], crashed_run.tables["metrics"]
    fig = plots.paper_figure(states, metrics, title="crash", snapshots=[4.0], labels=["lost 0"])
    assert fig.axes[1].get_title().startswith("lost 0\nt = 4")
    # Initial, one snapshot, final on top; trajectories, energy, coverage below.
    assert len(fig.axes) == 6
    trajectories = fig.axes[3]
    assert len(trajectories.collections[0].get_segments()) == 8
    # The crashed robot ends as a cross in the trajectories and the final deployment.
    assert any(line.get_marker() == "x" for line in trajectories.lines)
    assert any(line.get_marker() == "x" for line in fig.axes[2].lines)
    assert not any(line.get_marker() == "x" for line in fig.axes[1].lines)
    fig.savefig(tmp_path / "paper.png")
    plt.close(fig)
    assert (tmp_path / "paper.png").stat().st_size > 0


def test_draw_against_averages_each_group():
    frame = pd.DataFrame({"lost": [1, 1, 2, 2, 2], "y": [1.0, 3.0, 4.0, np.nan, 6.0]})
    fig, ax = plt.subplots()
    plots.draw_against(ax, frame, "lost", "y")
    means = ax.containers[0].lines[0].get_ydata()
    plt.close(fig)
    assert list(means) == [2.0, 5.0]
