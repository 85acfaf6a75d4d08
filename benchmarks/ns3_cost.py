"""Cost of the ns-3 radio backend against the native one, and of loading ns-3.

Workload: ``throughput.py``'s mobile case without loss and latency (the ns-3 backend refuses
them: its PHY decides): n robots uniform in a square giving about 12 neighbours within 100 m,
the spring law with ``pdt`` and ``on_receive`` updates (so ns-3 stops at every delivery
instant: the backend's worst case), beacons at ``rate`` Hz with 1 % jitter. The ns-3 backend
runs LR-WPAN with ALOHA (its default) and log-distance loss; its reach is about 115 m (half
the frames lost to noise), so the neighbourhoods are alike.

Figures: wall seconds of ``Simulation.run`` per simulated second (construction apart), and
the one-off cost of loading ns-3 and compiling the C++ shims, measured in a fresh process.

    python benchmarks/ns3_cost.py                                 # n = 20, 100, 500; 5, 20 Hz
    python benchmarks/ns3_cost.py --n 20 --rate 5 --duration 1    # one cell, quick
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from throughput import RANGE, square_side

IMPORT = (
    "import time; t = time.perf_counter(); from ns import ns; t1 = time.perf_counter(); "
    "from asyncmsn.radio.ns3 import shim; shim.device('lrwpan'); t2 = time.perf_counter(); "
    "print(t1 - t, t2 - t1)"
)


def scenario(backend: str, n: int, rate: float, duration: float, seed: int = 1):
    """The validated config of one cell."""
    from asyncmsn.config.models import ScenarioConfig

    side = square_side(n)
    radio = dict(range=RANGE, rate=rate, jitter=0.01, neighbour_timeout=0.5, backend=backend)
    return ScenarioConfig.model_validate(
        dict(
            seed=seed,
            duration=duration,
            robots=dict(count=n, placement=dict(kind="uniform", box=[0, 0, side, side])),
            controller=dict(enabled=True, k=0.25, c=40.0, kv=1.0, update="on_receive"),
            neighbourhood=dict(kind="pdt"),
            radio=radio,
            logging=dict(interval=1.0),
            coverage=dict(enabled=False),
        )
    )


def measure(backend: str, n: int, rate: float, duration: float) -> dict:
    """Wall time of one run, per simulated second, with its delivery counts."""
    from asyncmsn.simulation import Simulation

    t0 = time.perf_counter()
    sim = Simulation(scenario(backend, n, rate, duration))
    t1 = time.perf_counter()
    summary = sim.run().summary
    t2 = time.perf_counter()
    return dict(
        backend=backend,
        n=n,
        rate=rate,
        duration=duration,
        build_s=round(t1 - t0, 3),
        wall_per_sim_s=round((t2 - t1) / summary["end_time"], 4),
        delivered_per_s=round(summary["packets"]["delivered"] / summary["end_time"]),
        updates=summary["control_updates"],
    )


def import_cost() -> dict:
    """Seconds to load ns-3 (``from ns import ns``) and to compile the shims, fresh process."""
    out = subprocess.run(
        [sys.executable, "-c", IMPORT], capture_output=True, text=True, check=True
    ).stdout.split()
    return dict(import_ns3_s=round(float(out[-2]), 2), compile_shims_s=round(float(out[-1]), 2))


def main(argv: list[str] | None = None) -> None:
    """Print one JSON line per cell (both backends), then the import cost."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--n", type=int, nargs="+", default=[20, 100, 500])
    parser.add_argument("--rate", type=float, nargs="+", default=[5.0, 20.0])
    parser.add_argument("--duration", type=float, default=2.0, help="simulated seconds")
    args = parser.parse_args(argv)
    measure("ns3", 3, 5.0, 0.2)  # ns-3 loaded and the shims compiled outside the timings
    for n in args.n:
        for rate in args.rate:
            for backend in ("native", "ns3"):
                print(json.dumps(measure(backend, n, rate, args.duration)), flush=True)
    print(json.dumps(import_cost()), flush=True)


if __name__ == "__main__":
    main()
