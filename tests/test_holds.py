"""Hold policies: what a robot holds between updates, against closed forms and the theory."""

import numpy as np
import pytest
import scipy.linalg

from asyncmsn import kernels, theory
from asyncmsn.simulation import Simulation, run
from tests.helpers import explicit

K_GAIN, C, KV = 0.25, 40.0, 1.0
# One spring at rest length: the ZOH bound is h* = min(2/kv, 2 kv/(2k)) = 2 s.
PERIOD = 2.5


def pair(hold: str, period: float = PERIOD, stretch: float = 1.0, **controller):
    return explicit(
        [[0.0, 0.0], [C + stretch, 0.0]],
        controller={"k": K_GAIN, "c": C, "kv": KV, "hold": hold, **controller},
        neighbourhood={"kind": "dt"},
        # Entries older than the timeout are dropped by the inner loop: keep the held ones.
        radio={
            "rate": 1.0 / period,
            "latency": 0.0,
            "loss": 0.0,
            "jitter": 0.0,
            "neighbour_timeout": 2 * period,
        },
        duration=30 * period,
        logging={"interval": period},
        verdict={"stop_on_divergence": False},
    )


def stretch_samples(result) -> np.ndarray:
    """The spring's stretch d - c at every sample (the pair stays on the x axis)."""
    states = result.tables["states"].sort_values(["t", "robot"])
    x = states["x"].to_numpy().reshape(-1, 2)
    return x[:, 1] - x[:, 0] - C


def recurrence_radius(samples: np.ndarray) -> float:
    """Spectral radius of the order-2 linear recurrence that best fits the samples.

    A scalar second-order mode sampled once per period satisfies s[k+2] = a s[k+1] + b s[k]
    exactly; the roots of z² - a z - b are the eigenvalues of its one-period map.
    """
    rows = np.column_stack([samples[1:-1], samples[:-2]])
    (a, b), *_ = np.linalg.lstsq(rows, samples[2:], rcond=None)
    return float(np.max(np.abs(np.roots([1.0, -a, -b]))))


def stretch_map_neighbours_hold(h: float) -> np.ndarray:
    """One-period map of (r, ṙ) for r = d - c when both robots hold the other's position.

    Robot 0 sees x1 as sent, robot 1 sees x0 as sent, so r̈ = -k r - k r_k - kv ṙ with r_k
    the stretch at the last beacon: a linear system in (r, ṙ, r_k) with ṙ_k = 0.
    """
    generator = np.array([[0.0, 1.0, 0.0], [-K_GAIN, -KV, -K_GAIN], [0.0, 0.0, 0.0]])
    flow = scipy.linalg.expm(h * generator)
    return flow[:2, :2] + np.column_stack([flow[:2, 2], np.zeros(2)])


def test_neighbours_hold_matches_its_closed_form_and_the_theory():
    result = run(pair("neighbours", control_rate=400.0))
    measured = recurrence_radius(stretch_samples(result)[2:])
    closed = float(np.max(np.abs(np.linalg.eigvals(stretch_map_neighbours_hold(PERIOD)))))
    # The inner loop at 400 Hz holds the own-state terms for 2.5 ms: an O(1/rate) difference.
    assert measured == pytest.approx(closed, rel=0.02)
    # The stretch mode is one of the modes of the theory's full map.
    positions = np.array([[0.0, 0.0], [C, 0.0]])
    stiffness = theory.tangent_stiffness(positions, np.array([[0, 1]]), K_GAIN, C)
    moduli = np.abs(np.linalg.eigvals(theory.neighbours_hold_map(stiffness, KV, PERIOD)))
    assert np.min(np.abs(moduli - closed)) < 1e-9


def test_neighbours_hold_is_stable_where_the_zoh_diverges():
    assert theory.zoh_critical_period(2 * K_GAIN, KV) == pytest.approx(2.0)
    zoh = run(pair("zoh"))
    held = run(pair("neighbours"))
    zoh_stretch, held_stretch = np.abs(stretch_samples(zoh)), np.abs(stretch_samples(held))
    assert zoh_stretch[-1] > 10 * zoh_stretch[1]
    assert held_stretch[-1] < 1e-3 * held_stretch[1]
    assert zoh.summary["verdict"] == "unstable"
    assert held.summary["control_ticks"] > 0 and zoh.summary["control_ticks"] == 0


def test_faster_inner_loop_approaches_the_continuous_own_state():
    closed = float(np.max(np.abs(np.linalg.eigvals(stretch_map_neighbours_hold(PERIOD)))))
    errors = [
        abs(
            recurrence_radius(stretch_samples(run(pair("neighbours", control_rate=r)))[2:]) - closed
        )
        for r in (10.0, 40.0, 160.0)
    ]
    assert errors[0] > errors[1] > errors[2]


def test_dead_reckoned_table_positions():
    table = np.array([[1.0, 10.0, 5.0, 2.0, -1.0], [2.5, 0.0, 0.0, 0.0, 4.0]])
    np.testing.assert_array_equal(kernels.table_positions(table, 3.0, False), table[:, 1:3])
    np.testing.assert_allclose(
        kernels.table_positions(table, 3.0, True), [[14.0, 3.0], [0.0, 2.0]], rtol=0, atol=1e-12
    )


@pytest.mark.parametrize("hold", ["neighbours", "predict"])
def test_inner_loop_uses_own_state_now_and_the_held_or_predicted_neighbour(hold):
    sim = Simulation(pair(hold, period=0.5))
    sim.env.run(until=0.25)  # both robots heard each other at t = 0
    fleet, kin = sim.fleet, sim.kin
    row = fleet.tables.get(0, 1).copy()
    # Pretend robot 1 reported a velocity: predict must extrapolate it, neighbours must not.
    fleet.tables.data[0, 0, 3:5] = [2.0, 1.0]
    t = sim.env.now
    fleet.hold(np.array([0]))
    age = t - row[0]
    seen = row[1:3] + (age * np.array([2.0, 1.0]) if hold == "predict" else 0.0)
    own, velocity = kin.p[0].copy(), kin.v[0].copy()
    offset = own - seen
    d = np.linalg.norm(offset)
    expected = -K_GAIN * (d - C) * offset / d - KV * velocity
    np.testing.assert_allclose(kin.u[0], expected, rtol=1e-12)
    assert kin.t[0] == t
