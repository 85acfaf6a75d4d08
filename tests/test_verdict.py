"""The stability verdict: judged on the dynamics (``asyncmsn.verdict``), not the sampling grid."""

import math

import numpy as np
import pandas as pd
import pytest

from asyncmsn import theory
from asyncmsn.control.spring import potential_energy
from asyncmsn.simulation import Simulation, run
from asyncmsn.verdict import VerdictRule
from tests.helpers import explicit, scenario

# One spring at its natural length has the single nonzero mode λ = 2k of the relative
# displacement; with k = 0.25 and kv = 1 the ZOH bound min(2/kv, 2 kv/λ) is h* = 2 s.
CRITICAL_PERIOD = 2.0
K, C, KV = 0.25, 40.0, 1.0


def pair(rate: float, **verdict):
    return explicit(
        [[0.0, 0.0], [60.0, 0.0]],
        controller={"k": K, "c": C, "kv": KV},
        radio={"rate": rate, "latency": 0.0, "loss": 0.0, "jitter": 0.0},
        duration=200.0,
        logging={"interval": 0.5},
        verdict=verdict,
    )


def seven_robots(interval: float, duration: float = 30.0, timeout: float = 2.0, **verdict):
    """The issue's example: seven robots, k 0.25, c 40, kv 1, 20 Hz beacons, jitter 0.2."""
    return scenario(
        seed=9,
        duration=duration,
        robots={"count": 7, "placement": {"kind": "uniform", "box": [0, 0, 60, 60]}},
        controller={"k": K, "c": C, "kv": KV},
        neighbourhood={"kind": "dt"},
        radio={
            "range": 150,
            "rate": 20,
            "jitter": 0.2,
            "loss": 0,
            "latency": 0,
            "neighbour_timeout": timeout,
        },
        logging={"interval": interval},
        coverage={"enabled": False},
        verdict=verdict,
    )


def stressed_triangle():
    """A triangle with a robot at its centre, in equilibrium with every spring stressed.

    Sides s and spokes s/√3 balance at each corner when k(s/√3 - c) + √3 k(s - c) = 0, that
    is s = c (3 + √3)/4: the sides stretched 7.3 m, the spokes compressed 12.7 m, about
    80 m²/s² stored. Returns the positions and the Delaunay edges.
    """
    side = C * (3 + math.sqrt(3)) / 4
    angles = np.pi / 2 + 2 * np.pi * np.arange(3) / 3
    corners = side / math.sqrt(3) * np.c_[np.cos(angles), np.sin(angles)]
    positions = np.vstack([corners, [[0.0, 0.0]]])
    edges = np.array([[0, 1], [1, 2], [0, 2], [0, 3], [1, 3], [2, 3]])
    return positions, edges


def perturbed_triangle(period: float, duration: float = 30.0):
    positions, edges = stressed_triangle()
    stiffness = theory.tangent_stiffness(positions, edges, K, C)
    lam, modes = np.linalg.eigh(stiffness)
    # 5 cm along the stiffest mode, the one the ZOH destabilises first.
    start = positions + 0.05 * modes[:, -1].reshape(-1, 2)
    cfg = explicit(
        start.tolist(),
        controller={"k": K, "c": C, "kv": KV},
        neighbourhood={"kind": "dt"},
        radio={"rate": 1.0 / period, "latency": 0.0, "loss": 0.0, "jitter": 0.0},
        duration=duration,
        logging={"interval": 0.5},
        coverage={"enabled": False},
    )
    return cfg, theory.zoh_critical_period(float(lam[-1]), KV)


def test_divergent_run_stops_at_the_first_observation_past_the_bound():
    sim = Simulation(pair(rate=1.0 / (1.25 * CRITICAL_PERIOD)))
    result = sim.run()
    summary, metrics = result.summary, result.tables["metrics"]
    assert summary["stopped_early"] and summary["verdict"] == "unstable"
    assert "stopped at" in summary["verdict_reason"]
    assert summary["end_time"] < 200.0
    assert metrics["t"].iloc[-1] == summary["end_time"]
    # Recompute the rule from its definition on what the watch saw (one spring throughout:
    # no graph change added energy).
    assert sim.watch.added == 0.0
    watch = sim.watch.table()
    t = watch["t"].to_numpy()
    total = (watch["potential_energy"] + watch["kinetic_energy"]).to_numpy()
    reference = total[t <= sim.warmup].max()
    after = t >= sim.warmup
    settled = np.minimum.accumulate(watch["potential_energy"].to_numpy()[after])
    excess, available = total[after] - settled, reference - settled
    past = excess > np.maximum(100.0 * available, 1e-9)
    assert past[-1] and not past[:-1].any()
    assert t[-1] == summary["end_time"]
    # The states table ends at the same instant.
    assert result.tables["states"]["t"].max() == summary["end_time"]


def test_divergent_run_continues_when_told_to():
    result = run(pair(rate=1.0 / (1.25 * CRITICAL_PERIOD), stop_on_divergence=False))
    assert not result.summary["stopped_early"]
    assert result.summary["end_time"] == 200.0
    assert result.summary["verdict"] == "unstable"


def test_stable_run_below_the_critical_period_converges():
    result = run(pair(rate=1.0 / (0.8 * CRITICAL_PERIOD)))
    assert not result.summary["stopped_early"]
    assert result.summary["verdict"] == "converged"
    assert result.summary["decay_rate"] > 0


@pytest.fixture(scope="module")
def fine():
    """The seven robots sampled every 0.5 s: at rest from about 23.5 s of 30."""
    return run(seven_robots(0.5)).summary


@pytest.mark.parametrize("stop", [True, False])
def test_a_coarse_logging_interval_does_not_change_the_verdict(stop, fine):
    # The example: with one sample every 5 s the only warm-up sample was t = 0.
    coarse = run(seven_robots(5.0, stop_on_divergence=stop)).summary
    assert not coarse["stopped_early"] and coarse["end_time"] == 30.0
    assert coarse["verdict"] == fine["verdict"] == "converged"
    # Observed on the watch's grid (the beacon period), whatever the samples.
    assert coarse["at_rest_since"] == pytest.approx(fine["at_rest_since"], abs=0.05)


def test_the_watch_does_not_change_the_run():
    dense = run(seven_robots(5.0, duration=8.0, watch_interval=0.013))
    default = run(seven_robots(5.0, duration=8.0))
    pd.testing.assert_frame_equal(dense.tables["states"], default.tables["states"])


def test_a_growing_perturbation_of_a_stressed_equilibrium_is_unstable():
    cfg, critical = perturbed_triangle(period=2.05)
    assert critical == pytest.approx(2.0) and 2.05 > critical
    positions, edges = stressed_triangle()
    stored = potential_energy(positions, edges, K, C)
    assert stored > 75.0
    summary = run(cfg).summary
    assert summary["verdict"] == "unstable", summary["verdict_reason"]
    assert "perturbation energy" in summary["verdict_reason"]
    # The total energy never grew a hundredfold: the stored part hid the growth.
    assert summary["final_total_energy"] < 100 * stored


def test_a_stressed_equilibrium_below_the_critical_period_converges():
    cfg, critical = perturbed_triangle(period=1.9)
    assert 1.9 < critical
    summary = run(cfg).summary
    assert summary["verdict"] == "converged", summary["verdict_reason"]


def test_at_rest_after_80_percent_of_the_run_is_converged_since_then():
    # A short timeout makes the default rest window (twice the warm-up) 1.1 s.
    since = run(seven_robots(0.5, timeout=0.5)).summary["at_rest_since"]
    duration = since / 0.9
    result = run(seven_robots(0.5, duration=duration, timeout=0.5))
    summary, metrics = result.summary, result.tables["metrics"]
    assert summary["verdict"] == "converged", summary["verdict_reason"]
    assert summary["at_rest_since"] == since == summary["time_to_converge"]
    assert f"since t = {since:g} s" in summary["verdict_reason"]
    # The samples agree: all at rest from then on, one moving just before.
    moving = metrics["max_speed"] >= 0.05
    assert not moving[metrics["t"] >= since].any()
    assert metrics.loc[moving, "t"].max() < since <= metrics.loc[~moving, "t"].iloc[-1]
    assert since > 0.8 * duration and duration - since > 2 * (0.5 + 1 / 20)


def test_undecided_names_the_moving_robots_and_the_fastest():
    result = run(seven_robots(0.5, duration=10.0))
    summary, states = result.summary, result.tables["states"]
    assert summary["verdict"] == "undecided"
    last = states[states["t"] == states["t"].max()]
    speeds = np.hypot(last["vx"], last["vy"])
    moving = int((speeds >= 0.05).sum())
    assert 0 < moving
    assert f"{moving} of 7 running robots" in summary["verdict_reason"]
    assert f"fastest at {speeds.max():.3g} m/s" in summary["verdict_reason"]
    assert summary["at_rest_since"] is None and summary["time_to_converge"] is None


def watched(rule, rows, warmup=1.0):
    watch = rule.watch(warmup)
    for row in rows:
        watch.observe(*row)
    return rule.judge(watch, rows[-1][0])


def test_rule_order_and_reasons():
    rule = VerdictRule(rest_window=3.0)
    times = np.arange(10.0)
    # A stressed equilibrium: 80 stored, a perturbation decaying from 1.
    settling = [(t, 80.0 + 0.5 * math.exp(-t), 0.5 * math.exp(-t), 0.0, 0, 4) for t in times]
    verdict = watched(rule, settling)
    assert (verdict.verdict, verdict.at_rest_since) == ("converged", 0.0)
    assert verdict.decay_rate > 0
    # The same perturbation growing: 80 stored hides it from a total-energy test.
    growing = [(t, 80.0, 0.5 * math.exp(t), 0.0, 0, 4) for t in times]
    verdict = watched(rule, growing)
    assert verdict.verdict == "unstable" and "perturbation energy" in verdict.reason
    # Settling into a much lower minimum releases energy but never exceeds what was there.
    falling = [(t, 80.0 * math.exp(-t), 1.0, 1.0 if t < 5 else 0.0, 1, 4) for t in times]
    assert watched(rule, falling).verdict == "converged"
    nan = [*settling[:-1], (9.0, math.nan, 0.0, 0.0, 0, 4)]
    assert watched(rule, nan).reason.startswith("non-finite energy")
    late = [(t, 1.0, 0.0, 1.0 if t < 8 else 0.0, 2 if t < 8 else 0, 4) for t in times]
    verdict = watched(rule, late)
    assert verdict.verdict == "undecided" and "at rest only since t = 8 s" in verdict.reason
    moving = [(t, 1.0, 0.0, 0.3, 2, 4) for t in times]
    assert "2 of 4 running robots" in watched(rule, moving).reason
    creeping = [(t, 1.0, 1e-6 * t, 0.0, 0, 4) for t in times]
    assert "grew" in watched(rule, creeping).reason


def test_energy_a_new_edge_brings_is_no_divergence():
    rule = VerdictRule(rest_window=3.0)
    # At rest near 1 m²/s² until an edge of 500 m²/s² appears at t = 5 s, then settling.
    rows = [(t, 1.0 if t < 5 else 1.0 + 500 * math.exp(5 - t), 0.0, 0.0, 0, 4) for t in range(12)]
    joined = [(*row, 500.0 if row[0] == 5 else 0.0) for row in rows]
    assert watched(rule, joined).verdict == "converged"
    # The same jump with nothing to account for it is divergence.
    assert watched(rule, rows).verdict == "unstable"


def test_a_converged_run_whose_graph_ends_split_says_so():
    # Every beacon lost: the pair never hears each other and rests where it starts, 60 m
    # apart, with no spring between them. At rest is right; "the formation holds" is not.
    cfg = pair(1.0, rest_window=20.0).model_copy(update={"duration": 40.0})
    cfg = cfg.model_validate({**cfg.model_dump(), "radio": {**cfg.radio.model_dump(), "loss": 1.0}})
    summary = run(cfg).summary
    assert summary["verdict"] == "converged"
    assert summary["final_n_components"] == 2
    assert summary["verdict_reason"].endswith(
        "; caution: the graph in use ends split into 2 components (at best 2 during the run)"
    )


def test_a_converged_run_in_one_piece_has_no_caution():
    summary = run(pair(1.0, rest_window=20.0)).summary
    assert summary["verdict"] == "converged"
    assert summary["final_n_components"] == 1
    assert "caution" not in summary["verdict_reason"]
