"""Sweeping formations: the group reference, the law in its moving frame, the swept-area
raster and the formation error, each against closed forms and hand computations."""

import itertools
import math
import textwrap
from pathlib import Path

import numpy as np
import pytest

from asyncmsn.config import ConfigError, load_config
from asyncmsn.control.reference import PathReference, WithReference
from asyncmsn.control.spring import SpringLaw
from asyncmsn.formation import SWEEP_COLUMNS, formation_error
from asyncmsn.geometry.coverage import disc_union_area
from asyncmsn.geometry.sweep import (
    TILE,
    SweptRaster,
    capsule_cell_bounds,
    paint_tile,
    paint_tile_numpy,
    raster_error_bound,
)
from asyncmsn.simulation import run
from tests.helpers import explicit

# --- the reference ------------------------------------------------------------------------


def test_reference_runs_the_polyline_at_constant_speed():
    ref = PathReference([[0, 0], [30, 0], [30, 40]], speed=5.0, start=2.0)
    assert ref.length == 70.0 and ref.end == 2.0 + 70.0 / 5.0
    assert ref.position(1.0).tolist() == [0, 0] and ref.velocity(1.0).tolist() == [0, 0]
    assert ref.position(5.0).tolist() == [15, 0] and ref.velocity(5.0).tolist() == [5, 0]
    # The corner at t = 8 s: on it, and already on the second leg's velocity.
    assert ref.position(8.0).tolist() == [30, 0] and ref.velocity(8.0).tolist() == [0, 5]
    assert ref.position(12.0).tolist() == [30, 20]
    assert ref.position(16.0).tolist() == [30, 40] and ref.velocity(16.0).tolist() == [0, 0]
    assert ref.position(99.0).tolist() == [30, 40] and ref.velocity(99.0).tolist() == [0, 0]


def test_reference_velocity_integrates_to_its_position():
    ref = PathReference([[0, 0], [10, 5], [-3, 7], [4, -6]], speed=1.7, start=0.5)
    dt = 1e-3
    times = np.arange(0.0, ref.end + 2.0, dt)
    # Midpoint sums are exact for a piecewise-constant velocity except in the steps holding a
    # corner, each off by at most speed * dt.
    path = np.cumsum([ref.velocity(t + dt / 2) * dt for t in times], axis=0)
    expected = np.array([ref.position(t + dt) for t in times])
    assert np.abs(path - expected).max() <= 4 * ref.speed * dt
    speeds = [np.hypot(*ref.velocity(t)) for t in times if ref.start <= t < ref.end]
    assert np.allclose(speeds, 1.7, rtol=1e-12)


@pytest.mark.parametrize(
    "waypoints, speed, message",
    [([[0, 0]], 1.0, "at least two"), ([[0, 0], [0, 0]], 1.0, "zero length"),
     ([[0, 0], [1, 0]], 0.0, "speed")],
)  # fmt: skip
def test_reference_rejects_degenerate_paths(waypoints, speed, message):
    with pytest.raises(ValueError, match=message):
        PathReference(waypoints, speed)


# --- config -------------------------------------------------------------------------------


def config_errors(tmp_path, controller: str) -> list[str]:
    path = tmp_path / "ref.yaml"
    path.write_text("duration: 5\ncontroller:\n" + textwrap.indent(controller, "  "))
    with pytest.raises(ConfigError) as info:
        load_config(path)
    return [line.split(": ", 1)[1] for line in info.value.lines]


@pytest.mark.parametrize(
    "controller, key, words",
    [
        ("reference: {waypoints: [[0, 0]], speed: 1}\n", "controller.reference.waypoints",
         "at least 2"),
        ("reference: {waypoints: [[0, 0], [5, 5], [5, 5]], speed: 1}\n",
         "controller.reference.waypoints", "waypoints 1 and 2 coincide"),
        ("reference: {waypoints: [[0, 0], [1, .inf]], speed: 1}\n",
         "controller.reference.waypoints", "not finite"),
        ("reference: {waypoints: [[0, 0], [1, 0]], speed: 0}\n", "controller.reference.speed",
         "greater than 0"),
        ("reference: {waypoints: [[0, 0], [1, 0]]}\n", "controller.reference.speed", "required"),
        ("reference: {waypoints: [[0, 0], [1, 0]], speed: 1, gain: -1}\n",
         "controller.reference.gain", "greater than or equal to 0"),
        ("reference: {waypoints: [[0, 0], [1, 0]], speed: 1, start: -2}\n",
         "controller.reference.start", "greater than or equal to 0"),
        ("reference: {waypoints: [[0, 0], [1, 0]], speed: 1, sped: 2}\n",
         "controller.reference.sped", "did you mean 'speed'"),
        ("kv: 0\nreference: {waypoints: [[0, 0], [1, 0]], speed: 1}\n",
         "controller.reference.gain", "nothing would track"),
        ("enabled: false\nreference: {waypoints: [[0, 0], [1, 0]], speed: 1}\n",
         "controller.reference", "needs the controller"),
        ("max_speed: 1\nreference: {waypoints: [[0, 0], [1, 0]], speed: 2}\n",
         "controller.reference.speed", "faster than controller.max_speed"),
    ],
)  # fmt: skip
def test_bad_references_are_errors_naming_the_key(tmp_path, controller, key, words):
    [line] = config_errors(tmp_path, controller)
    assert line.startswith(key + ": ") and words in line


def test_a_good_reference_validates(tmp_path):
    path = tmp_path / "ok.yaml"
    path.write_text("controller:\n  kv: 0\n  reference: {waypoints: [[0, 0], [1, 0]], speed: 1,")
    path.write_text(path.read_text() + " gain: 2}\ncoverage: {swept_cell: 0.2}\n")
    cfg = load_config(path)
    assert cfg.controller.reference.gain == 2 and cfg.controller.reference.start == 0
    assert cfg.coverage.swept_cell == 0.2


# --- the law in the moving frame ----------------------------------------------------------


def test_spring_law_damps_the_velocity_relative_to_the_reference():
    spring = SpringLaw(k=0.25, c=40.0, kv=0.8)
    ref = PathReference([[0, 0], [10, 0], [10, 10]], speed=3.0)
    now = {"t": 4.0}  # on the second leg: ṙ = (0, 3)
    law = WithReference(spring, ref, lambda i: now["t"], gain=0.7)
    own, v = np.array([1.0, 2.0]), np.array([0.4, -0.3])
    ids, pos = np.array([1, 2]), np.array([[30.0, 5.0], [-20.0, 40.0]])
    force = spring.spring_force(0, own, ids, pos)
    expected = -force - (0.8 + 0.7) * (v - np.array([0.0, 3.0]))
    assert np.allclose(law.control(0, own, v, ids, pos), expected, rtol=0, atol=1e-12)
    # Before the start and after the end the reference rests: the plain law plus -k_ref v.
    now["t"] = 99.0
    assert np.allclose(law.control(0, own, v, ids, pos), -force - 1.5 * v, atol=1e-12)
    # Read by the fleet: the generic path, and the wrapped law's gains and methods.
    assert law.compiled is False and (law.k, law.c, law.kv) == (0.25, 40.0, 0.8)
    assert law.spring_force == spring.spring_force


# --- formation error ----------------------------------------------------------------------


def test_formation_error_ignores_rigid_motions_and_measures_the_rest():
    rng = np.random.default_rng(3)
    initial = rng.uniform(-50, 50, (9, 2))
    alive = np.ones(9, dtype=bool)
    angle = 2.1
    rot = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
    moved = initial @ rot.T + [300.0, -70.0]
    assert formation_error(moved, initial, alive) < 1e-12
    # Scaling about the centroid: the best rotation is none, the error ε·RMS|q⁰|.
    q0 = initial - initial.mean(axis=0)
    scaled = initial.mean(axis=0) + 1.03 * q0 @ rot.T
    rms = math.sqrt(np.mean(np.sum(q0**2, axis=1)))
    assert formation_error(scaled, initial, alive) == pytest.approx(0.03 * rms, rel=1e-12)
    # Any deformation: the minimum over rotations, by brute force.
    bent = initial + rng.normal(0, 2.0, initial.shape)
    q = bent - bent.mean(axis=0)
    angles = np.linspace(-math.pi, math.pi, 200_001)
    c, s = np.cos(angles)[:, None], np.sin(angles)[:, None]
    residual = (c * q[:, 0] - s * q[:, 1] - q0[:, 0]) ** 2 + (
        s * q[:, 0] + c * q[:, 1] - q0[:, 1]
    ) ** 2
    brute = math.sqrt(residual.mean(axis=1).min())
    # The grid misses the best angle by at most half a step: e² off by (step/2)² mean|q|².
    slack = (math.pi / 200_000) ** 2 * np.mean(np.sum(q**2, axis=1)) / brute
    error = formation_error(bent, initial, alive)
    assert brute - slack <= error <= brute + 1e-12
    # A mirror image is no rigid motion.
    assert formation_error(initial * [-1, 1], initial, alive) > 1.0


def test_formation_error_counts_only_running_robots():
    initial = np.array([[0.0, 0.0], [10.0, 0.0], [0.0, 10.0], [5.0, 5.0]])
    alive = np.array([True, True, True, False])
    moved = initial + np.array([7.0, 7.0])
    moved[3] = [900.0, -900.0]  # a crashed robot left behind, wherever it is
    assert formation_error(moved, initial, alive) < 1e-12
    assert math.isnan(formation_error(moved, initial, np.zeros(4, dtype=bool)))


# --- the swept-area raster ----------------------------------------------------------------


def test_compiled_painter_matches_its_numpy_twin_bit_for_bit():
    rng = np.random.default_rng(11)
    cell, radius = 0.37, 4.3
    starts = rng.uniform(-60, 60, (40, 2))
    ends = starts + rng.normal(0, 8, (40, 2))
    ends[::5] = starts[::5]  # some discs
    bounds = capsule_cell_bounds(starts, ends, cell, radius)
    for i0, j0 in [(-TILE, 0), (0, -TILE), (-TILE, -TILE), (0, 0), (-2 * TILE, -TILE)]:
        compiled = np.zeros((TILE, TILE), dtype=np.uint8)
        reference = compiled.copy()
        n1 = paint_tile(compiled, i0, j0, cell, radius, starts, ends, bounds)
        n2 = paint_tile_numpy(reference, i0, j0, cell, radius, starts, ends, bounds)
        assert n1 == n2 == int(compiled.sum()) > 0
        assert np.array_equal(compiled, reference)


@pytest.mark.parametrize("centre", [(0.0, 0.0), (0.123, -7.77), (-1000.5, 333.3)])
def test_a_static_disc_within_the_stated_bound(centre):
    radius, cell = 10.0, 0.1
    raster = SweptRaster(cell, radius)
    raster.paint([centre], [centre])
    bound = raster_error_bound(cell, 2 * math.pi * radius)
    assert abs(raster.area - math.pi * radius**2) <= bound


def test_the_raster_is_unbiased_over_grid_offsets():
    # The expected count of lattice points in a randomly translated set is its area / h²:
    # the mean over random centres must approach π r² far inside the worst-case bound.
    rng = np.random.default_rng(5)
    radius, cell = 3.0, 0.25
    areas = []
    for centre in rng.uniform(-100, 100, (400, 2)):
        raster = SweptRaster(cell, radius)
        raster.paint([centre], [centre])
        areas.append(raster.area)
    areas = np.array(areas)
    standard_error = areas.std(ddof=1) / math.sqrt(len(areas))
    assert abs(areas.mean() - math.pi * radius**2) <= 4 * standard_error
    assert 4 * standard_error < raster_error_bound(cell, 2 * math.pi * radius) / 10


def test_random_discs_match_the_exact_union_area():
    rng = np.random.default_rng(8)
    radius, cell = 6.0, 0.1
    centres = rng.uniform(0, 40, (12, 2))
    raster = SweptRaster(cell, radius)
    raster.paint(centres, centres)
    exact = disc_union_area(centres, radius, (-100, -100, 200, 200))
    # The union's boundary is part of the circles: at most 12 of them, 2πr each.
    bound = raster_error_bound(cell, 12 * 2 * math.pi * radius, curves=12)
    assert abs(raster.area - exact) <= bound


def lens_area(d: float, r: float) -> float:
    """Area of the intersection of two discs of radius r whose centres are d apart."""
    return 2 * r**2 * math.acos(d / (2 * r)) - d / 2 * math.sqrt(4 * r**2 - d**2)


def row_abreast_swept(m: int, spacing: float, r: float, length: float) -> tuple[float, float]:
    """Area and perimeter swept by m discs in a row, moved ``length`` across the row.

    Every line parallel to the motion meets the row in one interval (the discs share their
    abscissa), so the swept set is the row's union D plus a ``length`` × height band:
    ``area(D) + length · ((m - 1) spacing + 2r)``, perimeter ``P(D) + 2 length``.
    """
    union = m * math.pi * r**2 - (m - 1) * lens_area(spacing, r)
    boundary = m * 2 * math.pi * r - (m - 1) * 2 * (2 * r * math.acos(spacing / (2 * r)))
    height = (m - 1) * spacing + 2 * r
    return union + length * height, boundary + 2 * length


def test_a_row_abreast_sweeps_a_band_with_end_caps():
    radius, cell, spacing, length = 5.0, 0.05, 7.0, 30.0
    row = np.column_stack([np.full(4, 2.3), 1.1 + spacing * np.arange(4)])
    raster = SweptRaster(cell, radius)
    # In uneven steps, as samples come.
    for a, b in [(0.0, 0.4), (0.4, 3.0), (3.0, 17.5), (17.5, 30.0)]:
        raster.paint(row + np.array([a, 0.0]), row + np.array([b, 0.0]))
    area, perimeter = row_abreast_swept(4, spacing, radius, length)
    assert abs(raster.area - area) <= raster_error_bound(cell, perimeter)
    # A single disc moved straight: the stadium 2 r L + π r².
    one = SweptRaster(cell, radius)
    one.paint([[0.0, 0.0]], [[length, 0.0]])
    stadium_bound = raster_error_bound(cell, 2 * length + 2 * math.pi * radius)
    assert abs(one.area - (2 * radius * length + math.pi * radius**2)) <= stadium_bound


def test_painting_is_a_union_kept_in_tiles_of_the_swept_area():
    rng = np.random.default_rng(2)
    starts = rng.uniform(0, 300, (30, 2))
    ends = starts + rng.normal(0, 20, (30, 2))
    once = SweptRaster(0.5, 8.0)
    once.paint(starts, ends)
    pieces = SweptRaster(0.5, 8.0)
    for k in rng.permutation(30):
        pieces.paint(starts[k : k + 1], ends[k : k + 1])
    pieces.paint(starts, ends)  # again: nothing new
    assert pieces.cells == once.cells
    assert all(np.array_equal(once.tiles[key], pieces.tiles[key]) for key in once.tiles)
    # A long thin diagonal sweep holds tiles along it, not its bounding box.
    diagonal = SweptRaster(0.5, 5.0)
    diagonal.paint([[0.0, 0.0]], [[2000.0, 2000.0]])
    box_tiles = (2010 / (0.5 * TILE)) ** 2
    assert len(diagonal.tiles) < box_tiles / 10


# --- simulations --------------------------------------------------------------------------

SPEED = 2.0
CONTROL_RATE = 50.0
KV, GAIN = 1.0, 0.5
K_TRACK = KV + GAIN
HEXAGON = [[0.0, 0.0]] + [[40 * math.cos(a), 40 * math.sin(a)] for a in np.arange(6) * math.pi / 3]


def formation_run(waypoints, positions=HEXAGON, duration=30.0, **sections):
    """Robots at spring rest length, a fast lossless radio, jittered beacons, ``predict``.

    The range (50 m) reaches only the robots 40 m away, the Delaunay neighbours: robots that
    have heard only some of them still choose among true neighbours at rest length, so the
    tables filling up asynchronously pulls nobody (a longer range lets a robot that heard a
    far robot first pull towards it, several centimetres, until it hears the near ones).
    """
    controller = dict(hold="predict", kv=KV, control_rate=CONTROL_RATE)
    if waypoints is not None:
        controller["reference"] = dict(waypoints=waypoints, speed=SPEED, gain=GAIN)
    sections = dict(
        dict(
            seed=4,
            duration=duration,
            controller=controller,
            radio=dict(rate=20, jitter=0.5, latency=0.001, loss=0, range=50.0),
            logging=dict(interval=0.25),
        ),
        **sections,
    )
    return run(explicit(positions, **sections))


def low_pass(ref: PathReference, times: np.ndarray, k: float) -> np.ndarray:
    """``c(t) = ∫₀ᵗ k e^{-k(t-τ)} r(τ) dτ + e^{-kt} r(0)``: the first-order lag of the path."""
    fine = np.linspace(0.0, times[-1], 200_001)
    path = np.array([ref.position(t) for t in fine])
    out = []
    for t in times:
        upto = fine <= t
        weights = k * np.exp(-k * (t - fine[upto]))
        tau = fine[upto]
        integral = [np.trapezoid(weights * path[upto, axis], tau) for axis in range(2)]
        out.append(np.array(integral) + math.exp(-k * t) * path[0])
    return np.array(out)


def centroids(result) -> tuple[np.ndarray, np.ndarray]:
    states = result.tables["states"]
    mean = states.groupby("t")[["x", "y"]].mean()
    return mean.index.to_numpy(), mean.to_numpy()


def velocity_jumps(ref: PathReference) -> float:
    """Σ |Δṙ| over the reference's start, corners and end, m/s."""
    velocities = [np.zeros(2), *(ref.velocity(t) for t in ref._times[:-1]), np.zeros(2)]
    return float(sum(np.hypot(*(b - a)) for a, b in itertools.pairwise(velocities)))


def check_formation(result, ref: PathReference) -> np.ndarray:
    """Shape kept and centroid on the low-passed reference, within the derived bounds.

    Both bounds are ``h Σ|Δṙ|`` with h the control tick. Every robot sees a jump Δ of ṙ
    within one tick of the others (the ticks of all robots coincide; packet-driven updates
    in between only come earlier), so the jump gives relative velocities of at most k |Δ| h,
    which the spring modes, all damped at the same k, turn into displacements of at most
    |Δ| h. The centroid sees the jump up to h late (it trails the continuous filter by up to
    |Δ| h) and holds the damping over each tick (it leads by up to |Δ| h / 2). Returns the
    centroids.
    """
    h = 1.0 / CONTROL_RATE
    bound = h * velocity_jumps(ref)
    metrics = result.tables["metrics"]
    assert list(metrics.columns[-2:]) == list(SWEEP_COLUMNS)
    assert metrics["formation_error"].max() <= bound
    times, centre = centroids(result)
    expected = low_pass(ref, times, K_TRACK)
    assert np.hypot(*(centre - expected).T).max() <= bound
    return centre


def test_a_formation_following_a_straight_path_keeps_its_shape():
    result = formation_run([[0.0, 0.0], [40.0, 0.0]])
    ref = PathReference([[0.0, 0.0], [40.0, 0.0]], SPEED)
    centre = check_formation(result, ref)
    # Cruising at the reference speed, trailing it by s / k = s / (kv + gain): with only kv
    # it would trail by s / kv, damping plain v it would fall further behind all the time.
    times = result.tables["metrics"]["t"].to_numpy()
    cruise = (times > 8) & (times < ref.end)
    lag = np.array([ref.position(t)[0] for t in times[cruise]]) - centre[cruise, 0]
    assert np.allclose(lag, SPEED / K_TRACK, atol=SPEED / CONTROL_RATE)
    summary = result.summary
    assert summary["reference_length"] == 40.0 and summary["reference_end_time"] == 20.0
    assert summary["max_formation_error"] == result.tables["metrics"]["formation_error"].max()


def test_a_formation_turns_the_corner_with_the_reference():
    waypoints = [[0.0, 0.0], [25.0, 0.0], [25.0, 25.0]]
    result = formation_run(waypoints)
    ref = PathReference(waypoints, SPEED)
    centre = check_formation(result, ref)
    # It turned: from moving along x to moving along y, cutting the corner by about s / k
    # as the filter does, and came to rest on the last waypoint.
    times = result.tables["metrics"]["t"].to_numpy()
    cut = np.hypot(*(centre - [25.0, 0.0]).T).min()
    assert 0.5 * SPEED / K_TRACK < cut < SPEED / K_TRACK
    heading = np.diff(centre, axis=0)
    assert abs(heading[times[1:] < 10, 1]).max() < 1e-6 < heading[times[1:] > 16, 1].min()
    assert np.hypot(*(centre[-1] - [25.0, 25.0])) <= SPEED / CONTROL_RATE


def test_the_area_swept_by_a_row_abreast_matches_the_hand_computation():
    # Three robots in a column at spring rest length sweep across it; sensing discs overlap.
    row = [[0.0, -40.0], [0.0, 0.0], [0.0, 40.0]]
    radius, cell = 30.0, 0.1
    result = formation_run(
        [[0.0, 0.0], [40.0, 0.0]],
        positions=row,
        coverage=dict(sensing_radius=radius, swept_cell=cell),
    )
    states = result.tables["states"]
    x = states.pivot(index="t", columns="robot", values="x").to_numpy()
    y = states.pivot(index="t", columns="robot", values="y").to_numpy()
    length = float(np.mean(x[-1] - x[0]))
    area, perimeter = row_abreast_swept(3, 40.0, radius, length)
    # The robots keep x together and y still only up to a deformation δ, which moves the
    # swept set's boundary by at most δ: at most δ P more or less area.
    delta = max(np.abs(x - x[:, :1]).max(), np.abs(y - y[:1]).max())
    assert delta < 0.05
    swept = result.summary["final_swept_area"]
    assert abs(swept - area) <= raster_error_bound(cell, perimeter) + delta * perimeter


def test_one_robot_sweeps_a_stadium_even_between_sparse_samples():
    # 4 s between samples, 8 m apart at cruise: the discs at the samples alone would miss
    # the scallops between them (about L d² / (12 r) = 21 m², twice the bound below); the
    # capsule between two samples is exact for a robot moving straight.
    radius, cell = 10.0, 0.05
    result = run(
        explicit(
            [[3.0, -2.0]],
            duration=40.0,
            controller=dict(
                update="periodic", reference=dict(waypoints=[[3.0, -2.0], [43.0, -2.0]], speed=2.0)
            ),
            radio=dict(rate=10),
            logging=dict(interval=4.0),
            coverage=dict(sensing_radius=radius, swept_cell=cell),
        )
    )
    states = result.tables["states"]
    assert (states["y"] == -2.0).all()
    length = float(states["x"].max() - states["x"].min())
    assert length > 39.0
    expected = 2 * radius * length + math.pi * radius**2
    bound = raster_error_bound(cell, 2 * length + 2 * math.pi * radius)
    swept = result.tables["metrics"]["swept_area"]
    assert abs(swept.iloc[-1] - expected) <= bound
    assert abs(swept.iloc[0] - math.pi * radius**2) <= raster_error_bound(
        cell, 2 * math.pi * radius
    )
    assert swept.is_monotonic_increasing


def test_runs_without_a_reference_are_unchanged():
    result = run(explicit([[0.0, 0.0], [30.0, 0.0]], duration=2.0))
    assert not set(SWEEP_COLUMNS) & set(result.tables["metrics"].columns)
    assert not {"final_swept_area", "reference_length"} & set(result.summary)


def test_a_delayed_start_is_no_divergence_and_fixes_the_shape_then():
    # At rest length and at rest through the warm-up the energy is 0; once the reference
    # starts the group gains ½ n s² of kinetic energy, which must not read as divergence.
    ref = dict(waypoints=[[0.0, 0.0], [10.0, 0.0]], speed=SPEED, start=3.0)
    result = formation_run(
        None,
        duration=8.0,
        controller=dict(hold="predict", control_rate=CONTROL_RATE, reference=ref),
    )
    summary, metrics = result.summary, result.tables["metrics"]
    assert not summary["stopped_early"] and summary["verdict"] != "unstable"
    # Below the default floor (1e-9) through the warm-up, ~½ n s² = 14 m²/s² later.
    warmup = metrics["t"] <= 2.05
    assert metrics.loc[warmup, "total_energy"].max() < 1e-9
    assert metrics["kinetic_energy"].max() > 0.5 * 7 * SPEED**2 * 0.5
    # No shape to keep before the start; from the first sample at it, a kept shape.
    before = metrics["t"] < 3.0
    assert metrics.loc[before, "formation_error"].isna().all()
    assert metrics.loc[~before, "formation_error"].max() <= 2 * SPEED / CONTROL_RATE
    assert summary["max_formation_error"] == metrics["formation_error"].max()


def test_formation_runs_are_reproducible():
    first, second = (formation_run([[0.0, 0.0], [5.0, 5.0]], duration=4.0) for _ in range(2))
    assert first.tables["metrics"].equals(second.tables["metrics"])


def test_the_example_sweep_runs_and_reports():
    path = Path(__file__).resolve().parents[1] / "configs" / "formation_sweep.yaml"
    result = run(load_config(path, overrides=["duration=8"]))
    summary = result.summary
    assert summary["reference_length"] == pytest.approx(400 + 120 + 400)
    assert summary["final_swept_area"] > summary["final_coverage_area"]
    assert summary["max_formation_error"] < 0.1
