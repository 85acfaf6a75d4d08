"""Sweep files and batches: expansion, validation, executors, restarts, failures, tables."""

import dataclasses
import io
import json
import multiprocessing
import os
import signal
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from pathlib import Path

import pandas as pd
import pyarrow.compute as pc
import pytest
import yaml

import asyncmsn
from asyncmsn import cli
from asyncmsn.config import ConfigError
from asyncmsn.experiments import batch, replication_seed
from asyncmsn.experiments.batch import load_batch, run_batch
from asyncmsn.experiments.sweepfile import load_sweep, run_id
from tests.test_cli_errors import ERROR_LINE
from tests.test_cli_errors import asyncmsn as asyncmsn_cli

ROOT = Path(__file__).resolve().parents[1]

BASE = {
    "seed": 5,
    "duration": 2.0,
    "robots": {"count": 5, "placement": {"kind": "uniform", "box": [0, 0, 40, 40]}},
    "radio": {"rate": 4.0},
    "logging": {"interval": 0.5},
}


def write_sweep(folder: Path, sweep: dict, base=None, name="sweep.yaml") -> Path:
    path = folder / name
    path.write_text(yaml.safe_dump({"base": BASE if base is None else base, "sweep": sweep}))
    return path


SMALL = {"grid": {"radio.rate": [2.0, 4.0]}, "zip": [{"radio.loss": [0.0, 0.3]}]}


# --- sweep files -------------------------------------------------------------------------


def test_grid_zip_and_replications_expand_to_exactly_the_points(tmp_path):
    path = write_sweep(
        tmp_path,
        {
            "grid": {"radio.rate": [1.0, 2.0]},
            "zip": [{"radio.latency.value": [0.0, 0.1, 0.2], "radio.loss": [0.0, 0.1, 0.2]}],
            "replications": 2,
        },
    )
    sweep = load_sweep(path)
    assert sweep.keys == ["radio.rate", "radio.latency.value", "radio.loss"]
    got = [
        (p.config.radio.rate, p.config.radio.latency.value, p.config.radio.loss, p.config.seed)
        for p in sweep.points
    ]
    seeds = [replication_seed(5, r) for r in range(2)]
    expected = [(r, v, v, s) for r in (1.0, 2.0) for v in (0.0, 0.1, 0.2) for s in seeds]
    assert got == expected
    assert [p.replication for p in sweep.points] == [0, 1] * 6
    assert sweep.points[2].params == {
        "radio.rate": 1.0,
        "radio.latency.value": 0.1,
        "radio.loss": 0.1,
    }
    # Ids are content hashes of the validated config: distinct, stable, seed included.
    ids = [p.id for p in sweep.points]
    assert len(set(ids)) == 12 and ids == [p.id for p in load_sweep(path).points]
    assert all(p.id == run_id(p.config) for p in sweep.points)


def test_base_path_is_relative_to_the_sweep_file(tmp_path):
    (tmp_path / "configs").mkdir()
    (tmp_path / "configs" / "base.yaml").write_text(yaml.safe_dump(BASE))
    path = write_sweep(tmp_path / "configs", {"grid": {"seed": [1, 2]}}, base="base.yaml")
    sweep = load_sweep(path)
    assert [p.config.seed for p in sweep.points] == [1, 2]
    assert sweep.points[0].config.robots.count == 5
    # The example sweep of the repository loads.
    example = load_sweep(ROOT / "configs" / "sweeps" / "rate_latency.yaml")
    assert len(example.points) > 1


BAD_SWEEP = """\
base:
  duration: -1
  robots: {count: 5}
sweep:
  grid:
    radio.rate:
      - 2
      - -1
    radio.rat: [1]
    duration.x: [1]
"""


def test_a_bad_point_anywhere_fails_before_anything_runs(tmp_path):
    (tmp_path / "bad.yaml").write_text(BAD_SWEEP)
    with pytest.raises(ConfigError) as info:
        load_sweep(tmp_path / "bad.yaml")
    lines = [line.removeprefix(str(tmp_path / "bad.yaml")) for line in info.value.lines]
    assert lines == [
        ":2: duration: Input should be greater than 0 (got -1)",
        ":8: radio.rate: Input should be greater than 0 (got -1)",
        ":9: radio.rat: unknown key 'rat'; did you mean 'rate'?",
        ":10: duration.x: 'duration' is not a section",
    ]


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("base: nowhere.yaml\nsweep: {}\n", ["1: base"]),
        ("sweep: {}\n", ["1: base"]),
        ("base: {}\nsweep:\n  grid:\n    radio.rate: []\n", ["4: sweep.grid.radio.rate"]),
        ("base: {}\nsweep:\n  grid: {seed: [1]}\n  zip: [{seed: [2]}]\n", ["4: seed"]),
        (
            "base: {}\nsweep:\n  zip:\n    - {radio.rate: [1, 2], radio.loss: [0]}\n",
            ["4: sweep.zip.0"],
        ),
        ("base: {}\nsweep:\n  replications: 0\n", ["3: sweep.replications"]),
        ("base: {}\nsweep:\n  gird: {}\nextra: 1\n", ["3: sweep.gird", "4: extra"]),
        ("base: {}\nsweep:\n  grid: {radio.loss: [0, 0.0]}\n", ["2: sweep"]),
    ],
)
def test_sweep_file_mistakes_name_the_line_and_key(tmp_path, text, expected):
    (tmp_path / "s.yaml").write_text(text)
    with pytest.raises(ConfigError) as info:
        load_sweep(tmp_path / "s.yaml")
    got = [
        line.removeprefix(f"{tmp_path / 's.yaml'}:").split(": ")[:2] for line in info.value.lines
    ]
    assert [": ".join(g) for g in got] == expected


def test_a_bad_base_file_is_reported_at_its_own_lines(tmp_path):
    (tmp_path / "base.yaml").write_text("duration: 2\nradio:\n  rate: 0\n")
    write_sweep(tmp_path, {"grid": {"radio.loss": [0.0, 0.1]}}, base="base.yaml")
    with pytest.raises(ConfigError) as info:
        load_sweep(tmp_path / "sweep.yaml")
    assert info.value.lines == [
        f"{tmp_path / 'base.yaml'}:3: radio.rate: " + ("Input should be greater than 0 (got 0)")
    ]


def test_cli_reports_sweep_errors_as_file_line_key_with_exit_2(tmp_path):
    (tmp_path / "bad.yaml").write_text(BAD_SWEEP)
    proc = asyncmsn_cli("batch", "bad.yaml", "--out", "out", cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr and proc.stdout == ""
    lines = proc.stderr.splitlines()
    assert len(lines) == 4 and all(ERROR_LINE.match(line) for line in lines), lines
    assert lines[1] == "bad.yaml:8: radio.rate: Input should be greater than 0 (got -1)"
    assert not (tmp_path / "out").exists()  # nothing written


# --- batches -----------------------------------------------------------------------------


def test_a_small_batch_gives_one_row_per_point_and_lazy_tables(tmp_path):
    sweep = load_sweep(write_sweep(tmp_path, {**SMALL, "replications": 2}))
    report = run_batch(sweep, tmp_path / "out", progress=False)
    assert (report.total, report.done, report.failed_total, report.ok) == (8, 8, 0, True)
    loaded = asyncmsn.load_batch(tmp_path / "out")
    summary = loaded.summary
    assert summary["id"].tolist() == [p.id for p in sweep.points]
    assert list(summary.columns[:7]) == [
        "id",
        "radio.rate",
        "radio.loss",
        "replication",
        "seed",
        "status",
        "verdict",
    ]
    for column in [
        "verdict", "decay_rate", "final_total_energy", "final_kinetic_energy",
        "final_coverage_area", "packets_delivered", "packets_lost", "topology_events",
        "faults_injected",
    ]:  # fmt: skip
        assert column in summary, column
    assert (summary["status"] == "done").all()
    assert (summary.loc[summary["radio.loss"] == 0.3, "packets_lost"] > 0).all()
    assert loaded.errors.empty
    # Per-run tables, lazily, with a run column; one run's rows are that run's own table.
    metrics = loaded.table("metrics")
    assert set(metrics["run"]) == set(summary["id"]) and metrics.columns[0] == "run"
    first = summary["id"].iloc[0]
    own = pd.read_parquet(tmp_path / "out" / "runs" / first / "metrics.parquet")
    picked = loaded.table("metrics", filter=pc.field("run") == first).drop(columns="run")
    pd.testing.assert_frame_equal(picked.reset_index(drop=True), own, check_dtype=False)
    assert len(loaded.table("states", columns=["run", "x"])) > 0
    manifest = json.loads((tmp_path / "out" / "manifest.json").read_text())
    assert manifest["runs"] == 8 and manifest["sweep"]["keys"] == ["radio.rate", "radio.loss"]
    assert manifest["sessions"][0]["done"] == 8 and "pandas" in manifest["versions"]


def test_a_key_swept_over_numbers_and_sections_is_one_text_column(tmp_path):
    # A number and a mapping in one column once made summary.parquet unwritable.
    timeouts = [1.5, {"periods": 3}]
    sweep = load_sweep(write_sweep(tmp_path, {"grid": {"radio.neighbour_timeout": timeouts}}))
    assert run_batch(sweep, tmp_path / "out", progress=False).ok
    summary = asyncmsn.load_batch(tmp_path / "out").summary
    assert summary["radio.neighbour_timeout"].tolist() == ["1.5", '{"periods": 3}']
    assert [json.loads(text) for text in summary["radio.neighbour_timeout"]] == timeouts
    # Numbers alone stay numbers.
    assert summary["seed"].dtype.kind == "i"


def test_process_pool_and_serial_give_identical_summaries(tmp_path):
    sweep = load_sweep(write_sweep(tmp_path, SMALL))
    run_batch(sweep, tmp_path / "serial", progress=False)
    with ProcessPoolExecutor(2) as pool:
        run_batch(sweep, tmp_path / "pool", pool, progress=False)
    serial, pooled = load_batch(tmp_path / "serial"), load_batch(tmp_path / "pool")
    pd.testing.assert_frame_equal(serial.summary, pooled.summary)
    pd.testing.assert_frame_equal(serial.table("states"), pooled.table("states"))


def test_dask_local_cluster_gives_the_same_summary(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    sweep = load_sweep(write_sweep(tmp_path, SMALL))
    run_batch(sweep, tmp_path / "serial", progress=False)
    with (
        distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True) as cluster,
        distributed.Client(cluster) as client,
    ):
        run_batch(sweep, tmp_path / "dask", client.get_executor(), progress=False)
    pd.testing.assert_frame_equal(
        load_batch(tmp_path / "serial").summary, load_batch(tmp_path / "dask").summary
    )


def finished_stamps(out: Path) -> dict[str, int]:
    # pathlib's * matches hidden names too: a run killed between writing summary.json into its
    # temporary folder and the rename is not finished.
    return {
        path.parent.name: path.stat().st_mtime_ns
        for path in out.glob("runs/*/summary.json")
        if not path.parent.name.startswith(batch.TEMP_PREFIX)
    }


def test_a_restart_skips_finished_runs_and_cleans_what_a_crash_left(tmp_path):
    sweep = load_sweep(write_sweep(tmp_path, {**SMALL, "replications": 2}))
    out = tmp_path / "out"
    run_batch(dataclasses.replace(sweep, points=sweep.points[:3]), out, progress=False)
    before = finished_stamps(out)
    assert len(before) == 3
    # What a killed worker leaves: a temporary folder, a stray temporary file, and (from a
    # writer older than the rename) a final-named folder without summary.json.
    (out / "runs" / ".tmp-deadbeef-1-x").mkdir()
    (out / "runs" / ".tmp-deadbeef-1-x" / "states.parquet").write_bytes(b"half")
    (out / ".tmp-1-summary.parquet").write_bytes(b"half")
    unfinished = out / "runs" / sweep.points[5].id
    unfinished.mkdir()
    (unfinished / "states.parquet").write_bytes(b"half")
    calls = []
    real = batch.simulate

    def counting(cfg):
        calls.append(run_id(cfg))
        return real(cfg)

    batch.simulate = counting
    try:
        report = run_batch(sweep, out, progress=False)
    finally:
        batch.simulate = real
    assert (report.skipped, report.done, report.ok) == (3, 5, True)
    assert sorted(calls) == sorted(p.id for p in sweep.points[3:])  # nothing finished redone
    after = finished_stamps(out)
    assert {k: after[k] for k in before} == before
    assert sorted(after) == sorted(p.id for p in sweep.points)
    assert not list(out.rglob(".tmp-*"))
    assert len(load_batch(out).table("metrics").groupby("run")) == 8


def test_the_summary_catches_up_while_no_other_run_ends(tmp_path, monkeypatch):
    # The first run ends within TABLES_INTERVAL (made 3 s) of the batch's start, so its row is
    # held back; the second waits until the summary shows the first done, which only a write
    # that no run's end triggers can do (else it gives up after 30 s and the test fails).
    monkeypatch.setattr(batch, "TABLES_INTERVAL", 3.0)
    sweep = load_sweep(write_sweep(tmp_path, {"grid": {"seed": [1, 2]}}))
    first, second = (point.id for point in sweep.points)
    out = tmp_path / "out"
    seen = []

    def simulate(cfg):
        if run_id(cfg) == second:
            deadline = time.monotonic() + 30
            while time.monotonic() < deadline and not seen:
                summary = out / "summary.parquet"
                table = pd.read_parquet(summary)
                if (table.loc[table["id"] == first, "status"] == "done").all():
                    seen.append(time.monotonic())
                time.sleep(0.02)
        return REAL_SIMULATE(cfg)

    monkeypatch.setattr(batch, "simulate", simulate)
    with ThreadPoolExecutor(max_workers=2) as pool:
        report = run_batch(sweep, out, pool, progress=False)
    assert report.ok and seen


def test_sigkill_part_way_then_restart_redoes_only_the_rest(tmp_path):
    base = {
        **BASE,
        "duration": 10.0,
        "robots": {"count": 15, "placement": {"kind": "uniform", "box": [0, 0, 60, 60]}},
    }
    path = write_sweep(tmp_path, {"grid": {"seed": list(range(10))}}, base=base)
    args = [sys.executable, "-m", "asyncmsn", "batch", str(path), "--out", "out", "--workers", "1"]
    proc = subprocess.Popen(
        args, cwd=tmp_path, start_new_session=True, stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )  # fmt: skip
    out = tmp_path / "out"

    def summary_done() -> int:
        try:
            return int((pd.read_parquet(out / "summary.parquet")["status"] == "done").sum())
        except OSError:  # not written yet
            return 0

    # Killed once two runs have ended and the summary has caught up with one of them (it is
    # rewritten at most once per batch.TABLES_INTERVAL, runs ending or not).
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline and proc.poll() is None:
        if len(finished_stamps(out)) >= 2 and summary_done() >= 1:
            break
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)  # the parent and its pool worker, mid-run
    proc.wait()
    before = finished_stamps(out)
    assert 2 <= len(before) < 10, "the batch must be killed part-way"
    # The killed batch left a true partial summary: every 'done' row is a finished run (the
    # runs that ended in the last second may still read 'pending'), the rest pending.
    partial = pd.read_parquet(out / "summary.parquet")
    assert len(partial) == 10
    done_rows = set(partial.loc[partial["status"] == "done", "id"])
    assert done_rows and done_rows <= set(before)
    assert set(partial["status"]) <= {"done", "pending"}
    assert partial.loc[partial["status"] == "done", "verdict"].notna().all()
    # Every final-named folder is complete: its tables read.
    for run in (out / "runs").iterdir():
        if not run.name.startswith(".tmp-"):
            assert (run / "summary.json").is_file()
            for table in run.glob("*.parquet"):
                pd.read_parquet(table)

    done = asyncmsn_cli("batch", str(path), "--out", "out", "--workers", "1", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert f"{len(before)} already done" in done.stdout
    after = finished_stamps(out)
    assert {k: after[k] for k in before} == before  # nothing finished was recomputed
    sweep = load_sweep(path)
    assert sorted(after) == sorted(p.id for p in sweep.points)
    assert not list(out.rglob(".tmp-*"))
    loaded = load_batch(out)
    assert loaded.summary["id"].tolist() == [p.id for p in sweep.points]
    assert (loaded.summary["status"] == "done").all()
    for name in ("states", "metrics", "topology"):
        assert loaded.table(name)["run"].nunique() == 10


# --- failures ----------------------------------------------------------------------------


class Boom(RuntimeError):
    pass


REAL_SIMULATE = batch.simulate


def failing_at(rate: float):
    real = REAL_SIMULATE
    calls = []

    def simulate(cfg):
        calls.append(cfg.radio.rate)
        if cfg.radio.rate == rate:
            raise Boom(f"injected failure at rate {rate}")
        return real(cfg)

    return simulate, calls


def test_a_failing_run_is_recorded_and_retry_failed_reruns_only_it(tmp_path, monkeypatch):
    sweep = load_sweep(write_sweep(tmp_path, {"grid": {"radio.rate": [2.0, 3.0, 4.0]}}))
    out = tmp_path / "out"
    simulate, calls = failing_at(3.0)
    monkeypatch.setattr(batch, "simulate", simulate)
    report = run_batch(sweep, out, progress=False)
    assert (report.done, report.failed, report.failed_total, report.ok) == (2, 1, 1, False)
    loaded = load_batch(out)
    assert loaded.summary["status"].tolist() == ["done", "failed", "done"]
    (error,) = loaded.errors.to_dict("records")
    assert error["id"] == sweep.points[1].id
    assert json.loads(error["parameters"]) == {"radio.rate": 3.0}
    assert error["error"] == "Boom: injected failure at rate 3.0"
    assert "raise Boom" in error["traceback"]
    assert not (out / "runs" / sweep.points[1].id).exists()

    # A plain restart neither reruns the finished runs nor the failed one.
    calls.clear()
    again = run_batch(sweep, out, progress=False)
    assert calls == [] and (again.skipped, again.failed_total, again.ok) == (2, 1, False)

    # --retry-failed reruns exactly the failed run; it now succeeds.
    fixed, calls = failing_at(-1.0)
    monkeypatch.setattr(batch, "simulate", fixed)
    retried = run_batch(sweep, out, retry_failed=True, progress=False)
    assert calls == [3.0]
    assert (retried.done, retried.failed_total, retried.ok) == (1, 0, True)
    loaded = load_batch(out)
    assert loaded.errors.empty and (loaded.summary["status"] == "done").all()


def test_cli_exit_status_says_whether_any_run_failed(tmp_path, monkeypatch, capsys):
    path = write_sweep(tmp_path, {"grid": {"radio.rate": [2.0, 3.0]}})
    simulate, _ = failing_at(3.0)
    monkeypatch.setattr(batch, "simulate", simulate)
    argv = ["batch", str(path), "--out", str(tmp_path / "out"), "--workers", "0"]
    assert cli.main(argv) == 1
    printed = capsys.readouterr().out
    assert "1 failed" in printed and "--retry-failed" in printed
    monkeypatch.setattr(batch, "simulate", failing_at(-1.0)[0])
    assert cli.main([*argv, "--retry-failed"]) == 0
    assert "0 failed" in capsys.readouterr().out


def test_progress_lines_when_not_a_terminal(tmp_path, capsys):
    sweep = load_sweep(write_sweep(tmp_path, {"grid": {"radio.rate": [2.0, 4.0]}}))
    run_batch(sweep, tmp_path / "out", progress=False)
    err = capsys.readouterr().err
    assert "batch: 2 done, 0 failed, 0 remaining of 2" in err


def test_the_batch_benchmark_runs():
    script = ROOT / "benchmarks" / "batch_throughput.py"
    proc = subprocess.run(
        [sys.executable, str(script), "--runs", "2", "--memory-runs", "3"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    figures = json.loads(proc.stdout)
    assert figures["speedup"] > 0 and figures["memory_runs"] == 3


def test_a_progress_bar_counts_done_failed_and_remaining(tmp_path, monkeypatch):
    sweep = load_sweep(write_sweep(tmp_path, {"grid": {"radio.rate": [2.0, 3.0, 4.0]}}))
    monkeypatch.setattr(batch, "simulate", failing_at(3.0)[0])
    stream = io.StringIO()
    run_batch(sweep, tmp_path / "out", progress=True, stream=stream)
    last = stream.getvalue().replace("\r", "\n").strip().splitlines()[-1]
    assert "3/3" in last and "done=2" in last and "failed=1" in last and "remaining=0" in last


def test_a_worker_killed_mid_batch_breaks_the_pool_and_a_restart_finishes(tmp_path, monkeypatch):
    sweep = load_sweep(write_sweep(tmp_path, {"grid": {"radio.rate": [2.0, 3.0, 4.0, 5.0]}}))
    out = tmp_path / "out"

    def simulate(cfg):
        if cfg.radio.rate == 4.0:
            os.kill(os.getpid(), signal.SIGKILL)  # the worker process dies mid-run
        return REAL_SIMULATE(cfg)

    monkeypatch.setattr(batch, "simulate", simulate)
    # Forked workers inherit the patched module.
    pool = ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("fork"))
    with pool:
        report = run_batch(sweep, out, pool, progress=False)
    assert not report.ok and report.not_run >= 1 and "run again" in report.problem
    before = finished_stamps(out)
    assert sweep.points[2].id not in before
    monkeypatch.setattr(batch, "simulate", REAL_SIMULATE)
    again = run_batch(sweep, out, progress=False)
    assert again.ok and again.skipped == len(before) and again.done == 4 - len(before)
    assert {k: v for k, v in finished_stamps(out).items() if k in before} == before
    assert not list(out.rglob(".tmp-*"))


def test_publishing_a_run_another_batch_finished_first_keeps_the_first(tmp_path):
    final, temporary = tmp_path / "abc", tmp_path / ".tmp-abc-1"
    for folder, text in ((final, "first"), (temporary, "second")):
        folder.mkdir()
        (folder / "summary.json").write_text(text)
    batch._publish(temporary, final)
    assert (final / "summary.json").read_text() == "first" and not temporary.exists()
    # A final-named folder without summary.json is no result: it is replaced.
    (final / "summary.json").unlink()
    temporary.mkdir()
    (temporary / "summary.json").write_text("third")
    batch._publish(temporary, final)
    assert (final / "summary.json").read_text() == "third"


def test_cli_without_dask_says_how_to_install_it(tmp_path, monkeypatch, capsys):
    path = write_sweep(tmp_path, {"grid": {"radio.rate": [2.0]}})
    monkeypatch.setitem(sys.modules, "dask.distributed", None)  # import fails as if absent
    assert cli.main(["batch", str(path), "--out", str(tmp_path / "out"), "--dask", "local"]) == 2
    assert "asyncmsn[dask]" in capsys.readouterr().err


@pytest.mark.slow  # 22 s; the default suite keeps test_dask_local_cluster_gives_the_same_summary
def test_cli_dask_local_cluster(tmp_path):
    pytest.importorskip("dask.distributed")
    path = write_sweep(tmp_path, SMALL)
    args = ["batch", str(path), "--out", "out", "--dask", "local", "--workers", "2"]
    # Starting a LocalCluster of two worker processes took over 60 s on the busy 2 cores.
    proc = asyncmsn_cli(*args, cwd=tmp_path, timeout=240)
    assert proc.returncode == 0, proc.stderr
    assert "4 done now" in proc.stdout
    assert (load_batch(tmp_path / "out").summary["status"] == "done").all()
