"""The command line reports bad input as ``FILE:LINE: key: message`` lines, exit status 2."""

import os
import re
import subprocess
import sys
import types
from pathlib import Path

import pytest

from asyncmsn import cli

ERROR_LINE = re.compile(r"^[^:\n]+:\d+: [^:\s]+: \S.*$")


def asyncmsn(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "asyncmsn", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=60,
    )


def assert_error_lines(proc: subprocess.CompletedProcess, expected: list[str]) -> None:
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    assert proc.stdout == ""
    lines = proc.stderr.splitlines()
    assert all(ERROR_LINE.match(line) for line in lines), lines
    assert [line.split(": ")[0:2] for line in lines] == [e.split(": ") for e in expected]


@pytest.fixture
def workdir(tmp_path: Path) -> Path:
    (tmp_path / "good.yaml").write_text("duration: 5\nradio:\n  rate: 2\n")
    (tmp_path / "malformed.yaml").write_text("radio:\n  rate: 2\n   loss: [0\n")
    (tmp_path / "misspelt.yaml").write_text("duration: 5\nradio:\n  range: 100\n  rat: 2\n")
    (tmp_path / "negative.yaml").write_text("radio:\n  rate: -1\n")
    (tmp_path / "several.yaml").write_text("duration: 0\nradio:\n  rate: -1\n  rat: 2\n")
    return tmp_path


def test_good_file(workdir):
    proc = asyncmsn("validate", "good.yaml", cwd=workdir)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == "good.yaml: ok\n"
    assert proc.stderr == ""


def test_malformed_file(workdir):
    proc = asyncmsn("validate", "malformed.yaml", cwd=workdir)
    assert_error_lines(proc, ["malformed.yaml:3: <yaml>"])


def test_misspelt_key(workdir):
    proc = asyncmsn("validate", "misspelt.yaml", cwd=workdir)
    assert_error_lines(proc, ["misspelt.yaml:4: radio.rat"])
    assert proc.stderr.strip().endswith("did you mean 'rate'?")


def test_negative_rate(workdir):
    proc = asyncmsn("validate", "negative.yaml", cwd=workdir)
    assert_error_lines(proc, ["negative.yaml:2: radio.rate"])
    assert "greater than 0" in proc.stderr


def test_one_line_per_error(workdir):
    proc = asyncmsn("validate", "several.yaml", cwd=workdir)
    assert_error_lines(
        proc,
        ["several.yaml:1: duration", "several.yaml:3: radio.rate", "several.yaml:4: radio.rat"],
    )


def test_missing_file(workdir):
    proc = asyncmsn("validate", "absent.yaml", cwd=workdir)
    assert_error_lines(proc, ["absent.yaml:1: <file>"])


def test_override_errors_and_seed(workdir):
    proc = asyncmsn(
        "validate", "good.yaml", "--set", "radio.rate=3", "--set", "radio.rat=3", cwd=workdir
    )
    assert_error_lines(proc, ["--set:2: radio.rat"])
    proc = asyncmsn("validate", "good.yaml", "--seed", "7", "--set", "radio.rate=3", cwd=workdir)
    assert proc.returncode == 0, proc.stderr


def snapshot(folder: Path) -> dict[str, tuple[bytes, int]]:
    return {
        str(p.relative_to(folder)): (p.read_bytes() if p.is_file() else b"", p.stat().st_mtime_ns)
        for p in sorted(folder.rglob("*"))
    }


def test_run_on_bad_config_leaves_out_folder_untouched(workdir):
    out = workdir / "out"
    out.mkdir()
    (out / "keep.txt").write_text("previous run\n")
    os.utime(out / "keep.txt", ns=(1_000_000_000, 1_000_000_000))
    before, folder_mtime = snapshot(out), out.stat().st_mtime_ns

    proc = asyncmsn("run", "negative.yaml", "--out", "out", cwd=workdir)
    assert_error_lines(proc, ["negative.yaml:2: radio.rate"])
    assert snapshot(out) == before
    assert out.stat().st_mtime_ns == folder_mtime


def test_run_on_bad_config_creates_no_default_folder(workdir):
    proc = asyncmsn("run", "misspelt.yaml", cwd=workdir)
    assert_error_lines(proc, ["misspelt.yaml:4: radio.rat"])
    assert not (workdir / "results").exists()
    proc = asyncmsn("run", "--set", "radio.rate=0", cwd=workdir)
    assert_error_lines(proc, ["--set:1: radio.rate"])
    assert not (workdir / "results").exists()


@pytest.mark.parametrize(
    "command",
    [
        ["run", "good.yaml"],
        ["batch", "sweep.yaml"],
        ["reproduce", "--configs", "."],
    ],
)
def test_an_out_that_is_a_file_fails_before_any_work_and_keeps_the_file(workdir, command):
    (workdir / "sweep.yaml").write_text("base: good.yaml\nsweep:\n  grid:\n    seed: [1, 2]\n")
    taken = workdir / "taken"
    taken.write_text("somebody's notes\n")
    proc = asyncmsn(*command, "--out", "taken", cwd=workdir)
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.splitlines() == [
        f"asyncmsn {command[0]}: --out taken: exists and is not a folder"
    ]
    assert taken.read_text() == "somebody's notes\n"
    assert sorted(p.name for p in workdir.iterdir() if p.is_dir()) == []


def test_reproduce_without_scenarios_writes_nothing(workdir):
    (workdir / "no_scenarios").mkdir()
    proc = asyncmsn("reproduce", "--configs", "no_scenarios", "--out", "figures", cwd=workdir)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert proc.stderr.splitlines() == [
        "asyncmsn reproduce: no_scenarios: no *.yaml scenario files"
    ]
    assert not (workdir / "figures").exists()


def test_animate_to_a_folder_or_under_a_file_fails_in_one_line(workdir):
    (workdir / "taken").write_text("notes\n")
    (workdir / "folder").mkdir()
    for out, message in [
        ("taken/run.gif", "--out taken: exists and is not a folder"),
        ("folder", "--out folder: is a folder; name a .gif or .mp4 file"),
    ]:
        proc = asyncmsn("animate", "some_run", "--out", out, cwd=workdir)
        assert proc.returncode == 2 and "Traceback" not in proc.stderr
        assert proc.stderr.splitlines() == [f"asyncmsn animate: {message}"]
    assert (workdir / "taken").read_text() == "notes\n"


def test_plot_missing_folder(workdir):
    proc = asyncmsn("plot", "no_such_run", cwd=workdir)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stderr.splitlines() == ["asyncmsn plot: no_such_run: no such run folder"]
    (workdir / "empty").mkdir()
    proc = asyncmsn("plot", "empty", cwd=workdir)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    expected = "asyncmsn plot: empty: not a run folder (no states.parquet)"
    assert proc.stderr.splitlines() == [expected]


# The simulation and plotting modules are someone else's; fakes pin down how the CLI uses them.


def test_run_calls_simulation_and_prints_summary(workdir, monkeypatch, capsys):
    calls = []
    summary = {
        "robots": 50,
        "packets": {"delivered": 9, "lost": 1},
        "final_kinetic_energy": 0.125,
        "broadcasts": 10,
        "verdict": "converged",
        "verdict_reason": "energy decayed",
    }

    def run_to_folder(cfg, out_dir):
        calls.append((cfg, Path(out_dir)))
        return types.SimpleNamespace(summary=summary)

    fake = types.ModuleType("asyncmsn.simulation")
    fake.run_to_folder = run_to_folder
    monkeypatch.setitem(sys.modules, "asyncmsn.simulation", fake)
    monkeypatch.chdir(workdir)

    assert cli.main(["run", "good.yaml", "--seed", "5", "--set", "radio.rate=4"]) == 0
    [(cfg, out_dir)] = calls
    assert (cfg.seed, cfg.radio.rate, cfg.duration) == (5, 4, 5)
    assert out_dir == Path("results") / "good"
    lines = capsys.readouterr().out.splitlines()
    assert lines[1:-1] == [
        "  verdict: converged (energy decayed)",
        "  final_kinetic_energy: 0.125",
        "  packets: delivered=9, lost=1",
        "  broadcasts: 10",
    ]
    assert str(out_dir) in lines[-1]

    assert cli.main(["run"]) == 0
    assert calls[-1][1] == Path("results") / "default"
    assert calls[-1][0].robots.count == 50


def test_run_prints_every_entry_of_an_unfamiliar_summary(monkeypatch, capsys):
    fake = types.ModuleType("asyncmsn.simulation")
    fake.run_to_folder = lambda cfg, out_dir: types.SimpleNamespace(summary={"a": 1.5, "b": True})
    monkeypatch.setitem(sys.modules, "asyncmsn.simulation", fake)
    assert cli.main(["run", "--out", "somewhere"]) == 0
    assert capsys.readouterr().out.splitlines()[1:-1] == ["  a: 1.5", "  b: true"]


def test_plot_prints_written_paths(workdir, monkeypatch, capsys):
    (workdir / "run1").mkdir()
    for name in ("states.parquet", "metrics.parquet", "summary.json"):
        (workdir / "run1" / name).write_text("")  # only their presence is checked here
    fake = types.ModuleType("asyncmsn.plots")
    fake.plot_run = lambda run_dir: [Path(run_dir) / "a.png", Path(run_dir) / "b.png"]
    monkeypatch.setitem(sys.modules, "asyncmsn.plots", fake)

    assert cli.main(["plot", str(workdir / "run1")]) == 0
    assert capsys.readouterr().out.splitlines() == [
        str(workdir / "run1" / "a.png"),
        str(workdir / "run1" / "b.png"),
    ]
