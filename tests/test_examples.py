"""Smoke tests: every shipped example config validates and the analysis scripts run."""

import runpy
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


def test_stability_notebook_runs_a_small_sweep(tmp_path):
    # In a fresh interpreter: the notebook limits BLAS to one thread before numpy loads
    # (its small eigenproblems are several times faster so), which this process cannot.
    import os
    import subprocess
    import sys

    import pandas as pd

    env = {**os.environ, "ASYNCMSN_NOTEBOOK_SMALL": "1", "ASYNCMSN_NOTEBOOK_OUT": str(tmp_path)}
    script = ROOT / "analysis" / "stability_vs_rate.py"
    subprocess.run([sys.executable, str(script)], env=env, check=True, timeout=600)
    for name in ("hex_verdicts", "hex_contraction", "critical_rate_vs_latency", "dispersal"):
        assert (tmp_path / f"{name}.png").exists(), name
    sweep = pd.read_csv(tmp_path / "hex_sweep.csv")
    exact = sweep[sweep["theory_exact"]]
    assert len(exact) >= 2
    # Where the theory is exact, measured and predicted sides of the boundary agree.
    assert ((exact["measured_contraction"] < 1) == (exact["theory_contraction"] < 1)).all()
    assert set(exact.loc[exact["theory_contraction"] < 1, "verdict"]) == {"converged"}
