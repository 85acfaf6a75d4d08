"""Start-up: a 10-robot, 1 s ``asyncmsn run`` against the bare import of its libraries.

Each measurement is a fresh interpreter (``subprocess``), repeated; wall and CPU (user + sys)
times are reported as medians, and the ratio the first-contact target is stated in (run ÷
bare import of numpy, scipy, pandas and simpy). ``--phases`` also times, in one process, what
the run spends where (imports, kernel loading, simulating, tables, picture), in the order and
with the garbage collector as ``asyncmsn run`` has them. Prints JSON.

    .venv/bin/python benchmarks/startup.py [--repeat 5] [--phases]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time

BARE = [sys.executable, "-c", "import numpy, scipy, pandas, simpy"]
RUN = [sys.executable, "-m", "asyncmsn", "run", "--set", "robots.count=10", "--set", "duration=1"]

PHASES = """
import gc, sys, time
from pathlib import Path
last = [time.process_time(), time.perf_counter()]
rows = {}
def mark(label):
    cpu, wall = time.process_time(), time.perf_counter()
    rows[label] = {"cpu_s": round(cpu - last[0], 3), "wall_s": round(wall - last[1], 3)}
    last[:] = [cpu, wall]
import numpy, scipy, pandas, simpy; mark("numpy scipy pandas simpy")
from asyncmsn.config import load_config; mark("asyncmsn.config (pydantic models)")
cfg = load_config(None, ["robots.count=10", "duration=1"]); mark("load_config")
gc.disable()  # as `asyncmsn run` imports its stacks (cli._collector_paused)
import scipy.spatial, scipy.sparse.csgraph; mark("scipy.spatial, csgraph")
from asyncmsn import jit
from asyncmsn.config.work import estimate
if estimate(cfg).copies_bound <= jit.INTERPRET_AT_MOST:  # as `asyncmsn run` decides
    jit.interpret()
else:
    import numba
mark("numba (none if the kernels are interpreted)")
from asyncmsn.simulation import Simulation; mark("asyncmsn.simulation")
from asyncmsn.plots import save_final_deployment; mark("matplotlib (asyncmsn.plots)")
gc.freeze(); gc.enable()
sim = Simulation(cfg); mark("Simulation() (compiled kernels load from the cache)")
result = sim.run(); mark("simulate")
from asyncmsn.recording.writer import write_run
out = Path(sys.argv[1])
write_run(result, out, picture=False); mark("tables, manifest, summary")
save_final_deployment(result, out / "final_deployment.png"); mark("draw the picture")
print(__import__("json").dumps(rows))
"""


def timed(command: list[str], cwd: str) -> tuple[float, float]:
    """Wall and CPU seconds of one command (CPU of the child, user + sys)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run(command, cwd=cwd, check=True, capture_output=True)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="runs of each (default: 5)")
    parser.add_argument("--phases", action="store_true", help="also time the run's phases")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run([*RUN, "--out", "warm"], cwd=tmp, check=True, capture_output=True)
        bare = [timed(BARE, tmp) for _ in range(args.repeat)]
        run = [timed([*RUN, "--out", f"run{i}"], tmp) for i in range(args.repeat)]
        report = {
            "load_average": os.getloadavg()[0],
            "bare_import_wall_s": statistics.median(w for w, _ in bare),
            "bare_import_cpu_s": statistics.median(c for _, c in bare),
            "run_wall_s": statistics.median(w for w, _ in run),
            "run_cpu_s": statistics.median(c for _, c in run),
        }
        report["ratio_wall"] = report["run_wall_s"] / report["bare_import_wall_s"]
        report["ratio_cpu"] = report["run_cpu_s"] / report["bare_import_cpu_s"]
        if args.phases:
            done = subprocess.run(
                [sys.executable, "-c", PHASES, os.path.join(tmp, "phases")],
                check=True,
                capture_output=True,
                text=True,
            )
            report["phases"] = json.loads(done.stdout)
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
