"""Compile every kernel ahead of the runs that need them, a group of scenarios per process.

numba compiles a kernel the first time it is called and keeps it in its on-disk cache. A
fresh install pays that once, about a minute of CPU for the mobile path and the compiled MAC
together. Processes that start cold side by side (the workers of a batch or of a parallel test
run) each compile the same kernels at once. ``python -m asyncmsn.warmup`` compiles them
first, the :data:`GROUPS` in parallel processes, so that every later process loads them from
the cache. It leaves a stamp beside the cache and does nothing while the stamp matches the
package's sources and the Python and numba versions.

:data:`SCENARIOS` are small runs of the embedded default scenario that between them reach
every file of kernels; ``tests/test_interpreted.py`` runs the same ones with interpreted and
compiled kernels and compares their tables.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import subprocess
import sys
from collections.abc import Iterable, Sequence
from pathlib import Path

__all__ = ["GROUPS", "SCENARIOS", "run_scenario", "warm", "warm_in_parallel"]

_SHORT = ["robots.count=10", "duration=3"]
_FAULTS = (
    "faults=[{kind: crash, robots: [3], at: 1}, {kind: freeze, robots: [4], at: 0.5, "
    "duration: 1}, {kind: mute, robots: [5], at: 1, duration: 1}, "
    "{kind: deaf, robots: [6], at: 1.5, duration: 1}]"
)
_UNICYCLE = [
    "robots.count=8", "duration=2", "robots.dynamics=unicycle",
    "robots.unicycle={offset: 0.5, max_forward_speed: 1.5, max_turn_rate: 4.0, "
    "heading_step: 0.01, headings: random}",
    "radio.loss=0.1", "radio.latency={kind: uniform, low: 0.001, high: 0.02}",
]  # fmt: skip
_OBSTACLES = [
    *_SHORT, "robots.placement={kind: uniform, box: [5, 5, 80, 80]}", "radio.range=120",
    "world={arena: [0, 0, 300, 200], obstacles: [{kind: disc, centre: [120, 70], radius: 15}, "
    "{kind: polygon, vertices: [[200, 120], [250, 120], [250, 160], [215, 170]]}, "
    "{kind: segment, a: [150, 200], b: [150, 130]}], sensing_range: 30, sensing_rate: 5, "
    "k_obstacle: 0.25, c_obstacle: 15, repulsive_only: true, crashed_robots: obstacle}",
    "faults=[{kind: crash, robots: [4], at: 1}]",
]  # fmt: skip
_FORMATION = [
    "duration=6", "robots.count=7",
    "robots.placement={kind: explicit, positions: [[0, 0], [40, 0], [20, 34.641], "
    "[-20, 34.641], [-40, 0], [-20, -34.641], [20, -34.641]]}",
    "controller={k: 0.25, c: 40, kv: 1.0, update: on_receive, hold: predict, control_rate: 20, "
    "reference: {waypoints: [[0, 0], [400, 0], [400, 120], [0, 120]], speed: 4.0, gain: 1.0, "
    "start: 5.0}}",
    "radio.range=60", "radio.rate=10", "radio.loss=0.1", "radio.neighbour_timeout=1.0",
    "radio.latency={kind: uniform, low: 0.001, high: 0.02}",
    "coverage.region=[-100, -100, 500, 220]",
]  # fmt: skip

SCENARIOS: dict[str, list[str]] = {
    "spring": _SHORT,
    "faults": [*_SHORT, _FAULTS],
    "unicycle": _UNICYCLE,
    "obstacles": _OBSTACLES,
    "lloyd": [*_SHORT, "controller.kind=lloyd"],
    "repulsive": [*_SHORT, "controller.kind=repulsive"],
    "packet_log": [*_SHORT, "logging.packets=true"],
    "radio_only": [*_SHORT, "controller.enabled=false"],
    "radio_packet_log": [*_SHORT, "controller.enabled=false", "logging.packets=true"],
    "csma_sinr": [*_SHORT, "controller.enabled=false", "radio.mac.kind=csma"],
    "csma_moving": [*_SHORT, "radio.mac.kind=csma"],
    "formation": _FORMATION,
}
"""Overrides of the embedded default scenario, by name: the spring update with its arrivals and
odometry (holonomic, with loss, latency and four kinds of fault), the unicycle's, walls and
obstacles (impact, repulsive readings), Lloyd's cells, the repulsive law, the packet log on the
mobile path and on the radio-only calendar, the beacon calendar and compiled broadcast of a
radio-only fleet, the compiled MAC on the SINR medium (static and moving), and the swept raster
of a formation reference."""

GROUPS: tuple[tuple[str, ...], ...] = (
    ("spring", "faults", "packet_log", "unicycle", "obstacles", "lloyd", "repulsive"),
    ("csma_sinr", "csma_moving", "radio_only", "radio_packet_log", "formation"),
)
"""The :data:`SCENARIOS` one process each compiles: the mobile path and the controllers in
one, the compiled MAC and the radio-only calendar in the other: 66–69 s of CPU each on an
empty cache."""


def run_scenario(name: str):
    """Run scenario ``name`` of :data:`SCENARIOS` in this process.

    Returns:
        The run's :class:`asyncmsn.result.Result`.
    """
    from asyncmsn.config import load_config
    from asyncmsn.simulation import Simulation

    return Simulation(load_config(None, SCENARIOS[name])).run()


def warm(names: Iterable[str]) -> None:
    """Run the named scenarios here, compiling (or loading) the kernels they reach."""
    for name in names:
        run_scenario(name)


def _stamp() -> tuple[Path, str]:
    """Where the stamp of the last warm-up is kept, and what it must read to be current."""
    from importlib.metadata import version

    package = Path(__file__).resolve().parent
    sha = hashlib.sha256(f"{sys.version} numba {version('numba')}".encode())
    for path in sorted(package.rglob("*.py")):
        sha.update(path.relative_to(package).as_posix().encode())
        sha.update(path.read_bytes())
    folder = Path(os.environ["NUMBA_CACHE_DIR"]) if os.environ.get("NUMBA_CACHE_DIR") else package
    return folder / "__pycache__" / "warmup.stamp", sha.hexdigest()


def warm_in_parallel(groups: Sequence[Sequence[str]] = GROUPS) -> bool:
    """Warm each group of scenarios in a process of its own, all at once; wait for them.

    Returns:
        Whether any work was done: ``False`` when the stamp says the cache is current.

    Raises:
        RuntimeError: If a group's process fails, with what it wrote to stderr.
    """
    stamp, current = _stamp()
    try:
        if stamp.read_text() == current:
            return False
    except OSError:
        pass
    processes = [
        subprocess.Popen(
            [sys.executable, "-m", "asyncmsn.warmup", *group],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
            env={**os.environ, "ASYNCMSN_JIT": "1"},
        )
        for group in groups
    ]
    failed = []
    for group, process in zip(groups, processes, strict=True):
        _, stderr = process.communicate()
        if process.returncode:
            failed.append(f"{' '.join(group)}: exit {process.returncode}\n{stderr}")
    if failed:
        raise RuntimeError("warming the kernels failed:\n" + "\n".join(failed))
    try:
        stamp.parent.mkdir(parents=True, exist_ok=True)
        stamp.write_text(current)
    except OSError:
        pass  # a read-only install: warmed, but warmed again next time
    return True


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m asyncmsn.warmup [SCENARIO ...]``: warm those here, or every group at once."""
    parser = argparse.ArgumentParser(prog="python -m asyncmsn.warmup", description=__doc__)
    parser.add_argument("scenarios", nargs="*", metavar="SCENARIO", help=", ".join(SCENARIOS))
    args = parser.parse_args(argv)
    unknown = sorted(set(args.scenarios) - set(SCENARIOS))
    if unknown:
        parser.error(f"unknown scenarios {', '.join(unknown)}; choose from {', '.join(SCENARIOS)}")
    if args.scenarios:
        warm(args.scenarios)
    else:
        warm_in_parallel()
    return 0


if __name__ == "__main__":
    sys.exit(main())
