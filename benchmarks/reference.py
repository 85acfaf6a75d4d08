"""Compiled synchronous reference of the mobile workload: what one core does without events.

The workload of ``throughput.py mobile`` (and of the peers' ``_workload.py``): n robots uniform
in a square sized for about 12 neighbours within the 100 m range, the spring law
``u_i = -sum_j k (|p_i - p_j| - c) (p_i - p_j) / |p_i - p_j| - kv v_i`` (k = 0.25, c = 40 m,
kv = 1) over Gabriel neighbours. No packets and no clocks: every step, every robot

1. finds the robots within the range through a fixed-radius cell list (square cells of the
   range's side, the 3 x 3 block around its own);
2. keeps those of them no other one of them blocks (the local Gabriel test, with the
   tolerance and the operations of ``asyncmsn.geometry.gabriel``);
3. sums the spring forces over them;

then all robots take a semi-implicit Euler step of the double integrator with the forces of
that same instant (``v += dt (u - kv v)``, ``p += dt v``; unit mass). One robot doing 1-3 and
its Euler step is one robot-step. Numba, one thread (no ``parallel``), compiled before timing.

The graph is the Gabriel graph of the robots within range of each other, which is the global
Gabriel graph (``asyncmsn.geometry.gabriel_edges``) without its edges longer than the range:
a point blocking an edge no longer than the range is within range of both ends.
``tests/test_reference.py`` checks it, and the forces and the step, against brute force.

By default the run covers the simulated time of ``throughput.py --one mobile N D`` at one
step per beacon period (dt = 0.1 s, 10 Hz), repeated from the same start until at least
``--robot-steps`` robot-steps are timed, so the density stays the workload's. Prints one JSON
line (``robot_steps_per_s`` is the figure ``compare.py`` divides by).

    python benchmarks/reference.py --n 1000 --duration 2
    python benchmarks/reference.py --n 10000 --duration 0.5 --robot-steps 5e6
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np
from numba import njit
from throughput import RANGE, square_side  # the workload's square (script folder)

from asyncmsn.geometry import GABRIEL_RTOL

K, C, KV = 0.25, 40.0, 1.0
"""Spring gain (1/s²), natural length (m), damping (1/s): ``throughput.py``'s mobile case."""
DT = 0.1
"""Step, seconds: one per beacon period of the 10 Hz workload."""


def place(n: int, seed: int) -> np.ndarray:
    """``n`` positions uniform in the workload's square (``_workload.place``), shape (n, 2), m."""
    rng = np.random.default_rng(seed)
    side = square_side(n)
    return rng.uniform(0.0, side, size=(n, 2))


@njit(cache=True)
def cell_list(p, cell):  # pragma: no cover - compiled
    """Robots sorted by square cell of side ``cell``: ``(order, start, x0, y0, nx, ny)``.

    Cell ``(cx, cy)`` (from the lower-left corner ``(x0, y0)`` of the positions) holds
    ``order[start[cx * ny + cy]:start[cx * ny + cy + 1]]``.
    """
    n = p.shape[0]
    x0, y0 = p[0, 0], p[0, 1]
    x1, y1 = x0, y0
    for i in range(1, n):
        x0 = min(x0, p[i, 0])
        x1 = max(x1, p[i, 0])
        y0 = min(y0, p[i, 1])
        y1 = max(y1, p[i, 1])
    nx = int((x1 - x0) / cell) + 1
    ny = int((y1 - y0) / cell) + 1
    of = np.empty(n, dtype=np.int64)
    start = np.zeros(nx * ny + 1, dtype=np.int64)
    for i in range(n):
        c = int((p[i, 0] - x0) / cell) * ny + int((p[i, 1] - y0) / cell)
        of[i] = c
        start[c + 1] += 1
    for c in range(nx * ny):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    order = np.empty(n, dtype=np.int64)
    for i in range(n):
        order[fill[of[i]]] = i
        fill[of[i]] += 1
    return order, start, x0, y0, nx, ny


@njit(cache=True)
def within_range(i, p, radius, order, start, x0, y0, nx, ny, out):  # pragma: no cover
    """The robots within ``radius`` of robot ``i`` (itself excluded) into ``out``; their count."""
    r2 = radius * radius
    xi, yi = p[i, 0], p[i, 1]
    cx, cy = int((xi - x0) / radius), int((yi - y0) / radius)
    m = 0
    for ax in range(max(cx - 1, 0), min(cx + 2, nx)):
        for ay in range(max(cy - 1, 0), min(cy + 2, ny)):
            c = ax * ny + ay
            for s in range(start[c], start[c + 1]):
                j = order[s]
                if j == i:
                    continue
                dx, dy = p[j, 0] - xi, p[j, 1] - yi
                if dx * dx + dy * dy <= r2:
                    out[m] = j
                    m += 1
    return m


@njit(cache=True)
def gabriel_among(i, p, cand, m, keep):  # pragma: no cover - compiled
    """Which of robot ``i``'s ``m`` candidates ``cand[:m]`` no other candidate blocks.

    ``k`` blocks ``(i, j)`` iff ``(p_k - p_i)·(p_k - p_j) < -GABRIEL_RTOL |p_j - p_i|²``: the
    operations of ``asyncmsn.geometry.gabriel_edges``. Sets ``keep[:m]``; returns the count kept.
    """
    xi, yi = p[i, 0], p[i, 1]
    kept = 0
    for a in range(m):
        j = cand[a]
        dx, dy = p[j, 0] - xi, p[j, 1] - yi
        bound = -GABRIEL_RTOL * (dx * dx + dy * dy)
        ok = True
        for b in range(m):
            if b == a:
                continue
            k = cand[b]
            if (p[k, 0] - xi) * (p[k, 0] - p[j, 0]) + (p[k, 1] - yi) * (p[k, 1] - p[j, 1]) < bound:
                ok = False
                break
        keep[a] = ok
        kept += ok
    return kept


@njit(cache=True)
def forces(p, radius, k, c, f, degree):  # pragma: no cover - compiled
    """Each robot's spring force ``f[i]`` over its local Gabriel neighbours, ``degree[i]`` of them.

    Returns:
        The number of (directed) neighbour pairs.
    """
    n = p.shape[0]
    order, start, x0, y0, nx, ny = cell_list(p, radius)
    cand = np.empty(n, dtype=np.int64)
    keep = np.empty(n, dtype=np.bool_)
    pairs = 0
    for i in range(n):
        m = within_range(i, p, radius, order, start, x0, y0, nx, ny, cand)
        gabriel_among(i, p, cand, m, keep)
        fx, fy, deg = 0.0, 0.0, 0
        for a in range(m):
            if not keep[a]:
                continue
            j = cand[a]
            dx, dy = p[i, 0] - p[j, 0], p[i, 1] - p[j, 1]
            d = math.sqrt(dx * dx + dy * dy)
            w = -k * (d - c) / d
            fx += w * dx
            fy += w * dy
            deg += 1
        f[i, 0], f[i, 1] = fx, fy
        degree[i] = deg
        pairs += deg
    return pairs


@njit(cache=True)
def simulate(p, v, steps, dt, radius, k, c, kv):  # pragma: no cover - compiled
    """``steps`` synchronous steps of every robot, in place; the directed pairs summed over them."""
    n = p.shape[0]
    f = np.empty((n, 2))
    degree = np.empty(n, dtype=np.int64)
    pairs = 0
    for _ in range(steps):
        pairs += forces(p, radius, k, c, f, degree)
        for i in range(n):
            v[i, 0] += dt * (f[i, 0] - kv * v[i, 0])
            v[i, 1] += dt * (f[i, 1] - kv * v[i, 1])
            p[i, 0] += dt * v[i, 0]
            p[i, 1] += dt * v[i, 1]
    return pairs


def measure(n: int, duration: float, seed: int = 1, robot_steps: float = 2e6) -> dict:
    """Time the reference on the workload of ``n`` robots; its figures as a dict.

    Args:
        n: Robots.
        duration: Simulated seconds of one repeat (steps of ``DT``).
        seed: Seed of the placement.
        robot_steps: At least this many robot-steps are timed (whole repeats from the start).
    """
    start_p = place(n, seed)
    steps = max(1, round(duration / DT))
    repeats = max(1, math.ceil(robot_steps / (n * steps)))
    simulate(start_p.copy(), np.zeros_like(start_p), 1, DT, RANGE, K, C, KV)  # compile/load
    pairs = 0
    wall = 0.0
    for _ in range(repeats):
        p, v = start_p.copy(), np.zeros_like(start_p)
        begin = time.perf_counter()
        pairs += simulate(p, v, steps, DT, RANGE, K, C, KV)
        wall += time.perf_counter() - begin
    done = n * steps * repeats
    return dict(
        bench="compiled-reference",
        n=n,
        steps=steps,
        repeats=repeats,
        dt=DT,
        sim_seconds=round(steps * DT, 9),
        wall_s=round(wall, 6),
        robot_steps=done,
        robot_steps_per_s=round(done / wall, 1),
        mean_neighbours=round(pairs / done, 3),
        final_mean_speed=round(float(np.hypot(v[:, 0], v[:, 1]).mean()), 6),
        k=K,
        c=C,
        kv=KV,
        range=RANGE,
        seed=seed,
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--n", type=int, default=1000, help="robots (default 1000)")
    parser.add_argument(
        "--duration", type=float, default=2.0, help="simulated seconds per repeat (default 2)"
    )
    parser.add_argument("--seed", type=int, default=1, help="placement seed (default 1)")
    parser.add_argument(
        "--robot-steps",
        type=float,
        default=2e6,
        help="time at least this many robot-steps (default 2e6)",
    )
    args = parser.parse_args(argv)
    if args.n < 2:
        parser.error("--n: at least 2 robots")
    print(json.dumps(measure(args.n, args.duration, args.seed, args.robot_steps)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
