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


def asyncmsn(*args: str, cwd: Path, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "asyncmsn", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=timeout,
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

    def run_to_folder(cfg, out_dir, progress=None, picture=True):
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
    fake.run_to_folder = lambda cfg, out_dir, progress=None, picture=True: types.SimpleNamespace(
        summary={"a": 1.5, "b": True}
    )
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


# --- first contact: bad input that used to hang, run silently or eat memory ---------------


def _main(capsys, *args: str) -> tuple[int, str, str]:
    status = cli.main(list(args))
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def _one_line(err: str) -> str:
    lines = err.splitlines()
    assert len(lines) == 1, lines
    assert "Traceback" not in err
    return lines[0]


def billion_laughs(levels: int = 9) -> str:
    lines = ["a0: &a0 [1, 1, 1, 1, 1, 1, 1, 1, 1]"]
    for i in range(1, levels + 1):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]")
    return "\n".join([*lines, "radio:", f"  rate: *a{levels}", ""])


def test_a_yaml_alias_bomb_is_refused_at_once(tmp_path):
    # 541 bytes that expand 9x per level: this ran out of memory after 112 s.
    (tmp_path / "bomb.yaml").write_text(billion_laughs())
    proc = subprocess.run(
        [sys.executable, "-m", "asyncmsn", "run", "bomb.yaml", "--out", "out"],
        cwd=tmp_path, capture_output=True, text=True, timeout=30,
    )  # fmt: skip
    assert proc.returncode == 2
    line = _one_line(proc.stderr)
    assert line.startswith("bomb.yaml:1: <yaml>: aliases expand the file by 8,335,593,937 nodes")
    assert not (tmp_path / "out").exists()


def test_a_few_aliases_are_fine(tmp_path):
    (tmp_path / "ok.yaml").write_text(
        "box: &box [0, 0, 50, 50]\nrobots:\n  placement: {kind: uniform, box: *box}\n"
        "coverage:\n  region: *box\n"
    )
    proc = asyncmsn("validate", "ok.yaml", cwd=tmp_path)
    assert "<yaml>" not in proc.stderr  # the unknown key 'box' is the only problem
    assert proc.stderr.strip() == "ok.yaml:1: box: unknown key 'box'"


@pytest.mark.parametrize("command", ["run", "validate"])
def test_an_empty_file_is_an_error_pointing_to_the_embedded_default(tmp_path, capsys, command):
    (tmp_path / "empty.yaml").write_text("# nothing yet\n")
    out = tmp_path / "out"
    extra = ["--out", str(out)] if command == "run" else []
    status, stdout, err = _main(capsys, command, str(tmp_path / "empty.yaml"), *extra)
    assert status == 2 and stdout == ""
    assert _one_line(err).endswith(
        "empty.yaml:1: <root>: the file is empty (no settings); "
        "run without CONFIG for the embedded default scenario"
    )
    assert not out.exists()


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("radio:\n  rate: true\n", "f.yaml:2: radio.rate: Input should be a valid number (got true)"),  # noqa: E501
        ('duration: "5"\n', 'f.yaml:1: duration: Input should be a valid number (got "5")'),
        ("robots:\n  count: '7'\n", 'f.yaml:2: robots.count: Input should be a valid integer (got "7")'),  # noqa: E501
        (
            "robots:\n  placement: {box: [0, 0, true, 50]}\n",
            "f.yaml:2: robots.placement.box.2: Input should be a valid number (got true)",
        ),
        (
            "faults:\n  - {kind: crash, robots: [1], at: '3'}\n",
            'f.yaml:2: faults.0.at: Input should be a valid number (got "3")',
        ),
        # radio.loss is validated by hand (radio_models._validate_loss), outside the models.
        ("radio:\n  loss: true\n", "f.yaml:2: radio.loss: Input should be a valid number (got true)"),  # noqa: E501
        (
            "radio:\n  loss: [0.1, true]\n",
            "f.yaml:2: radio.loss.1: Input should be a valid number (got true)",
        ),
        (
            "radio:\n  loss: {kind: shadowing, sigma_db: true}\n",
            "f.yaml:2: radio.loss.sigma_db: Input should be a valid number (got true)",
        ),
        (
            "radio:\n  loss: [{kind: shadowing, sigma_db: '3'}]\n",
            'f.yaml:2: radio.loss.0.sigma_db: Input should be a valid number (got "3")',
        ),
    ],
)  # fmt: skip
def test_numbers_are_strict_no_booleans_no_strings(tmp_path, capsys, text, expected):
    (tmp_path / "f.yaml").write_text(text)
    status, _, err = _main(capsys, "validate", str(tmp_path / "f.yaml"))
    assert status == 2
    assert _one_line(err) == str(tmp_path / expected)


def test_numbers_in_exponent_form_are_numbers(tmp_path, capsys):
    # YAML 1.1 (PyYAML) reads 1e3 as a string; strict numbers would then refuse it.
    (tmp_path / "f.yaml").write_text("duration: 2e1\nradio:\n  rate: 1E1\n  latency: 5e-3\n")
    assert _main(capsys, "validate", str(tmp_path / "f.yaml"))[0] == 0
    from asyncmsn.config import load_config

    cfg = load_config(tmp_path / "f.yaml", ["radio.range=1.5e2"])
    assert (cfg.duration, cfg.radio.rate, cfg.radio.latency.value) == (20.0, 10.0, 0.005)
    assert cfg.radio.range == 150.0


def test_a_boolean_override_for_a_number_is_refused(capsys):
    status, _, err = _main(capsys, "validate", "--set", "radio.rate=true", str(ROOT_DEFAULT))
    assert status == 2
    assert _one_line(err) == "--set:1: radio.rate: Input should be a valid number (got true)"


ROOT_DEFAULT = Path(__file__).resolve().parents[1] / "asyncmsn" / "scenarios" / "default.yaml"


@pytest.mark.parametrize(
    ("override", "estimate"),
    [
        ("radio.rate=1e12", "about 6e+15 events: 6e+15 beacons (50 robots × 1e+12 Hz × 120 s)"),
        ("duration=1e308", "about inf events: inf beacons (50 robots × 5 Hz × 1e+308 s)"),
        ("logging.interval=1e-9", "about 6e+12 state rows (50 robots × 120 s / logging.interval"),
    ],
)
def test_absurd_work_is_refused_with_the_estimate_and_how_to_allow_it(
    tmp_path, capsys, override, estimate
):
    out = tmp_path / "out"
    status, stdout, err = _main(capsys, "run", "--set", override, "--out", str(out))
    assert status == 2 and stdout == ""
    line = _one_line(err)
    assert line.startswith(f"asyncmsn run: default scenario: too much work for one run: {estimate}")
    assert line.endswith("allowed; pass --allow-long to run it anyway")
    assert not out.exists()
    # validate says so too, and --allow-long lets it through.
    assert _main(capsys, "validate", str(ROOT_DEFAULT), "--set", override)[0] == 2
    assert _main(capsys, "validate", str(ROOT_DEFAULT), "--set", override, "--allow-long")[0] == 0


def test_the_work_estimate_counts_what_scales_with_the_settings():
    from asyncmsn.config import load_config
    from asyncmsn.config.work import estimate

    cfg = load_config(ROOT_DEFAULT, ["controller.hold=neighbours", "controller.control_rate=20"])
    work = estimate(cfg)
    assert work.beacons == 50 * 5 * 120
    assert work.control_ticks == 50 * 20 * 120
    assert work.sensing == 0 and work.heading_steps == 0
    assert work.state_rows == 50 * (120 / cfg.logging.interval + 1)
    assert work.events == work.beacons + work.control_ticks


def test_the_demo_and_the_examples_are_within_the_bound():
    from asyncmsn.config import load_config
    from asyncmsn.config.work import refusal

    configs = Path(__file__).resolve().parents[1] / "configs"
    for path in [ROOT_DEFAULT, *sorted(configs.rglob("*.yaml"))]:
        if {"sweep", "base"} & cli.top_level_keys(path):
            continue
        assert refusal(load_config(path)) is None, path


def test_validate_checks_every_point_of_a_sweep_file(tmp_path, capsys):
    (tmp_path / "sweep.yaml").write_text(
        "base: {duration: 1, robots: {count: 3}}\nsweep:\n  grid:\n    radio.rate: [1, 2]\n"
    )
    status, stdout, _ = _main(capsys, "validate", str(tmp_path / "sweep.yaml"))
    assert (status, stdout) == (0, f"{tmp_path / 'sweep.yaml'}: ok (2 runs)\n")
    (tmp_path / "bad.yaml").write_text(
        "base: {duration: 1, robots: {count: 3}}\nsweep:\n  grid:\n    radio.rate: [1, -2]\n"
    )
    status, _, err = _main(capsys, "validate", str(tmp_path / "bad.yaml"))
    assert status == 2
    assert _one_line(err).startswith(f"{tmp_path / 'bad.yaml'}:4: radio.rate: ")
    (tmp_path / "long.yaml").write_text(
        "base: {duration: 1, robots: {count: 3}}\nsweep:\n  grid:\n    radio.rate: [1, 1e12]\n"
    )
    status, _, err = _main(capsys, "validate", str(tmp_path / "long.yaml"))
    assert status == 2
    assert "point 1 (radio.rate=1e+12): too much work" in _one_line(err)


def _closed_port() -> int:
    import socket

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]  # nothing listens there once closed


def test_an_unreachable_dask_scheduler_is_one_line_and_leaves_no_folder(tmp_path, capsys):
    (tmp_path / "sweep.yaml").write_text(
        "base: {duration: 1, robots: {count: 3}}\nsweep:\n  grid:\n    radio.rate: [1, 2]\n"
    )
    address = f"tcp://127.0.0.1:{_closed_port()}"
    out = tmp_path / "out"
    args = ["batch", str(tmp_path / "sweep.yaml"), "--out", str(out), "--dask", address]
    status, stdout, err = _main(capsys, *args)
    assert status == 2 and stdout == ""
    assert _one_line(err).startswith(f"asyncmsn batch: --dask {address}: no scheduler reachable")
    assert not out.exists()
    status, _, err = _main(capsys, *args[:-1], "nonsense:port")
    assert status == 2
    assert "expected 'local' or a scheduler address tcp://HOST:PORT" in _one_line(err)


@pytest.mark.parametrize(
    ("override", "message"),
    [
        (
            "faults.5.at=3",
            "--set:1: faults.5.at: faults is an empty list; no item 5 "
            "(set the whole list, e.g. --set 'faults=[...]')",
        ),
        ("robots.placement.positions.2=[1, 1]", "--set:1: robots.placement.positions.2: "),
    ],
)
def test_override_messages_name_the_users_own_list_index(capsys, override, message):
    # It used to say "faults: Input should be a valid list".
    status, _, err = _main(capsys, "validate", str(ROOT_DEFAULT), "--set", override)
    assert status == 2
    assert _one_line(err).startswith(message)
