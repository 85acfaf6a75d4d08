"""Tests of asyncmsn.geometry.coverage against closed forms, Monte Carlo and brute force."""

from __future__ import annotations

import itertools
import math
import os

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree

from asyncmsn.geometry import GeometryError, polygon_area, voronoi_cells
from asyncmsn.geometry.coverage import (
    as_region,
    bounded_voronoi_cells,
    cell_centroids,
    convex_hull_area,
    coverage,
    cvt_energy,
    disc_polygon_area,
    disc_union_area,
    mean_centroid_distance,
    polygon_second_moment,
)
from asyncmsn.metrics import COVERAGE_COLUMNS, coverage_metrics
from asyncmsn.simulation import default_coverage_box, run
from tests.helpers import explicit, scenario

FAST = settings(max_examples=int(os.environ.get("COVERAGE_EXAMPLES", 60)), deadline=None)
SQUARE = (0.0, 0.0, 100.0, 100.0)
TRIANGLE = [[-50.0, -50.0], [50.0, -50.0], [0.0, 50.0]]
HEXAGON = [[60 * math.cos(a), 60 * math.sin(a)] for a in np.arange(6) * math.pi / 3]


def square_moment(length: float, a: float, b: float) -> float:
    """∫ over [0, L]² of (x − a)² + (y − b)²."""
    return length * ((length - a) ** 3 + a**3) / 3 + length * ((length - b) ** 3 + b**3) / 3


def lens_area(r: float, d: float) -> float:
    """Area of the intersection of two discs of radius r whose centres are d apart."""
    if d >= 2 * r:
        return 0.0
    return 2 * r * r * math.acos(d / (2 * r)) - 0.5 * d * math.sqrt(4 * r * r - d * d)


def monte_carlo_cover(points, r, box, n, seed):
    """Covered area of the box by Monte Carlo, and its standard error."""
    rng = np.random.default_rng(seed)
    xmin, ymin, xmax, ymax = box
    q = rng.uniform((xmin, ymin), (xmax, ymax), size=(n, 2))
    dist, _ = cKDTree(points).query(q)
    p = float(np.mean(dist <= r))
    area = (xmax - xmin) * (ymax - ymin)
    return p * area, math.sqrt(p * (1 - p) / n) * area


# --- closed forms ------------------------------------------------------------------------


def test_polygon_second_moment_closed_forms() -> None:
    unit = [[0, 0], [1, 0], [1, 1], [0, 1]]
    assert polygon_second_moment(unit, [0, 0]) == pytest.approx(2 / 3, rel=1e-14)
    assert polygon_second_moment(unit[::-1], [0.5, 0.5]) == pytest.approx(1 / 6, rel=1e-14)
    # Right triangle with legs 1 about its right angle: ∫∫ x² + y² = 1/6.
    assert polygon_second_moment([[0, 0], [1, 0], [0, 1]], [0, 0]) == pytest.approx(1 / 6)
    assert polygon_second_moment([[0, 0], [1, 0]], [0, 0]) == 0.0


@pytest.mark.parametrize("position", [(30.0, 40.0), (50.0, 50.0), (0.0, 0.0), (100.0, 30.0)])
def test_single_robot_in_square(position) -> None:
    a, b = position
    cov = coverage([position], SQUARE, 10.0)
    assert cov.cvt_energy == pytest.approx(square_moment(100.0, a, b), rel=1e-12)
    assert cov.mean_centroid_distance == pytest.approx(math.hypot(a - 50, b - 50), abs=1e-9)
    assert cov.hull_area == 0.0
    # The disc in the square: whole, half on a side, a quarter in a corner.
    inside = {(30.0, 40.0): 1.0, (50.0, 50.0): 1.0, (0.0, 0.0): 0.25, (100.0, 30.0): 0.5}[position]
    assert cov.coverage_area == pytest.approx(inside * math.pi * 100, rel=1e-12)


def test_single_robot_in_polygon_region_matches_polygon_moment() -> None:
    cov = coverage([[3.0, -4.0]], HEXAGON, 1.0)
    assert cov.cvt_energy == pytest.approx(polygon_second_moment(HEXAGON, [3.0, -4.0]), rel=1e-12)
    assert cov.mean_centroid_distance == pytest.approx(5.0, rel=1e-12)


@pytest.mark.parametrize("m", [1, 2, 5, 10])
def test_grid_is_centroidal(m: int) -> None:
    length, s = 100.0, 100.0 / m
    g = (np.arange(m) + 0.5) * s
    pts = np.array([(x, y) for x in g for y in g]) + 1e3  # far from the origin on purpose
    box = (1e3, 1e3, 1e3 + length, 1e3 + length)
    cov = coverage(pts, box, s / 2)
    assert cov.mean_centroid_distance == pytest.approx(0.0, abs=1e-9 * s)
    assert cov.cvt_energy == pytest.approx(m * m * s**4 / 6, rel=1e-10)
    # Inscribed discs touch but do not overlap.
    assert cov.coverage_area == pytest.approx(m * m * math.pi * (s / 2) ** 2, rel=1e-10)
    expected_hull = (length - s) ** 2
    assert cov.hull_area == pytest.approx(expected_hull, rel=1e-12, abs=1e-9)
    np.testing.assert_allclose(cell_centroids(pts, box), pts, atol=1e-9 * s)


def test_perturbed_grid_is_not_centroidal() -> None:
    g = (np.arange(4) + 0.5) * 25.0
    pts = np.array([(x, y) for x in g for y in g])
    pts[5] += (3.0, -2.0)
    assert mean_centroid_distance(pts, SQUARE) > 0.1
    # A centroidal configuration is a critical point of H: moving a robot off it costs.
    base = np.array([(x, y) for x in g for y in g])
    assert cvt_energy(pts, SQUARE) > cvt_energy(base, SQUARE)


# --- union of discs ------------------------------------------------------------------------


def test_separated_discs_cover_n_pi_r2() -> None:
    pts = np.array([[20.0, 20.0], [80.0, 20.0], [50.0, 80.0]])
    assert disc_union_area(pts, 15.0, SQUARE) == pytest.approx(3 * math.pi * 225, rel=1e-12)


@pytest.mark.parametrize("d", [0.0, 1e-6, 3.0, 10.0, 19.999, 20.0, 25.0])
def test_two_discs_lens(d: float) -> None:
    r = 10.0
    pts = [[0.0, 0.0], [d, 0.0]]
    expected = 2 * math.pi * r * r - lens_area(r, d)
    got = disc_union_area(pts, r, (-100, -100, 100, 100))
    assert got == pytest.approx(expected, rel=1e-11)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_union_of_discs_against_monte_carlo(seed: int) -> None:
    rng = np.random.default_rng(seed)
    pts = rng.uniform(0, 100, size=(25, 2))
    r = 12.0
    exact = disc_union_area(pts, r, SQUARE)
    estimate, se = monte_carlo_cover(pts, r, SQUARE, 200_000, seed + 100)
    # 5 standard errors of the binomial proportion: a false failure has odds below 1e-6.
    assert abs(exact - estimate) <= 5 * se
    assert exact <= min(len(pts) * math.pi * r * r, 100.0 * 100.0) + 1e-9


def test_union_in_polygon_region_against_monte_carlo() -> None:
    rng = np.random.default_rng(7)
    pts = rng.uniform(-70, 70, size=(30, 2))  # some outside the hexagon
    r = 15.0
    exact = disc_union_area(pts, r, HEXAGON)
    box = (-60.0, -60.0, 60.0, 60.0)
    q = np.random.default_rng(8).uniform(box[:2], box[2:], size=(300_000, 2))
    inside = as_region(HEXAGON).contains(q)
    covered = inside & (cKDTree(pts).query(q)[0] <= r)
    p = covered.mean()
    se = math.sqrt(p * (1 - p) / len(q)) * 120 * 120
    assert abs(exact - p * 120 * 120) <= 5 * se


def test_disc_polygon_area_cases() -> None:
    sq = [[-1, -1], [1, -1], [1, 1], [-1, 1]]
    assert disc_polygon_area(sq, [0, 0], 0.5) == pytest.approx(math.pi * 0.25)
    assert disc_polygon_area(sq, [0, 0], 2.0) == pytest.approx(4.0)
    assert disc_polygon_area(sq, [5, 5], 1.0) == 0.0
    # Inscribed circle touching all four sides.
    assert disc_polygon_area(sq, [0, 0], 1.0) == pytest.approx(math.pi, rel=1e-14)
    # Disc centred on a vertex: a quarter.
    assert disc_polygon_area(sq, [1, 1], 0.5) == pytest.approx(math.pi * 0.25 / 4, rel=1e-13)
    # Circle through the corners: a segment of each side's chord is cut.
    r = 1.2
    half_chord = math.sqrt(r * r - 1)
    segment = r * r * math.acos(1 / r) - half_chord
    assert disc_polygon_area(sq, [0, 0], r) == pytest.approx(math.pi * r * r - 4 * segment)
    assert disc_polygon_area(sq, [0, 0], 0.0) == 0.0


def test_zero_radius_covers_nothing() -> None:
    assert disc_union_area([[1.0, 1.0]], 0.0, SQUARE) == 0.0


# --- convex hull ------------------------------------------------------------------------


def brute_hull_area(pts: np.ndarray) -> float:
    """Hull area from the brute-force hull edges: pairs with every point on one side."""
    pts = np.unique(pts, axis=0)
    area = 0.0
    for i, j in itertools.permutations(range(len(pts)), 2):
        d = pts[j] - pts[i]
        side = d[0] * (pts[:, 1] - pts[i, 1]) - d[1] * (pts[:, 0] - pts[i, 0])
        if (side >= 0).all() and (side > 0).any():
            # A directed hull edge with the hull on its left; of collinear points on it only
            # the outermost pair counts.
            on = side == 0
            t = (pts[on] - pts[i]) @ d / (d @ d)
            if t.min() >= 0 and t.max() <= 1:
                area += 0.5 * (pts[i, 0] * pts[j, 1] - pts[j, 0] * pts[i, 1])
    return area


@given(
    st.lists(st.tuples(st.integers(-20, 20), st.integers(-20, 20)), min_size=3, max_size=12).map(
        lambda rows: np.array(rows, dtype=float)
    )
)
@FAST
def test_hull_matches_brute_force(pts: np.ndarray) -> None:
    assert convex_hull_area(pts) == pytest.approx(brute_hull_area(pts), abs=1e-9)


def test_hull_degenerate() -> None:
    assert convex_hull_area(np.zeros((0, 2))) == 0.0
    assert convex_hull_area([[1, 2]]) == 0.0
    assert convex_hull_area([[1, 2], [3, 4]]) == 0.0
    assert convex_hull_area([[0, 0], [1, 1], [2, 2], [5, 5]]) == 0.0
    assert convex_hull_area([[3, 3]] * 5) == 0.0
    assert convex_hull_area([[0, 0], [1, 0], [0, 1], [0, 1]]) == pytest.approx(0.5)
    # Too thin for Qhull (a robot flown off far away): the monotone chain still gets it.
    assert convex_hull_area([[0, 0], [1e12, 0], [0, 1e-3], [5, 1e-4]]) == pytest.approx(5e8)
    assert convex_hull_area([[0, 0], [1e20, -1e20 / 3], [50, 50]]) == pytest.approx(
        0.5 * abs(1e20 * 50 + 1e20 / 3 * 50), rel=1e-12
    )


# --- degenerate inputs ------------------------------------------------------------------


def regions():
    return st.sampled_from([SQUARE, (-3.0, 2.0, 5.0, 2.5), TRIANGLE, HEXAGON])


def point_sets():
    """Random, collinear, duplicated, near-duplicated and out-of-region configurations."""
    coord = st.floats(-120, 120, allow_nan=False, allow_infinity=False)
    base = st.lists(st.tuples(coord, coord), min_size=1, max_size=15).map(
        lambda rows: np.array(rows)
    )
    collinear = st.tuples(st.lists(coord, min_size=1, max_size=10), coord, coord).map(
        lambda c: np.column_stack([np.array(c[0]), c[1] + 0.5 * np.array(c[0])])
    )
    duplicated = base.map(lambda p: np.vstack([p, p[: max(1, len(p) // 2)], p[:1]]))
    near = st.tuples(base, st.sampled_from([1e-12, 1e-9, 1e-6])).map(
        lambda c: np.vstack([c[0], c[0] + c[1] * np.array([1.0, 0.5])])
    )
    grid = st.integers(1, 5).map(
        lambda m: np.array([(x, y) for x in range(m) for y in range(m)], dtype=float) * 20
    )
    return st.one_of(base, collinear, duplicated, near, grid)


@given(point_sets(), regions())
@FAST
def test_cells_partition_the_region(pts: np.ndarray, region) -> None:
    reg = as_region(region)
    cells = bounded_voronoi_cells(pts, region)
    assert len(cells) == len(pts)
    areas = [polygon_area(c) for c in cells]
    assert sum(areas) == pytest.approx(reg.area, rel=1e-9)
    # Every cell lies in the region, and its vertices are nearest to its robot (ties allowed).
    tol = 1e-9 * (1.0 + float(np.abs(np.vstack([pts, reg.vertices])).max()))
    for i, cell in enumerate(cells):
        if len(cell) == 0:
            continue
        assert reg.contains(cell, atol=tol).all()
        d_own = np.hypot(*(cell - pts[i]).T)
        d_all = np.hypot(*(cell[:, None, :] - pts[None, :, :]).transpose(2, 0, 1)).min(axis=1)
        assert (d_own <= d_all + tol).all()
    cov = coverage(pts, region, 10.0)
    assert 0.0 <= cov.coverage_area <= reg.area * (1 + 1e-9)
    assert cov.coverage_area <= len(np.unique(pts, axis=0)) * math.pi * 100 * (1 + 1e-9)
    assert cov.cvt_energy >= 0.0
    assert cov.hull_area >= 0.0
    # The cells partition the region, so some robot has a cell of positive area.
    assert math.isfinite(cov.mean_centroid_distance) and cov.mean_centroid_distance >= 0.0


@given(point_sets())
@FAST
def test_union_never_exceeds_region_or_disc_sum(pts: np.ndarray) -> None:
    r = 25.0
    area = disc_union_area(pts, r, SQUARE)
    single = max(disc_union_area(p[None, :], r, SQUARE) for p in pts)
    assert single - 1e-9 <= area <= 100 * 100 + 1e-9


def test_duplicates_share_their_cell() -> None:
    pts = np.array([[20.0, 20.0], [20.0, 20.0], [70.0, 60.0], [20.0, 20.0]])
    cells = bounded_voronoi_cells(pts, SQUARE)
    assert [len(c) > 0 for c in cells] == [True, False, True, False]
    cents = cell_centroids(pts, SQUARE)
    np.testing.assert_array_equal(cents[0], cents[1])
    np.testing.assert_array_equal(cents[0], cents[3])
    single = coverage(pts[[0, 2]], SQUARE, 10.0)
    cov = coverage(pts, SQUARE, 10.0)
    assert cov.cvt_energy == pytest.approx(single.cvt_energy, rel=1e-12)
    assert cov.coverage_area == pytest.approx(single.coverage_area, rel=1e-12)


def test_two_robots_and_collinear_robots() -> None:
    cov = coverage([[25.0, 50.0], [75.0, 50.0]], SQUARE, 1.0)
    assert cov.cvt_energy == pytest.approx(2 * (50 * 100**3 / 12 + 100 * 50**3 / 12))
    assert cov.mean_centroid_distance == pytest.approx(0.0, abs=1e-12)
    line = np.column_stack([np.linspace(10, 90, 5), np.full(5, 50.0)])
    cov = coverage(line, SQUARE, 5.0)
    assert cov.hull_area == 0.0
    assert cov.coverage_area == pytest.approx(5 * math.pi * 25)


def test_robots_outside_the_region() -> None:
    # A robot far outside owns nothing; one just outside owns the strip nearest to it.
    pts = np.array([[50.0, 50.0], [500.0, 50.0]])
    cov = coverage(pts, SQUARE, 10.0)
    assert cov.cvt_energy == pytest.approx(square_moment(100, 50, 50))
    assert cov.mean_centroid_distance == pytest.approx(0.0, abs=1e-12)
    assert len(bounded_voronoi_cells(pts, SQUARE)[1]) == 0
    cells = bounded_voronoi_cells([[50.0, 50.0], [110.0, 50.0]], SQUARE)
    assert polygon_area(cells[1]) == pytest.approx(100 * 20)
    # A robot flown off very far owns nothing and does not blur the others' cells.
    near = np.array([[10.0, 10.0], [50.0, 50.0], [30.0, 80.0]])
    for far in (1e8, 1e20, 1e300):
        with_far = coverage(np.vstack([near, [[far, -far / 3]]]), SQUARE, 10.0)
        alone = coverage(near, SQUARE, 10.0)
        assert with_far.cvt_energy == pytest.approx(alone.cvt_energy, rel=1e-12)
        assert with_far.coverage_area == pytest.approx(alone.coverage_area, rel=1e-12)
        assert with_far.mean_centroid_distance == pytest.approx(alone.mean_centroid_distance)
    # Everyone outside: the region is still partitioned.
    far = np.array([[-10.0, -10.0], [110.0, 110.0]])
    assert sum(polygon_area(c) for c in bounded_voronoi_cells(far, SQUARE)) == pytest.approx(1e4)
    # A disc centred outside still covers the part of the region it reaches.
    assert disc_union_area([[-5.0, 50.0]], 10.0, SQUARE) == pytest.approx(
        disc_polygon_area([[0, 0], [100, 0], [100, 100], [0, 100]], [-5, 50], 10.0)
    )


def test_no_robots() -> None:
    cov = coverage(np.zeros((0, 2)), SQUARE, 10.0)
    assert cov.coverage_area == 0.0 and cov.hull_area == 0.0
    assert math.isnan(cov.cvt_energy) and math.isnan(cov.mean_centroid_distance)
    assert bounded_voronoi_cells(np.zeros((0, 2)), SQUARE) == []


# --- errors -------------------------------------------------------------------------------


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_non_finite_positions_raise(bad: float) -> None:
    with pytest.raises(GeometryError, match="NaN or infinite"):
        coverage([[1.0, 2.0], [bad, 3.0]], SQUARE, 10.0)


@pytest.mark.parametrize(
    "region, message",
    [
        ((0, 0, -1, 1), "xmin < xmax"),
        ((0, 0, math.nan, 1), "finite"),
        ([[0, 0], [1, 0]], "at least 3"),
        ([[0, 0], [1, 1], [2, 2]], "no area"),
        ([[0, 0], [2, 0], [1, 0.2], [1, 2]], "not convex"),
        ([[0, 0], [1, 0], [math.nan, 1]], "NaN"),
        ([[math.cos(a), math.sin(a)] for a in np.arange(5) * 4 * math.pi / 5], "winds 2"),
    ],
)
def test_bad_regions_raise(region, message: str) -> None:
    with pytest.raises(GeometryError, match=message):
        as_region(region)


def test_bad_radius_raises() -> None:
    for r in (-1.0, math.nan, math.inf):
        with pytest.raises(GeometryError, match="radius"):
            coverage([[1.0, 1.0]], SQUARE, r)


def test_region_orientation_and_box_detection() -> None:
    cw = as_region([[0, 0], [0, 1], [1, 1], [1, 0]])
    assert cw.box == (0.0, 0.0, 1.0, 1.0) and cw.area == pytest.approx(1.0)
    tri = as_region(TRIANGLE[::-1])
    assert tri.box is None and tri.area == pytest.approx(5000.0)


# --- in the simulation ------------------------------------------------------------------


def small_dispersal(**sections):
    return scenario(
        duration=sections.pop("duration", 6.0),
        robots={"count": 12, "placement": {"box": [0.0, 0.0, 30.0, 30.0]}},
        radio={"rate": 10.0},
        **sections,
    )


def test_metrics_columns_equal_direct_computation():
    result = run(small_dispersal(coverage={"sensing_radius": 20.0}))
    metrics, states = result.tables["metrics"], result.tables["states"]
    init = result.initial_positions
    # No region given: room for the 12 robots as a lattice at c = 40 m, grown by 20 m.
    region = default_coverage_box(init, 40.0, 20.0)
    side = math.sqrt(12 * math.sqrt(3) / 2) * 40.0 + 2 * 20.0
    assert region[2] - region[0] == pytest.approx(side)
    assert result.summary["coverage_region_area"] == pytest.approx(side**2)
    assert result.summary["coverage_region_source"] == "default"
    for t in metrics["t"].iloc[[0, len(metrics) // 2, -1]]:
        rows = states[(states["t"] == t) & states["alive"]].sort_values("robot")
        direct = coverage(rows[["x", "y"]].to_numpy(), region, 20.0)
        row = metrics[metrics["t"] == t].iloc[0]
        for name, value in direct._asdict().items():
            assert row[name] == pytest.approx(value, rel=1e-12), name
    last = metrics.iloc[-1]
    for name in ("coverage_area", "hull_area", "cvt_energy", "mean_centroid_distance"):
        assert result.summary[f"final_{name}"] == last[name]


def test_coverage_can_be_switched_off():
    result = run(small_dispersal(duration=1.0, coverage={"enabled": False}))
    assert "coverage_area" not in result.tables["metrics"]
    assert not any("coverage" in key or "cvt" in key for key in result.summary)


def test_explicit_polygon_region():
    result = run(small_dispersal(duration=1.0, coverage={"region": TRIANGLE}))
    assert result.summary["coverage_region_area"] == pytest.approx(5000.0)
    assert (result.tables["metrics"]["coverage_area"] <= 5000.0 + 1e-9).all()


def test_dispersal_enlarges_and_congregation_shrinks_the_covered_area():
    dense = run(small_dispersal(duration=15.0)).tables["metrics"]
    assert dense["coverage_area"].iloc[-1] > 1.5 * dense["coverage_area"].iloc[0]
    assert dense["hull_area"].iloc[-1] > 2 * dense["hull_area"].iloc[0]
    sparse = run(
        explicit(
            [[0.0, 0.0], [90.0, 0.0], [0.0, 90.0], [90.0, 90.0], [45.0, 140.0]],
            duration=20.0,
            radio={"rate": 10.0, "range": 500.0},
        )
    ).tables["metrics"]
    # Separated discs at the start: the union is five whole discs.
    assert sparse["coverage_area"].iloc[0] == pytest.approx(5 * math.pi * 30**2)
    assert sparse["coverage_area"].iloc[-1] < 0.9 * sparse["coverage_area"].iloc[0]
    assert sparse["hull_area"].iloc[-1] < 0.7 * sparse["hull_area"].iloc[0]


def test_only_running_robots_count():
    pts = np.array([[20.0, 20.0], [80.0, 80.0], [20.0, 80.0]])
    alive = np.array([True, False, True])
    row = coverage_metrics(pts, alive, as_region(SQUARE), 10.0)
    assert row == coverage(pts[alive], SQUARE, 10.0)._asdict()
    assert set(row) == set(COVERAGE_COLUMNS)
    # A diverged robot makes the row NaN instead of raising, so the verdict can report it.
    pts[2] = (math.inf, 0.0)
    row = coverage_metrics(pts, alive, as_region(SQUARE), 10.0)
    assert all(math.isnan(row[name]) for name in COVERAGE_COLUMNS)
    pts[2] = (math.nan, 0.0)
    alive[2] = False
    assert math.isfinite(coverage_metrics(pts, alive, as_region(SQUARE), 10.0)["coverage_area"])


def test_config_rejects_a_bad_region():
    with pytest.raises(ValueError, match=r"coverage\.region[\s\S]*not convex"):
        scenario(coverage={"region": [[0, 0], [10, 0], [5, 1], [5, 10]]})
    with pytest.raises(ValueError, match=r"coverage\.sensing_radius"):
        scenario(coverage={"sensing_radius": 0})


@pytest.mark.parametrize("region", [SQUARE, HEXAGON])
def test_energy_and_centroids_against_monte_carlo(region) -> None:
    # H is the integral over the region of the squared distance to the nearest robot, and
    # each centroid the mean of the points nearest to its robot.
    rng = np.random.default_rng(3)
    pts = rng.uniform(-70, 110, size=(12, 2))
    reg = as_region(region)
    xmin, ymin, xmax, ymax = reg.bounds
    q = np.random.default_rng(4).uniform((xmin, ymin), (xmax, ymax), size=(400_000, 2))
    q = q[reg.contains(q)]
    d, nearest = cKDTree(pts).query(q)
    d2 = d * d
    h_mc = d2.mean() * reg.area
    h_se = d2.std() / math.sqrt(len(q)) * reg.area
    assert abs(cvt_energy(pts, region) - h_mc) <= 5 * h_se
    cents = cell_centroids(pts, region)
    for i in range(len(pts)):
        mine = q[nearest == i]
        if len(mine) < 1000:
            continue
        se = mine.std(axis=0) / math.sqrt(len(mine))
        assert (np.abs(cents[i] - mine.mean(axis=0)) <= 5 * se + 1e-9).all()


@pytest.mark.parametrize("layout", ["uniform", "middle", "corner", "sides"])
def test_box_cells_with_partial_mirroring_equal_half_plane_cells(layout: str) -> None:
    # voronoi_cells mirrors only the sites that can reach each side; the half-plane
    # construction needs no mirrors, so the two must agree cell by cell.
    from asyncmsn.geometry.voronoi import _box_polygon, _cell_by_halfplanes

    rng = np.random.default_rng(11)
    unit = {
        "uniform": rng.random((300, 2)),
        "middle": 0.45 + 0.1 * rng.random((300, 2)),
        "corner": np.clip(rng.normal(0.1, 0.05, (300, 2)), 0, 1),
        "sides": rng.beta(0.2, 0.2, (300, 2)),
    }[layout]
    pts = unit * 100.0
    box_poly = _box_polygon((-50.0, -50.0, 50.0, 50.0))
    for i, cell in enumerate(voronoi_cells(pts, SQUARE)):
        exact = _cell_by_halfplanes(i, pts - 50.0, box_poly) + 50.0
        assert polygon_area(cell) == pytest.approx(polygon_area(exact), rel=1e-9, abs=1e-12)
        gap = np.abs(cell[:, None, :] - exact[None, :, :]).max(axis=2).min(axis=1)
        assert gap.max() <= 1e-7


def test_network_region_is_the_hull_grown_by_the_pad():
    from asyncmsn.geometry.coverage import network_region

    points = np.array([[0.0, 0.0], [30.0, 0.0], [30.0, 10.0], [0.0, 10.0], [12.0, 4.0]])
    pad = 5.0
    region = network_region(points, pad)
    # Steiner's formula for the hull grown by a disc: area + perimeter pad + pi pad^2, with the
    # circumscribed 64-gon in place of the disc.
    polygon_disc = 64 * np.tan(np.pi / 64) * pad**2
    assert region.area == pytest.approx(300.0 + 80.0 * pad + polygon_disc, rel=1e-12)
    probes = points[:4] + pad * np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) / np.sqrt(2)
    assert region.contains(probes, atol=1e-9).all()
    assert not region.contains([[-1.01 * pad, 5.0], [15.0, 10.0 + 1.01 * pad]]).any()
