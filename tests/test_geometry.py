"""Tests of asyncmsn.geometry: Delaunay, Gabriel and Voronoi, against brute force."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from asyncmsn.geometry import (
    GeometryError,
    as_points,
    delaunay_edges,
    delaunay_triangles,
    gabriel_edges,
    gabriel_mask,
    local_delaunay_mask,
    polygon_area,
    polygon_centroid,
    voronoi_cells,
)

FAST = settings(max_examples=100, deadline=None)

# --- helpers -----------------------------------------------------------------------------


def edge_set(edges: np.ndarray) -> set[tuple[int, int]]:
    return {(int(i), int(j)) for i, j in edges}


def neighbours(edges: np.ndarray, i: int) -> set[int]:
    return {int(b) for a, b in edges if a == i} | {int(a) for a, b in edges if b == i}


def assert_valid_graph(edges: np.ndarray, n: int) -> None:
    """Well-formed edge array; connected (so every point has an edge) when n >= 2."""
    assert edges.dtype == np.int64
    assert edges.ndim == 2 and edges.shape[1] == 2
    if len(edges):
        assert np.all(edges[:, 0] < edges[:, 1])
        assert edges.min() >= 0 and edges.max() < n
        assert np.array_equal(edges, np.unique(edges, axis=0)), "rows not unique and sorted"
    if n >= 2:
        adj = coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n))
        n_comp, _ = connected_components(adj, directed=False)
        assert n_comp == 1, f"graph has {n_comp} components"


def chain_edges(order: np.ndarray) -> set[tuple[int, int]]:
    return {(int(min(a, b)), int(max(a, b))) for a, b in itertools.pairwise(order)}


def assert_no_crossings(points: np.ndarray, edges: np.ndarray) -> None:
    """No two edges cross at a point interior to both (edges sharing an endpoint may touch)."""
    p, q = points[edges[:, 0]], points[edges[:, 1]]
    scale = float(np.ptp(points, axis=0).max())
    tol = 1e-9 * scale * scale

    def orient(a, b, c):
        return (b[..., 0] - a[..., 0]) * (c[..., 1] - a[..., 1]) - (b[..., 1] - a[..., 1]) * (
            c[..., 0] - a[..., 0]
        )

    a, b = p[:, None], q[:, None]
    c, d = p[None, :], q[None, :]
    proper = (orient(a, b, c) * orient(a, b, d) < -tol * tol) & (
        orient(c, d, a) * orient(c, d, b) < -tol * tol
    )
    shared = (edges[:, None, :, None] == edges[None, :, None, :]).any(axis=(2, 3))
    bad = proper & ~shared
    assert not bad.any(), f"crossing edges {edges[np.argwhere(bad)[0]].tolist()}"


def brute_gabriel(points: np.ndarray) -> set[tuple[int, int]]:
    n = len(points)
    out = set()
    for i in range(n):
        for j in range(i + 1, n):
            dots = np.einsum("kd,kd->k", points - points[i], points - points[j])
            dots[[i, j]] = 0.0
            if not np.any(dots < 0):
                out.add((i, j))
    return out


def circle_exists(points: np.ndarray, i: int, j: int, margin: float) -> bool:
    """Whether some circle through p_i, p_j has every other point outside by ``margin``.

    Centres lie on the bisector, c(t) = m + t·r·u (u the unit normal, r the half-length). In
    units of r², "k not strictly inside" reads a_k·t >= b_k with a_k = -2 u·(p_k - m)/r and
    b_k = 1 - |p_k - m|²/r², so the feasible t form an interval. ``margin > 0`` asks for a
    clearly empty circle, ``margin < 0`` tolerates rounding.
    """
    m = 0.5 * (points[i] + points[j])
    half = 0.5 * (points[j] - points[i])
    r = math.hypot(*half)
    u = np.array([-half[1], half[0]]) / r
    rel = np.delete(points, [i, j], axis=0) - m
    a = -2.0 * (rel @ u) / r
    b = 1.0 - np.einsum("kd,kd->k", rel, rel) / (r * r) + margin
    flat = np.abs(a) < 1e-12
    if np.any(b[flat] > 0):
        return False
    lo = np.max(b[a >= 1e-12] / a[a >= 1e-12], initial=-np.inf)
    hi = np.min(b[a <= -1e-12] / a[a <= -1e-12], initial=np.inf)
    return bool(lo <= hi)


def circumcircles(points: np.ndarray, tris: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    a, b, c = (points[tris[:, k]] for k in range(3))
    b, c = b - a, c - a
    d = 2.0 * (b[:, 0] * c[:, 1] - b[:, 1] * c[:, 0])
    bb, cc = (b * b).sum(1), (c * c).sum(1)
    ux = (c[:, 1] * bb - b[:, 1] * cc) / d
    uy = (b[:, 0] * cc - c[:, 0] * bb) / d
    centre = a + np.c_[ux, uy]
    return centre, ux * ux + uy * uy


def assert_empty_circumcircles(points: np.ndarray, tris: np.ndarray, rtol: float = 1e-9) -> None:
    centre, r2 = circumcircles(points, tris)
    d2 = ((points[None, :, :] - centre[:, None, :]) ** 2).sum(-1)
    d2[np.arange(len(tris))[:, None], tris] = np.inf
    inside = d2 < r2[:, None] * (1 - rtol)
    assert not inside.any(), f"triangle {tris[np.argwhere(inside)[0][0]]} has a point inside"


def signed_area(poly: np.ndarray) -> float:
    poly = poly - poly[0]
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def contains(poly: np.ndarray, p: np.ndarray, tol: float) -> bool:
    """Point in a convex counter-clockwise polygon, boundary included up to ``tol``."""
    edge = np.roll(poly, -1, axis=0) - poly
    to_p = p - poly
    return bool(np.all(edge[:, 0] * to_p[:, 1] - edge[:, 1] * to_p[:, 0] >= -tol))


# --- strategies --------------------------------------------------------------------------


@st.composite
def general_sets(draw, min_n: int = 3, max_n: int = 30) -> np.ndarray:
    """Random points in general position (with probability one) at varied scales and offsets."""
    seed = draw(st.integers(0, 2**32 - 1))
    n = draw(st.integers(min_n, max_n))
    scale = draw(st.sampled_from([1e-3, 1.0, 1e4]))
    offset = scale * draw(st.sampled_from([0.0, 10.0, -1000.0]))
    rng = np.random.default_rng(seed)
    return offset + scale * rng.random((n, 2))


@st.composite
def collinear_sets(draw) -> tuple[np.ndarray, np.ndarray]:
    """Points on a line in shuffled order, and their order along the line."""
    seed = draw(st.integers(0, 2**32 - 1))
    n = draw(st.integers(3, 30))
    rng = np.random.default_rng(seed)
    angle = draw(st.sampled_from([0.0, math.pi / 2, math.pi / 4, -math.pi / 4, None]))
    if angle is None:
        angle = rng.uniform(0, math.pi)
    direction = np.array([math.cos(angle), math.sin(angle)])
    t = np.sort(rng.uniform(-1, 1, n)) * draw(st.sampled_from([1e-2, 1.0, 1e3]))
    origin = rng.uniform(-100, 100, 2)
    perm = rng.permutation(n)
    pts = np.empty((n, 2))
    pts[perm] = origin + t[:, None] * direction
    if angle == 0.0:
        pts[:, 1] = origin[1]
    return pts, perm


@st.composite
def duplicate_sets(draw) -> np.ndarray:
    """Random points, some repeated exactly, rows shuffled."""
    base = draw(general_sets(min_n=1, max_n=15))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    extra = rng.integers(0, len(base), draw(st.integers(1, 10)))
    pts = np.vstack([base, base[extra]])
    return pts[rng.permutation(len(pts))]


@st.composite
def near_duplicate_sets(draw) -> np.ndarray:
    """Random points (maybe a thin strip) with near-copies offset by ``rel`` of the set's size.

    The offsets span Qhull's "coplanar" range (1e-16 to 1e-13), the range where its in-circle
    tests are meaningless (below 1e-8) and the grouping threshold (NEAR_DUPLICATE_RTOL).
    """
    base = draw(general_sets(min_n=2, max_n=15))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    base[:, 1] *= draw(st.sampled_from([1.0, 1.0, 1e-3, 1e-6]))
    extra = rng.integers(0, len(base), draw(st.integers(1, 12)))
    size = float(np.ptp(base, axis=0).max())
    rel = draw(st.sampled_from([1e-5, 1e-6, 3e-7, 1e-7, 1e-8, 1e-10, 1e-12, 1e-14, 1e-16]))
    near = base[extra] + rel * size * rng.standard_normal((len(extra), 2))
    return np.vstack([base, near])


@st.composite
def regular_polygons(draw) -> tuple[np.ndarray, bool]:
    """Vertices of a regular k-gon (random size, rotation, position), maybe with its centre."""
    k = draw(st.integers(3, 48))
    with_centre = draw(st.booleans())
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    angle = rng.uniform(0, 2 * math.pi) + 2 * math.pi * np.arange(k) / k
    radius = draw(st.sampled_from([1e-3, 1.0, 1e3]))
    centre = rng.uniform(-10, 10, 2) * radius
    pts = centre + radius * np.c_[np.cos(angle), np.sin(angle)]
    if with_centre:
        pts = np.vstack([pts, centre])
    return pts, with_centre


# --- as_points and errors ----------------------------------------------------------------


def test_as_points_shapes() -> None:
    assert as_points([]).shape == (0, 2)
    assert as_points(np.empty((0, 2))).shape == (0, 2)
    arr = as_points([[1, 2], [3, 4]])
    assert arr.dtype == np.float64 and arr.shape == (2, 2)
    assert as_points(np.array([[1.5, 2.5]], dtype=np.float32)).dtype == np.float64


@pytest.mark.parametrize(
    "bad",
    [
        [1.0, 2.0],
        [[1.0, 2.0, 3.0]],
        np.zeros((2, 2, 2)),
        [[1.0, 2.0], [3.0]],
        [["a", "b"]],
        [[1 + 2j, 0]],
        5.0,
    ],
)
def test_as_points_rejects_wrong_shape(bad) -> None:
    with pytest.raises(GeometryError):
        as_points(bad)


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_rejected_everywhere(value: float) -> None:
    pts = np.array([[0.0, 0.0], [1.0, value], [2.0, 0.0], [value, value], [0.5, 0.5]])
    with pytest.raises(GeometryError, match=r"2 row\(s\).*first bad row: 1"):
        as_points(pts)
    for fn in (delaunay_edges, delaunay_triangles, gabriel_edges):
        with pytest.raises(GeometryError):
            fn(pts)
    with pytest.raises(GeometryError):
        voronoi_cells(pts, (0, 0, 3, 3))
    with pytest.raises(GeometryError):
        gabriel_mask([0.0, value], [[1.0, 1.0]])
    with pytest.raises(GeometryError):
        local_delaunay_mask([0.0, 0.0], [[1.0, value]])


def test_geometry_error_is_value_error() -> None:
    assert issubclass(GeometryError, ValueError)


def test_center_shape_checked() -> None:
    with pytest.raises(GeometryError):
        gabriel_mask([0.0, 0.0, 0.0], [[1.0, 1.0]])
    with pytest.raises(GeometryError):
        local_delaunay_mask([[0.0, 0.0]], [[1.0, 1.0]])


# --- Delaunay: brute force ---------------------------------------------------------------


@FAST
@given(general_sets())
def test_triangles_have_empty_circumcircles(pts: np.ndarray) -> None:
    tris = delaunay_triangles(pts)
    n = len(pts)
    assert tris.dtype == np.int64 and tris.shape[1] == 3
    # Euler's formula for a triangulation using every point: V - E + (t + 1) = 2.
    edges = delaunay_edges(pts)
    assert len(np.unique(tris)) == n
    assert len(edges) == n + len(tris) - 1
    assert_empty_circumcircles(pts, tris)
    u = pts[tris[:, 1]] - pts[tris[:, 0]]
    v = pts[tris[:, 2]] - pts[tris[:, 0]]
    assert np.all(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0] > 0), "triangles not counter-clockwise"
    sides = np.sort(np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]]), axis=1)
    assert edge_set(sides) == edge_set(edges)


@FAST
@given(general_sets(max_n=25))
def test_edges_match_empty_circle_brute_force(pts: np.ndarray) -> None:
    edges = edge_set(delaunay_edges(pts))
    n = len(pts)
    for i in range(n):
        for j in range(i + 1, n):
            if (i, j) in edges:
                assert circle_exists(pts, i, j, margin=-1e-9), f"edge {(i, j)} has no empty circle"
            elif circle_exists(pts, i, j, margin=1e-9):
                raise AssertionError(f"pair {(i, j)} has an empty circle but is not an edge")


def test_brute_force_detects_a_wrong_edge() -> None:
    # The helper itself must be able to fail: the long diagonal of a kite is not Delaunay.
    pts = np.array([[0.0, 0.0], [4.0, 0.0], [2.0, 0.5], [2.0, -0.5]])
    assert not circle_exists(pts, 0, 1, margin=-1e-9)
    assert circle_exists(pts, 2, 3, margin=1e-9)
    assert edge_set(delaunay_edges(pts)) == {(0, 2), (0, 3), (1, 2), (1, 3), (2, 3)}


# --- Delaunay: degenerate inputs ---------------------------------------------------------


def test_fewer_than_three_points() -> None:
    for pts in ([], np.empty((0, 2)), [[1.0, 2.0]]):
        e = delaunay_edges(pts)
        assert e.shape == (0, 2) and e.dtype == np.int64
        assert delaunay_triangles(pts).shape == (0, 3)
        assert gabriel_edges(pts).shape == (0, 2)
    for pts in ([[0.0, 0.0], [1.0, 1.0]], [[3.0, 3.0], [3.0, 3.0]]):
        assert delaunay_edges(pts).tolist() == [[0, 1]]
        assert gabriel_edges(pts).tolist() == [[0, 1]]
        assert delaunay_triangles(pts).shape == (0, 3)


@FAST
@given(collinear_sets())
def test_collinear_is_the_chain(case: tuple[np.ndarray, np.ndarray]) -> None:
    pts, order = case
    edges = delaunay_edges(pts)
    assert_valid_graph(edges, len(pts))
    assert edge_set(edges) == chain_edges(order)
    assert delaunay_triangles(pts).shape == (0, 3)
    assert edge_set(gabriel_edges(pts)) == chain_edges(order)


@pytest.mark.parametrize(
    "pts",
    [
        [[0, 0], [2, 0], [1, 0], [5, 0]],
        [[0, 3], [0, 1], [0, 2], [0, -7]],
        [[1, 1], [3, 3], [2, 2], [0, 0], [-4, -4]],
    ],
)
def test_collinear_exact(pts) -> None:
    pts = np.asarray(pts, dtype=float)
    order = np.argsort(pts.sum(axis=1))
    assert edge_set(delaunay_edges(pts)) == chain_edges(order)


def test_all_coincident_is_index_chain() -> None:
    pts = np.tile([[2.5, -1.0]], (5, 1))
    assert delaunay_edges(pts).tolist() == [[0, 1], [1, 2], [2, 3], [3, 4]]
    assert gabriel_edges(pts).tolist() == [[0, 1], [1, 2], [2, 3], [3, 4]]


def test_collinear_with_duplicates_ties_by_index() -> None:
    pts = np.array([[2.0, 0.0], [0.0, 0.0], [2.0, 0.0], [1.0, 0.0]])
    assert edge_set(delaunay_edges(pts)) == {(1, 3), (0, 3), (0, 2)}


def test_nearly_flat_is_collinear() -> None:
    rng = np.random.default_rng(7)
    pts = np.c_[rng.random(20), 1e-14 * rng.random(20)]
    assert edge_set(delaunay_edges(pts)) == chain_edges(np.argsort(pts[:, 0]))


@FAST
@given(general_sets(max_n=20), st.sampled_from([1e-3, 1e-5, 1e-7]))
def test_thin_strip_is_triangulated(pts: np.ndarray, thickness: float) -> None:
    # Far above COLLINEAR_RTOL: a genuine (if thin) two-dimensional set.
    pts = pts.copy()
    pts[:, 1] = pts[:, 1].min() + thickness * (pts[:, 1] - pts[:, 1].min())
    tris = delaunay_triangles(pts)
    assert len(tris) >= len(pts) - 2
    edges = edge_set(delaunay_edges(pts))
    for i in range(len(pts)):
        for j in range(i + 1, len(pts)):
            if circle_exists(pts, i, j, margin=1e-6):
                assert (i, j) in edges


def test_collinear_clusters_of_rounding_noise_stay_connected() -> None:
    # Two clusters whose members differ in the last few bits only, far from the origin: the
    # exact Gabriel test on that noise would cut the chain.
    rng = np.random.default_rng(23)
    base = np.array([[106414.58220878, 101286.44224318], [101137.08050131, 106533.45521335]])
    noise = 1e-14 * 7000.0 * rng.standard_normal((12, 2))
    pts = np.vstack([base, base[rng.integers(0, 2, 12)] + noise])
    for edges in (delaunay_edges(pts), gabriel_edges(pts)):
        assert_valid_graph(edges, len(pts))


def test_near_duplicates_are_grouped() -> None:
    pts = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1e-9, 0.0]])
    edges = edge_set(delaunay_edges(pts))
    assert (0, 4) in edges
    assert neighbours(delaunay_edges(pts), 0) - {4} == neighbours(delaunay_edges(pts), 4) - {0}
    assert edge_set(gabriel_edges(pts)) >= {(0, 4), (0, 1), (1, 4), (0, 2), (2, 4)}


@FAST
@given(duplicate_sets())
def test_exact_duplicates(pts: np.ndarray) -> None:
    n = len(pts)
    edges = delaunay_edges(pts)
    assert_valid_graph(edges, n)
    gab = gabriel_edges(pts)
    assert_valid_graph(gab, n)
    assert edge_set(gab) <= edge_set(edges)
    if np.linalg.matrix_rank(pts - pts.mean(axis=0), tol=1e-9 * np.ptp(pts)) < 2:
        return
    # Documented semantics: a group is chained by index and its members share outside neighbours.
    _, group = np.unique(pts, axis=0, return_inverse=True)
    group = group.ravel()
    for g in np.unique(group):
        members = np.flatnonzero(group == g)
        assert chain_edges(members) <= edge_set(edges)
        outside = [neighbours(edges, int(i)) - set(members.tolist()) for i in members]
        assert all(o == outside[0] for o in outside)
        assert outside[0], "a group without outside neighbours"
        inner = {(int(a), int(b)) for a in members for b in members if a < b}
        assert edge_set(edges) & inner == chain_edges(members)
    # Every triangle vertex is a representative, and the triangles have empty circumcircles.
    tris = delaunay_triangles(pts)
    reps = np.unique(tris)
    assert len(reps) == len(np.unique(group))
    assert_empty_circumcircles(pts, tris)


@FAST
@given(near_duplicate_sets())
def test_near_duplicates(pts: np.ndarray) -> None:
    n = len(pts)
    edges = delaunay_edges(pts)
    assert_valid_graph(edges, n)
    gab = gabriel_edges(pts)
    assert edge_set(gab) <= edge_set(edges)
    assert_valid_graph(gab, n)


@FAST
@given(regular_polygons())
def test_regular_polygons(case: tuple[np.ndarray, bool]) -> None:
    pts, with_centre = case
    k = len(pts) - with_centre
    edges = delaunay_edges(pts)
    assert_valid_graph(edges, len(pts))
    assert_no_crossings(pts, edges)
    ring = {(min(i, (i + 1) % k), max(i, (i + 1) % k)) for i in range(k)}
    assert ring <= edge_set(edges)
    if with_centre:
        # The centre lies inside the circumcircle of every triangle of vertices: a unique fan.
        assert edge_set(edges) == ring | {(i, k) for i in range(k)}
        assert len(delaunay_triangles(pts)) == k
    else:
        assert len(edges) == 2 * k - 3
        assert len(delaunay_triangles(pts)) == k - 2
    assert_empty_circumcircles(pts, delaunay_triangles(pts))
    gab = gabriel_edges(pts)
    assert edge_set(gab) <= edge_set(edges)
    # The centre of a triangle is strictly inside its sides' diametral circles (on them for k=4).
    assert (ring <= edge_set(gab)) != (with_centre and k == 3)
    assert_valid_graph(gab, len(pts))


def test_square_corners() -> None:
    pts = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    edges = edge_set(delaunay_edges(pts))
    ring = {(0, 1), (1, 2), (2, 3), (0, 3)}
    assert len(edges) == 5 and ring < edges
    assert (0, 2) in edges or (1, 3) in edges
    # The diagonal's diametral circle has the other corners on it, not inside: kept.
    assert edge_set(gabriel_edges(pts)) == edges
    assert len(delaunay_triangles(pts)) == 2


def test_square_plus_centre_and_duplicate_corner() -> None:
    pts = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.5, 0.5], [1.0, 1.0]])
    edges = edge_set(delaunay_edges(pts))
    ring = {(0, 1), (1, 2), (2, 3), (0, 3), (1, 5), (3, 5)}
    spokes = {(0, 4), (1, 4), (2, 4), (3, 4), (4, 5)}
    assert edges == ring | spokes | {(2, 5)}
    assert edge_set(gabriel_edges(pts)) == edges


def test_grid_is_planar_triangulation() -> None:
    xs, ys = np.meshgrid(np.arange(7.0), np.arange(5.0))
    pts = np.c_[xs.ravel(), ys.ravel()]
    edges = delaunay_edges(pts)
    assert_valid_graph(edges, len(pts))
    assert_no_crossings(pts, edges)
    hull = 2 * (7 + 5) - 4
    assert len(edges) == 3 * len(pts) - 3 - hull
    assert_empty_circumcircles(pts, delaunay_triangles(pts))
    # Grid diagonals have the other two corners on their diametral circle: the Gabriel graph
    # keeps them, the lattice sides are always kept.
    gab = edge_set(gabriel_edges(pts))
    sides = {(int(i), int(j)) for i, j in edges if np.isclose(np.ptp(pts[[i, j]], axis=0).sum(), 1)}
    assert sides <= gab


# --- Gabriel -----------------------------------------------------------------------------


@FAST
@given(general_sets())
def test_gabriel_matches_brute_force(pts: np.ndarray) -> None:
    gab = gabriel_edges(pts)
    assert_valid_graph(gab, len(pts))
    assert edge_set(gab) == brute_gabriel(pts)
    assert edge_set(gab) <= edge_set(delaunay_edges(pts))


def test_gabriel_removes_obtuse_edge() -> None:
    pts = np.array([[0.0, 0.0], [2.0, 0.0], [1.0, 0.2], [1.0, -30.0]])
    assert (0, 1) in edge_set(delaunay_edges(pts))
    assert (0, 1) not in edge_set(gabriel_edges(pts))


def test_gabriel_point_exactly_on_circle_keeps_edge() -> None:
    # (1, 1) is on the circle with diameter (0, 0)-(2, 0): |(1, 1) - (1, 0)| = 1 = r.
    pts = np.array([[0.0, 0.0], [2.0, 0.0], [1.0, 1.0], [1.0, -5.0]])
    assert (0, 1) in edge_set(gabriel_edges(pts))


@FAST
@given(general_sets(max_n=25))
def test_gabriel_mask_agrees_with_gabriel_edges(pts: np.ndarray) -> None:
    gab = gabriel_edges(pts)
    dt = delaunay_edges(pts)
    for i in range(len(pts)):
        expected = neighbours(gab, i)
        others = np.delete(np.arange(len(pts)), i)
        mask = gabriel_mask(pts[i], pts[others])
        assert set(others[mask].tolist()) == expected
        # A robot only knows its Delaunay neighbours; that is enough for the Gabriel test.
        table = np.array(sorted(neighbours(dt, i)))
        mask = gabriel_mask(pts[i], pts[table])
        assert set(table[mask].tolist()) == expected


@FAST
@given(st.one_of(duplicate_sets(), regular_polygons().map(lambda c: c[0])))
def test_gabriel_mask_over_delaunay_table_on_degenerate_sets(pts: np.ndarray) -> None:
    gab = gabriel_edges(pts)
    dt = delaunay_edges(pts)
    for i in range(len(pts)):
        table = np.array(sorted(neighbours(dt, i)), dtype=np.int64)
        mask = gabriel_mask(pts[i], pts[table])
        assert set(table[mask].tolist()) == neighbours(gab, i)


def test_gabriel_mask_small_cases() -> None:
    assert gabriel_mask([0.0, 0.0], np.empty((0, 2))).shape == (0,)
    assert gabriel_mask([0.0, 0.0], [[1.0, 0.0]]).tolist() == [True]
    assert gabriel_mask([0.0, 0.0], [[0.0, 0.0], [1.0, 0.0]]).tolist() == [True, True]
    assert gabriel_mask([0.0, 0.0], [[2.0, 0.0], [1.0, 0.1]]).tolist() == [False, True]
    assert gabriel_mask([0.0, 0.0], [[2.0, 0.0], [1.0, 1.0]]).tolist() == [True, True]


# --- local Delaunay ----------------------------------------------------------------------


def test_local_delaunay_mask_small_cases() -> None:
    assert local_delaunay_mask([0.0, 0.0], np.empty((0, 2))).shape == (0,)
    assert local_delaunay_mask([0.0, 0.0], [[1.0, 0.0]]).tolist() == [True]
    assert local_delaunay_mask([0.0, 0.0], [[1.0, 0.0], [2.0, 0.0]]).tolist() == [True, False]


@FAST
@given(general_sets(max_n=25))
def test_local_delaunay_mask_agrees_with_delaunay_edges(pts: np.ndarray) -> None:
    dt = delaunay_edges(pts)
    for i in range(len(pts)):
        others = np.delete(np.arange(len(pts)), i)
        mask = local_delaunay_mask(pts[i], pts[others])
        assert set(others[mask].tolist()) == neighbours(dt, i)


# --- Voronoi -----------------------------------------------------------------------------


@st.composite
def boxed_sets(draw) -> tuple[np.ndarray, tuple[float, float, float, float]]:
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    n = draw(st.integers(1, 60))
    w, h = draw(st.sampled_from([(1.0, 1.0), (100.0, 20.0), (1e-2, 3e-2)]))
    x0, y0 = rng.uniform(-50, 50, 2) * w
    box = (x0, y0, x0 + w, y0 + h)
    pts = np.c_[x0 + w * rng.random(n), y0 + h * rng.random(n)]
    return pts, box


def assert_partition(pts: np.ndarray, box, cells: list[np.ndarray], strict: bool = True) -> None:
    """Cells tile the box; ``strict=False`` allows zero-area slivers (near-duplicate points)."""
    xmin, ymin, xmax, ymax = box
    box_area = (xmax - xmin) * (ymax - ymin)
    assert len(cells) == len(pts)
    total = sum(polygon_area(c) for c in cells)
    assert abs(total - box_area) <= 1e-9 * box_area
    tol = 1e-9 * box_area
    for p, cell in zip(pts, cells, strict=True):
        if len(cell) == 0:
            continue
        assert cell.shape[1] == 2 and (len(cell) >= 3 or not strict)
        assert signed_area(cell) > (0 if strict else -tol), "cell not counter-clockwise"
        assert contains(cell, p, tol), "cell does not contain its generator"
        assert np.all(cell >= [xmin, ymin]) and np.all(cell <= [xmax, ymax])


@FAST
@given(boxed_sets())
def test_voronoi_partition_and_nearest_site(case) -> None:
    pts, box = case
    cells = voronoi_cells(pts, box)
    assert_partition(pts, box, cells)
    assert all(len(c) >= 3 for c in cells)
    # Probe points belong to the cell of their nearest generator (unless nearly tied).
    rng = np.random.default_rng(0)
    xmin, ymin, xmax, ymax = box
    probes = np.c_[rng.uniform(xmin, xmax, 100), rng.uniform(ymin, ymax, 100)]
    d = np.linalg.norm(probes[:, None] - pts[None], axis=2)
    order = np.argsort(d, axis=1)
    tol = 1e-9 * (xmax - xmin) * (ymax - ymin)
    for q, row, dist in zip(probes, order, d, strict=True):
        if len(pts) > 1 and dist[row[1]] - dist[row[0]] < 1e-6 * (xmax - xmin + ymax - ymin):
            continue
        assert contains(cells[row[0]], q, tol)


def test_voronoi_single_point_is_box() -> None:
    box = (2.0, -1.0, 6.0, 3.0)
    (cell,) = voronoi_cells([[2.5, 0.0]], box)
    assert polygon_area(cell) == pytest.approx(16.0)
    assert signed_area(cell) > 0
    np.testing.assert_allclose(polygon_centroid(cell), [4.0, 1.0])


def test_voronoi_empty() -> None:
    assert voronoi_cells(np.empty((0, 2)), (0, 0, 1, 1)) == []


def test_voronoi_grid_gives_grid_squares() -> None:
    nx, ny, box = 5, 4, (10.0, 20.0, 15.0, 28.0)
    xs = 10.0 + (np.arange(nx) + 0.5)
    ys = 20.0 + 2.0 * (np.arange(ny) + 0.5)
    gx, gy = np.meshgrid(xs, ys)
    pts = np.c_[gx.ravel(), gy.ravel()]
    cells = voronoi_cells(pts, box)
    assert_partition(pts, box, cells)
    for p, cell in zip(pts, cells, strict=True):
        expected = {(p[0] + dx, p[1] + dy) for dx in (-0.5, 0.5) for dy in (-1.0, 1.0)}
        got = {(round(x, 9), round(y, 9)) for x, y in cell}
        assert got == {(round(x, 9), round(y, 9)) for x, y in expected}
        assert polygon_area(cell) == pytest.approx(2.0)
        np.testing.assert_allclose(polygon_centroid(cell), p, atol=1e-12)


def test_voronoi_duplicates_get_empty_cells() -> None:
    pts = np.array([[0.2, 0.2], [0.8, 0.7], [0.2, 0.2], [0.5, 0.9], [0.8, 0.7]])
    cells = voronoi_cells(pts, (0, 0, 1, 1))
    assert [len(c) > 0 for c in cells] == [True, True, False, True, False]
    assert cells[2].shape == (0, 2) and cells[4].shape == (0, 2)
    assert_partition(pts, (0, 0, 1, 1), cells)
    two = voronoi_cells([[0.3, 0.3], [0.3, 0.3]], (0, 0, 1, 1))
    assert polygon_area(two[0]) == pytest.approx(1.0) and two[1].shape == (0, 2)


def test_voronoi_points_on_boundary_and_corners() -> None:
    pts = np.array([[0.0, 0.0], [1.0, 0.5], [0.5, 1.0], [0.3, 0.4], [0.0, 0.7], [1.0, 1.0]])
    cells = voronoi_cells(pts, (0, 0, 1, 1))
    assert_partition(pts, (0, 0, 1, 1), cells)
    assert all(len(c) >= 3 for c in cells)


@pytest.mark.parametrize("gap", [0.0, 1e-15, 1e-12, 1e-9])
def test_voronoi_points_next_to_the_sides(gap: float) -> None:
    rng = np.random.default_rng(5)
    inner = rng.uniform(0.1, 0.9, (12, 2))
    side = np.array([[gap, 0.3], [1 - gap, 0.6], [0.4, gap], [0.7, 1 - gap], [gap, 1 - gap]])
    pts = np.vstack([inner, side])
    cells = voronoi_cells(pts, (0, 0, 1, 1))
    assert_partition(pts, (0, 0, 1, 1), cells)


def points_near_sides(seed: int) -> tuple[np.ndarray, tuple[float, float, float, float]]:
    """Random points in a box plus a few at distances 1e-16..1e-5 (relative) from its sides."""
    rng = np.random.default_rng(seed)
    n = rng.integers(2, 30)
    w, h = [(1, 1), (100, 3), (1e-3, 1e-2)][seed % 3]
    x0, y0 = rng.uniform(-1e3, 1e3, 2) * [w, h]
    box = (x0, y0, x0 + w, y0 + h)
    u = rng.random((n, 2))
    m = rng.integers(1, 6)
    gap = 10.0 ** rng.uniform(-16, -5, m)
    which = rng.integers(0, 4, m)
    t = rng.random(m)
    near = np.select(
        [which[:, None] == 0, which[:, None] == 1, which[:, None] == 2],
        [np.c_[gap, t], np.c_[1 - gap, t], np.c_[t, gap]],
        np.c_[t, 1 - gap],
    )
    u = np.vstack([u, near])
    pts = np.clip(np.c_[x0 + w * u[:, 0], y0 + h * u[:, 1]], box[:2], box[2:])
    return pts, box


# Seeds 206 and 221 once made Qhull's vertices next to a side inaccurate enough to break the
# partition by more than 1e-9; the others are random.
@pytest.mark.parametrize("seed", [206, 221, 1, 2, 3, 4])
def test_voronoi_points_very_near_the_sides(seed: int) -> None:
    pts, box = points_near_sides(seed)
    assert_partition(pts, box, voronoi_cells(pts, box), strict=False)


def test_voronoi_two_points_split_box() -> None:
    cells = voronoi_cells([[0.25, 0.5], [0.75, 0.5]], (0, 0, 1, 1))
    assert [polygon_area(c) for c in cells] == [pytest.approx(0.5), pytest.approx(0.5)]
    np.testing.assert_allclose(polygon_centroid(cells[0]), [0.25, 0.5])


@FAST
@given(near_duplicate_sets())
def test_voronoi_near_duplicates(pts: np.ndarray) -> None:
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = 0.1 * (hi - lo).max()
    box = (lo[0] - pad, lo[1] - pad, hi[0] + pad, hi[1] + pad)
    assert_partition(pts, box, voronoi_cells(pts, box), strict=False)


def test_voronoi_rejects_outside_points_and_bad_boxes() -> None:
    with pytest.raises(GeometryError, match="outside"):
        voronoi_cells([[0.5, 0.5], [1.5, 0.5]], (0, 0, 1, 1))
    for box in [(0, 0, 0, 1), (1, 0, 0, 1), (0, 0, math.nan, 1), (0, 0, 1), "abcd"]:
        with pytest.raises(GeometryError):
            voronoi_cells([[0.5, 0.5]], box)


def test_polygon_area_and_centroid() -> None:
    square = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]])
    assert polygon_area(square) == pytest.approx(4.0)
    assert polygon_area(square[::-1]) == pytest.approx(4.0)
    np.testing.assert_allclose(polygon_centroid(square[::-1]), [1.0, 1.0])
    tri = np.array([[0.0, 0.0], [3.0, 0.0], [0.0, 3.0]]) + 1e6
    assert polygon_area(tri) == pytest.approx(4.5)
    np.testing.assert_allclose(polygon_centroid(tri), [1e6 + 1.0, 1e6 + 1.0])
    ell = np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]], dtype=float)
    assert polygon_area(ell) == pytest.approx(3.0)
    np.testing.assert_allclose(polygon_centroid(ell), [5 / 6, 5 / 6])
    assert polygon_area(np.empty((0, 2))) == 0.0
    assert polygon_area([[0.0, 0.0], [1.0, 1.0]]) == 0.0
    np.testing.assert_allclose(polygon_centroid([[0.0, 0.0], [2.0, 2.0]]), [1.0, 1.0])
    with pytest.raises(GeometryError):
        polygon_centroid(np.empty((0, 2)))
