"""Distance travelled: the closed-form arc length and the odometer the simulation keeps."""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from asyncmsn.robot.odometry import arc_length
from asyncmsn.robot.state import Kinematics
from asyncmsn.simulation import run
from tests.helpers import scenario


def quad_length(v, u, tau):
    """∫_0^tau |v + u s| ds by adaptive quadrature, split where the speed is least."""
    v, u = np.asarray(v, float), np.asarray(u, float)
    a2 = float(u @ u)
    least = -float(v @ u) / a2 if a2 else -1.0
    points = [least] if 0.0 < least < tau else None

    def speed(s):
        return math.hypot(*(v + u * s))

    return quad(speed, 0.0, tau, points=points, epsabs=0, epsrel=1e-13)[0]


def test_arc_length_matches_quadrature_on_random_segments():
    rng = np.random.default_rng(7)
    for _ in range(300):
        v = rng.normal(0, 3, 2) * rng.choice([1.0, 1e-3])
        u = rng.normal(0, 2, 2) * rng.choice([1.0, 1e-2, 1e-5])
        tau = rng.uniform(0, 5)
        assert arc_length(*v, *u, tau) == pytest.approx(quad_length(v, u, tau), rel=1e-10)


@pytest.mark.parametrize(
    ("v", "u", "tau", "expected"),
    [
        ((3.0, 4.0), (0.0, 0.0), 2.0, 10.0),  # constant velocity: |v| T
        ((0.0, 0.0), (0.6, 0.8), 3.0, 4.5),  # from rest: |u| T² / 2
        ((1.0, 0.0), (2.0, 0.0), 1.0, 2.0),  # speeding up in a line: T (|v0| + |v1|) / 2
        ((-1.0, 0.0), (1.0, 0.0), 3.0, 2.5),  # stops at 1 s (0.5 m) and comes back 2 s (2 m)
        ((0.0, 2.0), (0.0, -1.0), 4.0, 4.0),  # up 2 m and back down 2 m
        ((0.0, 0.0), (0.0, 0.0), 5.0, 0.0),
    ],
)
def test_arc_length_of_straight_motions(v, u, tau, expected):
    assert arc_length(*v, *u, tau) == pytest.approx(expected, rel=1e-14, abs=1e-15)


def test_arc_length_is_exact_for_a_coasting_robot():
    # |u| T ≪ |v|: the length is T |v| + (u·v̂) T²/2 up to |u|² T³/|v| ≈ 1e-20 m. The textbook
    # difference of antiderivatives, divided by |u|, is off by 1.7e-8 m and 5e-5 m here.
    assert arc_length(1.0, 0.0, 1e-9, 0.0, 0.2) == pytest.approx(0.2 + 2e-11, rel=2e-16)
    assert arc_length(1.0, 0.0, 1e-12, 1e-12, 0.2) == pytest.approx(0.2 + 2e-14, rel=2e-16)


def test_arc_length_of_a_parabola_against_its_closed_form():
    # p(s) = (s, s²/2): length ∫_0^T √(1 + s²) ds = (T √(1 + T²) + asinh T) / 2.
    for tau in (1e-3, 0.5, 2.0, 30.0):
        closed = 0.5 * (tau * math.sqrt(1 + tau * tau) + math.asinh(tau))
        assert arc_length(1.0, 0.0, 0.0, 1.0, tau) == pytest.approx(closed, rel=1e-14)


@pytest.mark.parametrize("scale", [1e-170, 1e-100, 1e100])
def test_arc_length_scales_with_the_motion_without_underflow(scale):
    # L(c v, c u, τ) = c L(v, u, τ): at tiny scales the products of the closed form underflow
    # (Hypothesis once found a 0/0 there), at huge ones they must not overflow.
    rng = np.random.default_rng(7)
    for vx, vy, ux, uy in rng.normal(size=(50, 4)):
        tau = 2.0
        unit = arc_length(vx, vy, ux, uy, tau)
        assert arc_length(scale * vx, scale * vy, scale * ux, scale * uy, tau) == pytest.approx(
            scale * unit, rel=1e-12
        )
    assert arc_length(2.3e-195, -4.1e-278, 0.0, -1.0, 1.17e-185) >= 0.0  # the case it found


def test_odometer_adds_segments_whatever_the_split():
    kin = Kinematics(np.zeros((2, 2)))
    kin.v[:] = [[1.0, -2.0], [0.5, 0.0]]
    kin.u[:] = [[-0.3, 0.7], [0.0, -1.0]]
    whole = [arc_length(*kin.v[i], *kin.u[i], 4.0) for i in range(2)]
    np.testing.assert_allclose(kin.distances_at(4.0), whole, rtol=1e-14)
    for t in (0.3, 1.1, 2.5):  # robot 0 by advance, robot 1 by the compiled advance_rows
        kin.advance(0, t)
        kin.advance_rows(np.array([1]), t)
    kin.advance_all(4.0)
    np.testing.assert_allclose(kin.odometer, whole, rtol=1e-12)
    kin.stop(0, 5.0)
    stopped = kin.odometer[0]
    assert kin.distances_at(9.0)[0] == stopped > whole[0]


DEPLOYMENT = dict(
    seed=11,
    robots={"count": 10, "placement": {"kind": "uniform", "box": [0, 0, 30, 30]}},
    radio={"rate": 4.0, "jitter": 0.3, "loss": 0.1},
    duration=12.0,
)


def polyline_lengths(states):
    """Each robot's path length through its sampled positions, a lower bound of the arc."""
    steps = states.groupby("robot")[["x", "y"]].diff().dropna()
    return np.hypot(steps["x"], steps["y"]).groupby(states["robot"]).sum().to_numpy()


def test_sampled_paths_converge_to_the_odometer_from_below():
    gaps, exact = [], None
    for interval in (0.4, 0.2, 0.1, 0.05):
        result = run(scenario(**DEPLOYMENT, logging={"interval": interval}))
        states = result.tables["states"]
        final = states[states["t"] == states["t"].max()]["distance"].to_numpy()
        summary = result.summary
        assert summary["total_distance_travelled"] == pytest.approx(final.sum(), rel=1e-12)
        assert summary["max_distance_travelled"] == final.max()
        if exact is None:
            exact = final
        # Sampling does not change the motion, so neither does it change the odometer.
        np.testing.assert_array_equal(final, exact)
        chords = polyline_lengths(states)
        assert (chords <= exact * (1 + 1e-12)).all()
        gaps.append(float((exact - chords).sum()))
    assert exact.min() > 1.0  # they did move
    # The path is C¹ with bounded curvature (the velocity is continuous, the input piecewise
    # constant), so the chords fall short by O(h²): 64× less at an 8× finer interval, give
    # or take where the samples fall (first order would be 8×).
    assert np.all(np.diff(gaps) < 0)
    assert gaps[0] / gaps[-1] > 30
    assert gaps[-1] < 1e-4 * exact.sum()


def test_a_crashed_robot_stops_counting():
    faults = [{"kind": "crash", "robots": [0], "at": 4.0}]
    result = run(scenario(**DEPLOYMENT, faults=faults, logging={"interval": 0.5}))
    states = result.tables["states"]
    mine = states[states["robot"] == 0].set_index("t")["distance"]
    assert mine.loc[4.0] > 0
    assert (mine.loc[4.0:] == mine.loc[4.0]).all()
    assert (states.groupby("robot")["distance"].diff().dropna() >= 0).all()
