"""Batch throughput and the parent's memory: ``asyncmsn batch`` on a pool against one by one.

Runs the same sweep twice, one run after the other in this process (``--workers 0``) and on a
process pool, and reports the speed-up (the pool's time includes starting its workers); then
runs a sweep of many small runs on the pool and reports the parent's peak RSS, which must not
grow with the number of runs (the workers write the tables; the parent keeps one summary row
per run). Prints one JSON object.

    .venv/bin/python benchmarks/batch_throughput.py [--runs 48] [--memory-runs 500] [--workers 2]
"""

from __future__ import annotations

import argparse
import json
import resource
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import yaml

from asyncmsn.experiments.batch import run_batch
from asyncmsn.experiments.sweepfile import load_sweep


def sweep_file(folder: Path, robots: int, duration: float, runs: int) -> Path:
    base = {
        "duration": duration,
        "robots": {"count": robots, "placement": {"kind": "uniform", "box": [0, 0, 60, 60]}},
        "radio": {"rate": 4.0},
    }
    path = folder / f"sweep-{robots}-{runs}.yaml"
    path.write_text(yaml.safe_dump({"base": base, "sweep": {"grid": {"seed": list(range(runs))}}}))
    return path


def peak_rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=48, help="runs of the throughput sweep")
    parser.add_argument("--memory-runs", type=int, default=500, help="runs of the memory sweep")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        sweep = load_sweep(sweep_file(folder, 15, 30.0, args.runs))
        run_batch(sweep, folder / "warm", progress=False)  # compiled kernels cached, imports done
        start = time.perf_counter()
        run_batch(sweep, folder / "serial", progress=False)
        serial = time.perf_counter() - start
        start = time.perf_counter()
        with ProcessPoolExecutor(args.workers) as pool:
            run_batch(sweep, folder / "pool", pool, progress=False)
        pooled = time.perf_counter() - start

        small = load_sweep(sweep_file(folder, 5, 2.0, args.memory_runs))
        before = peak_rss_mib()
        start = time.perf_counter()
        with ProcessPoolExecutor(args.workers) as pool:
            run_batch(small, folder / "many", pool, progress=False)
        many = time.perf_counter() - start
        after = peak_rss_mib()
    print(
        json.dumps(
            dict(
                runs=args.runs,
                workers=args.workers,
                serial_s=round(serial, 3),
                pool_s=round(pooled, 3),
                speedup=round(serial / pooled, 3),
                memory_runs=args.memory_runs,
                memory_sweep_s=round(many, 3),
                parent_peak_rss_mib_before=round(before, 1),
                parent_peak_rss_mib_after=round(after, 1),
            ),
            indent=2,
        )
    )


if __name__ == "__main__":
    main()
