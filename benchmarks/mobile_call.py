"""CPU time per control update of the compiled mobile call, replayed from one captured state.

Whole runs on a shared machine spread by ±30 %; this replays one call instead. It runs the
mobile workload of ``throughput.py`` up to the first call of ``robot.mobile.run_mobile`` at or
after ``--at`` simulated seconds, copies that call's arguments (the fleet's tables, the range
index, the calendar, the draws), then calls it ``--repeat`` times on fresh copies of them, each
time from the same state, and reports CPU microseconds per control update (``process_time``;
best, first quartile and median) with the 1-minute load average. The loss and delay blocks are
replaced by long blocks of uniform draws (other numbers than the run's, same distribution),
so that a call runs until the range index needs its next snapshot (about 50 000 updates at
n = 10 000) rather than until the channel's next refill of draws. The numbers after the call
are not the run's; only its cost is measured.

    python benchmarks/mobile_call.py                     # n = 10 000, from 0.25 s, 15 times
    python benchmarks/mobile_call.py --n 1000 --at 1.0 --repeat 9
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import throughput

BLOCK = 4_000_000
"""Draws of the replayed call's loss and delay blocks."""


class _Captured(Exception):
    """Stops the run once the call's arguments are copied."""


def capture(n: int, at: float) -> tuple:
    """The arguments of the first ``run_mobile`` call at or after ``at`` (copies)."""
    from asyncmsn.robot import mobile
    from asyncmsn.simulation import Simulation

    sim = Simulation(throughput.scenario("mobile", n, at + 1.0))
    channel, run_mobile, saved = sim.channel, mobile.run_mobile, []
    rng = np.random.default_rng(0)
    blocks = {
        id(channel._loss_draws.values): rng.random(BLOCK),
        id(channel._delay_draws.values): rng.random(BLOCK),
        id(channel._loss_draws.position): np.zeros(1, dtype=np.int64),
        id(channel._delay_draws.position): np.zeros(1, dtype=np.int64),
    }

    def grab(*args):
        if sim.env.now < at:
            return run_mobile(*args)
        saved.append(tuple(_copy(blocks.get(id(a), a)) for a in args))
        raise _Captured

    mobile.run_mobile = grab
    try:
        sim.run()
    except _Captured:
        pass
    finally:
        mobile.run_mobile = run_mobile
    if not saved:
        raise RuntimeError(f"no compiled mobile call at or after t = {at} s")
    return saved[0]


def _copy(value):
    return value.copy() if isinstance(value, np.ndarray) else value


def _compact(args: list) -> None:
    """What ``Channel.prepare`` does for ``GROW``: room in the calendar, compacted or grown."""
    from asyncmsn.radio.calendar import Calendar
    from asyncmsn.robot import mobile

    names = mobile.run_mobile.py_func.__code__.co_varnames
    fields = ("rows", "ints", "links", "arena", "meta")
    at = [names.index(name) for name in ("rows", "ints", "links", "arena", "cmeta")]
    cal = Calendar.__new__(Calendar)
    for field, q in zip(fields, at, strict=True):
        setattr(cal, field, args[q])
    wanted = int(args[names.index("out")][0])
    cal.reserve(wanted, wanted)
    for field, q in zip(fields, at, strict=True):
        args[q] = getattr(cal, field)


def replay(args: tuple, repeat: int) -> dict:
    """Call ``run_mobile`` ``repeat`` times from ``args``; microseconds per update.

    A call that asks for room in the calendar (``GROW``) gets it as the channel gives it and
    goes on; the time of that is counted.
    """
    from asyncmsn.radio import compiled
    from asyncmsn.robot import mobile

    costs, updates = [], 0
    for _ in range(repeat + 1):  # the first loads the compiled call: not counted
        fresh = [_copy(a) for a in args]
        start = time.process_time()
        while mobile.run_mobile(*fresh) == compiled.GROW:
            _compact(fresh)
        cpu = time.process_time() - start
        updates = int(fresh[-1][mobile.S_UPDATES])
        costs.append(cpu / max(updates, 1) * 1e6)
    costs = sorted(costs[1:])
    return dict(
        updates_per_call=updates,
        best_us=round(costs[0], 3),
        q1_us=round(costs[len(costs) // 4], 3),
        median_us=round(costs[len(costs) // 2], 3),
    )


def main(argv: list[str] | None = None) -> int:
    """Parse the arguments, capture, replay, print one JSON line."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=10_000, help="robots (default 10000)")
    parser.add_argument("--at", type=float, default=0.25, help="simulated s (default 0.25)")
    parser.add_argument("--repeat", type=int, default=15, help="timed calls (default 15)")
    args = parser.parse_args(argv)
    load_before = os.getloadavg()[0]
    row = dict(n=args.n, at=args.at, repeat=args.repeat)
    row.update(replay(capture(args.n, args.at), args.repeat))
    row.update(load_before=round(load_before, 2), load_after=round(os.getloadavg()[0], 2))
    print(json.dumps(row))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
