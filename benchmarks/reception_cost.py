"""Cost of the shared medium on the ``radio`` workload, with and without a MAC.

Four variants: no MAC; CSMA with SINR reception (the compiled MAC, ``radio.contention``);
the same on SimPy timeouts and ``Channel.transmit`` (``-engine``, the reference it reproduces
bit for bit); CSMA with the collision rule (Python only).

The workload is ``benchmarks/throughput.py``'s ``radio`` case (static robots, about 12
neighbours within 100 m, 10 Hz beacons, 1 ms latency, no loss); ``csma`` adds unslotted
CSMA-CA with 32-byte frames at 250 kbit/s. Each run is its own subprocess, the variants
interleaved repeat by repeat (the machine may be shared: the load average is printed); the
figures are the wall and CPU times of ``Simulation.run`` (setup apart), best of ``--repeat``,
and their ratios to the no-MAC run of the same n. The first run in a process also loads the
compiled kernels from numba's cache (about 0.12 s, with or without a MAC); ``--warm``
runs 0.1 simulated seconds of the same scenario first, so that the timed run is the model's
steady cost alone.

    python benchmarks/reception_cost.py                 # n = 1000, 10 simulated seconds
    python benchmarks/reception_cost.py --n 300 1000 --duration 5 --repeat 3
    python benchmarks/reception_cost.py --variants none csma-sinr --repeat 5 --warm
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

VARIANTS = {
    "none": "none",
    "csma-sinr": {"kind": "csma", "reception": "sinr"},
    "csma-sinr-engine": {"kind": "csma", "reception": "sinr"},
    "csma-collision": {"kind": "csma", "reception": "collision"},
}


def measure(variant: str, n: int, duration: float, warm: bool = False) -> dict:
    """Run one variant here; its wall time and copy counts (``warm``: after a short run)."""
    from throughput import scenario

    from asyncmsn.config.models import ScenarioConfig
    from asyncmsn.radio import contention
    from asyncmsn.simulation import Simulation

    if variant.endswith("-engine"):
        contention.for_channel = lambda channel: None
    base = scenario("radio", n, duration).model_dump()
    base["radio"]["mac"] = VARIANTS[variant]
    if warm:
        Simulation(ScenarioConfig.model_validate({**base, "duration": 0.1})).run()
    cfg = ScenarioConfig.model_validate(base)
    sim = Simulation(cfg)
    start, cpu = time.perf_counter(), time.process_time()
    summary = sim.run().summary
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu
    return dict(
        variant=variant,
        n=n,
        sim_seconds=duration,
        wall_s=round(wall, 3),
        cpu_s=round(cpu, 3),
        broadcasts=summary["broadcasts"],
        delivered=summary["packets"]["delivered"],
        collided=summary["packets"]["collided"],
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawTextHelpFormatter
    )
    parser.add_argument("--n", type=int, nargs="+", default=[1000])
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--repeat", type=int, default=1)
    parser.add_argument("--warm", action="store_true", help="time a second run per process")
    parser.add_argument("--one", nargs=3, metavar=("VARIANT", "N", "DURATION"))
    parser.add_argument("--variants", nargs="+", choices=list(VARIANTS), default=list(VARIANTS))
    args = parser.parse_args(argv)
    if args.one:
        variant, n, duration = args.one
        print(json.dumps(measure(variant, int(n), float(duration), args.warm)))
        return 0
    rows = []
    variants = ["none"] + [v for v in args.variants if v != "none"]
    print(f"load average before: {os.getloadavg()}", flush=True)
    for n in args.n:
        best = {}
        for _ in range(args.repeat):
            for variant in variants:
                command = [sys.executable, __file__, "--one", variant, str(n), str(args.duration)]
                out = subprocess.run(
                    command + (["--warm"] if args.warm else []),
                    capture_output=True,
                    text=True,
                    check=True,
                )
                row = json.loads(out.stdout.strip().splitlines()[-1])
                for key in ("wall_s", "cpu_s"):
                    if variant in best:
                        row[key] = min(row[key], best[variant][key])
                best[variant] = row
        for row in best.values():
            row["ratio_to_none"] = round(row["wall_s"] / best["none"]["wall_s"], 2)
            row["cpu_ratio"] = round(row["cpu_s"] / best["none"]["cpu_s"], 2)
            rows.append(row)
            print(json.dumps(row), flush=True)
    print(f"load average after: {os.getloadavg()}")
    header = ["variant", "n", "sim_seconds", "wall_s", "ratio_to_none", "cpu_s", "cpu_ratio"]
    header += ["delivered", "collided"]
    print("\n| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    for row in rows:
        print("| " + " | ".join(str(row[key]) for key in header) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
