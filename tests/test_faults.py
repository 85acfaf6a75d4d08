"""Node loss: scheduled crashes, detection through the neighbour timeout, redeployment."""

import numpy as np
import pytest

from asyncmsn.simulation import Simulation, run
from tests.helpers import explicit, scenario
from tests.test_cli_errors import assert_error_lines, asyncmsn

CRASH_AT, TIMEOUT, RATE, LATENCY = 30.0, 1.0, 5.0, 0.02


def deployment(**sections):
    return scenario(
        seed=3,
        robots={"count": 14, "placement": {"kind": "uniform", "box": [0, 0, 60, 60]}},
        radio={
            "rate": RATE,
            "jitter": 0.3,
            "loss": 0.05,
            "range": 150.0,
            "latency": {"kind": "uniform", "low": 0.0, "high": LATENCY},
            "neighbour_timeout": TIMEOUT,
        },
        faults=[{"kind": "crash", "robots": [2, 5], "at": CRASH_AT}],
        duration=90.0,
        **sections,
    )


def test_crash_is_detected_only_through_the_timeout_by_those_who_knew():
    sim = Simulation(deployment())
    sim.env.run(until=CRASH_AT)
    tables = sim.fleet.tables
    last_heard = {
        (i, subject): tables.get(i, subject)[0]
        for subject in (2, 5)
        for i in range(14)
        if i not in (2, 5) and tables.get(i, subject) is not None
    }
    result = sim.run()
    faults = result.tables["faults"]
    injected = faults[faults["event"] == "injected"]
    assert sorted(injected["robot"]) == [2, 5]
    assert (injected["t"] == CRASH_AT).all() and (injected["detector"] == -1).all()
    detected = faults[faults["event"] == "detected"]
    pairs = list(zip(detected["detector"], detected["robot"], strict=True))
    assert sorted(pairs) == sorted(last_heard)
    # A robot forgets the crashed one at its first update after the last packet it heard is
    # older than the timeout: that packet (or one still in flight at the crash, at most the
    # latency later) plus the timeout, plus at most one own beacon period.
    period = (1 + 0.3 / 2) / RATE
    for (detector, subject), t in zip(pairs, detected["t"], strict=True):
        heard = last_heard[(detector, subject)]
        assert heard + TIMEOUT < t <= heard + LATENCY + TIMEOUT + period
    assert result.summary["faults_injected"] == 2
    assert result.summary["fault_detections"] == len(last_heard)


def test_after_the_timeout_nobody_keeps_a_crashed_robot_and_survivors_redeploy():
    sim = Simulation(deployment())
    sim.env.run(until=CRASH_AT + TIMEOUT + 2.0 / RATE + LATENCY)
    for i in range(14):
        if i in (2, 5):
            continue
        assert not {2, 5} & set(sim.fleet.tables.ids_of(i).tolist()), i
        assert not {2, 5} & set(sim.fleet.neighbours_of(i).tolist()), i
    result = sim.run()
    metrics = result.tables["metrics"]
    final = metrics.iloc[-1]
    assert final["n_alive"] == 12 and final["n_components"] == 1
    assert result.summary["verdict"] == "converged"
    # Crashed robots stay where they stopped.
    states = result.tables["states"]
    for robot in (2, 5):
        track = states[(states["robot"] == robot) & (states["t"] >= CRASH_AT)]
        assert (~track["alive"]).all()
        assert track["x"].nunique() == 1 and track["y"].nunique() == 1


def test_a_robot_whose_only_neighbour_crashed_forgets_it_and_brakes():
    # Moving apart when robot 1 crashes: robot 0 hears nobody afterwards. Without the own
    # beacon update it would hold its last command for ever and accelerate without end.
    cfg = explicit(
        [[0.0, 0.0], [80.0, 0.0]],
        radio={"rate": RATE, "neighbour_timeout": TIMEOUT},
        faults=[{"robots": [1], "at": 1.0}],
        duration=20.0,
        logging={"interval": 0.5},
    )
    result = run(cfg)
    states = result.tables["states"]
    survivor = states[states["robot"] == 0]
    speed = np.hypot(survivor["vx"], survivor["vy"]).to_numpy()
    assert speed[survivor["t"] == 1.0][0] > 1.0
    assert speed[-1] < 1e-3 * speed.max()
    assert result.tables["faults"]["event"].tolist() == ["injected", "detected"]
    assert result.summary["final_n_components"] == 1  # the survivor alone


@pytest.mark.parametrize(
    "fault, key",
    [
        ("{robots: [1, 9], at: 1}", "faults.0.robots"),
        ("{robots: [1], at: 99}", "faults.0.at"),
        ("{robots: [1, 1], at: 1}", "faults.0.robots"),
        ("{kind: crsh, robots: [1], at: 1}", "faults.0.kind"),
    ],
)
def test_bad_fault_schedules_are_config_errors(tmp_path, fault, key):
    text = f"duration: 10\nrobots:\n  count: 5\nfaults:\n  - {fault}\n"
    (tmp_path / "faults.yaml").write_text(text)
    proc = asyncmsn("validate", "faults.yaml", cwd=tmp_path)
    assert_error_lines(proc, [f"faults.yaml:5: {key}"])
