"""asyncmsn side by side with peer simulators on the same beacon workload, in one run.

Measures, for each robot count n, in this order and one subprocess at a time:

* ours: ``benchmarks/throughput.py --one radio N DURATION`` and ``--one mobile N D``
  (D shorter at large n), run with the project virtualenv's python;
* the compiled synchronous reference of the mobile workload, ``benchmarks/reference.py --n N
  --duration D`` (numba, one thread), with the same python. It and ours mobile run
  interleaved, A B A B A B (``--rounds``, default 3), and the ratio of their best rates is
  reported with the 1-minute load average before each of those runs beside it;
* the peer reference scripts of ``--peers DIR`` (default ``../shared/peers`` beside the
  project root), run from that folder: ``bench_naive_simpy.py --deliver callback`` and
  ``--deliver process``, ``bench_wsnsimpy.py`` (``--setup direct`` for n >= 2000) and
  ``sync_numpy_limit.py --graph dt`` and ``--graph gabriel``.

The peers run in their own virtualenv, ``benchmarks/.venv-peers``, created on first use
(``python -m venv`` then ``pip install -r PEERS/requirements.txt``; reinstalled when that file
changes). It must be ignored by git. If the peers folder is missing, the peers are skipped
with a message and only our figures are written.

Results go to ``OUT/compare.json`` (every run, its command, its JSON line and peak memory,
the machine) and ``OUT/compare.md`` (the ratio table, then every measurement), both written
atomically after each run, so an interrupted run leaves the figures measured so far.

    python benchmarks/compare.py                     # n = 1000, 5000, 10000 (10-20 min)
    python benchmarks/compare.py --n 1000 --duration 5
    python benchmarks/compare.py --skip-slow         # no process-per-delivery SimPy at 10000
    python benchmarks/compare.py --quick --out /tmp/cmp  # n = 100, 1 s, no install (smoke)
    python benchmarks/compare.py --reference-only --n 1000 10000  # ours mobile vs reference

``--quick`` runs n = 100 for 1 simulated second (20 controller steps) and only the peers that
need no install (naive SimPy with callbacks, numpy Gabriel), with the project's python, and
two rounds of the interleaved pair. ``--reference-only`` runs nothing but the interleaved
pair (no peers needed).
"""

from __future__ import annotations

import argparse
import contextlib
import datetime
import hashlib
import json
import os
import platform
import shlex
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
THROUGHPUT = ROOT / "benchmarks" / "throughput.py"
REFERENCE = ROOT / "benchmarks" / "reference.py"
DEFAULT_PEERS = ROOT.parent / "shared" / "peers"
PEERS_VENV = ROOT / "benchmarks" / ".venv-peers"
DEFAULT_OUT = ROOT / "benchmarks" / "results"
PROJECT_VENV_PYTHON = ROOT / ".venv" / "bin" / "python"

DEFAULT_NS = [1000, 5000, 10000]
RATE_HZ = 10.0
SEED = 1
WSNSIMPY_DIRECT_FROM = 2000  # the library's own O(n^3) setup takes minutes beyond this
STOPPED_EARLY_EXIT = 3  # throughput.py --one: the run stopped before its duration
SLOW_FROM = 10000  # --skip-slow drops the process-per-delivery SimPy peer from this n on

OURS_RADIO = "asyncmsn radio"
OURS_MOBILE = "asyncmsn mobile"
NAIVE_CALLBACK = "naive-simpy callback"
NAIVE_PROCESS = "naive-simpy process"
WSNSIMPY = "wsnsimpy"
NUMPY_DT = "sync-numpy dt"
NUMPY_GABRIEL = "sync-numpy gabriel"
COMPILED_REFERENCE = "compiled reference"
ROUNDS = 3  # runs of each of the interleaved pair; their best is taken
REFERENCE_ROBOT_STEPS = 2e6  # each reference run times at least this many (~1.3 s)
QUICK_PEERS = (NAIVE_CALLBACK, NUMPY_GABRIEL)  # need only simpy, numpy, scipy

PEER_SCRIPTS = {
    NAIVE_CALLBACK: "bench_naive_simpy.py",
    NAIVE_PROCESS: "bench_naive_simpy.py",
    WSNSIMPY: "bench_wsnsimpy.py",
    NUMPY_DT: "sync_numpy_limit.py",
    NUMPY_GABRIEL: "sync_numpy_limit.py",
}

VERSIONS_SNIPPET = """
import json, platform, sys
from importlib import metadata
versions = {}
for name in ("simpy", "numpy", "scipy", "numba", "wsnsimpy"):
    try:
        versions[name] = metadata.version(name)
    except metadata.PackageNotFoundError:
        pass
print(json.dumps(dict(executable=sys.executable, python=platform.python_version(),
                      implementation=platform.python_implementation(), packages=versions)))
"""


def log(message: str) -> None:
    print(f"[compare] {message}", file=sys.stderr, flush=True)


@dataclass
class Job:
    """One benchmark subprocess to run."""

    impl: str
    workload: str
    n: int
    cmd: list[str]
    cwd: Path
    interpreter: str
    sim_seconds: float
    round: int = 1


# --------------------------------------------------------------------------- subprocesses


def run_child(cmd: list[str], cwd: Path, timeout: float) -> dict[str, Any]:
    """Run one command, returning its output, exit code, wall time and its own peak RSS.

    ``os.wait4`` gives the resource usage of that child alone, so peers that do not report
    their memory get a peak RSS comparable with ours. The child leads its own process group,
    which is killed on timeout or interrupt.
    """
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        start = time.perf_counter()
        proc = subprocess.Popen(cmd, cwd=cwd, stdout=out, stderr=err, start_new_session=True)
        timed_out = threading.Event()

        def kill() -> None:
            timed_out.set()
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGKILL)

        timer = threading.Timer(timeout, kill)
        timer.daemon = True
        timer.start()
        try:
            _, status, usage = os.wait4(proc.pid, 0)
        except BaseException:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
            raise
        finally:
            timer.cancel()
        proc.returncode = os.waitstatus_to_exitcode(status)
        elapsed = time.perf_counter() - start
        out.seek(0)
        err.seek(0)
        return dict(
            returncode=proc.returncode,
            timed_out=timed_out.is_set(),
            elapsed_s=round(elapsed, 3),
            child_peak_rss_mib=round(usage.ru_maxrss / 1024.0, 1),
            stdout=out.read().decode(errors="replace"),
            stderr=err.read().decode(errors="replace"),
        )


def last_json_line(text: str) -> dict[str, Any] | None:
    for line in reversed(text.strip().splitlines()):
        line = line.strip()
        if line.startswith("{"):
            try:
                return json.loads(line)
            except json.JSONDecodeError:
                return None
    return None


def interpreter_info(python: Path | str) -> dict[str, Any]:
    try:
        out = subprocess.run(
            [str(python), "-c", VERSIONS_SNIPPET],
            capture_output=True,
            text=True,
            timeout=120,
            check=True,
        )
        return json.loads(out.stdout.strip().splitlines()[-1])
    except (OSError, subprocess.SubprocessError, json.JSONDecodeError, IndexError) as exc:
        return dict(executable=str(python), error=str(exc))


def ensure_peers_venv(peers: Path, venv: Path) -> Path | None:
    """The peers' virtualenv python, created and filled from ``requirements.txt`` if needed.

    A stamp file holds the hash of the requirements it was installed from. Returns ``None``
    (after saying why) when it cannot be set up.
    """
    requirements = peers / "requirements.txt"
    python = venv / "bin" / "python"
    stamp = venv / ".installed"
    if not requirements.is_file():
        log(f"{requirements} not found: cannot set up the peers' virtualenv")
        return None
    digest = hashlib.sha256(requirements.read_bytes()).hexdigest()
    if python.exists() and stamp.is_file() and stamp.read_text().strip() == digest:
        return python
    try:
        if not python.exists():
            log(f"creating the peers' virtualenv {venv}")
            subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
        log(f"installing {requirements} into {venv}")
        subprocess.run(
            [str(python), "-m", "pip", "install", "-q", "-r", str(requirements)], check=True
        )
    except (OSError, subprocess.CalledProcessError) as exc:
        log(f"could not set up the peers' virtualenv ({exc})")
        return None
    stamp.write_text(digest + "\n")
    return python


# --------------------------------------------------------------------------- the plan


def mobile_duration(n: int) -> float:
    """Simulated seconds of the mobile case: as ``throughput.py``, 2 s at 1000, 0.5 s at 10000."""
    return max(0.5, min(10.0, 2000.0 / n))


def plan(args: argparse.Namespace, ours_py: Path, peers_py: dict[str, Path | None]) -> list[Job]:
    """The runs, grouped by n; peers whose interpreter is missing are left out."""
    jobs: list[Job] = []
    peers: Path = args.peers
    for n in args.n:
        radio_d = args.duration
        mobile_d = args.mobile_duration or mobile_duration(n)
        radio_args = ["--n", str(n), "--rate", str(RATE_HZ), "--duration", str(radio_d)]
        radio_args += ["--seed", str(SEED)]
        numpy_args = ["--n", str(n), "--dt", str(args.dt), "--steps", str(args.steps)]
        numpy_args += ["--seed", str(SEED)]
        numpy_sim = args.steps * args.dt
        wsn_setup = "direct" if n >= WSNSIMPY_DIRECT_FROM else "library"
        specs: list[tuple[str, str, list[str], float]] = [
            (OURS_RADIO, "radio", ["radio", str(n), str(radio_d)], radio_d),
            (NAIVE_CALLBACK, "radio", [*radio_args, "--deliver", "callback"], radio_d),
            (NAIVE_PROCESS, "radio", [*radio_args, "--deliver", "process"], radio_d),
            (WSNSIMPY, "radio", [*radio_args, "--setup", wsn_setup], radio_d),
            (NUMPY_DT, "controller", [*numpy_args, "--graph", "dt"], numpy_sim),
            (NUMPY_GABRIEL, "controller", [*numpy_args, "--graph", "gabriel"], numpy_sim),
        ]
        reference_args = ["--n", str(n), "--duration", str(mobile_d), "--seed", str(SEED)]
        reference_args += ["--robot-steps", f"{args.reference_robot_steps:g}"]
        mobile_cmd = [str(ours_py), str(THROUGHPUT), "--one", "mobile", str(n), str(mobile_d)]
        reference_cmd = [str(ours_py), str(REFERENCE), *reference_args]
        pair = [  # A B A B ...: both see the same load
            Job(impl, "mobile", n, cmd, ROOT, "project", mobile_d, index)
            for index in range(1, args.rounds + 1)
            for impl, cmd in ((OURS_MOBILE, mobile_cmd), (COMPILED_REFERENCE, reference_cmd))
        ]
        if args.reference_only:
            jobs += pair
            continue
        for impl, workload, argv, sim_seconds in specs:
            if impl == OURS_RADIO:
                cmd = [str(ours_py), str(THROUGHPUT), "--one", *argv]
                jobs.append(Job(impl, workload, n, cmd, ROOT, "project", sim_seconds))
                jobs += pair  # where ours mobile used to run, after ours radio
                continue
            python = peers_py.get(impl)
            if python is None:
                continue
            if args.skip_slow and impl == NAIVE_PROCESS and n >= SLOW_FROM:
                continue
            interpreter = "project" if python == ours_py else "peers"
            cmd = [str(python), str(peers / PEER_SCRIPTS[impl]), *argv]
            jobs.append(Job(impl, workload, n, cmd, peers, interpreter, sim_seconds))
    return jobs


def skipped_runs(args: argparse.Namespace, peers_py: dict[str, Path | None]) -> list[str]:
    notes = []
    for impl, python in peers_py.items():
        if python is None:
            notes.append(f"{impl}: not run ({args.peer_reasons.get(impl, 'skipped')})")
    if args.skip_slow and peers_py.get(NAIVE_PROCESS) is not None:
        big = [n for n in args.n if n >= SLOW_FROM]
        if big:
            sizes = ", ".join(str(n) for n in big)
            notes.append(f"{NAIVE_PROCESS}: skipped at n = {sizes} (--skip-slow)")
    return notes


# --------------------------------------------------------------------------- figures


def metrics(impl: str, result: dict[str, Any], sim_seconds: float) -> dict[str, Any]:
    """The comparable figures of one run's JSON line (``None`` where not applicable)."""
    wall = result.get("wall_s")
    if impl in (OURS_RADIO, OURS_MOBILE):
        control = result.get("control_updates_per_s") if impl == OURS_MOBILE else None
        return dict(
            deliveries_per_s=result.get("deliveries_per_s"),
            control_per_s=control,
            sim_s_per_wall_s=result.get("sim_s_per_wall_s"),
            setup_s=result.get("setup_s"),
            wall_s=wall,
            peak_rss_mib=result.get("peak_rss_mib"),
        )
    if impl == COMPILED_REFERENCE:
        # It repeats its window of sim_seconds from the same start.
        simulated = sim_seconds * result.get("repeats", 1)
        return dict(
            deliveries_per_s=None,
            control_per_s=result.get("robot_steps_per_s"),
            sim_s_per_wall_s=round(simulated / wall, 4) if wall else None,
            setup_s=None,
            wall_s=wall,
        )
    speed = round(sim_seconds / wall, 4) if wall else None
    if impl in (NUMPY_DT, NUMPY_GABRIEL):
        return dict(
            deliveries_per_s=None,
            control_per_s=result.get("robot_steps_per_s"),
            sim_s_per_wall_s=speed,
            setup_s=None,
            wall_s=wall,
        )
    return dict(
        deliveries_per_s=result.get("deliveries_per_s"),
        control_per_s=None,
        sim_s_per_wall_s=speed,
        setup_s=result.get("setup_s"),
        wall_s=wall,
    )


def ok_runs(runs: list[dict[str, Any]], impl: str, n: int) -> list[dict[str, Any]]:
    return [run for run in runs if run["impl"] == impl and run["n"] == n and run["status"] == "ok"]


def best(runs: list[dict[str, Any]], impl: str, n: int, key: str) -> float | None:
    """The largest ``key`` over the runs of ``impl`` at ``n`` (``None`` if none ran).

    The best of the rounds for a rate, the worst for memory or setup time.
    """
    values = [run["metrics"].get(key) for run in ok_runs(runs, impl, n)]
    values = [value for value in values if value is not None]
    return max(values) if values else None


def pair_load(runs: list[dict[str, Any]], n: int) -> float | None:
    """The highest 1-minute load average before a run of the interleaved pair at ``n``."""
    loads = [
        run["load_average_before"]
        for impl in (OURS_MOBILE, COMPILED_REFERENCE)
        for run in ok_runs(runs, impl, n)
    ]
    return max(loads) if loads else None


def divide(a: float | None, b: float | None) -> float | None:
    if a is None or b is None or b == 0:
        return None
    return round(a / b, 4)


def ratio_rows(runs: list[dict[str, Any]], ns: list[int]) -> list[dict[str, Any]]:
    """The target figures of the performance issue, one row each, one value per n."""

    def metric(impl: str, n: int, key: str) -> float | None:
        return best(runs, impl, n, key)

    def worst(n: int, key: str) -> float | None:
        values = [metric(impl, n, key) for impl in (OURS_RADIO, OURS_MOBILE)]
        values = [v for v in values if v is not None]
        return max(values) if values else None

    def over(a: str, b: str, key: str, b_at: int | None = None):
        # a's key over b's at the same n (or at b_at)
        return lambda n: divide(metric(a, n, key), metric(b, b_at or n, key))

    base_n = min(ns)
    rows = [
        (
            "radio_vs_naive_callback",
            "ours radio deliveries/s ÷ naive SimPy (callback) deliveries/s",
            "×",
            over(OURS_RADIO, NAIVE_CALLBACK, "deliveries_per_s"),
        ),
        (
            "radio_vs_wsnsimpy",
            "ours radio deliveries/s ÷ wsnsimpy deliveries/s",
            "×",
            over(OURS_RADIO, WSNSIMPY, "deliveries_per_s"),
        ),
        (
            "radio_scaling",
            f"ours radio deliveries/s ÷ ours at n={base_n}",
            "×",
            over(OURS_RADIO, OURS_RADIO, "deliveries_per_s", base_n),
        ),
        (
            "mobile_vs_numpy_gabriel",
            "ours mobile control updates/s ÷ sync numpy (Gabriel) robot-steps/s",
            "×",
            over(OURS_MOBILE, NUMPY_GABRIEL, "control_per_s"),
        ),
        (
            "mobile_vs_compiled_reference",
            "ours mobile control updates/s ÷ compiled reference robot-steps/s "
            "(best of the interleaved rounds each)",
            "×",
            over(OURS_MOBILE, COMPILED_REFERENCE, "control_per_s"),
        ),
        (
            "pair_load_average",
            "highest 1-min load average before a run of the interleaved pair",
            "load",
            lambda n: pair_load(runs, n),
        ),
        (
            "mobile_sim_s_per_wall_s",
            "ours mobile simulated s per wall s",
            "sim s / s",
            lambda n: metric(OURS_MOBILE, n, "sim_s_per_wall_s"),
        ),
        (
            "peak_rss_mib",
            "ours peak RSS (larger of radio, mobile)",
            "MiB",
            lambda n: worst(n, "peak_rss_mib"),
        ),
        (
            "setup_s",
            "ours setup time (larger of radio, mobile)",
            "s",
            lambda n: worst(n, "setup_s"),
        ),
    ]
    return [
        dict(key=key, label=label, unit=unit, values={str(n): value(n) for n in ns})
        for key, label, unit, value in rows
    ]


# --------------------------------------------------------------------------- output


def machine_info() -> dict[str, Any]:
    cpu_model = None
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu_model = line.split(":", 1)[1].strip()
                break
    mem_gib = None
    with contextlib.suppress(OSError, ValueError, IndexError):
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal:"):
                mem_gib = round(int(line.split()[1]) / 1024**2, 1)
                break
    try:
        nproc = len(os.sched_getaffinity(0))
    except AttributeError:
        nproc = os.cpu_count()
    return dict(
        nproc=nproc,
        cpu_count=os.cpu_count(),
        cpu_model=cpu_model or platform.processor() or "unknown",
        mem_total_gib=mem_gib,
        python=platform.python_version(),
        python_implementation=platform.python_implementation(),
        platform=platform.platform(),
        load_average=[round(x, 2) for x in os.getloadavg()],
    )


def git_revision() -> str | None:
    try:
        head = subprocess.run(
            ["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(ROOT), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None
    return head + ("+dirty" if dirty else "")


def invoked_python() -> str:
    """This interpreter as the user would type it: relative when inside the project."""
    executable = Path(sys.executable)
    with contextlib.suppress(ValueError):
        return str(executable.relative_to(ROOT))
    return str(executable)


def write_atomic(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, 0o644)  # mkstemp makes it 0600; the results are meant to be read
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def fmt_number(value: float | None, digits: int = 0) -> str:
    if value is None:
        return "n/a"
    if digits == 0:
        return f"{value:,.0f}"
    return f"{value:,.{digits}f}"


def fmt_ratio(value: float | None, unit: str) -> str:
    if value is None:
        return "n/a"
    if unit == "MiB":
        return f"{value:,.0f}"
    if unit == "s":
        return f"{value:.3f}"
    if unit == "load":
        return f"{value:.2f}"
    if abs(value) >= 100:
        return f"{value:,.0f}"
    if abs(value) >= 0.1:
        return f"{value:.2f}"
    return f"{value:.3g}"


def markdown(report: dict[str, Any]) -> str:
    m = report["machine"]
    s = report["settings"]
    ns = s["n"]
    lines = [
        "# asyncmsn vs peers: beacon workload throughput",
        "",
        f"- machine: {m['nproc']} CPU(s), {m['cpu_model']}, {m['mem_total_gib']} GiB, "
        f"{m['platform']}; load average (1, 5, 15 min) at start {m['load_average']}"
        + (f", at end {m['load_average_end']}" if "load_average_end" in m else ""),
        f"- python: {m['python_implementation']} {m['python']}; "
        + "; ".join(
            f"{name}: {info.get('python', '?')} "
            + " ".join(f"{k} {v}" for k, v in sorted(info.get("packages", {}).items()))
            for name, info in report["interpreters"].items()
        ),
        f"- asyncmsn revision: {report['revision'] or 'unknown'}; started {report['started']}, "
        f"finished {report['finished'] or '(running)'}"
        + ("" if report["complete"] else " **(incomplete)**"),
        f"- command: `{report['command']}`",
        f"- workload: n robots uniform in a square giving ~12 neighbours within 100 m, "
        f"{RATE_HZ:g} Hz beacons, seed {SEED}; radio runs {s['duration']:g} simulated s; "
        f"ours mobile runs "
        + ", ".join(f"{s['mobile_durations'][str(n)]:g} s at n={n}" for n in ns)
        + f"; sync numpy runs {s['steps']} steps of dt = {s['dt']:g} s; the compiled reference "
        f"runs ours mobile's window at dt = 0.1 s, repeated to at least "
        f"{s['reference_robot_steps']:g} robot-steps, interleaved with ours mobile, "
        f"{s['rounds']} round(s) each (A B A B)",
        "",
        "## Ratios",
        "",
        "| metric | unit | " + " | ".join(f"n={n}" for n in ns) + " |",
        "|---|---|" + "---:|" * len(ns),
    ]
    for row in report["ratios"]:
        cells = [fmt_ratio(row["values"][str(n)], row["unit"]) for n in ns]
        lines.append(f"| {row['label']} | {row['unit']} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "## Measurements",
        "",
        "Rates are per second of wall time of the run phase (setup excluded); "
        "peak RSS is the child process's own (ru_maxrss). "
        "For ours mobile the control rate is control updates/s, for sync numpy and the "
        "compiled reference robot-steps/s. Load: the 1-minute load average before the run.",
        "",
        "| n | implementation | sim s | wall s | setup s | deliveries/s | control/s | "
        "sim s / wall s | peak RSS MiB | load | status |",
        "|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---|",
    ]
    for run in report["runs"]:
        mm = run.get("metrics") or {}
        status = run["status"]
        if run.get("reason"):
            status += f" ({run['reason']})"
        label = run["impl"]
        if run["impl"] == WSNSIMPY and run.get("result"):
            label += f" ({run['result'].get('setup', '?')} setup)"
        if run["impl"] in (OURS_MOBILE, COMPILED_REFERENCE):
            label += f" (round {run['round']})"
        lines.append(
            f"| {run['n']} | {label} | {run['sim_seconds']:g} | "
            f"{fmt_number(mm.get('wall_s'), 2)} | {fmt_number(mm.get('setup_s'), 3)} | "
            f"{fmt_number(mm.get('deliveries_per_s'))} | {fmt_number(mm.get('control_per_s'))} | "
            f"{fmt_number(mm.get('sim_s_per_wall_s'), 3)} | "
            f"{fmt_number(mm.get('peak_rss_mib') or run.get('child_peak_rss_mib'))} | "
            f"{fmt_number(run.get('load_average_before'), 2)} | {status} |"
        )
    if report["notes"]:
        lines += ["", "## Notes", ""] + [f"- {note}" for note in report["notes"]]
    return "\n".join(lines) + "\n"


def write_report(out: Path, report: dict[str, Any]) -> None:
    report["ratios"] = ratio_rows(report["runs"], report["settings"]["n"])
    write_atomic(out / "compare.json", json.dumps(report, indent=2) + "\n")
    write_atomic(out / "compare.md", markdown(report))


# --------------------------------------------------------------------------- main


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--n", type=int, nargs="+", help="robot counts (default 1000 5000 10000)")
    parser.add_argument(
        "--duration", type=float, help="simulated seconds of the radio runs (default 10)"
    )
    parser.add_argument(
        "--mobile-duration",
        type=float,
        help="simulated seconds of our mobile runs (default max(0.5, min(10, 2000 / n)))",
    )
    parser.add_argument("--steps", type=int, help="sync numpy steps (default 200)")
    parser.add_argument("--dt", type=float, default=0.05, help="sync numpy step (default 0.05)")
    parser.add_argument(
        "--peers",
        type=Path,
        default=DEFAULT_PEERS,
        help=f"folder of the peer scripts (default {DEFAULT_PEERS})",
    )
    parser.add_argument(
        "--out", type=Path, default=DEFAULT_OUT, help=f"output folder (default {DEFAULT_OUT})"
    )
    parser.add_argument(
        "--skip-slow",
        action="store_true",
        help=f"skip {NAIVE_PROCESS} (the slowest peer, in no ratio) at n >= {SLOW_FROM}",
    )
    parser.add_argument(
        "--quick",
        action="store_true",
        help="n = 100, 1 s, only the peers needing no install, with the project's python",
    )
    parser.add_argument(
        "--rounds",
        type=int,
        help=f"interleaved runs of ours mobile and the compiled reference each (default "
        f"{ROUNDS}, 2 with --quick); the best of each is compared",
    )
    parser.add_argument(
        "--reference-robot-steps",
        type=float,
        help=f"robot-steps each reference run times (default {REFERENCE_ROBOT_STEPS:g}, "
        "2e5 with --quick)",
    )
    parser.add_argument(
        "--reference-only",
        action="store_true",
        help="run only ours mobile and the compiled reference, interleaved (no peers)",
    )
    parser.add_argument(
        "--timeout", type=float, default=3600.0, help="seconds allowed per run (default 3600)"
    )
    args = parser.parse_args(argv)
    if args.n is None:
        args.n = [100] if args.quick else list(DEFAULT_NS)
    args.n = sorted(set(args.n))
    if args.duration is None:
        args.duration = 1.0 if args.quick else 10.0
    if args.mobile_duration is None and args.quick:
        args.mobile_duration = 1.0
    if args.rounds is None:
        args.rounds = 2 if args.quick else ROUNDS
    if args.reference_robot_steps is None:
        args.reference_robot_steps = 2e5 if args.quick else REFERENCE_ROBOT_STEPS
    if args.rounds < 1:
        parser.error("--rounds: at least 1")
    if args.steps is None:
        args.steps = max(1, round(1.0 / args.dt)) if args.quick else 200
    args.peers = args.peers.resolve()
    args.out = args.out.resolve()
    if min(args.n) < 2:
        parser.error("--n: robot counts must be at least 2")
    return args


def peer_interpreters(args: argparse.Namespace, ours_py: Path) -> dict[str, Path | None]:
    """Which python runs each peer (``None``: not run; the reason goes to ``peer_reasons``)."""
    impls = list(PEER_SCRIPTS)
    args.peer_reasons = {}
    if args.reference_only:
        args.peer_reasons = dict.fromkeys(impls, "--reference-only")
        return dict.fromkeys(impls)
    if not args.peers.is_dir():
        log(f"peers folder {args.peers} not found: peer runs skipped (give it with --peers DIR)")
        args.peer_reasons = dict.fromkeys(impls, f"peers folder {args.peers} not found")
        return dict.fromkeys(impls)
    missing = [impl for impl in impls if not (args.peers / PEER_SCRIPTS[impl]).is_file()]
    for impl in missing:
        log(f"{args.peers / PEER_SCRIPTS[impl]} not found: {impl} skipped")
        args.peer_reasons[impl] = f"{PEER_SCRIPTS[impl]} not found"
    if args.quick:
        chosen = {impl: (ours_py if impl in QUICK_PEERS else None) for impl in impls}
        for impl in impls:
            if impl not in QUICK_PEERS:
                args.peer_reasons[impl] = "--quick runs only the peers needing no install"
    else:
        venv_py = ensure_peers_venv(args.peers, PEERS_VENV)
        if venv_py is None:
            log("falling back to the project's python for the peers needing only simpy/numpy")
            chosen = {impl: (ours_py if impl != WSNSIMPY else None) for impl in impls}
            args.peer_reasons[WSNSIMPY] = "the peers' virtualenv could not be set up"
        else:
            chosen = dict.fromkeys(impls, venv_py)
    for impl in missing:
        chosen[impl] = None
    return chosen


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    ours_py = PROJECT_VENV_PYTHON if PROJECT_VENV_PYTHON.exists() else Path(sys.executable)
    peers_py = peer_interpreters(args, ours_py)
    interpreters = {"project": interpreter_info(ours_py)}
    venv_used = {p for p in peers_py.values() if p is not None and p != ours_py}
    if venv_used:
        interpreters["peers"] = interpreter_info(next(iter(venv_used)))
    jobs = plan(args, ours_py, peers_py)
    report: dict[str, Any] = dict(
        schema=1,
        complete=False,
        started=datetime.datetime.now().astimezone().isoformat(timespec="seconds"),
        finished=None,
        command=shlex.join([invoked_python(), *sys.argv]),
        revision=git_revision(),
        machine=machine_info(),
        interpreters=interpreters,
        settings=dict(
            n=args.n,
            duration=args.duration,
            mobile_durations={str(n): args.mobile_duration or mobile_duration(n) for n in args.n},
            steps=args.steps,
            dt=args.dt,
            rounds=args.rounds,
            reference_robot_steps=args.reference_robot_steps,
            reference_only=args.reference_only,
            rate_hz=RATE_HZ,
            seed=SEED,
            quick=args.quick,
            skip_slow=args.skip_slow,
            peers=str(args.peers),
            peers_found=args.peers.is_dir(),
            timeout_s=args.timeout,
        ),
        notes=skipped_runs(args, peers_py),
        runs=[],
        ratios=[],
    )
    log(f"{len(jobs)} runs; writing {args.out / 'compare.md'} and compare.json")
    failures = 0
    try:
        for index, job in enumerate(jobs, 1):
            log(f"[{index}/{len(jobs)}] {job.impl} n={job.n}: {shlex.join(job.cmd)}")
            load_before = round(os.getloadavg()[0], 2)
            child = run_child(job.cmd, job.cwd, args.timeout)
            result = last_json_line(child["stdout"])
            run: dict[str, Any] = dict(
                impl=job.impl,
                workload=job.workload,
                n=job.n,
                sim_seconds=job.sim_seconds,
                round=job.round,
                interpreter=job.interpreter,
                command=shlex.join(job.cmd),
                cwd=str(job.cwd),
                status="ok",
                elapsed_s=child["elapsed_s"],
                load_average_before=load_before,
                child_peak_rss_mib=child["child_peak_rss_mib"],
                result=result,
                metrics=None,
            )
            if child["timed_out"]:
                run.update(status="timeout", reason=f"> {args.timeout:g} s")
            elif child["returncode"] == STOPPED_EARLY_EXIT:
                # Its rates would be per simulated second it never ran.
                tail = child["stderr"].strip().splitlines()[-1:]
                run.update(status="refused", reason="the run stopped early", stderr=tail)
            elif child["returncode"] != 0 or result is None:
                tail = child["stderr"].strip().splitlines()[-5:]
                run.update(status="failed", reason=f"exit {child['returncode']}", stderr=tail)
            else:
                # Our runs say how long they simulated (their end_time); peers run as told.
                run["sim_seconds"] = result.get("sim_seconds", job.sim_seconds)
                run["metrics"] = metrics(job.impl, result, run["sim_seconds"])
                run["metrics"].setdefault("peak_rss_mib", child["child_peak_rss_mib"])
            if run["status"] != "ok":
                failures += 1
                log(f"    {run['status']}: {run.get('reason')} {run.get('stderr', '')}")
            else:
                mm = run["metrics"]
                log(
                    f"    {child['elapsed_s']:.1f} s: deliveries/s {mm['deliveries_per_s']}, "
                    f"control/s {mm['control_per_s']}, peak {mm['peak_rss_mib']} MiB"
                )
            report["runs"].append(run)
            write_report(args.out, report)
    except KeyboardInterrupt:
        report["notes"].append("interrupted")
        write_report(args.out, report)
        log("interrupted; partial results written")
        return 130
    report["complete"] = True
    report["machine"]["load_average_end"] = [round(x, 2) for x in os.getloadavg()]
    report["finished"] = datetime.datetime.now().astimezone().isoformat(timespec="seconds")
    write_report(args.out, report)
    log(f"wrote {args.out / 'compare.md'}")
    print((args.out / "compare.md").read_text(), end="")
    return 1 if failures else 0


if __name__ == "__main__":
    raise SystemExit(main())
