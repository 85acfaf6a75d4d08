"""Actuator limits: the held command clipped to max_accel, the speed capped at max_speed."""

import numpy as np
import pytest

from asyncmsn import kernels
from asyncmsn.simulation import Simulation, run
from tests.helpers import explicit, scenario

AMAX, VMAX = 1.0, 2.0


def pulled_pair(period: float, **controller):
    # Stretched by 100 m: the spring asks for 25 m/s², far above the limit.
    return explicit(
        [[0.0, 0.0], [140.0, 0.0]],
        controller={"k": 0.25, "c": 40.0, "kv": 0.0, **controller},
        neighbourhood={"kind": "dt"},
        radio={
            "rate": 1.0 / period,
            "jitter": 0.0,
            "latency": 0.0,
            "neighbour_timeout": 2 * period,
        },
        duration=period,
        logging={"interval": 0.5},
    )


def test_command_is_scaled_down_to_the_acceleration_limit():
    result = run(pulled_pair(10.0, max_accel=AMAX))
    states = result.tables["states"]
    first = states[(states["t"] == 0.5) & (states["robot"] == 0)].iloc[0]
    assert np.hypot(first["ux"], first["uy"]) == pytest.approx(AMAX, rel=1e-12)
    assert (np.hypot(states["ux"], states["uy"]) <= AMAX * (1 + 1e-12)).all()


def test_speed_limit_is_reached_exactly_and_then_cruised():
    # One command at t = 0 held for 10 s: accelerate at 1 m/s² until 2 m/s (t = 2 s, 2 m),
    # then cruise; at t = 5 s robot 0 has moved 2 + 2·3 = 8 m, at the end 2 + 2·8 = 18 m.
    sim = Simulation(pulled_pair(10.0, max_accel=AMAX, max_speed=VMAX))
    result = sim.run()
    states = result.tables["states"]
    robot = states[states["robot"] == 0].set_index("t")
    assert robot.loc[1.0, "vx"] == pytest.approx(1.0, rel=1e-12)
    assert robot.loc[5.0, "x"] == pytest.approx(8.0, rel=1e-12)
    assert robot.loc[5.0, "vx"] == pytest.approx(VMAX, rel=1e-12)
    assert robot.loc[5.0, "ux"] == 0.0
    assert result.final_positions[0, 0] == pytest.approx(18.0, rel=1e-12)
    assert (np.hypot(states["vx"], states["vy"]) <= VMAX * (1 + 1e-12)).all()


def test_a_command_at_the_limit_keeps_only_what_does_not_raise_the_speed():
    v = np.array([[VMAX, 0.0]])
    pushing = np.array([[1.0, 1.0]])  # forward and sideways
    assert kernels.limit_input(0, v, pushing, np.inf, VMAX) == np.inf
    np.testing.assert_array_equal(pushing, [[0.0, 0.0]])  # sideways alone raises it at once
    braking = np.array([[-1.0, 0.5]])
    tau = kernels.limit_input(0, v, braking, np.inf, VMAX)
    # Slows first, back at the limit when |v + u τ| = VMAX again: τ = -2 v·u / |u|².
    assert tau == pytest.approx(2 * 2.0 / 1.25, rel=1e-12)
    np.testing.assert_array_equal(braking, [[-1.0, 0.5]])


def test_time_to_the_limit_from_inside():
    v = np.array([[0.5, 0.0]])
    u = np.array([[0.0, 3.0]])
    tau = kernels.limit_input(0, v, u, np.inf, VMAX)
    assert np.hypot(0.5, 3.0 * tau) == pytest.approx(VMAX, rel=1e-12)


def test_limited_deployment_still_converges():
    cfg = scenario(
        seed=4,
        robots={"count": 10, "placement": {"kind": "uniform", "box": [0, 0, 40, 40]}},
        controller={"max_accel": 0.5, "max_speed": 1.5},
        radio={"rate": 10.0},
        duration=200.0,  # the limits slow the approach: 90 s suffice without them
    )
    result = run(cfg)
    states = result.tables["states"]
    assert (np.hypot(states["vx"], states["vy"]) <= 1.5 * (1 + 1e-9)).all()
    assert (np.hypot(states["ux"], states["uy"]) <= 0.5 * (1 + 1e-12)).all()
    assert result.summary["verdict"] == "converged"


def test_limits_give_the_same_numbers_on_the_generic_path():
    cfg = scenario(
        seed=6,
        robots={"count": 12, "placement": {"kind": "uniform", "box": [0, 0, 50, 50]}},
        controller={"max_accel": 0.5, "max_speed": 1.0},
        radio={"rate": 5.0, "jitter": 0.3, "latency": {"kind": "uniform", "high": 0.01}},
        duration=10.0,
    )
    fast = Simulation(cfg).run()
    slow_sim = Simulation(cfg)
    slow_sim.fleet.compiled = False
    slow = slow_sim.run()
    for name in ("states", "metrics", "topology"):
        assert fast.tables[name].equals(slow.tables[name]), name
