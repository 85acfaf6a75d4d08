"""The sweep runner: grid expansion, seeding, flat rows, executors, theory columns."""

import math
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from asyncmsn import theory
from asyncmsn.config import load_config
from asyncmsn.experiments import (
    expand,
    perturbed,
    replication_seed,
    run_sweep,
    swept_columns,
    theory_columns,
)
from tests.helpers import scenario

HEX = load_config(Path(__file__).resolve().parents[1] / "configs" / "stability" / "hex_patch.yaml")


def small(**sections):
    base = {
        "duration": 3.0,
        "robots": {"count": 6, "placement": {"kind": "uniform", "box": [0, 0, 40, 40]}},
        "radio": {"rate": 4.0},
    }
    for key, value in sections.items():
        base[key] = {**base.get(key, {}), **value} if isinstance(value, dict) else value
    return scenario(**base)


# --- expand --------------------------------------------------------------------------------


def test_expand_is_the_product_in_order_with_replications_innermost():
    base = small(seed=7)
    configs = expand(base, {"radio.rate": [1.0, 2.0], "radio.loss": [0.0, 0.1, 0.2]}, 2)
    assert len(configs) == 12
    points = [(cfg.radio.rate, cfg.radio.loss, cfg.seed) for cfg in configs]
    seeds = [replication_seed(7, r) for r in range(2)]
    expected = [(r, p, s) for r in (1.0, 2.0) for p in (0.0, 0.1, 0.2) for s in seeds]
    assert points == expected
    # Everything not swept is the base's.
    for cfg in configs:
        assert cfg.robots == base.robots and cfg.controller == base.controller
        assert cfg.radio.range == base.radio.range


def test_replication_seeds():
    assert replication_seed(7, 0) == 7  # one replication reruns the base scenario
    seeds = [replication_seed(7, r) for r in range(50)]
    assert len(set(seeds)) == 50 and all(seed >= 0 for seed in seeds)
    assert seeds == [replication_seed(7, r) for r in range(50)]  # deterministic
    assert replication_seed(8, 1) != replication_seed(7, 1)
    with pytest.raises(ValueError):
        replication_seed(-1, 0)


def test_expand_sweeps_seeds_sections_and_nested_keys():
    base = small()
    configs = expand(base, {"seed": [3, 4], "radio.latency": [0.01, {"kind": "uniform"}]})
    assert [cfg.seed for cfg in configs] == [3, 3, 4, 4]
    assert configs[0].radio.latency.kind == "constant" and configs[0].radio.latency.value == 0.01
    assert configs[1].radio.latency.kind == "uniform"
    nested = expand(base, {"radio.latency.value": [0.0, 0.5]})
    assert [cfg.radio.latency.value for cfg in nested] == [0.0, 0.5]
    assert expand(base, {}) == [base]


@pytest.mark.parametrize(
    ("grid", "replications", "message"),
    [
        ({"radio.rate": [1.0, -1.0]}, 1, "radio.rate=-1.0"),
        ({"radio.rat": [1.0]}, 1, "rat"),
        ({"radio.rate.value": [1.0]}, 1, "not a section"),
        ({"radio.rate": []}, 1, "non-empty"),
        ({"radio.rate": [1.0]}, 0, "replications"),
    ],
)
def test_expand_rejects_bad_points(grid, replications, message):
    with pytest.raises(ValueError, match=message):
        expand(small(), grid, replications)


# --- run_sweep -----------------------------------------------------------------------------


def test_sweep_rows_are_flat_and_name_the_swept_settings():
    configs = expand(small(), {"radio.rate": [2.0, 4.0], "radio.loss": [0.0, 0.5]})
    frame = run_sweep(configs)
    assert len(frame) == 4
    assert list(frame.columns[:4]) == ["run", "seed", "radio.rate", "radio.loss"]
    for column in [
        "verdict",
        "decay_rate",
        "final_total_energy",
        "final_potential_energy",
        "final_kinetic_energy",
        "packets_delivered",
        "packets_lost",
        "topology_events",
        "control_updates",
        "theory_critical_rate",
        "theory_contraction",
    ]:
        assert column in frame, column
    assert frame["run"].tolist() == [0, 1, 2, 3]
    assert (frame.loc[frame["radio.loss"] == 0, "packets_lost"] == 0).all()
    assert (frame.loc[frame["radio.loss"] == 0.5, "packets_lost"] > 0).all()
    # Twice the rate, twice the broadcasts.
    by_rate = frame.groupby("radio.rate")["broadcasts"].mean()
    assert by_rate[4.0] == pytest.approx(2 * by_rate[2.0], rel=0.1)
    # Each row is what a single run of its config reports.
    from asyncmsn.simulation import run

    summary = run(configs[3]).summary
    assert frame.loc[3, "final_total_energy"] == summary["final_total_energy"]
    assert frame.loc[3, "packets_delivered"] == summary["packets"]["delivered"]


def test_a_process_pool_gives_the_same_rows():
    configs = expand(small(radio={"loss": 0.2, "jitter": 0.3}), {"radio.rate": [2.0, 5.0]}, 2)
    serial = run_sweep(configs)
    with ProcessPoolExecutor(max_workers=2) as pool:
        parallel = run_sweep(configs, executor=pool)
    pd.testing.assert_frame_equal(serial, parallel)
    assert serial["seed"].nunique() == 2


def test_swept_columns_keep_scalars_that_vary():
    configs = [
        perturbed(HEX, 0.1),
        perturbed(HEX.model_copy(update={"seed": 1}), 0.1),
    ]
    columns = swept_columns(configs)
    assert list(columns.columns) == ["seed"]  # positions differ but are not scalar
    assert columns["seed"].tolist() == [0, 1]


# --- the theory columns --------------------------------------------------------------------


def test_theory_columns_of_the_hex_patch():
    lattice = theory.hex_patch(2, HEX.controller.c)
    edges = theory.scenario_edges(HEX, lattice)
    ctl = HEX.controller
    pred = theory.predict(lattice, edges, ctl.k, ctl.c, ctl.kv, h=1 / HEX.radio.rate)
    exact = theory_columns(HEX)
    assert exact["theory_critical_rate"] == pytest.approx(pred.critical_rate, rel=1e-12)
    assert exact["theory_contraction"] == pytest.approx(pred.contraction, rel=1e-9)
    assert exact["theory_lambda_max"] == pytest.approx(pred.lambda_max, rel=1e-12)
    assert exact["theory_exact"] is True
    # Slightly perturbed: the equilibrium it returns to, to first order in the perturbation.
    near = theory_columns(perturbed(HEX, 0.05))
    assert near["theory_critical_rate"] == pytest.approx(pred.critical_rate, rel=5e-3)
    lossy = theory_columns(
        HEX.model_copy(update={"radio": HEX.radio.model_copy(update={"loss": 0.1})})
    )
    assert lossy["theory_exact"] is False
    assert lossy["theory_critical_rate"] == exact["theory_critical_rate"]


def test_theory_columns_with_latency_follow_the_latency_map():
    cfg = expand(HEX, {"radio.latency": [0.2]})[0]
    row = theory_columns(cfg)
    lattice = theory.hex_patch(2, HEX.controller.c)
    stiffness = theory.tangent_stiffness(
        lattice, theory.scenario_edges(HEX, lattice), HEX.controller.k, HEX.controller.c
    )
    period = 1 / row["theory_critical_rate"]
    for factor, stable in ((0.999, True), (1.001, False)):
        radius = theory.latency_hold_contraction(stiffness, HEX.controller.kv, factor * period, 0.2)
        assert (radius < 1) == stable
    assert row["theory_contraction"] == pytest.approx(
        theory.latency_hold_contraction(stiffness, HEX.controller.kv, 1 / HEX.radio.rate, 0.2)
    )
    assert row["theory_critical_rate"] > theory_columns(HEX)["theory_critical_rate"]


@pytest.mark.parametrize(
    "cfg",
    [
        small(),  # a packed random start is far from any equilibrium
        HEX.model_copy(update={"controller": HEX.controller.model_copy(update={"enabled": False})}),
        expand(HEX, {"radio.latency": [{"kind": "exponential", "mean": 0.1}]})[0],
    ],
    ids=["dispersal", "controller-off", "random-latency"],
)
def test_theory_columns_are_empty_where_the_theory_says_nothing(cfg):
    row = theory_columns(cfg)
    assert math.isnan(row["theory_critical_rate"]) and math.isnan(row["theory_contraction"])
    assert row["theory_exact"] is False


# --- perturbed -----------------------------------------------------------------------------


def test_perturbed_is_seeded_and_has_the_amplitude():
    lattice = np.array(HEX.robots.placement.positions)
    a, b = perturbed(HEX, 0.5), perturbed(HEX, 0.5)
    assert a == b
    other = perturbed(HEX.model_copy(update={"seed": 3}), 0.5)
    assert other != a
    moved = np.array(a.robots.placement.positions) - lattice
    assert 0.3 < moved.std() < 0.7
    assert perturbed(HEX, 0.0) == HEX
    with pytest.raises(ValueError):
        perturbed(small(), 0.1)
