"""The simulator against the linear theory on a perturbed hexagonal patch.

The scenario is ``configs/stability/hex_patch.yaml``: 19 robots on the triangular lattice at
spacing c (a spring equilibrium), synchronous beacons, no loss, a range that reaches the six
lattice neighbours only, ``on_receive`` + ``zoh``. The tests displace the robots slightly
(seeded), run at a fraction of the critical period h* of ``asyncmsn.theory`` with one sample
per beacon round, and compare the sampled trajectory with the theory's discrete map.

At a synchronous instant t = kh every robot beacons its state at t (positions in packets are
at the send instant); with zero latency every copy is an urgent event, so it lands before the
next robot acts, and each arrival recomputes the receiver's u. The last arrival of the instant
therefore sees the packets of all neighbours sent at kh and the receiver's own state at kh:
the held u is -K x_k - k_v v_k, exactly the ZOH map of the theory (no one-period delay, which
``test_sampled_trajectory_is_the_zoh_map`` would detect). With a constant latency τ the
receiver combines its *own* state at kh + τ with its neighbours' positions at kh; that is
``theory.latency_hold_map``, not the per-mode ``theory.latency_mode_matrix`` (tested below).
"""

import io
import json
import math
import re
from contextlib import redirect_stdout
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from asyncmsn import theory
from asyncmsn.cli import main
from asyncmsn.config import ScenarioConfig, load_config
from asyncmsn.simulation import Result, run

HEX_PATH = Path(__file__).resolve().parents[1] / "configs" / "stability" / "hex_patch.yaml"
HEX = load_config(HEX_PATH)
CTL = HEX.controller
LATTICE = theory.hex_patch(2, CTL.c)
EDGES = theory.scenario_edges(HEX, LATTICE)
STIFFNESS = theory.tangent_stiffness(LATTICE, EDGES, CTL.k, CTL.c)
PRED = theory.predict(LATTICE, EDGES, CTL.k, CTL.c, CTL.kv)
H_STAR = PRED.critical_period
_EIGENVALUES, _VECTORS = np.linalg.eigh(STIFFNESS)
MODES = _VECTORS[:, np.abs(_EIGENVALUES) > PRED.zero_tol]
"""Orthonormal basis of the nonzero modes of K: displacements with the rigid motions removed."""


@dataclass
class Trajectory:
    """A run of the perturbed patch, sampled once per beacon round."""

    h: float
    result: Result
    x: np.ndarray  # displacement from the lattice, (samples, 2n), metres
    v: np.ndarray  # velocities, (samples, 2n), m/s
    u: np.ndarray  # held inputs as sampled (before the robots act at that instant), m/s²

    @property
    def amplitude(self) -> np.ndarray:
        """Norm of the displacement in the nonzero modes at each sample, metres."""
        return np.linalg.norm(self.x @ MODES, axis=1)


def patch_run(
    fraction: float,
    periods: int,
    amplitude: float,
    seed: int = 0,
    latency: float = 0.0,
    stop_on_divergence: bool = True,
    reference: dict | None = None,
) -> Trajectory:
    """Run the patch displaced by N(0, amplitude²) per coordinate at period fraction · h*.

    ``reference``, a ``controller.reference`` mapping, makes the patch a sweeping formation.
    """
    h = fraction * H_STAR
    rng = np.random.default_rng(seed)
    start = LATTICE + rng.normal(scale=amplitude, size=LATTICE.shape)
    data = HEX.model_dump()
    data["robots"]["placement"]["positions"] = start.tolist()
    data["radio"].update(rate=1.0 / h, latency=latency)
    data["logging"]["interval"] = h
    data["duration"] = periods * h
    data["verdict"] = {**data.get("verdict", {}), "stop_on_divergence": stop_on_divergence}
    data["controller"]["reference"] = reference
    result = run(ScenarioConfig.model_validate(data))
    states = result.tables["states"]
    times = np.unique(states["t"].to_numpy())
    np.testing.assert_allclose(times, h * np.arange(len(times)), rtol=1e-12, atol=1e-12)
    n = len(LATTICE)

    def column(*names: str) -> np.ndarray:
        return states[list(names)].to_numpy().reshape(len(times), 2 * n)

    x = column("x", "y") - LATTICE.ravel()
    return Trajectory(h, result, x, column("vx", "vy"), column("ux", "uy"))


def per_period_factor(values: np.ndarray, start: int) -> float:
    """exp of the least-squares slope of log(values) against the sample index, from ``start``."""
    index = np.arange(len(values))[start:]
    return math.exp(np.polyfit(index, np.log(values[start:]), 1)[0])


def zoh_map(h: float) -> np.ndarray:
    """The theory's one-period map of (x, v) for the whole patch: u = -K x - k_v v held."""
    eye = np.eye(len(STIFFNESS))
    u = np.hstack([-STIFFNESS, -CTL.kv * eye])
    return np.vstack([np.hstack([eye, h * eye]), np.hstack([0 * eye, eye])]) + np.vstack(
        [h * h / 2 * u, h * u]
    )


# --- the scenario is what the theory assumes -------------------------------------------------


def test_hex_config_is_the_lattice_at_equilibrium():
    np.testing.assert_allclose(HEX.robots.placement.positions, LATTICE, rtol=0, atol=1e-12)
    assert (HEX.radio.jitter, HEX.radio.loss, HEX.radio.latency.value) == (0, 0, 0)
    assert (CTL.update, CTL.hold, HEX.neighbourhood.kind) == ("on_receive", "zoh", "pdt")
    assert len(LATTICE) == 19 and len(EDGES) == 42
    assert (PRED.n_zero, PRED.n_negative, PRED.max_length_error) == (3, 0, pytest.approx(0))
    # The range holds every lattice edge and nothing of the next shell (c √3 away).
    gaps = np.linalg.norm(LATTICE[:, None] - LATTICE[None, :], axis=2)[np.triu_indices(19, 1)]
    assert gaps[gaps > CTL.c + 1e-9].min() > HEX.radio.range > CTL.c
    # λ_max > k_v², so the oscillatory bound 2 k_v / λ_max is the critical period.
    assert PRED.lambda_max > CTL.kv**2
    assert H_STAR == pytest.approx(2 * CTL.kv / PRED.lambda_max, rel=1e-12)


def test_robots_use_exactly_the_lattice_graph():
    traj = patch_run(0.9, 20, amplitude=0.05)
    topology = traj.result.tables["topology"]
    # Everybody gains its lattice neighbours at t = 0 and never changes them.
    assert len(topology) == 2 * len(EDGES)
    assert (topology["t"] == 0).all() and (topology["event"] == "gained").all()
    np.testing.assert_array_equal(traj.result.final_edges, EDGES)
    metrics = traj.result.tables["metrics"]
    assert (metrics.loc[metrics["t"] > 0, "n_edges"] == len(EDGES)).all()


# --- the discrete map ------------------------------------------------------------------------


@pytest.mark.parametrize("fraction", [0.9, 1.1])
def test_sampled_trajectory_is_the_zoh_map(fraction):
    amplitude = 1e-3
    traj = patch_run(fraction, 30, amplitude=amplitude, stop_on_divergence=False)
    states = np.hstack([traj.x, traj.v])
    mapping = zoh_map(traj.h)
    scale = np.linalg.norm(states[1:], axis=1)
    residual = np.linalg.norm(states[1:] - states[:-1] @ mapping.T, axis=1) / scale
    # What is left is the nonlinearity, of the order of amplitude / c.
    assert residual.max() < 10 * amplitude / CTL.c
    # A one-period delay (u_k from the state at k - 1) would not fit: the test can fail.
    x, v = traj.x, traj.v
    u_late = -x[:-2] @ STIFFNESS - CTL.kv * v[:-2]
    h = traj.h
    late = np.hstack([x[1:-1] + h * v[1:-1] + h * h / 2 * u_late, v[1:-1] + h * u_late])
    assert (np.linalg.norm(states[2:] - late, axis=1) / scale[1:]).max() > 0.1
    # The input the robots hold is -K x - k_v v of the last beacon instant. A sample at t = kh
    # shows the u held before kh or the one computed at kh: sample times are multiples of the
    # interval, beacon times accumulate the period, so the two can differ by an ulp.
    computed = -x @ STIFFNESS - CTL.kv * v
    miss = np.minimum(
        np.abs(traj.u[1:] - computed[:-1]).max(axis=1),
        np.abs(traj.u[1:] - computed[1:]).max(axis=1),
    )
    assert miss.max() < 10 * amplitude**2 / CTL.c


@pytest.mark.parametrize(("fraction", "stable"), [(0.9, True), (1.1, False)])
def test_stable_below_and_unstable_above_the_critical_period(fraction, stable):
    traj = patch_run(fraction, 60, amplitude=0.01)
    metrics = traj.result.tables["metrics"]
    energy = metrics.loc[metrics["t"] > 0, "total_energy"].to_numpy()
    summary = traj.result.summary
    if stable:
        assert energy[-1] < 1e-2 * energy[0]
        assert summary["verdict"] == "converged"
        assert summary["decay_rate"] > 0
    else:
        assert energy.max() > 1e2 * energy[0]
        assert summary["verdict"] == "unstable"


@pytest.mark.parametrize(
    ("fraction", "periods", "amplitude"),
    [(0.5, 80, 0.05), (0.7, 80, 0.05), (0.9, 80, 0.05), (1.1, 80, 1e-4)],
)
def test_measured_contraction_matches_the_spectral_radius(fraction, periods, amplitude):
    traj = patch_run(fraction, periods, amplitude, stop_on_divergence=False)
    predicted = theory.predict(LATTICE, EDGES, CTL.k, CTL.c, CTL.kv, h=traj.h).contraction
    # After the faster modes have died out, the slowest one sets the per-period factor.
    measured = per_period_factor(traj.amplitude, start=periods // 3)
    assert measured == pytest.approx(predicted, rel=0.02)
    # The energy (a quadratic form) decays by the square of it.
    energy = traj.result.tables["metrics"]["total_energy"].to_numpy()
    assert math.sqrt(per_period_factor(energy, start=periods // 3)) == pytest.approx(
        predicted, rel=0.02
    )


def test_stability_boundary_is_sharp():
    # Either side of h* by 3 %: the factors are 0.985 and 1.015 per period.
    below = patch_run(0.97, 150, amplitude=0.01)
    above = patch_run(1.03, 150, amplitude=1e-4, stop_on_divergence=False)
    assert per_period_factor(below.amplitude, 50) < 1 < per_period_factor(above.amplitude, 50)
    assert below.amplitude[-1] < 0.2 * below.amplitude[0]
    assert above.amplitude[-1] > 3 * above.amplitude[0]


# --- latency -------------------------------------------------------------------------------


@pytest.mark.parametrize("tau_over_h", [0.3, 1.3])
def test_latency_is_the_latency_hold_map(tau_over_h):
    fraction, amplitude = 0.7, 1e-3
    h = fraction * H_STAR
    tau = tau_over_h * h
    traj = patch_run(fraction, 60, amplitude, latency=tau, stop_on_divergence=False)
    q = math.floor(tau / h)
    x, v, u = traj.x, traj.v, traj.u
    lifted = np.array(
        [
            np.concatenate([x[k], v[k], u[k], *[x[k - lag] for lag in range(1, q + 1)]])
            for k in range(q + 2, len(x))
        ]
    )
    mapping = theory.latency_hold_map(STIFFNESS, CTL.kv, h, tau)
    residual = np.linalg.norm(lifted[1:] - lifted[:-1] @ mapping.T, axis=1)
    assert (residual / np.linalg.norm(lifted[1:], axis=1)).max() < 10 * amplitude / CTL.c
    predicted = theory.latency_hold_contraction(STIFFNESS, CTL.kv, h, tau)
    assert per_period_factor(traj.amplitude, start=20) == pytest.approx(predicted, rel=0.02)
    # The per-mode model (whole u computed at the send instant) is a different system.
    per_mode = max(
        theory.latency_spectral_radius(float(lam), CTL.kv, h, tau)
        for lam in _EIGENVALUES[np.abs(_EIGENVALUES) > PRED.zero_tol]
    )
    assert abs(per_mode - predicted) > 0.01


# --- the command line ----------------------------------------------------------------------


def stability_json(path, *overrides: str) -> dict:
    out = io.StringIO()
    args = ["stability", str(path), "--json"] + [f"--set={o}" for o in overrides]
    with redirect_stdout(out):
        assert main(args) == 0
    return json.loads(out.getvalue())


def test_stability_command_prints_the_theorys_critical_rate(hex_stability):
    report = hex_stability
    assert report["critical_rate"] == pytest.approx(1 / H_STAR, rel=1e-5)
    assert report["critical_period"] == pytest.approx(H_STAR, rel=1e-5)
    assert report["equilibrium"]["lambda_max"] == pytest.approx(PRED.lambda_max, rel=1e-9)
    contraction = theory.predict(LATTICE, EDGES, CTL.k, CTL.c, CTL.kv, h=1 / HEX.radio.rate)
    assert report["factor_per_period"] == pytest.approx(contraction.contraction, rel=1e-9)
    eq = report["equilibrium"]
    assert (eq["rigid_modes"], eq["mechanisms"], eq["negative_modes"]) == (3, 0, 0)
    assert report["verdict"] == "stable" and report["model"]["kind"] == "lifted"
    assert report["ignored"] == [] and report["warnings"] == []


def test_stability_command_reports_the_configured_latency():
    report = stability_json(HEX_PATH, "radio.latency=0.2", "radio.rate=0.7")  # ZOH alone: stable
    period = theory.latency_critical_period(STIFFNESS, CTL.kv, 0.2)
    assert report["critical_period"] == pytest.approx(period, rel=1e-5)
    assert report["verdict"] == "unstable"
    assert report["model"]["latency"] == {"kind": "constant", "value": 0.2}


def test_stability_command_models_the_inner_loop_of_the_neighbours_hold():
    continuous = theory.critical_period(
        lambda h: theory.neighbours_hold_spectral_radius(STIFFNESS, CTL.kv, h),
        h_min=H_STAR / 2.0,
        h_max=20.0 * H_STAR,
    )
    # Below the ZOH critical rate, above the neighbours hold's.
    report = stability_json(HEX_PATH, "controller.hold=neighbours", "radio.rate=0.3")
    assert report["verdict"] == "stable" and report["model"]["inner_loop_rate"] == 50
    # The inner loop at 50 Hz is not the continuous one: the critical rates differ, and
    # converge as the inner loop speeds up.
    assert abs(report["critical_period"] / continuous - 1) > 5e-3


@pytest.mark.slow
def test_the_inner_loop_model_tends_to_the_continuous_one_as_it_speeds_up():
    continuous = theory.critical_period(
        lambda h: theory.neighbours_hold_spectral_radius(STIFFNESS, CTL.kv, h),
        h_min=H_STAR / 2.0,
        h_max=20.0 * H_STAR,
    )
    at_50, at_1000 = (
        stability_json(HEX_PATH, "controller.hold=neighbours", f"controller.control_rate={rate}")[
            "critical_period"
        ]
        for rate in (50, 1000)
    )
    assert abs(at_1000 / continuous - 1) < abs(at_50 / continuous - 1) / 10


if __name__ == "__main__":
    # The figures quoted in README.md: python tests/test_stability_sim.py
    print(f"lambda_max = {PRED.lambda_max:.6g} 1/s^2, h* = {H_STAR:.6g} s")
    print("h/h*   measured   predicted   ratio   (per-period contraction, 80 periods)")
    for fraction, amplitude in ((0.5, 0.05), (0.7, 0.05), (0.9, 0.05), (1.1, 1e-4)):
        traj = patch_run(fraction, 80, amplitude, stop_on_divergence=False)
        measured = per_period_factor(traj.amplitude, start=80 // 3)
        predicted = theory.predict(LATTICE, EDGES, CTL.k, CTL.c, CTL.kv, h=traj.h).contraction
        print(f"{fraction:4.2f}   {measured:.5f}    {predicted:.5f}     {measured / predicted:.4f}")
    for tau_over_h in (0.3, 1.3):
        h = 0.7 * H_STAR
        traj = patch_run(0.7, 60, 1e-3, latency=tau_over_h * h, stop_on_divergence=False)
        measured = per_period_factor(traj.amplitude, start=20)
        predicted = theory.latency_hold_contraction(STIFFNESS, CTL.kv, h, tau_over_h * h)
        print(
            f"0.70, latency {tau_over_h:g} h: measured {measured:.5f}, latency map {predicted:.5f}"
        )


# --- a sweeping formation: the reference gain adds to the damping ---------------------------

SWEEP_GAIN = 1.0  # 1/s, as much again as k_v
SWEEP = {"waypoints": [[0.0, 0.0], [10_000.0, 0.0]], "speed": 2.0, "gain": SWEEP_GAIN}
SWEEP_DAMPING = CTL.kv + SWEEP_GAIN
SWEEP_H_STAR = theory.predict(LATTICE, EDGES, CTL.k, CTL.c, SWEEP_DAMPING).critical_period


@pytest.mark.parametrize("fraction", [0.8, 1.1])
def test_a_sweeping_patch_is_stable_below_the_critical_period_of_its_whole_damping(fraction):
    # With k_v + k_ref = 2/s every mode has λ < (k_v + k_ref)², so the flip bound 2/(k_v + k_ref)
    # binds, well below the h* of k_v alone: a theory that ignored k_ref would call both stable.
    assert SWEEP_H_STAR == pytest.approx(2.0 / SWEEP_DAMPING, rel=1e-12)
    assert 1.1 * SWEEP_H_STAR < 0.75 * H_STAR
    h = fraction * SWEEP_H_STAR
    periods = 40
    traj = patch_run(h / H_STAR, periods, 0.01, stop_on_divergence=False, reference=SWEEP)
    # In the frame moving with ṙ the rigid velocity obeys w' = (1 - k_t h) w with w_0 = -ṙ,
    # since the spring forces cancel in pairs: the group's mean velocity in closed form.
    n = len(LATTICE)
    mean_vx = traj.v[:, 0::2].sum(axis=1) / n
    factor = 1.0 - SWEEP_DAMPING * h
    expected = SWEEP["speed"] * (1.0 - factor ** np.arange(len(mean_vx)))
    np.testing.assert_allclose(mean_vx, expected, rtol=1e-9, atol=1e-9 * SWEEP["speed"])
    # The shape (the nonzero modes) contracts or grows at the rate of its slowest mode.
    eigenvalues = PRED.eigenvalues[PRED.eigenvalues > PRED.zero_tol]
    predicted = max(theory.zoh_spectral_radius(lam, SWEEP_DAMPING, h) for lam in eigenvalues)
    measured = per_period_factor(traj.amplitude, start=periods // 3)
    assert measured == pytest.approx(predicted, rel=0.02)
    assert (measured < 1.0) == (fraction < 1.0)


def test_stability_command_adds_the_reference_gain_to_the_damping(tmp_path):
    cfg = tmp_path / "sweep.yaml"
    data = HEX.model_dump(mode="json")
    data["controller"]["reference"] = SWEEP
    cfg.write_text(json.dumps(data))  # JSON is YAML
    out = io.StringIO()
    with redirect_stdout(out):
        assert main(["stability", str(cfg)]) == 0
    text = out.getvalue()
    assert re.search(r"damping: 2 1/s", text)
    period = float(re.search(r"critical_period: (\S+) s", text).group(1))
    assert period == pytest.approx(SWEEP_H_STAR, rel=1e-5)
    assert period < 0.75 * H_STAR
