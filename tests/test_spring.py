import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from asyncmsn.control.spring import (
    SpringLaw,
    graph_forces,
    potential_energy,
    tie_break_directions,
)


def random_graph(rng, n, p=0.4):
    pairs = np.array([(i, j) for i in range(n) for j in range(i + 1, n)])
    return pairs[rng.random(len(pairs)) < p]


@given(seed=st.integers(0, 2**32 - 1), n=st.integers(2, 12))
def test_forces_are_minus_gradient_of_potential(seed, n):
    rng = np.random.default_rng(seed)
    positions = rng.uniform(0, 100, size=(n, 2))
    edges = random_graph(rng, n)
    k, c = 0.25, 40.0
    forces = graph_forces(positions, edges, k, c)
    h = 1e-5
    numeric = np.zeros_like(positions)
    for i in range(n):
        for axis in range(2):
            plus, minus = positions.copy(), positions.copy()
            plus[i, axis] += h
            minus[i, axis] -= h
            numeric[i, axis] = -(
                potential_energy(plus, edges, k, c) - potential_energy(minus, edges, k, c)
            ) / (2 * h)
    np.testing.assert_allclose(forces, numeric, rtol=1e-5, atol=1e-6)


@given(seed=st.integers(0, 2**32 - 1), n=st.integers(2, 10))
def test_per_robot_law_matches_graph_forces(seed, n):
    """Eq. 4 evaluated by each robot over its neighbours is the gradient of V (edges once)."""
    rng = np.random.default_rng(seed)
    positions = rng.uniform(0, 100, size=(n, 2))
    edges = random_graph(rng, n, 0.6)
    law = SpringLaw(k=0.3, c=25.0, kv=0.7)
    velocity = rng.normal(size=2)
    expected = graph_forces(positions, edges, law.k, law.c)
    for i in range(n):
        nbrs = np.array(
            [j for a, b in edges for j in ((b,) if a == i else (a,) if b == i else ())],
            dtype=np.intp,
        )
        u = law.control(i, positions[i], velocity, nbrs, positions[nbrs])
        np.testing.assert_allclose(u, expected[i] - law.kv * velocity, rtol=1e-10, atol=1e-10)


def test_sign_convention_stretched_spring_attracts():
    law = SpringLaw(k=0.25, c=40.0, kv=0.0)
    u = law.control(0, np.array([0.0, 0.0]), np.zeros(2), np.array([1]), np.array([[60.0, 0.0]]))
    # Stretched by 20 m: pulled towards the neighbour with k * 20 = 5 m/s².
    np.testing.assert_allclose(u, [5.0, 0.0])
    u = law.control(0, np.array([0.0, 0.0]), np.zeros(2), np.array([1]), np.array([[30.0, 0.0]]))
    np.testing.assert_allclose(u, [-2.5, 0.0])


def test_coincident_robots_are_pushed_apart_without_nan():
    law = SpringLaw(k=0.25, c=40.0, kv=0.0)
    here = np.array([5.0, 5.0])
    u0 = law.control(3, here, np.zeros(2), np.array([8]), here[None, :])
    u1 = law.control(8, here, np.zeros(2), np.array([3]), here[None, :])
    assert np.all(np.isfinite(u0))
    np.testing.assert_allclose(np.linalg.norm(u0), 0.25 * 40.0)
    np.testing.assert_allclose(u0, -u1)
    forces = graph_forces(np.array([here, here]), np.array([[0, 1]]), 0.25, 40.0)
    np.testing.assert_allclose(forces.sum(axis=0), 0.0, atol=1e-12)
    assert np.linalg.norm(forces[0]) == pytest.approx(10.0)


def test_tie_break_depends_on_pair_only():
    a = tie_break_directions(2, np.array([7]))[0]
    b = tie_break_directions(7, np.array([2]))[0]
    np.testing.assert_allclose(a, -b)
    np.testing.assert_allclose(np.linalg.norm(a), 1.0)
    assert not np.allclose(tie_break_directions(2, np.array([9]))[0], a)
