"""``asyncmsn reproduce``: the paper's experiments as one resumable batch, every figure drawn."""

import shutil
from pathlib import Path

import pandas as pd
import pytest
import yaml

from asyncmsn import cli

PAPER = Path(__file__).resolve().parents[1] / "configs" / "paper"


# 23 s: the paper's experiments are checked one by one in test_paper.
@pytest.mark.slow
def test_reproduce_draws_each_experiment_and_resumes(tmp_path, capsys):
    configs = tmp_path / "paper"
    configs.mkdir()
    for name in ("fig13_corridor", "fig14_failures"):
        shutil.copy(PAPER / f"{name}.yaml", configs)
    # The Fig. 9 study over 3 of its 20 seeds (the full study takes a minute).
    study = yaml.safe_load((PAPER / "fig09_seven_robots.yaml").read_text())
    assert study["sweep"]["grid"]["seed"] == list(range(20))
    study["sweep"]["grid"]["seed"] = [7, 8, 9]
    (configs / "fig09_seven_robots.yaml").write_text(yaml.safe_dump(study))
    out = tmp_path / "out"
    args = ["reproduce", "--configs", str(configs), "--out", str(out), "--scale", "0.05"]
    assert cli.main([*args, "--workers", "0"]) == 0
    assert "3 experiments" in capsys.readouterr().out
    assert sorted(p.name for p in out.glob("*.png")) == [
        "fig09_seven_robots.png",
        "fig13_corridor.png",
        "fig14_failures.png",
    ]
    outcomes = pd.read_csv(out / "outcomes.csv").set_index("experiment")
    assert outcomes.loc["fig13_corridor", "wall_contacts"] >= 0
    assert (outcomes["duration"] == [150 * 0.05, 600 * 0.05, 200 * 0.05]).all()
    # Fig. 9 is a study: every start with each kind, counted, in one row and its own table.
    assert outcomes.loc["fig09_seven_robots", "seeds"] == 3
    assert outcomes.loc["fig09_seven_robots", "neighbourhood"] == "dt, pdt"
    runs = sorted((out / "batch" / "runs").iterdir())
    assert len(runs) == 6 + 2
    text = (out / "outcomes.md").read_text()
    sections = text.split("## ")[1:]
    assert [s.splitlines()[0] for s in sections] == [
        "Measured outcomes",
        "fig09_seven_robots: starts reaching V ≈ 0 (final potential energy below 0.001 m²/s²)",
        "The paper's claims",
    ]
    measured = [line for line in sections[0].splitlines() if line.startswith("|")]
    assert len(measured) == 2 + 3 and "| wall contacts |" in measured[0]
    study = [
        line
        for line in sections[1].splitlines()
        if line.startswith("| dt") or line.startswith("| pdt")
    ]
    assert len(study) == 2 and all("| 3 |" in line for line in study)
    claims = [line for line in sections[2].splitlines() if line.startswith("| Fig")]
    assert [line.split(" | ")[1] for line in claims] == list(outcomes.index)
    assert all(line.split(" | ")[3] in ("yes", "partly", "no") for line in claims)
    # Fig. 14 reports the coverage lost and regained after each of its three losses.
    recovery = outcomes.loc["fig14_failures", "recovery"]
    assert [part.split(" at ")[0] for part in recovery.split("; ")] == [
        "lost 1",
        "lost 2",
        "lost 4",
    ]
    assert recovery.count("regained") == 3
    # A second call finds every run done and only redraws.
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
