"""The rival deployment laws (``controller.kind``): lloyd and repulsive, against closed forms.

* The limited-range cell centroid against the closed form of a disc cut by one bisector and
  against a fine-grid brute force (region, disc and several neighbours).
* ``lloyd`` in a square under fast communication: the mean centroid distance falls below a
  stated bound and H falls at every sample.
* ``repulsive``: the force is minus the gradient of its pair potential; from rest, with fast
  beacons and every robot in range, the energy never rises above its start E0 (up to a stated
  tolerance for the hold), so no pair comes closer than k_rep / E0.
* Config: kind selection, errors naming keys, bit-for-bit reproducible runs of every kind.
"""

import math
import textwrap

import numpy as np
import pytest

from asyncmsn import cli
from asyncmsn.config import ConfigError, load_config
from asyncmsn.control import LloydLaw, RepulsiveLaw, SpringLaw, make_law
from asyncmsn.geometry.cell import local_cell, local_cell_centroid
from asyncmsn.geometry.coverage import as_region, disc_polygon_area, disc_polygon_moments
from asyncmsn.simulation import Simulation, run
from tests.helpers import scenario

# --- the cell centroid ----------------------------------------------------------------------


def segment(radius: float, a: float) -> tuple[float, float]:
    """Area and centroid abscissa of the circular segment ``x >= a`` of a disc at the origin."""
    area = radius**2 * math.acos(a / radius) - a * math.sqrt(radius**2 - a**2)
    return area, (2.0 / 3.0) * (radius**2 - a**2) ** 1.5 / area


@pytest.mark.parametrize("a", [0.5, 3.0, 7.5])
def test_disc_cut_by_one_bisector_matches_the_segment_closed_form(a):
    radius = 10.0
    own = np.array([2.0, -1.0])
    # A neighbour at distance 2a puts the bisector at distance a: the cell is the disc less the
    # segment beyond it, whose centroid is the disc's (own) less the segment's moment.
    area, centroid = local_cell_centroid(own, own + np.array([[2 * a, 0.0]]), None, radius)
    seg_area, seg_x = segment(radius, a)
    expected_area = math.pi * radius**2 - seg_area
    assert area == pytest.approx(expected_area, rel=1e-12)
    shift = np.array([-seg_area * seg_x / expected_area, 0.0])
    np.testing.assert_allclose(centroid, own + shift, atol=1e-12)


def test_disc_polygon_moments_agree_with_the_area_function_and_a_square_in_a_disc():
    square = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]])
    # Entirely inside: the polygon's own area and centroid.
    area, centroid = disc_polygon_moments(square, [1.0, 1.0], 5.0)
    assert area == pytest.approx(4.0, rel=1e-14)
    np.testing.assert_allclose(centroid, [1.0, 1.0], atol=1e-14)
    # A disc of radius 1 at a corner: a quarter disc, centroid 4r/(3π) from both sides.
    area, centroid = disc_polygon_moments(square, [0.0, 0.0], 1.0)
    assert area == pytest.approx(math.pi / 4, rel=1e-13)
    np.testing.assert_allclose(centroid, [4 / (3 * math.pi)] * 2, atol=1e-13)
    rng = np.random.default_rng(0)
    for _ in range(20):
        centre, radius = rng.uniform(-1, 3, 2), rng.uniform(0.2, 3.0)
        area, _ = disc_polygon_moments(square[::-1], centre, radius)
        assert area == pytest.approx(disc_polygon_area(square, centre, radius), rel=1e-12)


REGION = [[0.0, 0.0], [20.0, 0.0], [25.0, 15.0], [3.0, 18.0]]


def brute_force_cell(own, others, region, radius, points=1000):
    """Area and centroid of the cell on a ``points × points`` grid (midpoint rule).

    The grid spans the part of the region's bounding box within ``radius`` of ``own`` in each
    coordinate, which holds the cell.
    """
    lo = np.maximum(np.min(region, axis=0), own - radius)
    hi = np.minimum(np.max(region, axis=0), own + radius)
    step = (hi - lo) / points
    axes = [lo[k] + step[k] * (np.arange(points) + 0.5) for k in (0, 1)]
    grid = np.stack(np.meshgrid(*axes), axis=-1).reshape(-1, 2)
    d_own = ((grid - own) ** 2).sum(axis=1)
    inside = (d_own <= radius**2) & as_region(region).contains(grid)
    for q in others:
        inside &= d_own <= ((grid - q) ** 2).sum(axis=1)
    return inside.sum() * step[0] * step[1], grid[inside].mean(axis=0)


@pytest.mark.parametrize("radius", [2.5, 6.0, 100.0])
@pytest.mark.parametrize("seed", [0, 1])
def test_cell_centroid_matches_a_fine_grid(seed, radius):
    rng = np.random.default_rng(seed)
    own = rng.uniform(3.0, 12.0, 2)
    others = rng.uniform(0.0, 20.0, (6, 2))
    area, centroid = local_cell_centroid(own, others, REGION, radius)
    grid_area, grid_centroid = brute_force_cell(own, others, REGION, radius)
    # Only grid cells the boundary crosses err, each by at most its area and with random sign,
    # so the error is far below the worst case 2 · perimeter · step (about 1 % here):
    # 0.2 % of the area and 0.01 m for the centroid, whose scale is the radius or 10 m.
    assert area == pytest.approx(grid_area, rel=2e-3)
    np.testing.assert_allclose(centroid, grid_centroid, atol=1e-2)


@pytest.mark.parametrize("with_region", [True, False])
def test_compiled_cell_agrees_with_the_numpy_references(with_region):
    rng = np.random.default_rng(7)
    region = as_region(REGION) if with_region else None
    for _ in range(200):
        own = rng.uniform(0.0, 20.0, 2)
        others = rng.uniform(-5.0, 25.0, (rng.integers(0, 12), 2))
        radius = float(rng.choice([rng.uniform(0.5, 15.0), math.inf if with_region else 30.0]))
        area, centroid = local_cell_centroid(own, others, region, radius)
        ref_area, ref_centroid = disc_polygon_moments(
            local_cell(own, others, region, radius), own, radius
        )
        assert area == pytest.approx(ref_area, rel=1e-9, abs=1e-9)
        if ref_area > 0:
            np.testing.assert_allclose(centroid, ref_centroid, rtol=0, atol=1e-9)
        else:
            assert np.isnan(centroid).all()


def test_cell_ignores_coincident_and_far_robots_and_needs_a_bound():
    own = np.array([5.0, 5.0])
    near = np.array([[8.0, 5.0]])
    base = local_cell_centroid(own, near, None, 3.0)
    with_more = local_cell_centroid(own, np.vstack([near, own, [[12.0, 5.0]]]), None, 3.0)
    assert base[0] == with_more[0]
    np.testing.assert_array_equal(base[1], with_more[1])
    with pytest.raises(ValueError, match="finite radius"):
        local_cell_centroid(own, near)


def test_lloyd_law_pulls_to_the_centroid_and_only_brakes_without_a_cell():
    law = LloydLaw(kp=0.5, kv=2.0, radius=10.0, region=as_region([0.0, 0.0, 100.0, 100.0]))
    own, velocity = np.array([0.0, 0.0]), np.array([1.0, -1.0])
    # Alone at a corner of the region: a quarter disc, centroid 4r/(3π) along both axes.
    u = law.control(0, own, velocity, np.zeros(0, np.int64), np.zeros((0, 2)))
    c = 4 * 10.0 / (3 * math.pi)
    np.testing.assert_allclose(u, 0.5 * np.array([c, c]) - 2.0 * velocity, atol=1e-12)
    # Farther than r from the region: it sees none of it and only brakes.
    far = np.array([-20.0, 50.0])
    u = law.control(0, far, velocity, np.zeros(0, np.int64), np.zeros((0, 2)))
    np.testing.assert_array_equal(u, -2.0 * velocity)


# --- lloyd drives a square to a centroidal Voronoi configuration -----------------------------

SIDE = 60.0
N_LLOYD = 9


def lloyd_square(**controller):
    return scenario(
        seed=0,
        duration=60.0,
        robots={"count": N_LLOYD, "placement": {"kind": "uniform", "box": [0, 0, SIDE, SIDE]}},
        controller={"kind": "lloyd", "kv": 2.0, "update": "periodic", "lloyd": {"kp": 1.0}}
        | controller,
        neighbourhood={"kind": "all_in_range"},
        radio={"range": 10 * SIDE, "rate": 20.0},
        coverage={"region": [0, 0, SIDE, SIDE]},
        logging={"interval": 0.5},
    )


def test_lloyd_reaches_a_centroidal_voronoi_configuration_with_falling_energy():
    result = run(lloyd_square())
    metrics = result.tables["metrics"]
    distance = metrics["mean_centroid_distance"].to_numpy()
    energy = metrics["cvt_energy"].to_numpy()
    # Critically damped (kv² = 4 kp), 20 Hz beacons, every robot in range, the disc (300 m)
    # covering the square: the continuous Lloyd flow, which ends at a centroidal Voronoi
    # configuration. Bound: 1 % of the cell scale sqrt(A / n) = 20 m, from about 5 m.
    assert distance[0] > 3.0
    assert distance[-1] < 0.01 * math.sqrt(SIDE * SIDE / N_LLOYD)
    # H never rises from one sample to the next, up to rounding (1e-9 of H at the start).
    assert np.diff(energy).max() <= 1e-9 * energy[0]
    # From this start the flow heads for the 3 × 3 grid: cells of side s = 20 m, each with polar
    # moment s⁴/6 about its centre.
    s = SIDE / 3
    assert energy[-1] == pytest.approx(N_LLOYD * s**4 / 6, rel=1e-3)
    # (H is flat along the grid's shear modes: positions still differ from the cell centres
    # by up to about a metre, an energy difference of order 1e-4.)


def test_underdamped_lloyd_overshoots_so_energy_can_rise():
    # What the monotone check above rules out happens once the pull is underdamped.
    energy = run(lloyd_square(kv=0.3)).tables["metrics"]["cvt_energy"].to_numpy()
    assert np.diff(energy).max() > 1e-3 * energy[0]


# --- repulsive --------------------------------------------------------------------------------


def test_repulsion_is_minus_the_gradient_of_its_pair_potential():
    law = RepulsiveLaw(gain=50.0, kv=0.0, min_distance=1.0)
    rng = np.random.default_rng(4)
    own, others = rng.uniform(0, 10, 2), rng.uniform(0, 10, (5, 2))
    others[0] = own + np.array([0.4, 0.3])  # inside the softening distance

    def potential(p):
        return law.pair_potential(np.linalg.norm(others - p, axis=1)).sum()

    h = 1e-6
    grad = [(potential(own + e) - potential(own - e)) / (2 * h) for e in np.eye(2) * h]
    u = law.control(0, own, np.zeros(2), np.arange(1, 6), others)
    np.testing.assert_allclose(u, -np.array(grad), rtol=1e-6)
    # Inverse-square beyond the softening distance, capped at gain / d_min² inside it.
    single = law.repulsion(0, np.zeros(2), np.array([1]), np.array([[0.0, 4.0]]))
    np.testing.assert_allclose(single, [0.0, -50.0 / 16.0], rtol=1e-15)
    capped = law.repulsion(0, np.zeros(2), np.array([1]), np.array([[0.5, 0.0]]))
    np.testing.assert_allclose(capped, [-50.0, 0.0], rtol=1e-15)
    # The potential is continuous at d_min.
    assert law.pair_potential(1.0 - 1e-12) == pytest.approx(law.pair_potential(1.0), rel=1e-9)


def test_obstacle_acceleration_is_the_same_inverse_square_field():
    law = RepulsiveLaw(gain=10.0, obstacle_gain=30.0)
    own = np.array([1.0, 2.0])
    np.testing.assert_array_equal(law.obstacle_accel(own, np.zeros((0, 2))), [0.0, 0.0])
    one = law.obstacle_accel(own, [[4.0, 2.0]])
    np.testing.assert_allclose(one, [-30.0 / 9.0, 0.0], rtol=1e-15)
    symmetric = law.obstacle_accel(own, [[4.0, 2.0], [-2.0, 2.0], [1.0, 2.0]])
    np.testing.assert_allclose(symmetric, [0.0, 0.0], atol=1e-15)
    assert not hasattr(LloydLaw(radius=1.0), "obstacle_accel")


def test_coincident_robots_are_pushed_apart_in_opposite_directions():
    law = RepulsiveLaw(gain=4.0, min_distance=0.5)
    a = law.repulsion(2, np.zeros(2), np.array([7]), np.zeros((1, 2)))
    b = law.repulsion(7, np.zeros(2), np.array([2]), np.zeros((1, 2)))
    assert np.linalg.norm(a) == pytest.approx(16.0)
    np.testing.assert_allclose(a, -b)


GAIN = 100.0
N_REP = 8


def repulsive_spread(rate: float):
    return scenario(
        seed=0,
        duration=10.0,
        robots={"count": N_REP, "placement": {"kind": "uniform", "box": [0, 0, 20, 20]}},
        controller={
            "kind": "repulsive",
            "kv": 1.0,
            "update": "periodic",
            "repulsive": {"gain": GAIN, "min_distance": 0.1},
        },
        neighbourhood={"kind": "all_in_range"},
        radio={"range": 1e4, "rate": rate},
        coverage={"enabled": False},
        logging={"interval": 0.05},
    )


def pair_energy(states):
    """Distances of every pair, (samples, pairs), and the energy Σ k/r + ½ Σ |v|² per sample."""
    positions = states[["x", "y"]].to_numpy().reshape(-1, N_REP, 2)
    velocities = states[["vx", "vy"]].to_numpy().reshape(-1, N_REP, 2)
    i, j = np.triu_indices(N_REP, 1)
    dist = np.linalg.norm(positions[:, i] - positions[:, j], axis=2)
    return dist, (GAIN / dist).sum(axis=1) + 0.5 * (velocities**2).sum(axis=(1, 2))


def test_repulsive_keeps_every_pair_beyond_the_energy_bound():
    result = run(repulsive_spread(rate=50.0))
    dist, energy = pair_energy(result.tables["states"])
    e0 = energy[0]
    # Continuous all-to-all interaction: dE/dt = -kv Σ|v|² <= 0. The zero-order hold of every
    # input for 1/50 s (and the first round, in which robots act on part of the others)
    # breaks that by a little: allow 1 % of E0. Then k/r_ij <= E <= 1.01 E0 for every pair.
    assert energy.max() <= 1.01 * e0
    bound = GAIN / (1.01 * e0)
    assert bound > 0.1  # the softening distance: the law's force is exactly inverse-square here
    assert dist.min() >= bound
    # And they do spread: the closest pair ends farther apart than the closest pair started.
    assert dist[-1].min() > 2 * dist[0].min()
    # The logged total energy is this energy once every robot has heard every other.
    metrics = result.tables["metrics"]
    late = metrics["n_edges"].to_numpy() == N_REP * (N_REP - 1) // 2
    np.testing.assert_allclose(metrics["total_energy"].to_numpy()[late], energy[late], rtol=1e-9)


def test_slow_beacons_break_the_energy_bound():
    # The same start at 2 Hz: a stiff close pair's push, held for half a second, overshoots.
    dist, energy = pair_energy(run(repulsive_spread(rate=2.0)).tables["states"])
    assert energy.max() > 1.1 * energy[0]
    assert dist.min() < GAIN / (1.01 * energy[0])


# --- config and runs ---------------------------------------------------------------------------


def test_kind_selects_the_law_with_its_settings():
    assert isinstance(make_law(scenario().controller), SpringLaw)
    cfg = scenario(
        controller={"kind": "lloyd", "kv": 0.5, "lloyd": {"kp": 0.7}}, radio={"range": 80.0}
    )
    law = make_law(cfg.controller, None, cfg.radio.range)
    assert isinstance(law, LloydLaw)
    assert (law.kp, law.kv, law.radius, law.region) == (0.7, 0.5, 40.0, None)
    cfg = scenario(
        controller={"kind": "lloyd", "lloyd": {"radius": 12.0}}, coverage={"region": [0, 0, 9, 9]}
    )
    sim = Simulation(cfg)
    assert sim.law.radius == 12.0 and sim.law.region.box == (0, 0, 9, 9)
    law = make_law(
        scenario(controller={"kind": "repulsive", "repulsive": {"gain": 3.0}}).controller
    )
    assert isinstance(law, RepulsiveLaw)
    assert (law.gain, law.obstacle_gain, law.min_distance) == (3.0, 3.0, 1.0)
    # Settings of kinds not selected are allowed (one file can carry every kind's settings).
    assert scenario(controller={"lloyd": {"kp": 2.0}}).controller.kind == "spring"


def config_errors(tmp_path, text):
    path = tmp_path / "bad.yaml"
    path.write_text(textwrap.dedent(text).lstrip("\n"))
    with pytest.raises(ConfigError) as info:
        load_config(path)
    return [line.split(": ", 2)[1:] for line in info.value.lines]


def test_bad_controller_settings_name_their_keys(tmp_path):
    errors = config_errors(
        tmp_path,
        """
        controller:
          kind: loyd
          lloyd: {kp: -1}
          repulsive: {gian: 3}
        """,
    )
    keys = [key for key, _ in errors]
    assert keys == ["controller.kind", "controller.lloyd.kp", "controller.repulsive.gian"]
    assert "'lloyd'" in errors[0][1]
    assert "did you mean 'gain'" in errors[2][1]


def test_lloyd_without_any_bound_names_the_radius(tmp_path):
    errors = config_errors(tmp_path, "controller: {kind: lloyd}\nradio: {range: .inf}\n")
    assert errors == [
        [
            "controller.lloyd.radius",
            "lloyd cells are unbounded: give a finite radius (or radio.range) or a coverage.region",
        ]
    ]
    # A region bounds the cells instead.
    load_config(
        overrides=["controller.kind=lloyd", "radio.range=.inf", "coverage.region=[0,0,9,9]"]
    )


def test_stability_refuses_other_kinds(tmp_path, capsys):
    path = tmp_path / "lloyd.yaml"
    path.write_text("controller: {kind: lloyd}\n")
    assert cli.main(["stability", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.splitlines() == [
        "asyncmsn stability: the stability theory is for the spring law; controller.kind is lloyd"
    ]


@pytest.mark.parametrize("kind", ["spring", "lloyd", "repulsive"])
def test_every_kind_runs_reproducibly_under_loss_holds_and_faults(kind):
    cfg = scenario(
        seed=11,
        duration=4.0,
        robots={"count": 12, "placement": {"kind": "uniform", "box": [0, 0, 50, 50]}},
        controller={"kind": kind, "hold": "predict", "control_rate": 10.0},
        neighbourhood={"kind": "local_dt"},
        radio={
            "rate": 5.0,
            "jitter": 0.3,
            "loss": 0.2,
            "range": 60.0,
            "latency": {"kind": "uniform"},
        },
        faults=[{"kind": "crash", "robots": [3], "at": 1.5}],
        coverage={"region": [0, 0, 50, 50]},
    )
    first, second = run(cfg), run(cfg)
    assert first.summary == second.summary
    for name, table in first.tables.items():
        assert table.equals(second.tables[name]), name
    np.testing.assert_array_equal(first.final_positions, second.final_positions)
    assert first.summary["control_ticks"] > 0 and first.summary["faults_injected"] == 1
    moved = np.linalg.norm(first.final_positions - first.initial_positions, axis=1)
    assert moved.max() > 0.1
