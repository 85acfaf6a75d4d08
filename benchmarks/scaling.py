"""How asyncmsn scales from 1 000 to 100 000 robots: one table of both benchmark cases.

The workload of ``benchmarks/throughput.py`` (``radio``: static robots, deliveries per second;
``mobile``: the spring law over ``pdt``, control updates per second), at each n, each case in
a subprocess of its own (``throughput.py --one``) so that its peak RSS (``ru_maxrss``) and
start-up are its own. Per case: wall seconds per simulated second, the rate, peak RSS, setup
seconds and the 1-minute load average before and after the run. Simulated time is the
run's ``end_time``; a run that stopped early is refused (``throughput.StoppedEarly``).

Default simulated durations shrink with n so that each case takes seconds to a minute:
radio 10 s up to 10 000 robots and 1 s at 100 000; mobile 2 s, 0.5 s and 0.2 s.

    python benchmarks/scaling.py                          # n = 1000, 10000, 100000, both cases
    python benchmarks/scaling.py --n 1000 10000 --case mobile
    python benchmarks/scaling.py --n 40 --duration 0.2    # the smoke run of the test suite
    python benchmarks/scaling.py --json out.json          # the rows as JSON too
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from throughput import workload_parser

THROUGHPUT = Path(__file__).resolve().parent / "throughput.py"


def default_duration(case: str, n: int) -> float:
    """Simulated seconds of a case at n robots (see the module docstring)."""
    if case == "radio":
        return 10.0 if n <= 10_000 else 1.0
    return 2.0 if n <= 1_000 else 0.5 if n <= 10_000 else 0.2


def run_case(case: str, n: int, duration: float) -> dict:
    """``throughput.py --one`` in a subprocess, with the load average around it.

    Raises:
        RuntimeError: If the run failed or stopped early (its message says which).
    """
    load_before = os.getloadavg()[0]
    out = subprocess.run(
        [sys.executable, str(THROUGHPUT), "--one", case, str(n), str(duration)],
        capture_output=True,
        text=True,
    )
    if out.returncode != 0:
        lines = out.stderr.strip().splitlines() or ["(no output)"]
        raise RuntimeError(f"{case} n={n}: {lines[-1]}")
    row = json.loads(out.stdout.strip().splitlines()[-1])
    simulated = row["sim_seconds"]
    rate = row["control_updates_per_s"] if case == "mobile" else row["deliveries_per_s"]
    return dict(
        case=case,
        n=n,
        sim_seconds=simulated,
        wall_s=row["wall_s"],
        cpu_s=row["cpu_s"],
        wall_per_sim_s=round(row["wall_s"] / simulated, 4),
        rate_name="control updates/s" if case == "mobile" else "deliveries/s",
        rate=rate,
        peak_rss_mib=row["peak_rss_mib"],
        setup_s=row["setup_s"],
        load_before=round(load_before, 2),
        load_after=round(os.getloadavg()[0], 2),
    )


HEADER = [
    "case",
    "n",
    "sim s",
    "wall s / sim s",
    "rate",
    "per wall s",
    "peak RSS MiB",
    "setup s",
    "load average",
]


def markdown(rows: list[dict]) -> str:
    """The rows as a Markdown table."""
    lines = ["| " + " | ".join(HEADER) + " |", "|---|---:|---:|---:|---|---:|---:|---:|---|"]
    for r in rows:
        cells = [
            r["case"],
            f"{r['n']:,}",
            f"{r['sim_seconds']:g}",
            f"{r['wall_per_sim_s']:.3g}",
            r["rate_name"],
            f"{r['rate']:,}",
            f"{r['peak_rss_mib']:,.0f}",
            f"{r['setup_s']:.2f}",
            f"{r['load_before']:.1f}–{r['load_after']:.1f}",
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = workload_parser(
        __doc__, [1_000, 10_000, 100_000], None, "simulated seconds (default: by n)"
    )
    parser.add_argument("--json", type=Path, default=None, help="also write the rows here")
    args = parser.parse_args(argv)
    cases = ["mobile", "radio"] if args.case == "both" else [args.case]
    rows, failed = [], 0
    for case in cases:
        for n in args.n:
            duration = args.duration or default_duration(case, n)
            try:
                row = run_case(case, n, duration)
            except RuntimeError as exc:
                failed += 1
                print(exc, file=sys.stderr, flush=True)
                continue
            rows.append(row)
            print(json.dumps(row), flush=True)
    print()
    print(markdown(rows))
    if args.json is not None:
        args.json.write_text(json.dumps(rows, indent=1) + "\n")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
