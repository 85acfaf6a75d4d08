"""Unicycle robots: the point-ahead law, the heading's integration, deployments, the config.

The reference for the tracking tests is the real unicycle (axle, heading; inputs s and ω from
the point-ahead law, clipped to the wheel limits) integrated independently by scipy's
``solve_ivp`` at tight tolerance.
"""

import itertools
import math
import textwrap

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from asyncmsn.config import ConfigError, load_config
from asyncmsn.robot.unicycle import (
    MAX_SUBSTEP_TURN,
    UnicycleKinematics,
    heading_after,
    point_speed_limit,
    wheel_inputs,
)
from asyncmsn.simulation import Simulation, run
from tests.helpers import explicit, scenario

TIGHT = dict(method="DOP853", rtol=1e-13, atol=1e-13)
STATE_COLUMNS = ["t", "robot", "x", "y", "vx", "vy", "ux", "uy", "degree", "alive", "distance"]


def wrapped(angle):
    """Angles (or angle differences) wrapped into [-π, π]."""
    return np.remainder(np.asarray(angle) + np.pi, 2 * np.pi) - np.pi


# --- the law --------------------------------------------------------------------------------


def test_wheel_inputs_realise_the_commanded_velocity_and_are_bounded_by_it():
    rng = np.random.default_rng(1)
    velocity = rng.normal(size=(200, 2)) * 3.0
    heading = rng.uniform(-10, 10, 200)
    b = 0.7
    s, omega = wheel_inputs(velocity, heading, b)
    e = np.column_stack([np.cos(heading), np.sin(heading)])
    normal = np.column_stack([-np.sin(heading), np.cos(heading)])
    np.testing.assert_allclose(s[:, None] * e + b * omega[:, None] * normal, velocity, atol=1e-12)
    speed = np.hypot(velocity[:, 0], velocity[:, 1])
    assert (np.abs(s) <= speed * (1 + 1e-12)).all()
    assert (b * np.abs(omega) <= speed * (1 + 1e-12)).all()


# --- the heading ----------------------------------------------------------------------------


@pytest.mark.parametrize("psi0", [0.3, 2.0, 3.0, -3.1])
@pytest.mark.parametrize("tau", [0.05, 1.0, 5.0])
def test_heading_under_constant_velocity_follows_the_closed_form(psi0, tau):
    # q̇ constant at angle φ: ψ = θ − φ obeys ψ̇ = −(|q̇|/b) sin ψ, so
    # tan(ψ/2) = tan(ψ0/2) exp(−|q̇| τ / b).
    v, b = np.array([1.2, -0.7]), 0.5
    phi, speed = math.atan2(v[1], v[0]), math.hypot(*v)
    theta = heading_after(phi + psi0, v[0], v[1], 0.0, 0.0, tau, b, 0.01)
    psi = 2 * math.atan2(math.exp(-speed * tau / b) * math.sin(psi0 / 2), math.cos(psi0 / 2))
    # RK4 turning at most 0.02 rad per substep; starting near the unstable rest ψ = π
    # magnifies its error (up to exp(|q̇| τ / b)) until the heading turns round.
    assert abs(wrapped(theta - phi - psi)) < 1e-8
    assert -math.pi <= theta < math.pi


def heading_by_scipy(theta, v, u, tau, b):
    def rate(t, y):
        wx, wy = v[0] + u[0] * t, v[1] + u[1] * t
        return [(wy * math.cos(y[0]) - wx * math.sin(y[0])) / b]

    return solve_ivp(rate, (0.0, tau), [theta], **TIGHT).y[0, -1]


def test_heading_integration_converges_at_fourth_order():
    v, u, b, tau, theta0 = (0.8, 0.3), (-0.1, 0.2), 40.0, 4.0, 2.5
    exact = heading_by_scipy(theta0, v, u, tau, b)
    steps = [0.4, 0.2, 0.1]
    # Slow turning, so the time step alone sets the substeps (not the turn bound).
    fastest = max(math.hypot(*v), math.hypot(v[0] + u[0] * tau, v[1] + u[1] * tau)) / b
    assert fastest * max(steps) < MAX_SUBSTEP_TURN
    errors = [abs(wrapped(heading_after(theta0, *v, *u, tau, b, h) - exact)) for h in steps]
    ratios = [errors[0] / errors[1], errors[1] / errors[2]]
    assert all(12 < r < 20 for r in ratios), (errors, ratios)


def test_fast_turning_is_split_into_small_turns():
    # 40 m/s at b = 0.1 m: 400 rad/s, past RK4's stability limit for a 0.01 s step; the
    # per-substep turn bound keeps it accurate.
    v, u, b, tau = (40.0, 0.0), (0.0, 5.0), 0.1, 0.5
    exact = heading_by_scipy(2.0, v, u, tau, b)
    assert abs(wrapped(heading_after(2.0, *v, *u, tau, b, 0.01) - exact)) < 1e-8


def test_advance_all_equals_advancing_robot_by_robot():
    rng = np.random.default_rng(3)
    n = 30
    kin_one, kin_all = (
        UnicycleKinematics(rng.uniform(0, 10, (n, 2)), rng.uniform(-3, 3, n), 0.4) for _ in range(2)
    )
    kin_all.p[:], kin_all.theta[:] = kin_one.p, kin_one.theta
    for kin in (kin_one, kin_all):
        kin.v[:] = np.random.default_rng(4).normal(size=(n, 2))
        kin.u[:] = np.random.default_rng(5).normal(size=(n, 2))
        kin.t[:] = np.random.default_rng(6).uniform(0, 1, n)
    kin_one.v[:3] = kin_one.u[:3] = kin_all.v[:3] = kin_all.u[:3] = 0.0  # at rest
    predicted = kin_all.headings_at(1.7)
    for i in range(n):
        kin_one.advance(i, 1.7)
    kin_all.advance_all(1.7)
    for name in ("p", "v", "t", "theta"):
        np.testing.assert_array_equal(getattr(kin_one, name), getattr(kin_all, name))
    np.testing.assert_array_equal(predicted, kin_all.theta)
    np.testing.assert_array_equal(kin_all.theta[:3], kin_one.theta[:3])


# --- tracking a holonomic reference ---------------------------------------------------------

B, V_MAX, W_MAX = 0.5, 1.0, 2.5  # cap min(V_MAX, B W_MAX) = 1 m/s


def accelerations_reference():
    """Random piecewise-constant accelerations from rest, scaled to a top speed of 0.95 m/s."""
    rng = np.random.default_rng(11)
    times = np.concatenate([[0.0], np.cumsum(rng.uniform(0.05, 1.5, 25))])
    inputs = rng.normal(scale=0.6, size=(len(times) - 1, 2))
    inputs[7] = 0.0  # a cruise
    # |v| is convex along a segment, so the top speed is at a segment's end.
    top = np.hypot(*reference_velocities(times, inputs, np.zeros(2)).T).max()
    return times, inputs * 0.95 / top, np.zeros(2)


def circle_reference():
    """Centripetal input refreshed at 20 Hz: about a circle of radius 3 m at 0.9 m/s."""
    radius, speed, rate = 3.0, 0.9, 20.0
    times = np.arange(0.0, 25.0 + 1e-9, 1.0 / rate)
    v0 = np.array([0.0, speed])
    q, v, inputs = np.array([radius, 0.0]), v0, []
    for h in np.diff(times):
        u = -(speed**2 / radius**2) * q
        inputs.append(u)
        q, v = q + h * v + 0.5 * h * h * u, v + h * u
    return times, np.array(inputs), v0


def reference_velocities(times, inputs, v0):
    """Velocity of the reference at the start of each segment and at the end (closed form)."""
    return v0 + np.concatenate([[[0.0, 0.0]], np.cumsum(np.diff(times)[:, None] * inputs, 0)])


def unicycle_by_scipy(times, inputs, q0, v0, theta0, samples):
    """The real unicycle under the point-ahead law, wheel limits applied: (axle, θ) at samples."""
    velocities = reference_velocities(times, inputs, v0)
    axle = np.asarray(q0) - B * np.array([math.cos(theta0), math.sin(theta0)])
    state, out = np.array([*axle, theta0]), []
    for k, (t0, t1) in enumerate(itertools.pairwise(times)):

        def plant(t, y, k=k, t0=t0):
            qdot = velocities[k] + inputs[k] * (t - t0)
            s, omega = wheel_inputs(qdot[None, :], np.array([y[2]]), B)
            s, omega = np.clip(s[0], -V_MAX, V_MAX), np.clip(omega[0], -W_MAX, W_MAX)
            return [s * math.cos(y[2]), s * math.sin(y[2]), omega]

        inside = samples[(samples >= t0) & (samples < t1)]
        y = solve_ivp(plant, (t0, t1), state, t_eval=[*inside, t1], **TIGHT).y
        out.extend(y[:, :-1].T)
        state = y[:, -1]
    return np.array(out)


@pytest.mark.parametrize(
    "reference, theta0",
    # The circle starts moving along +y: a heading of -π/2 + 0.1 faces almost backwards.
    [(accelerations_reference, 0.4), (accelerations_reference, -2.9), (circle_reference, -1.47)],
    ids=["accelerations", "accelerations-facing-back", "circle-facing-back"],
)
def test_unicycle_follows_a_holonomic_reference(reference, theta0):
    times, inputs, v0 = reference()
    q0 = np.array([2.0, -1.0])
    kin = UnicycleKinematics(q0[None, :], theta0, B, heading_step=0.01)
    kin.v[0] = v0
    samples = np.arange(0.0, times[-1], 0.137)
    sampled = {}
    segment = 0
    # Drive it as the fleet does: at each input change advance, then hold the new input.
    for t in np.union1d(times[:-1], samples):
        while segment < len(inputs) and times[segment] <= t:
            kin.advance(0, times[segment])
            kin.u[0] = inputs[segment]
            segment += 1
        if t in samples:
            sampled[t] = (kin.positions_at(t)[0], kin.velocities_at(t)[0], kin.headings_at(t)[0])
    q_sim = np.array([sampled[t][0] for t in samples])
    qdot_sim = np.array([sampled[t][1] for t in samples])
    theta_sim = np.array([sampled[t][2] for t in samples])
    axle_sim = q_sim - B * np.column_stack([np.cos(theta_sim), np.sin(theta_sim)])

    top = np.hypot(*reference_velocities(times, inputs, v0).T).max()
    assert top <= min(V_MAX, B * W_MAX)  # the reference respects the cap
    truth = unicycle_by_scipy(times, inputs, q0, v0, theta0, samples)
    axle, theta = truth[:, :2], truth[:, 2]
    q_true = axle + B * np.column_stack([np.cos(theta), np.sin(theta)])
    # The real unicycle's point ahead is the holonomic reference (scipy's error only)...
    assert np.abs(q_true - q_sim).max() < 1e-9
    # ...and the simulator's heading and axle are the real unicycle's (RK4's error only).
    assert np.abs(wrapped(theta_sim - theta)).max() < 1e-8
    assert np.abs(axle_sim - axle).max() < B * 1e-8
    # The wheels never hit their limits, so the clipping above never acted.
    s, omega = wheel_inputs(qdot_sim, theta_sim, B)
    assert np.abs(s).max() <= V_MAX and np.abs(omega).max() <= W_MAX


# --- deployments ----------------------------------------------------------------------------

DEPLOYMENT = dict(
    seed=3,
    robots={"count": 15, "placement": {"kind": "uniform", "box": [0, 0, 50, 50]}},
    radio={"rate": 5.0, "jitter": 0.3, "latency": {"kind": "uniform", "high": 0.01}},
    duration=10.0,
)


def with_unicycles(sections, **unicycle):
    robots = {**sections["robots"], "dynamics": "unicycle", "unicycle": unicycle}
    return scenario(**{**sections, "robots": robots})


@pytest.mark.parametrize("controller", [{}, {"hold": "neighbours", "control_rate": 20.0}])
def test_unlimited_unicycles_deploy_exactly_like_holonomic_robots(controller):
    sections = {**DEPLOYMENT, "controller": controller}
    holonomic = run(scenario(**sections))
    sim = Simulation(with_unicycles(sections, offset=0.8))
    assert not sim.fleet.compiled and Simulation(scenario(**sections)).fleet.compiled
    unicycles = sim.run()
    states = unicycles.tables["states"]
    assert holonomic.tables["states"].columns.tolist() == STATE_COLUMNS
    assert states.columns.tolist() == [*STATE_COLUMNS, "heading", "axle_x", "axle_y"]
    # Bit for bit: the points ahead are the holonomic robots.
    assert holonomic.tables["states"].equals(states[STATE_COLUMNS])
    for name in ("metrics", "topology"):
        assert holonomic.tables[name].equals(unicycles.tables[name]), name
    np.testing.assert_array_equal(holonomic.final_positions, unicycles.final_positions)
    # The axle is 0.8 m behind the point ahead, along the heading.
    heading = states["heading"].to_numpy()
    behind = states[["x", "y"]].to_numpy() - states[["axle_x", "axle_y"]].to_numpy()
    np.testing.assert_allclose(behind, 0.8 * np.column_stack([np.cos(heading), np.sin(heading)]))
    assert ((-np.pi <= heading) & (heading < np.pi)).all()
    # Random initial headings from their own stream: the seed alone decides them.
    initial = states.loc[states["t"] == 0, "heading"].to_numpy()
    assert np.ptp(initial) > 3
    np.testing.assert_array_equal(Simulation(with_unicycles(sections)).kin.theta, initial)
    other_seed = with_unicycles({**sections, "seed": 4}, offset=0.8)
    assert not np.isin(Simulation(other_seed).kin.theta, initial).any()


def test_recorded_headings_obey_the_heading_equation_in_a_deployment():
    # Synchronous beacons and no latency: every update is at a beacon instant (multiples of
    # 0.2 s); sampled every 0.1 s, each interval between samples holds one input, the one
    # recorded at its sample between two beacon instants.
    cfg = explicit(
        [[0.0, 0.0], [12.0, 3.0], [4.0, 15.0], [-6.0, 8.0]],
        robots={"dynamics": "unicycle", "unicycle": {"offset": 0.5, "headings": [0, 2, -2, 3]}},
        radio={"rate": 5.0, "jitter": 0.0, "latency": 0.0},
        logging={"interval": 0.1},
        duration=6.0,
    )
    states = run(cfg).tables["states"]
    worst, turned = 0.0, 0.0
    for _, robot in states.groupby("robot"):
        rows = robot.to_numpy()
        t, v, u, heading = rows[:, 0], rows[:, 4:6], rows[:, 6:8], robot["heading"].to_numpy()
        for j in range(len(rows) - 1):
            between = j if round(t[j] / 0.1) % 2 else j + 1
            expected = heading_by_scipy(heading[j], v[j], u[between], t[j + 1] - t[j], 0.5)
            worst = max(worst, abs(wrapped(heading[j + 1] - expected)))
            turned = max(turned, abs(wrapped(heading[j + 1] - heading[j])))
    assert turned > 0.5  # they do turn
    assert worst < 1e-8


def wheel_inputs_of(states, offset):
    heading = states["heading"].to_numpy()
    return wheel_inputs(states[["vx", "vy"]].to_numpy(), heading, offset)


def test_wheel_limits_hold_along_a_deployment_and_it_still_converges():
    # The cap is offset · max_turn_rate = 1.5 m/s < max_forward_speed: the turn rate binds.
    limits = dict(offset=1.0, max_forward_speed=2.0, max_turn_rate=1.5)
    sections = dict(
        seed=4,
        robots={"count": 10, "placement": {"kind": "uniform", "box": [0, 0, 40, 40]}},
        radio={"rate": 10.0},
        duration=100.0,  # converged by about 55 s (about 25 s without the limits)
    )
    unlimited = run(with_unicycles({**sections, "duration": 10.0}, offset=1.0))
    s, omega = wheel_inputs_of(unlimited.tables["states"], 1.0)
    assert np.abs(s).max() > 2.0 and np.abs(omega).max() > 1.5  # the limits would matter

    sim = Simulation(with_unicycles(sections, **limits))
    assert sim.fleet.settings.max_speed == 1.5
    result = sim.run()
    states = result.tables["states"]
    s, omega = wheel_inputs_of(states, 1.0)
    assert np.abs(s).max() <= 2.0 * (1 + 1e-12)
    assert np.abs(omega).max() <= 1.5 * (1 + 1e-12)
    speed = np.hypot(states["vx"], states["vy"])
    assert speed.max() > 1.5 * (1 - 1e-9)  # the cap binds
    assert result.summary["verdict"] == "converged"
    assert result.summary["final_kinetic_energy"] < 1e-4


def test_point_speed_limit_is_the_tighter_wheel_limit():
    robots = with_unicycles(DEPLOYMENT, offset=0.5, max_forward_speed=2.0, max_turn_rate=3.0)
    assert point_speed_limit(robots.robots) == 1.5
    robots = with_unicycles(DEPLOYMENT, offset=0.5, max_forward_speed=1.2, max_turn_rate=3.0)
    assert point_speed_limit(robots.robots) == 1.2
    assert point_speed_limit(with_unicycles(DEPLOYMENT).robots) == math.inf
    assert point_speed_limit(scenario(**DEPLOYMENT).robots) == math.inf
    capped = with_unicycles({**DEPLOYMENT, "controller": {"max_speed": 1.0}}, max_forward_speed=2.0)
    assert Simulation(capped).fleet.settings.max_speed == 1.0


def test_explicit_headings_are_used_and_wrapped():
    sections = {**DEPLOYMENT, "robots": {**DEPLOYMENT["robots"], "count": 3}}
    kin = Simulation(with_unicycles(sections, headings=[0.5, 4.0, -7.0])).kin
    np.testing.assert_allclose(kin.theta, [0.5, 4.0 - 2 * np.pi, -7.0 + 2 * np.pi])
    kin = Simulation(with_unicycles(sections, headings=1.0)).kin
    np.testing.assert_array_equal(kin.theta, [1.0, 1.0, 1.0])


# --- configuration --------------------------------------------------------------------------


def errors_of(tmp_path, text):
    path = tmp_path / "scenario.yaml"
    path.write_text(textwrap.dedent(text).lstrip("\n"))
    with pytest.raises(ConfigError) as info:
        load_config(path)
    return [line.removeprefix(f"{path}:") for line in info.value.lines]


def test_heading_list_of_the_wrong_length_names_the_key(tmp_path):
    lines = errors_of(
        tmp_path,
        """
        robots:
          count: 3
          dynamics: unicycle
          unicycle:
            headings: [0, 1]
        """,
    )
    assert lines == ["5: robots.unicycle.headings: count is 3 but 2 are given"]


def test_bad_unicycle_values_name_their_keys(tmp_path):
    lines = errors_of(
        tmp_path,
        """
        robots:
          dynamics: unicylce
          unicycle:
            offset: 0
            max_turn_rate: -1
            heading_stp: 0.1
            headings: [.nan]
        """,
    )
    assert lines[0].startswith("2: robots.dynamics: Input should be 'holonomic' or 'unicycle'")
    assert lines[0].endswith("did you mean 'unicycle'?")
    assert lines[1] == "4: robots.unicycle.offset: Input should be greater than 0 (got 0)"
    assert lines[2] == "5: robots.unicycle.max_turn_rate: Input should be greater than 0 (got -1)"
    assert lines[3] == (
        "6: robots.unicycle.heading_stp: unknown key 'heading_stp'; did you mean 'heading_step'?"
    )
    assert lines[4].startswith("7: robots.unicycle.headings")
    assert len(lines) == 5


def test_unicycle_fields_document_unit_and_default():
    from asyncmsn.config.base import field_docs
    from asyncmsn.config.unicycle_models import UnicycleConfig

    docs = field_docs(UnicycleConfig)
    for name in UnicycleConfig.model_fields:
        assert "default" in docs.get(name, "").lower(), name
