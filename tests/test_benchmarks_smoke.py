"""Smoke test of the benchmarks: tiny runs of throughput.py and of compare.py --quick."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
THROUGHPUT = ROOT / "benchmarks" / "throughput.py"
COMPARE = ROOT / "benchmarks" / "compare.py"
PEER_DIRS = [Path("/work/shared/peers"), ROOT.parent / "shared" / "peers"]

FIELDS = [
    "case",
    "n",
    "sim_seconds",
    "setup_s",
    "wall_s",
    "cpu_s",
    "deliveries_per_s",
    "broadcasts_per_s",
    "control_updates_per_s",
    "sim_s_per_wall_s",
    "peak_rss_mib",
]
RATIO_KEYS = [
    "radio_vs_naive_callback",
    "radio_vs_wsnsimpy",
    "radio_scaling",
    "mobile_vs_numpy_gabriel",
    "mobile_vs_compiled_reference",
    "pair_load_average",
    "mobile_sim_s_per_wall_s",
    "peak_rss_mib",
    "setup_s",
]


def last_json_line(script, *args: str) -> dict:
    """Run a benchmark script in a subprocess; the JSON line it prints last."""
    out = subprocess.run(
        [sys.executable, str(script), *args],
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
        cwd=ROOT,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def run_one(case: str) -> dict:
    return last_json_line(THROUGHPUT, "--one", case, "60", "0.5")


# The default suite runs both cases through ``throughput.py --one`` in the scaling smoke below;
# this checks every field of the rows, one subprocess per case.
@pytest.mark.slow
@pytest.mark.parametrize("case", ["radio", "mobile"])
def test_throughput_one(case):
    row = run_one(case)
    assert [key for key in FIELDS if key not in row] == []
    assert row["case"] == case
    assert row["n"] == 60
    assert row["sim_seconds"] == 0.5 and not row["stopped_early"]
    assert row["setup_s"] >= 0
    for key in ("wall_s", "cpu_s", "broadcasts_per_s", "sim_s_per_wall_s", "peak_rss_mib"):
        assert row[key] > 0, key
    if case == "radio":
        assert row["deliveries_per_s"] > 0
        assert row["control_updates_per_s"] == 0
    else:
        assert row["control_updates_per_s"] > 0
        assert row["control_updates_per_cpu_s"] > 0
        assert row["deliveries_per_s"] > 0


def run_compare(out_dir: Path, *args: str) -> dict:
    """Run compare.py with ``args`` into ``out_dir``; its compare.json."""
    out = subprocess.run(
        [sys.executable, str(COMPARE), *args, "--out", str(out_dir)],
        capture_output=True,
        text=True,
        timeout=180,
        cwd=ROOT,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads((out_dir / "compare.json").read_text())


@pytest.mark.slow  # 23 s; test_compare_reference_only keeps compare.py in the default suite
def test_compare_quick(tmp_path):
    peers = next((path for path in PEER_DIRS if path.is_dir()), None)
    if peers is None:
        pytest.skip("no peers folder (/work/shared/peers or ../shared/peers)")
    report = run_compare(tmp_path, "--quick", "--peers", str(peers))
    table = (tmp_path / "compare.md").read_text()
    assert report["complete"] is True
    assert report["settings"]["n"] == [100]
    assert report["machine"]["nproc"] >= 1
    assert report["machine"]["python"]
    assert "cpu_model" in report["machine"]
    runs = report["runs"]
    assert [(run["impl"], run["round"]) for run in runs] == [
        ("asyncmsn radio", 1),
        # ours mobile and the compiled reference interleaved, two rounds in quick mode
        ("asyncmsn mobile", 1),
        ("compiled reference", 1),
        ("asyncmsn mobile", 2),
        ("compiled reference", 2),
        ("naive-simpy callback", 1),
        ("sync-numpy gabriel", 1),
    ]
    assert all(run["status"] == "ok" for run in runs)
    ratios = {row["key"]: row for row in report["ratios"]}
    assert list(ratios) == RATIO_KEYS
    for key in ("radio_vs_naive_callback", "mobile_vs_numpy_gabriel", "mobile_sim_s_per_wall_s"):
        assert ratios[key]["values"]["100"] > 0, key
    # The reference ratio is best over best, and the load beside it the highest seen.
    pair = [run for run in runs if run["impl"] in ("asyncmsn mobile", "compiled reference")]
    ours = max(run["metrics"]["control_per_s"] for run in pair[0::2])
    reference = max(run["metrics"]["control_per_s"] for run in pair[1::2])
    assert reference > 0 and pair[1]["result"]["robot_steps"] >= 2e5
    ratio = ratios["mobile_vs_compiled_reference"]["values"]["100"]
    assert ratio == pytest.approx(ours / reference, abs=5e-5)  # rounded to 4 places
    load = ratios["pair_load_average"]["values"]["100"]
    assert load == max(run["load_average_before"] for run in pair)
    assert ratios["radio_vs_wsnsimpy"]["values"]["100"] is None  # not run in quick mode
    assert ratios["radio_scaling"]["values"]["100"] == 1.0
    assert "## Ratios" in table
    assert "| metric | unit | n=100 |" in table
    assert "| 100 | compiled reference (round 2) |" in table
    for row in ratios.values():
        assert f"| {row['label']} | {row['unit']} |" in table
    # atomic writes leave no temporary files behind
    assert sorted(path.name for path in tmp_path.iterdir()) == ["compare.json", "compare.md"]


def load_throughput():
    import importlib.util

    spec = importlib.util.spec_from_file_location("throughput", THROUGHPUT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_throughput_refuses_a_run_that_stopped_early(monkeypatch, capsys):
    from tests.helpers import explicit

    throughput = load_throughput()
    # Two robots held 2.5 s under a 2 s ZOH bound: the verdict stops it after a few periods.
    diverging = explicit(
        [[0.0, 0.0], [60.0, 0.0]],
        controller={"k": 0.25, "c": 40.0, "kv": 1.0},
        radio={"rate": 0.4, "latency": 0.0, "loss": 0.0, "jitter": 0.0},
        duration=200.0,
    )
    monkeypatch.setattr(throughput, "scenario", lambda case, n, duration: diverging)
    with pytest.raises(throughput.StoppedEarly) as caught:
        throughput.measure("mobile", 2, 200.0)
    message, row = caught.value.args
    assert row["stopped_early"] and row["sim_seconds"] < 200.0
    # Had it been reported, its rate would be per simulated second it ran, not per 200 s.
    rate = row["sim_s_per_wall_s"]
    assert rate == pytest.approx(row["sim_seconds"] / row["wall_s"], rel=0.1)
    assert rate < 0.5 * 200.0 / row["wall_s"]
    assert "stopped at t = " in message and "not reported" in message
    assert throughput.main(["--one", "mobile", "2", "200"]) == 3
    assert "not reported" in capsys.readouterr().err


def test_compare_reference_only(tmp_path):
    report = run_compare(
        tmp_path,
        *("--reference-only", "--n", "60", "--rounds", "1", "--mobile-duration", "0.5"),
        *("--reference-robot-steps", "1000"),
    )
    assert [run["impl"] for run in report["runs"]] == ["asyncmsn mobile", "compiled reference"]
    ratios = {row["key"]: row["values"]["60"] for row in report["ratios"]}
    assert ratios["mobile_vs_compiled_reference"] > 0
    assert ratios["radio_vs_naive_callback"] is None


SCALING = ROOT / "benchmarks" / "scaling.py"
PACKET_LOG_COST = ROOT / "benchmarks" / "packet_log_cost.py"


def test_scaling_table_smoke(tmp_path):
    """``scaling.py`` at tiny n: one subprocess per case, the table and its JSON rows."""
    out_json = tmp_path / "scaling.json"
    out = subprocess.run(
        [sys.executable, str(SCALING), "--n", "40", "--duration", "0.3", "--json", str(out_json)],
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
        cwd=ROOT,
    )
    rows = json.loads(out_json.read_text())
    assert [(r["case"], r["n"]) for r in rows] == [("mobile", 40), ("radio", 40)]
    for r in rows:
        assert r["sim_seconds"] == 0.3  # the run's end_time: it did not stop early
        assert r["wall_per_sim_s"] > 0 and r["rate"] > 0 and r["peak_rss_mib"] > 0
        assert r["setup_s"] >= 0 and r["load_before"] >= 0
    assert rows[0]["rate_name"] == "control updates/s"
    assert "| mobile | 40 | 0.3 |" in out.stdout and "| radio | 40 | 0.3 |" in out.stdout


def test_packet_log_cost_one_run():
    """One run of ``packet_log_cost.py`` with the log on (after its warm-up): rows logged."""
    row = last_json_line(PACKET_LOG_COST, "--one", "radio", "40", "0.3", "on")
    assert row["packets"] is True and row["rows"] > 0 and row["sim_seconds"] == 0.3


MOBILE_CALL = ROOT / "benchmarks" / "mobile_call.py"


@pytest.mark.slow  # about 5 s, most of it the subprocess's imports
def test_mobile_call_replay_smoke():
    """``mobile_call.py`` at tiny n: a captured compiled call replayed, its cost per update."""
    row = last_json_line(MOBILE_CALL, "--n", "40", "--at", "0.2", "--repeat", "2")
    assert row["updates_per_call"] > 0 and 0 < row["best_us"] <= row["median_us"]
