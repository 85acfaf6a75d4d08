"""The compiled synchronous reference (benchmarks/reference.py) against numpy and brute force."""

from __future__ import annotations

import importlib
import itertools
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from asyncmsn.geometry import GABRIEL_RTOL, gabriel_edges

SMALL = ("--duration", "0.5", "--robot-steps", "2000")
BENCHMARKS = Path(__file__).resolve().parent.parent / "benchmarks"


@pytest.fixture(scope="module")
def ref():
    sys.path.insert(0, str(BENCHMARKS))
    try:
        yield importlib.import_module("reference")
    finally:
        sys.path.remove(str(BENCHMARKS))


def brute_gabriel(p: np.ndarray, radius: float) -> set[tuple[int, int]]:
    """Pairs within ``radius`` with no third point strictly inside their diametral circle."""
    edges = set()
    for i, j in itertools.combinations(range(len(p)), 2):
        d = p[j] - p[i]
        d2 = d @ d
        if d2 > radius * radius:
            continue
        depth = np.einsum("kx,kx->k", p - p[i], p - p[j])
        depth[[i, j]] = np.inf
        if not (depth < -GABRIEL_RTOL * d2).any():
            edges.add((i, j))
    return edges


def brute_forces(p: np.ndarray, edges: set[tuple[int, int]], k: float, c: float) -> np.ndarray:
    """Eq. 4 without damping, summed edge by edge over both ends."""
    f = np.zeros_like(p)
    for i, j in edges:
        diff = p[i] - p[j]
        d = np.sqrt(diff @ diff)
        push = -k * (d - c) * diff / d
        f[i] += push
        f[j] -= push
    return f


def reference_graph(ref, p: np.ndarray) -> tuple[set[tuple[int, int]], np.ndarray, np.ndarray]:
    f = np.empty_like(p)
    degree = np.empty(len(p), dtype=np.int64)
    pairs = ref.forces(p, ref.RANGE, ref.K, ref.C, f, degree)
    order, start, x0, y0, nx, ny = ref.cell_list(p, ref.RANGE)
    cand = np.empty(len(p), dtype=np.int64)
    keep = np.empty(len(p), dtype=np.bool_)
    directed = set()
    for i in range(len(p)):
        m = ref.within_range(i, p, ref.RANGE, order, start, x0, y0, nx, ny, cand)
        ref.gabriel_among(i, p, cand, m, keep)
        directed |= {(i, int(j)) for j in cand[:m][keep[:m]]}
    assert pairs == len(directed) == degree.sum()
    # Each end keeps the edge or neither does (the same numbers, factors swapped).
    assert directed == {(j, i) for i, j in directed}
    return {(i, j) for i, j in directed if i < j}, f, degree


def test_the_workload_square_and_placement(ref):
    p = ref.place(1000, seed=1)
    side = ref.square_side(1000)
    assert p.shape == (1000, 2) and 0 <= p.min() and p.max() <= side
    # About 12 neighbours within the range on average (the square's definition).
    from scipy.spatial import cKDTree

    pairs = cKDTree(p).query_pairs(ref.RANGE, output_type="ndarray")
    assert 2 * len(pairs) / len(p) == pytest.approx(12.0, rel=0.1)


@pytest.mark.parametrize("n, seed", [(60, 3), (250, 1), (400, 7)])
def test_graph_is_the_numpy_gabriel_graph_within_range(ref, n, seed):
    p = ref.place(n, seed)
    edges, _, degree = reference_graph(ref, p)
    numpy_edges = gabriel_edges(p)
    length = np.linalg.norm(p[numpy_edges[:, 0]] - p[numpy_edges[:, 1]], axis=1)
    within = {tuple(e) for e in numpy_edges[length <= ref.RANGE].tolist()}
    assert edges == within
    assert edges == brute_gabriel(p, ref.RANGE)
    assert len(edges) > n  # a real graph, not an empty one
    # The pruning is exercised: pairs in range that are not Gabriel exist and are left out.
    from scipy.spatial import cKDTree

    in_range = cKDTree(p).query_pairs(ref.RANGE)
    assert len(in_range) > 1.5 * len(edges)
    assert degree.sum() == 2 * len(edges)


def test_an_edge_longer_than_the_range_is_not_seen(ref):
    # Two robots 150 m apart are Gabriel neighbours globally, out of range of each other here.
    p = np.array([[0.0, 0.0], [150.0, 0.0], [75.0, 300.0]])
    assert [0, 1] in gabriel_edges(p).tolist()
    edges, f, degree = reference_graph(ref, p)
    assert edges == set() and degree.tolist() == [0, 0, 0]
    assert f.tolist() == [[0.0, 0.0]] * 3


def test_forces_are_the_spring_law_over_the_gabriel_edges(ref):
    p = ref.place(300, seed=2)
    _, f, _ = reference_graph(ref, p)
    expected = brute_forces(p, brute_gabriel(p, ref.RANGE), ref.K, ref.C)
    np.testing.assert_allclose(f, expected, rtol=1e-12, atol=1e-12)
    assert np.abs(expected).max() > 1.0  # the springs are far from rest at the start


def test_two_robots_closed_form(ref):
    # One spring 70 m long, natural length 40 m: pull k (70 - 40) towards each other.
    p = np.array([[0.0, 0.0], [70.0, 0.0]])
    _, f, _ = reference_graph(ref, p)
    assert f.tolist() == [[0.25 * 30.0, 0.0], [-0.25 * 30.0, 0.0]]


def test_euler_steps_are_semi_implicit_over_the_current_graph(ref):
    p0 = ref.place(200, seed=4)
    v0 = np.random.default_rng(5).normal(size=p0.shape)
    p, v = p0.copy(), v0.copy()
    ref.simulate(p, v, 2, ref.DT, ref.RANGE, ref.K, ref.C, ref.KV)
    q, w = p0.copy(), v0.copy()
    for _ in range(2):
        f = brute_forces(q, brute_gabriel(q, ref.RANGE), ref.K, ref.C)
        w = w + ref.DT * (f - ref.KV * w)
        q = q + ref.DT * w
    np.testing.assert_allclose(v, w, rtol=1e-11, atol=1e-11)
    np.testing.assert_allclose(p, q, rtol=1e-12, atol=1e-9)
    assert np.abs(p - p0).max() > 0.1


def test_script_prints_its_figures(ref):
    out = subprocess.run(
        [sys.executable, str(BENCHMARKS / "reference.py"), "--n", "100", *SMALL],
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    )
    row = json.loads(out.stdout.strip().splitlines()[-1])
    assert row["bench"] == "compiled-reference"
    assert (row["n"], row["steps"], row["repeats"]) == (100, 5, 4)
    assert row["robot_steps"] == 2000 and row["sim_seconds"] == 0.5
    assert row["robot_steps_per_s"] == pytest.approx(2000 / row["wall_s"], rel=0.01)
    assert 2.0 < row["mean_neighbours"] < 6.0  # a Gabriel graph's mean degree is about 4
