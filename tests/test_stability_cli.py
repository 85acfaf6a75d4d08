"""``asyncmsn stability``: what it models, what it says it leaves out, and in which order."""

import io
import json
from contextlib import redirect_stdout
from pathlib import Path

import numpy as np
import pytest

from asyncmsn import theory
from asyncmsn.cli import main
from asyncmsn.config import load_config
from asyncmsn.geometry import gabriel_edges
from asyncmsn.theory.equilibrium import gabriel_equilibrium, spring_forces
from asyncmsn.theory.scenario import analyse

HEX_PATH = Path(__file__).resolve().parents[1] / "configs" / "stability" / "hex_patch.yaml"
HEX = load_config(HEX_PATH)
CTL = HEX.controller
LATTICE = theory.hex_patch(2, CTL.c)
EDGES = theory.scenario_edges(HEX, LATTICE)


def stability(path, *options: str) -> tuple[int, str]:
    out = io.StringIO()
    with redirect_stdout(out):
        code = main(["stability", str(path), *options])
    return code, out.getvalue()


def report(path, *overrides: str, options=()) -> dict:
    code, text = stability(path, "--json", *options, *[f"--set={o}" for o in overrides])
    assert code == 0
    return json.loads(text)


def write_positions(tmp_path, positions, **radio) -> Path:
    data = HEX.model_dump(mode="json")
    data["robots"]["placement"]["positions"] = np.asarray(positions).tolist()
    data["robots"]["count"] = len(positions)
    data["radio"].update(radio)
    path = tmp_path / "scenario.yaml"
    path.write_text(json.dumps(data))  # JSON is YAML
    return path


def test_json_has_every_field(hex_stability):
    out = hex_stability
    for key in ("model", "critical_rate", "critical_period", "factor_per_period", "verdict"):
        assert key in out
    assert set(out["model"]) >= {"hold", "inner_loop_rate", "latency", "synchrony", "loss"}
    assert {"energy", "moved", "max_force", "negative_modes"} <= set(out["equilibrium"])
    assert out["critical_period"] == pytest.approx(1 / out["critical_rate"])


def test_text_leads_with_the_verdict_and_the_caveats():
    code, text = stability(HEX_PATH, "--set=radio.mac=aloha", "--set=radio.rate=0.5")
    lines = text.splitlines()
    assert code == 0
    assert lines[0].startswith("verdict: unstable (")
    assert lines[1] == "caveats:"
    assert lines[2].startswith("  - not modelled: radio.mac: collisions are not modelled")


def test_a_timeout_shorter_than_the_period_is_a_warning():
    out = report(HEX_PATH, "radio.neighbour_timeout=0.5")  # the period is 1 s
    assert any("shorter than the beacon period" in w for w in out["warnings"])
    assert any(i["feature"] == "radio.neighbour_timeout" for i in out["ignored"])
    assert report(HEX_PATH, "radio.neighbour_timeout={periods: 2}")["warnings"] == []


def test_a_perturbed_stressed_equilibrium_is_relaxed_first(tmp_path):
    positions, edges, energy = gabriel_equilibrium(9, CTL.k, CTL.c, seed=2)
    assert energy > 5.0  # stressed: the springs cannot all be at rest
    perturbed = positions + np.random.default_rng(0).normal(scale=0.05, size=positions.shape)
    assert np.array_equal(gabriel_edges(perturbed), edges)
    # At the perturbed configuration the rotation is no longer a zero mode: the old
    # linearisation reported a negative mode there ("no rate is stable").
    old = theory.predict(perturbed, edges, CTL.k, CTL.c, CTL.kv, near_equilibrium=0.05)
    assert old.n_negative == 1
    out = report(write_positions(tmp_path, perturbed, range=1000.0))
    eq = out["equilibrium"]
    assert eq["negative_modes"] == 0 and eq["rigid_modes"] == 3
    assert eq["edges"] == len(edges) and eq["graph_kept"]
    assert 0 < eq["moved"] < 1.0 and eq["energy"] == pytest.approx(energy, rel=1e-9)
    assert eq["max_force"] < 1e-9 < eq["start_max_force"]
    assert out["verdict"] == "stable"


def test_an_equilibrium_with_rounding_error_forces_is_an_equilibrium(tmp_path, hex_stability):
    rotated = LATTICE @ np.array([[np.cos(0.3), -np.sin(0.3)], [np.sin(0.3), np.cos(0.3)]])
    forces = np.abs(spring_forces(rotated, EDGES, CTL.k, CTL.c)).max()
    assert 0 < forces < 1e-12  # rounding: of the order of the 8e-14 of issue 14
    out = report(write_positions(tmp_path, rotated))
    assert out["verdict"] == "stable" and out["warnings"] == []
    assert out["equilibrium"]["moved"] < 1e-9
    assert out["critical_rate"] == pytest.approx(hex_stability["critical_rate"], rel=1e-9)


def test_far_from_equilibrium_the_reason_is_in_the_caveats_not_the_verdict(tmp_path):
    squeezed = LATTICE * 0.7
    _, text = stability(write_positions(tmp_path, squeezed))
    lines = text.splitlines()
    assert lines[0].startswith("verdict: stable (contraction")
    assert "not near an equilibrium" in lines[2]


@pytest.mark.parametrize(
    ("overrides", "kind"),
    [
        (["radio.jitter=0.3"], "monte_carlo"),
        (["radio.latency={kind: uniform, low: 0, high: 0.3}"], "monte_carlo"),
        (["radio.loss=0.3"], "mean_square"),
        (["controller.hold=predict"], "lifted"),
    ],
)
@pytest.mark.parametrize("scan", [False, pytest.param(True, marks=pytest.mark.slow)])
def test_each_feature_picks_its_model(overrides, kind, scan):
    if scan:  # the command, critical-rate scan included
        out = report(HEX_PATH, *overrides, options=("--replications=2", "--periods=20"))
    else:
        cfg = load_config(HEX_PATH, overrides)
        out = analyse(cfg, replications=2, periods=20, critical=False).as_dict()
    assert out["model"]["kind"] == kind and out["verdict"] in ("stable", "unstable")
    if kind == "monte_carlo":
        assert out["factor_stderr"] > 0 and "lyapunov_exponent" in out
    if kind == "mean_square" and scan:
        assert out["worst_case_one_lost_round_rate"] == pytest.approx(
            2 * out["lossless_critical_rate"]
        )
        assert out["model"]["loss"]["mean_delivery"] == pytest.approx(0.7)
