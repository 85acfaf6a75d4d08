"""``asyncmsn reproduce``: the paper's experiments as one resumable batch, every figure drawn."""

import shutil
from pathlib import Path

import pandas as pd

from asyncmsn import cli

PAPER = Path(__file__).resolve().parents[1] / "configs" / "paper"


def test_reproduce_draws_each_experiment_and_resumes(tmp_path, capsys):
    configs = tmp_path / "paper"
    configs.mkdir()
    for name in ("fig09_seven_robots", "fig13_corridor"):
        shutil.copy(PAPER / f"{name}.yaml", configs)
    out = tmp_path / "out"
    args = ["reproduce", "--configs", str(configs), "--out", str(out), "--scale", "0.05"]
    assert cli.main([*args, "--workers", "0"]) == 0
    assert "2 experiments" in capsys.readouterr().out
    assert sorted(p.name for p in out.glob("*.png")) == [
        "fig09_seven_robots.png",
        "fig13_corridor.png",
    ]
    outcomes = pd.read_csv(out / "outcomes.csv").set_index("experiment")
    assert outcomes.loc["fig09_seven_robots", "wall_contacts"] == 0
    assert (outcomes["duration"] == [90 * 0.05, 150 * 0.05]).all()
    table = (out / "outcomes.md").read_text().splitlines()
    assert len(table) == 4 and "| wall contacts |" in table[0]
    # A second call finds every run done and only redraws.
    runs = sorted((out / "batch" / "runs").iterdir())
    stamps = [(run / "summary.json").stat().st_mtime_ns for run in runs]
    assert cli.main([*args, "--workers", "0"]) == 0
    assert [(run / "summary.json").stat().st_mtime_ns for run in runs] == stamps


def test_reproduce_without_configs_is_a_one_line_error(tmp_path, capsys):
    status = cli.main(["reproduce", "--configs", str(tmp_path / "nowhere")])
    err = capsys.readouterr().err
    assert status == 2
    assert (
        err.strip()
        == f"asyncmsn reproduce: {tmp_path / 'nowhere'}: no such folder of scenario files"
    )
    (tmp_path / "empty").mkdir()
    assert (
        cli.main(["reproduce", "--configs", str(tmp_path / "empty"), "--out", str(tmp_path / "o")])
        == 2
    )
    assert "no *.yaml scenario files" in capsys.readouterr().err
