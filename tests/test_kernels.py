import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from asyncmsn import kernels
from asyncmsn.control.spring import graph_forces
from asyncmsn.geometry import gabriel_mask

coords = st.floats(-1000, 1000, allow_nan=False, allow_infinity=False)


@given(
    center=st.tuples(coords, coords),
    others=st.lists(st.tuples(coords, coords), min_size=0, max_size=25),
)
def test_compiled_gabriel_equals_reference(center, others):
    pos = np.array(others, dtype=float).reshape(-1, 2)
    expected = gabriel_mask(np.array(center), pos)
    np.testing.assert_array_equal(kernels.gabriel_keep(center[0], center[1], pos), expected)


@given(seed=st.integers(0, 2**32 - 1), m=st.integers(1, 30))
def test_compiled_gabriel_on_grid_like_and_duplicate_inputs(seed, m):
    rng = np.random.default_rng(seed)
    pos = rng.integers(-3, 4, size=(m, 2)).astype(float) * 10.0  # many co-circular, duplicates
    center = rng.integers(-3, 4, size=2).astype(float) * 10.0
    np.testing.assert_array_equal(
        kernels.gabriel_keep(center[0], center[1], pos), gabriel_mask(center, pos)
    )


@given(seed=st.integers(0, 2**32 - 1), m=st.integers(0, 20))
def test_compiled_spring_force_matches_numpy_gradient(seed, m):
    rng = np.random.default_rng(seed)
    positions = rng.uniform(0, 200, size=(m + 1, 2))
    if m >= 2:
        positions[2] = positions[0]  # a coincident neighbour
    edges = np.column_stack([np.zeros(m, dtype=int), np.arange(1, m + 1)])
    expected = -graph_forces(positions, edges, 0.25, 40.0)[0]
    ids = np.arange(1, m + 1)
    fx, fy = kernels.spring_force(
        0, positions[0, 0], positions[0, 1], ids, positions[1:], 0.25, 40.0
    )
    np.testing.assert_allclose([fx, fy], expected, rtol=1e-12, atol=1e-9)


def test_usable_rows_filters_age_and_range():
    data = np.array(
        [
            [0.0, 10.0, 0.0, 0, 0],  # old
            [0.9, 10.0, 0.0, 0, 0],  # fresh, near
            [0.9, 500.0, 0.0, 0, 0],  # fresh, far
        ]
    )
    fresh, usable = kernels.usable_rows(data, data[:, 1:3], 1.0, 0.5, 0.0, 0.0, 100.0**2)
    np.testing.assert_array_equal(fresh, [False, True, True])
    np.testing.assert_array_equal(usable, [False, True, False])


@pytest.mark.parametrize("seed", range(4))
def test_sort_ids_sorts_a_prefix_in_place_as_numpy_does(seed):
    rng = np.random.default_rng(seed)
    ids = rng.permutation(1000)[:40].astype(np.int64)
    m = int(rng.integers(0, 41))
    expected = np.concatenate([np.sort(ids[:m]), ids[m:]])
    kernels.sort_ids(ids, m)
    np.testing.assert_array_equal(ids, expected)


def test_note_change_raises_each_bound_to_the_max_of_it_and_the_hypot():
    from asyncmsn.jit import hypot

    rng = np.random.default_rng(11)
    edges = [0.0, -0.0, 1e-320, 1e-150, 1e-100, 1e-99, 1e99, 1e100, 1e160, np.inf, np.nan]
    for _ in range(4000):
        b = rng.choice(edges) if rng.random() < 0.2 else rng.random() * 10.0 ** rng.integers(-3, 4)
        # Vectors at, just inside and just outside the bound, and random ones.
        angle = rng.random() * 2 * np.pi
        scale = b * (1.0 + rng.choice([0.0, 1e-16, -1e-16, 1e-13, -1e-13, 4e-13, -4e-13]))
        if rng.random() < 0.3:
            scale = rng.random() * 10.0 ** rng.integers(-3, 4)
        x, y = scale * np.cos(angle), scale * np.sin(angle)
        p, v, u = np.array([[x, y]]), np.array([[y, x]]), np.array([[-x, y]])
        bounds = np.array([b, b, b])
        kernels.note_change(0, p, v, u, np.zeros((1, 2)), bounds)
        for k, (a, c) in enumerate([(x, y), (y, x), (-x, y)]):
            expected = max(b, hypot(a, c))
            assert np.array_equal(bounds[k], expected, equal_nan=True), (b, a, c)
