"""The simulator against each stability model of ``asyncmsn.theory.scenario``.

Each case is a configuration of the hexagonal patch (``configs/stability/hex_patch.yaml``) or
of a stressed random equilibrium generated here, with one feature that selects a model: the
``neighbours`` hold with its 50 Hz inner loop, ``predict``, a constant or a random latency,
jittered beacons, per-copy loss. The model gives the critical period ``h_c``; the robots,
displaced slightly from the equilibrium (seeded), run at ``0.85 h_c``, and the per-period
factor of their displacement in the non-rigid modes, fitted over the second half of the run,
must be within 0.01 of the model's ``factor_per_period``. At ``0.9 h_c`` the displacement must
shrink and at ``1.1 h_c`` grow.

For per-copy loss the model's figure is the RMS (mean-square) contraction, an upper bound
of the almost-sure rate one run shows; the run is compared with the Monte Carlo exponent of
the same loss (``asyncmsn.theory.montecarlo``), and must not exceed the mean-square factor.
"""

import functools
import math
from pathlib import Path

import numpy as np
import pytest

from asyncmsn import theory
from asyncmsn.config import ScenarioConfig, load_config
from asyncmsn.geometry import gabriel_edges
from asyncmsn.simulation import run
from asyncmsn.theory.equilibrium import gabriel_equilibrium, shape_distance
from asyncmsn.theory.montecarlo import replicate
from asyncmsn.theory.scenario import analyse

HEX_PATH = Path(__file__).resolve().parents[1] / "configs" / "stability" / "hex_patch.yaml"
HEX = load_config(HEX_PATH)
CTL = HEX.controller


RANDOM = gabriel_equilibrium(12, CTL.k, CTL.c, seed=2)[0]


def base(kind: str) -> tuple[dict, np.ndarray]:
    """The scenario as a dict and its equilibrium positions."""
    data = HEX.model_dump(mode="json")
    if kind == "hex":
        return data, theory.hex_patch(2, CTL.c)
    edges = gabriel_edges(RANDOM)
    longest = np.linalg.norm(RANDOM[edges[:, 0]] - RANDOM[edges[:, 1]], axis=1).max()
    data["robots"]["count"] = len(RANDOM)
    data["robots"]["placement"]["positions"] = RANDOM.tolist()
    data["radio"]["range"] = 1.3 * longest  # neighbours and some robots that are not
    return data, RANDOM


def configure(data: dict, overrides: dict, rate: float) -> ScenarioConfig:
    data = {**data, "radio": {**data["radio"]}, "controller": {**data["controller"]}}
    for key, value in overrides.items():
        section, name = key.split(".")
        data[section] = {**data[section], name: value}
    data["radio"]["rate"] = rate
    # The timeout in periods: a neighbour is never forgotten between beacons.
    data["radio"]["neighbour_timeout"] = {"periods": 10}
    return ScenarioConfig.model_validate(data)


def simulate(cfg: ScenarioConfig, equilibrium: np.ndarray, periods: int, amplitude: float):
    """Per-period factor of the non-rigid displacement over the second half, and its ratio."""
    h = 1.0 / cfg.radio.rate
    rng = np.random.default_rng(7)
    start = equilibrium + rng.normal(scale=amplitude, size=equilibrium.shape)
    data = cfg.model_dump(mode="json")
    data["robots"]["placement"]["positions"] = start.tolist()
    data["logging"] = {**data["logging"], "interval": h, "topology": False}
    data["duration"] = periods * h
    data["verdict"] = {**data["verdict"], "stop_on_divergence": False}
    data["coverage"] = {**data["coverage"], "enabled": False}
    result = run(ScenarioConfig.model_validate(data))
    states = result.tables["states"]
    n = len(equilibrium)
    samples = states[["x", "y"]].to_numpy().reshape(-1, n, 2)
    amplitude = np.array([shape_distance(sample, equilibrium) for sample in samples])
    index = np.arange(len(amplitude))
    window = slice(len(amplitude) // 2, None)
    slope = np.polyfit(index[window], np.log(amplitude[window]), 1)[0]
    return math.exp(slope), amplitude[-1] / amplitude[0]


CASES = {
    "hex-neighbours": ("hex", {"controller.hold": "neighbours"}),
    "hex-predict": ("hex", {"controller.hold": "predict"}),
    "hex-latency": ("hex", {"radio.latency": 0.3}),
    "hex-uniform-latency": ("hex", {"radio.latency": {"kind": "uniform", "low": 0, "high": 0.6}}),
    "hex-jitter": ("hex", {"radio.jitter": 0.5}),
    "hex-loss": ("hex", {"radio.loss": 0.3}),
    "random-zoh": ("random", {}),
    "random-neighbours": ("random", {"controller.hold": "neighbours"}),
    "random-jitter": ("random", {"radio.jitter": 0.5}),
}
FAST = {"random-zoh", "random-neighbours"}
"""Cases in the default suite (seconds each); the rest are marked slow (up to a minute)."""


def case_params():
    return [pytest.param(name, marks=() if name in FAST else pytest.mark.slow) for name in CASES]


@functools.cache
def critical(name: str) -> tuple[ScenarioConfig, float]:
    where, overrides = CASES[name]
    data, _ = base(where)
    out = analyse(configure(data, overrides, 1.0), replications=4, periods=100)
    assert out.critical_period is not None
    return out, out.critical_period


@pytest.mark.parametrize("name", case_params())
def test_the_simulator_follows_the_model_at_085_of_its_critical_period(name):
    where, overrides = CASES[name]
    data, equilibrium = base(where)
    _, h_c = critical(name)
    cfg = configure(data, overrides, 1.0 / (0.85 * h_c))
    predicted = analyse(cfg, replications=8, periods=200, critical=False)
    measured, _ = simulate(cfg, equilibrium, periods=80, amplitude=0.01)
    if predicted.model["kind"] == "mean_square":
        network_rate = replicate_for(cfg, predicted)
        assert measured == pytest.approx(network_rate, abs=0.01)
        assert measured <= predicted.factor_per_period + 0.01
    else:
        assert measured == pytest.approx(predicted.factor_per_period, abs=0.01)


def replicate_for(cfg: ScenarioConfig, predicted) -> float:
    """The almost-sure factor of the loss model's network, by the Monte Carlo engine."""
    from asyncmsn.theory import scenario

    lin = scenario.linearise(cfg)
    network, keep = lin.network, lin.keep
    return replicate(network, cfg.controller.hold, 1.0 / cfg.radio.rate, 3, 8, 200, 40,
                     keep=keep).factor  # fmt: skip


@pytest.mark.parametrize("name", case_params())
def test_the_simulator_flips_between_09_and_11_of_the_critical_period(name):
    where, overrides = CASES[name]
    data, equilibrium = base(where)
    _, h_c = critical(name)
    _, below = simulate(configure(data, overrides, 1.0 / (0.9 * h_c)), equilibrium, 80, 0.01)
    _, above = simulate(configure(data, overrides, 1.0 / (1.1 * h_c)), equilibrium, 80, 1e-4)
    assert below < 0.5 < 2.0 < above
