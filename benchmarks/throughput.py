"""Throughput and memory of asyncmsn on the standard beacon workload.

Workload: n robots uniform in a square sized so that each has about 12 others within the
100 m range, 10 Hz beacons with random phases. Two cases:

* ``radio``: controller off (static robots), 1 ms constant latency, no loss:
  deliveries per second of wall time.
* ``mobile``: the spring law with ``pdt``, ``on_receive``, 10 % loss, latency uniform in
  [0.5, 1.5] ms: control updates per second and simulated seconds per wall second.

Each (case, n) runs in its own subprocess so that peak memory (``ru_maxrss``) is its own.
Rates are per wall second of the run; ``cpu_s`` and ``control_updates_per_cpu_s`` give the
run's CPU time (``time.process_time``), which a shared machine's load moves less.

    python benchmarks/throughput.py                      # all cases, n = 100, 1000, 10000
    python benchmarks/throughput.py --n 100 1000 --case radio --duration 5
    python benchmarks/throughput.py --one radio 1000 10  # one case, prints one JSON line
"""

from __future__ import annotations

import argparse
import json
import math
import resource
import subprocess
import sys
import time

RANGE = 100.0
DEGREE = 12.0


def square_side(n: int, radio_range: float = RANGE, degree: float = DEGREE) -> float:
    """Side of the square giving ``degree`` expected neighbours, boundary effect included.

    For two uniform points in a unit square, P(distance < r) = π r² − 8/3 r³ + r⁴/2 (r ≤ 1).
    """
    target = degree / max(n - 1, 1)
    prob = lambda r: math.pi * r * r - 8.0 / 3.0 * r**3 + 0.5 * r**4  # noqa: E731
    if target >= prob(1.0):
        return radio_range
    low, high = 1e-9, 1.0
    for _ in range(100):
        mid = 0.5 * (low + high)
        low, high = (mid, high) if prob(mid) < target else (low, mid)
    return radio_range / (0.5 * (low + high))


def scenario(case: str, n: int, duration: float, seed: int = 1):
    """The validated config of one benchmark case."""
    from asyncmsn.config.models import ScenarioConfig

    side = square_side(n)
    radio = dict(range=RANGE, rate=10.0, jitter=0.01, neighbour_timeout=0.5)
    if case == "radio":
        radio.update(loss=0.0, latency=0.001)
        controller = dict(enabled=False)
    else:
        radio.update(loss=0.1, latency=dict(kind="uniform", low=0.0005, high=0.0015))
        controller = dict(enabled=True, k=0.25, c=40.0, kv=1.0, update="on_receive")
    return ScenarioConfig.model_validate(
        dict(
            seed=seed,
            duration=duration,
            robots=dict(count=n, placement=dict(kind="uniform", box=[0, 0, side, side])),
            controller=controller,
            neighbourhood=dict(kind="pdt"),
            radio=radio,
            logging=dict(interval=1.0),
            # Coverage geometry is an analysis cost (Voronoi cells each sample, about 12 ms
            # at n = 1000), not the simulator's: measured apart, off here.
            coverage=dict(enabled=False),
        )
    )


class StoppedEarly(RuntimeError):
    """A run that ended before its configured duration: its rates would be wrong."""


def measure(case: str, n: int, duration: float) -> dict:
    """Run one case in this process and return its figures.

    Simulated time is the run's own ``end_time``, never the configured duration.

    Raises:
        StoppedEarly: If the run stopped before ``duration`` (the verdict's divergence
            stop); its figures are in the exception's second argument, not reported.
    """
    from asyncmsn.simulation import Simulation

    cfg = scenario(case, n, duration)
    start = time.perf_counter()
    sim = Simulation(cfg)
    setup = time.perf_counter() - start
    start, cpu_start = time.perf_counter(), time.process_time()
    result = sim.run()
    wall = time.perf_counter() - start
    # CPU time of the run too: on a shared machine it moves less with the load than wall time.
    cpu = time.process_time() - cpu_start
    summary = result.summary
    simulated = summary["end_time"]
    peak_mib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    row = dict(
        case=case,
        n=n,
        sim_seconds=simulated,
        stopped_early=summary["stopped_early"],
        setup_s=round(setup, 3),
        wall_s=round(wall, 3),
        cpu_s=round(cpu, 3),
        deliveries=summary["packets"]["delivered"],
        deliveries_per_s=round(summary["packets"]["delivered"] / wall),
        broadcasts_per_s=round(summary["broadcasts"] / wall),
        control_updates_per_s=round(summary["control_updates"] / wall),
        control_updates_per_cpu_s=round(summary["control_updates"] / cpu) if cpu > 0 else None,
        sim_s_per_wall_s=round(simulated / wall, 4),
        peak_rss_mib=round(peak_mib, 1),
    )
    if summary["stopped_early"] or simulated < duration:
        raise StoppedEarly(
            f"{case} n={n}: the run stopped at t = {simulated:g} s of {duration:g} s "
            f"({summary['verdict_reason']}); not reported",
            row,
        )
    return row


def workload_parser(
    doc: str, n: list[int], duration: float | None, duration_help: str
) -> argparse.ArgumentParser:
    """The options of a script over this workload: ``--n``, ``--case`` and ``--duration``."""
    parser = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawTextHelpFormatter)
    parser.add_argument("--n", type=int, nargs="+", default=n)
    parser.add_argument("--case", choices=["radio", "mobile", "both"], default="both")
    parser.add_argument("--duration", type=float, default=duration, help=duration_help)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = workload_parser(
        __doc__,
        [100, 1000, 10000],
        None,
        "simulated seconds (default: 10 for radio, shorter for big mobile)",
    )
    parser.add_argument(
        "--one",
        nargs=3,
        metavar=("CASE", "N", "DURATION"),
        help="run one case here and print its JSON line",
    )
    args = parser.parse_args(argv)
    if args.one:
        case, n, duration = args.one
        try:
            print(json.dumps(measure(case, int(n), float(duration))))
        except StoppedEarly as exc:
            print(exc.args[0], file=sys.stderr)
            return 3
        return 0
    cases = ["radio", "mobile"] if args.case == "both" else [args.case]
    rows, refused = [], 0
    for case in cases:
        for n in args.n:
            duration = args.duration or (10.0 if case == "radio" else max(0.5, min(10.0, 2000 / n)))
            out = subprocess.run(
                [sys.executable, __file__, "--one", case, str(n), str(duration)],
                capture_output=True,
                text=True,
            )
            if out.returncode != 0:
                refused += 1
                print(out.stderr.strip().splitlines()[-1], file=sys.stderr, flush=True)
                continue
            row = json.loads(out.stdout.strip().splitlines()[-1])
            rows.append(row)
            print(json.dumps(row), flush=True)
    header = [
        "case",
        "n",
        "sim_seconds",
        "setup_s",
        "wall_s",
        "deliveries_per_s",
        "control_updates_per_s",
        "sim_s_per_wall_s",
        "peak_rss_mib",
    ]
    print("\n| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    for row in rows:
        print("| " + " | ".join(str(row[key]) for key in header) + " |")
    return 1 if refused else 0


if __name__ == "__main__":
    raise SystemExit(main())
