"""What ``logging.packets`` costs: run time of the standard workload with the log off and on.

The cases of ``benchmarks/throughput.py`` (``radio``, ``mobile``), each run with
``logging.packets`` off and on, interleaved (off, on, off, on, ...), each run in a
subprocess of its own that first makes a small warm-up run of the same case and setting (so
the first calls of the cached kernels are not counted), then times ``Simulation.run``, the
packets table included. The best of the repeats of each is kept, CPU time
(``time.process_time``) and wall time, with the 1-minute load average before each run; the
ratio is on / off. Simulated time is the run's ``end_time``.

    python benchmarks/packet_log_cost.py                       # radio and mobile, n = 1000, 1 s
    python benchmarks/packet_log_cost.py --n 1000 --duration 1 --repeat 3
    python benchmarks/packet_log_cost.py --one mobile 1000 1 on  # one run, one JSON line
    python benchmarks/packet_log_cost.py --same-process           # all runs in this process

``--same-process`` runs the interleaved pairs in this one process instead (as a batch of runs
would: the memory of earlier runs is reused, so fresh pages are not counted).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from throughput import scenario, workload_parser


def config(case: str, n: int, duration: float, packets: bool):
    """``throughput.scenario`` with ``logging.packets`` set."""
    cfg = scenario(case, n, duration)
    logging = cfg.logging.model_copy(update={"packets": packets})
    return cfg.model_copy(update={"logging": logging})


def measure(case: str, n: int, duration: float, packets: bool, warm_up: bool = True) -> dict:
    """One timed run in this process (after a warm-up run of 50 robots for 0.2 s)."""
    from asyncmsn.simulation import Simulation

    if warm_up:
        Simulation(config(case, 50, 0.2, packets)).run()
    sim = Simulation(config(case, n, duration, packets))
    load = os.getloadavg()[0]
    start, cpu_start = time.perf_counter(), time.process_time()
    result = sim.run()
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu_start
    table = result.tables.get("packets")
    return dict(
        case=case,
        n=n,
        packets=packets,
        sim_seconds=result.summary["end_time"],
        wall_s=round(wall, 4),
        cpu_s=round(cpu, 4),
        rows=None if table is None else len(table),
        load=round(load, 2),
    )


def run_here(case: str, n: int, duration: float, packets: bool) -> dict:
    """``measure`` in this process, warmed up once per setting."""
    warm = (case, packets) not in _WARM
    _WARM.add((case, packets))
    return measure(case, n, duration, packets, warm_up=warm)


_WARM: set[tuple[str, bool]] = set()


def run_one(case: str, n: int, duration: float, packets: bool) -> dict:
    """``measure`` in a subprocess of its own."""
    setting = "on" if packets else "off"
    out = subprocess.run(
        [sys.executable, __file__, "--one", case, str(n), str(duration), setting],
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    parser = workload_parser(__doc__, [1000], 1.0, "simulated seconds")
    parser.add_argument("--repeat", type=int, default=3, help="runs of each setting (best kept)")
    parser.add_argument("--one", nargs=4, metavar=("CASE", "N", "DURATION", "ON|OFF"))
    parser.add_argument("--same-process", action="store_true", help="no subprocesses")
    args = parser.parse_args(argv)
    if args.one:
        case, n, duration, setting = args.one
        print(json.dumps(measure(case, int(n), float(duration), setting == "on")))
        return 0
    cases = ["radio", "mobile"] if args.case == "both" else [args.case]
    table = []
    for case in cases:
        for n in args.n:
            runs = {False: [], True: []}
            for _ in range(args.repeat):
                for packets in (False, True):
                    run = run_here if args.same_process else run_one
                    row = run(case, n, args.duration, packets)
                    if row["sim_seconds"] < args.duration:
                        print(f"{case} n={n}: stopped early, not reported", file=sys.stderr)
                        return 1
                    runs[packets].append(row)
                    print(json.dumps(row), flush=True)
            off = min(runs[False], key=lambda r: r["cpu_s"])
            on = min(runs[True], key=lambda r: r["cpu_s"])
            loads = [r["load"] for r in runs[False] + runs[True]]
            table.append(
                (case, n, off["sim_seconds"], on["rows"], off["cpu_s"], on["cpu_s"],
                 round(on["cpu_s"] / off["cpu_s"], 2), min(r["wall_s"] for r in runs[False]),
                 min(r["wall_s"] for r in runs[True]), f"{min(loads):.2f}–{max(loads):.2f}")
            )  # fmt: skip
    header = ["case", "n", "sim s", "rows logged", "CPU s off", "CPU s on", "on / off",
              "wall s off", "wall s on", "load average"]  # fmt: skip
    print("\n| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    for row in table:
        print("| " + " | ".join(str(value) for value in row) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
