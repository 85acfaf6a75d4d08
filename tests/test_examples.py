"""Smoke tests: every shipped example config validates and the analysis notebooks run."""

import os
import runpy
import subprocess
import sys
from pathlib import Path

import pytest

from asyncmsn.config import load_config

ROOT = Path(__file__).resolve().parents[1]


SWEEPS = ROOT / "configs" / "sweeps"


@pytest.mark.parametrize(
    "path",
    [p for p in sorted((ROOT / "configs").glob("**/*.yaml")) if SWEEPS not in p.parents],
    ids=str,
)
def test_example_configs_validate(path):
    from asyncmsn.experiments.reproduce import is_study
    from asyncmsn.experiments.sweepfile import load_sweep

    # A paper study (configs/paper/fig09_seven_robots.yaml) is a sweep file.
    if is_study(path):
        assert load_sweep(path).points
    else:
        load_config(path)


@pytest.mark.parametrize("path", sorted(SWEEPS.glob("*.yaml")), ids=str)
def test_example_sweeps_validate(path):
    from asyncmsn.experiments.sweepfile import load_sweep

    assert load_sweep(path).points


def test_quickstart_notebook_runs(tmp_path, monkeypatch):
    source = (ROOT / "analysis" / "quickstart.py").read_text()
    source = source.replace("DURATION = 40.0", "DURATION = 6.0").replace(
        "OUT = None", f"OUT = {str(tmp_path / 'run')!r}"
    )
    script = tmp_path / "quickstart.py"
    script.write_text(source)
    runpy.run_path(str(script), run_name="__main__")
    assert (tmp_path / "run" / "summary.json").exists()


NOTEBOOK_TIMEOUT = 600  # seconds per cell (nbclient) or per script


def run_notebook(name: str, **env: str) -> str:
    """Execute ``analysis/<name>.py`` on its small sweep in a fresh process; say how.

    With the ``notebooks`` extra installed (``make test`` installs it) the jupytext file is
    converted to a notebook and executed by nbclient in a Jupyter kernel, working folder
    ``analysis/`` as when opened there; without it, it runs as a script. Either way a new
    interpreter, so the notebook can limit BLAS threads before numpy loads.
    """
    env = {**os.environ, "ASYNCMSN_NOTEBOOK_SMALL": "1", "OPENBLAS_NUM_THREADS": "1", **env}
    path = ROOT / "analysis" / f"{name}.py"
    try:
        import jupytext
        import nbclient
    except ImportError:
        subprocess.run([sys.executable, str(path)], env=env, check=True, timeout=NOTEBOOK_TIMEOUT)
        return "script"
    notebook = jupytext.read(path)
    client = nbclient.NotebookClient(
        notebook,
        timeout=NOTEBOOK_TIMEOUT,
        kernel_name="python3",
        resources={"metadata": {"path": str(path.parent)}},
    )
    client.execute(env=env)
    return "notebook"


TINY_RATE_SWEEP = """
base:
  duration: 8
  robots: {count: 8, placement: {kind: uniform, box: [0, 0, 40, 40]}}
  logging: {interval: 0.5}
sweep:
  grid:
    radio.rate: [1.0, 4.0]
  zip:
    - radio.latency: [0.0, 0.1]
      radio.loss: [0.0, 0.2]
"""


# 28 s: the stability sweep's theory is tested in test_stability_cli and test_stability_sim.
@pytest.mark.slow
def test_stability_notebook_runs_a_small_sweep(tmp_path):
    import pandas as pd

    from asyncmsn.experiments.batch import run_batch
    from asyncmsn.experiments.sweepfile import load_sweep

    rates = tmp_path / "rates.yaml"
    rates.write_text(TINY_RATE_SWEEP)
    assert run_batch(load_sweep(rates), tmp_path / "batch", progress=False).ok
    run_notebook(
        "stability_vs_rate",
        ASYNCMSN_NOTEBOOK_OUT=str(tmp_path),
        ASYNCMSN_BATCH=str(tmp_path / "batch"),
    )
    figures = ("hex_verdicts", "hex_contraction", "critical_rate_vs_latency", "dispersal")
    for name in (*figures, "timeout", "batch_vs_rate"):
        assert (tmp_path / f"{name}.png").exists(), name
    timeouts = pd.read_csv(tmp_path / "timeout_sweep.csv")
    assert timeouts.groupby("timeout")["radio.rate"].apply(list).to_dict() == {
        "1.5 s": [1.0, 4.0],
        "7.5 periods": [1.0, 4.0],
    }
    sweep = pd.read_csv(tmp_path / "hex_sweep.csv")
    exact = sweep[sweep["theory_exact"]]
    assert len(exact) >= 2
    # Where the theory is exact, measured and predicted sides of the boundary agree.
    assert ((exact["measured_contraction"] < 1) == (exact["theory_contraction"] < 1)).all()
    assert set(exact.loc[exact["theory_contraction"] < 1, "verdict"]) == {"converged"}
    # The collision trade-off: both reception rules beside the run without a MAC, per frame.
    assert (tmp_path / "collisions.png").exists()
    macs = pd.read_csv(tmp_path / "mac_sweep.csv")
    assert macs.groupby("frame_bytes")["model"].nunique().to_dict() == {2048: 3}
    aloha = macs[macs["model"] != "no MAC"]
    assert (aloha["collided_fraction"] > 0).all()


def test_failure_recovery_notebook_runs_a_small_batch(tmp_path):
    import pandas as pd

    batch = tmp_path / "batch"
    run_notebook("failure_recovery", ASYNCMSN_BATCH=str(batch), ASYNCMSN_NOTEBOOK_OUT=str(tmp_path))
    for name in ("recovery_vs_lost", "worst_run"):
        assert (tmp_path / f"{name}.png").exists(), name
    assert (batch / "sweep.yaml").exists() and (batch / "summary.parquet").exists()
    recovery = pd.read_csv(tmp_path / "recovery.csv")
    assert sorted(recovery["lost"]) == [1, 3]  # one crash episode per run, as swept
    assert (recovery["coverage_before"] > 0).all()
    # The survivors' graph is in one piece again before the run ends.
    assert recovery["time_to_reconnect"].notna().all()


# The longest default test (about 2.5 min on a busy 2-core machine). The default suite still
# runs reproduce() end to end on two paper configs (tests/test_reproduce_cli.py) and loads every
# paper config (tests/test_cli_errors.py::test_the_demo_and_the_examples_are_within_the_bound).
@pytest.mark.slow
def test_reproduce_paper_notebook_runs_every_paper_config(tmp_path):
    import pandas as pd

    batch = tmp_path / "batch"
    run_notebook("reproduce_paper", ASYNCMSN_BATCH=str(batch), ASYNCMSN_NOTEBOOK_OUT=str(tmp_path))
    names = sorted(path.stem for path in (ROOT / "configs" / "paper").glob("*.yaml"))
    assert names and sorted(p.stem for p in tmp_path.glob("*.png")) == names
    outcomes = pd.read_csv(tmp_path / "outcomes.csv").set_index("experiment")
    assert sorted(outcomes.index) == names
    measured = (tmp_path / "outcomes.md").read_text().split("## ")[1].splitlines()
    table = [line for line in measured if line.startswith("|")]
    assert "| final mean edge (m) |" in table[0] and len(table) == 2 + len(names)
    # Even shortened: the dense starts spread out, the sparse ones draw together.
    dispersal = outcomes.filter(like="fig11", axis=0)
    congregation = outcomes.filter(like="fig10", axis=0)
    assert (dispersal["final_coverage"] > dispersal["initial_coverage"]).all()
    assert (congregation["final_coverage"] < congregation["initial_coverage"]).all()
    assert outcomes.loc["fig14_failures", "lost"] == 4


# 22 s: every controller kind runs in test_controllers; this is the notebook around them.
@pytest.mark.slow
def test_controller_comparison_notebook_runs_a_small_grid(tmp_path):
    import itertools
    import json

    import pandas as pd

    batch = tmp_path / "batch"
    run_notebook(
        "controller_comparison", ASYNCMSN_BATCH=str(batch), ASYNCMSN_NOTEBOOK_OUT=str(tmp_path)
    )
    figures = ("coverage_vs_rate", "distance_vs_rate", "distance_vs_coverage", "verdicts")
    for name in (*figures, "final_deployments"):
        assert (tmp_path / f"{name}.png").exists(), name
    grid = json.loads((batch / "manifest.json").read_text())["sweep"]["file"]
    table = pd.read_csv(tmp_path / "comparison.csv")
    scenarios = ["dispersal", "corridor", "node_loss"]
    laws = ["spring", "lloyd", "repulsive"]
    points = set(itertools.product(scenarios, laws, grid["rates"], grid["losses"]))
    keys = ["scenario", "controller", "rate", "loss"]
    assert len(table) == len(points) * grid["replications"]
    assert set(table[keys].itertuples(index=False, name=None)) == points
    markdown = (tmp_path / "comparison.md").read_text().splitlines()
    assert markdown[0].startswith("| scenario |") and len(markdown) == 2 + len(table)
    assert table["coverage_percent"].between(0, 100, inclusive="right").all()
    # A path is at least as long as the straight line from its start to its end.
    assert (table["distance"] >= table["displacement"] * (1 - 1e-12)).all()
    assert (table["displacement"] > 0).all()
    # Beacons are time-triggered: the same seed sends the same messages whatever the law or
    # the loss (a run that stopped early on divergence sends fewer).
    full = table[table["end_time"] == table["duration"]]
    per_rate = full.groupby(["scenario", "rate", "replication"])["messages"]
    assert (per_rate.nunique() == 1).all()
    # Without crashes, each robot beacons every period stretched by at most ±jitter/2, so the
    # messages sent are robots × duration × rate within those bounds: lower rate, fewer.
    cfg = json.loads(next((batch / "runs").glob("*/manifest.json")).read_text())["config"]
    half = cfg["radio"]["jitter"] / 2
    intact = full[full["scenario"] != "node_loss"]
    robots, periods = intact["robots"], intact["duration"] * intact["rate"]
    assert (intact["messages"] >= robots * (periods / (1 + half) - 1)).all()
    assert (intact["messages"] <= robots * (periods / (1 - half) + 1)).all()
    by_point = ["scenario", "controller", "loss", "replication"]
    lowest = intact[intact["rate"] == min(grid["rates"])].set_index(by_point)["messages"]
    highest = intact[intact["rate"] == max(grid["rates"])].set_index(by_point)["messages"]
    assert len(lowest) and (lowest < highest).all()
    # The springs' dispersal at the grid's loss, with the timeout in seconds and in periods.
    timeouts = pd.read_csv(tmp_path / "timeout.csv")
    assert sorted(timeouts[["rate", "timeout"]].itertuples(index=False, name=None)) == sorted(
        itertools.product(grid["rates"], ["1.5 s", "7.5 periods"])
    )
    springs = table[(table["scenario"] == "dispersal") & (table["controller"] == "spring")]
    fixed = timeouts[timeouts["timeout"] == "1.5 s"].set_index("rate")["distance"]
    grid_rows = springs[springs["loss"] == max(grid["losses"])].set_index("rate")["distance"]
    pd.testing.assert_series_equal(fixed.sort_index(), grid_rows.sort_index(), check_names=False)
