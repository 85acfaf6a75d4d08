"""analysis/collision_tradeoff.py runs its small sweep and states the best rates."""

import pandas as pd
from test_examples import run_notebook


def test_collision_tradeoff_notebook_runs_a_small_sweep(tmp_path):
    run_notebook("collision_tradeoff", ASYNCMSN_NOTEBOOK_OUT=str(tmp_path))
    assert (tmp_path / "tradeoff.png").exists()
    sweep = pd.read_csv(tmp_path / "sweep.csv")
    assert set(sweep["reception"]) == {"sinr", "collision"}
    assert (sweep["per_link_per_s"] <= sweep["rate"] + 1e-9).all()  # at most every beacon
    # At equal load, SINR reception delivers at least what the all-or-nothing rule does.
    pivot = sweep.pivot_table(index=["mac", "rate"], columns="reception", values="per_link_per_s")
    assert (pivot["sinr"] >= pivot["collision"]).all()
