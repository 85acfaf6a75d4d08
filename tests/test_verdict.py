"""The stability verdict: the documented rule, and runs that stop early on divergence."""

import math

import numpy as np
import pandas as pd
import pytest

from asyncmsn.metrics import VerdictRule, warmup_reference
from asyncmsn.simulation import run
from tests.helpers import explicit

# One spring at its natural length has the single nonzero mode λ = 2k of the relative
# displacement; with k = 0.25 and kv = 1 the ZOH bound min(2/kv, 2 kv/λ) is h* = 2 s.
CRITICAL_PERIOD = 2.0


def pair(rate: float, **verdict):
    return explicit(
        [[0.0, 0.0], [60.0, 0.0]],
        controller={"k": 0.25, "c": 40.0, "kv": 1.0},
        radio={"rate": rate, "latency": 0.0, "loss": 0.0, "jitter": 0.0},
        duration=200.0,
        logging={"interval": 0.5},
        verdict=verdict,
    )


def table(times, energy, speed=0.0):
    return pd.DataFrame({"t": times, "total_energy": energy, "max_speed": speed})


def test_divergent_run_stops_at_the_first_sample_past_the_bound():
    rule = VerdictRule()
    result = run(pair(rate=1.0 / (1.25 * CRITICAL_PERIOD)))
    summary, metrics = result.summary, result.tables["metrics"]
    assert summary["stopped_early"] and summary["verdict"] == "unstable"
    assert "stopped at" in summary["verdict_reason"]
    assert summary["end_time"] < 200.0
    assert metrics["t"].iloc[-1] == summary["end_time"]
    warmup = 2.0 + 1.0 / (1.0 / 2.5)
    times, energy = metrics["t"].to_numpy(), metrics["total_energy"].to_numpy()
    reference = warmup_reference(times, energy, warmup)
    bound = rule.divergence_factor * reference
    assert energy[-1] > bound
    assert np.all(energy[:-1] <= bound)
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


def test_rule_order_and_reasons():
    rule = VerdictRule(window=0.5)
    times = np.arange(10.0)
    decaying = table(times, np.exp(-times))
    verdict, _, decay = rule.judge(decaying, warmup=0.0)
    assert verdict == "converged"
    assert decay == pytest.approx(1.0)
    moving = table(times, np.exp(-times), speed=1.0)
    assert rule.judge(moving)[0] == "undecided"
    growing = table(times, np.exp(times))
    assert rule.judge(growing)[:2] == (
        "unstable",
        "energy exceeded 100x its value after warm-up",
    )
    assert rule.judge(table(times, np.r_[np.ones(9), math.nan]))[1] == "non-finite energy"
    # The reference is the warm-up maximum: a start that rises 50x and then decays is fine.
    rising = table(times, np.r_[1.0, 50.0, 50.0 * np.exp(-times[:-2])])
    assert rule.judge(rising, warmup=1.0)[0] == "converged"
    assert rule.judge(rising, warmup=0.0)[0] == "converged"
    assert VerdictRule(divergence_factor=10).judge(rising, warmup=0.0)[0] == "unstable"


def test_summary_reports_the_time_to_converge():
    from asyncmsn.metrics import time_to_converge

    settled = run(pair(rate=1.0 / (0.8 * CRITICAL_PERIOD)))
    metrics = settled.tables["metrics"]
    t = settled.summary["time_to_converge"]
    assert t == time_to_converge(metrics) and 0 < t < 200.0
    assert (metrics.loc[metrics["t"] >= t, "max_speed"] < 0.05).all()
    assert metrics.loc[metrics["t"] < t, "max_speed"].iloc[-1] >= 0.05
    diverged = run(pair(rate=1.0 / (1.25 * CRITICAL_PERIOD)))
    assert diverged.summary["time_to_converge"] is None
