"""The failure-injection toolkit: builders, and each assertion passing and failing readably."""

import re
from dataclasses import replace
from importlib import metadata
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from pydantic import ValidationError

from asyncmsn import testing
from asyncmsn.config import ConfigError
from asyncmsn.testing import (
    assert_converges,
    assert_detected,
    assert_no_collisions,
    assert_reconnects,
    assert_settles,
    crash,
    detections,
    fault,
    msn_scenario,
    pick_robots,
    run,
)

pytest_plugins = ["pytester"]

TIMEOUT, RATE, JITTER = 1.0, 5.0, 0.3
PERIOD = (1 + JITTER / 2) / RATE
"""The longest beacon period, s."""


def placed(positions, **kwargs):
    robots = {"count": len(positions), "placement": {"kind": "explicit", "positions": positions}}
    return msn_scenario(robots=robots, **kwargs)


@pytest.fixture(scope="module")
def chain():
    # Robot 2's crash cuts the chain until 1 and 3 forget it; 5 is out of 2's range.
    cfg = placed(
        [[30.0 * i, 0.0] for i in range(6)],
        faults=[crash(robots=2, at=10)],
        duration=30,
        radio={"range": 100, "loss": 0.0},
    )
    return run(cfg)


@pytest.fixture(scope="module")
def bridge():
    # Two squares joined only through robot 4; its crash leaves them 100 m apart, out of range.
    square = [[0, 0], [30, 0], [0, 30], [30, 30]]
    positions = [*square, [80, 15], *([x + 130, y] for x, y in square)]
    return run(placed(positions, faults=[crash(robots=4, at=10)], duration=20, radio={"range": 60}))


def failure(check, *args, **kwargs) -> str:
    with pytest.raises(AssertionError) as caught:
        check(*args, **kwargs)
    return str(caught.value)


# --- builders -----------------------------------------------------------------------------


def test_fault_builds_any_kind_and_the_named_constructors_fill_it_in():
    assert fault("mute", robots=1, at=5, duration=3) == {
        "kind": "mute",
        "robots": [1],
        "at": 5,
        "duration": 3,
    }
    assert crash(robots=[3], at=20) == {"kind": "crash", "robots": [3], "at": 20}
    for kind in testing.FAULT_KINDS:
        assert getattr(testing, kind)(at=1) == {"kind": kind, "at": 1}


def test_pick_robots_is_reproducible_rounded_and_honours_exclusions():
    assert pick_robots(20, 0.1, seed=4) == pick_robots(20, 0.1, seed=4)
    assert len(pick_robots(20, 0.1)) == 2 and len(pick_robots(20, 0.01)) == 1
    assert not {0, 1, 2} & set(pick_robots(20, 0.5, exclude=[0, 1, 2]))
    with pytest.raises(ValueError, match="fraction"):
        pick_robots(20, 0)


def test_msn_scenario_merges_sections_replaces_variants_and_takes_dotted_keys():
    cfg = msn_scenario(
        robots=12,
        faults=[crash(robots=[3], at=20)],
        radio={"rate": 2.0, "latency": {"kind": "constant", "value": 0.05}},
        **{"controller.kv": 0.5},
    )
    assert cfg.robots.count == 12 and cfg.faults[0].robots == [3]
    assert cfg.radio.rate == 2.0 and cfg.radio.neighbour_timeout == 1.0  # the rest stays
    assert cfg.radio.latency.kind == "constant" and cfg.radio.latency.value == 0.05
    assert cfg.controller.kv == 0.5 and cfg.logging.packets
    side = cfg.robots.placement.box[2]
    assert side == pytest.approx(testing.SPACING * np.sqrt(12))


def test_msn_scenario_reports_bad_faults_as_config_errors():
    with pytest.raises(ConfigError) as caught:
        msn_scenario(robots=5, faults=[crash(robots=[9], at=1)])
    assert caught.value.lines == [
        "msn_scenario: faults.0.robots: robot ids [9] do not exist (robots.count is 5)"
    ]
    with pytest.raises(ConfigError, match=r"unknown kind 'crsh'.*; did you mean 'crash'[?]$"):
        msn_scenario(robots=5, faults=[fault("crsh", robots=[1], at=1)])


@pytest.mark.parametrize(
    "settings",
    [{"radio": {"rat": 2}}, {"radio.rat": 2}],
    ids=["section", "dotted"],
)
def test_msn_scenario_gives_the_cli_one_line_error_for_a_misspelt_key(settings):
    with pytest.raises(ConfigError) as caught:
        msn_scenario(robots=5, **settings)
    # As the CLI words it, with the source in place of FILE:LINE; no pydantic dump.
    expected = "msn_scenario: radio.rat: unknown key 'rat'; did you mean 'rate'?"
    assert caught.value.lines == [expected]
    assert not isinstance(caught.value, ValidationError)


def test_the_msn_run_fixture_gives_the_same_one_line_error(msn_run):
    with pytest.raises(ConfigError) as caught:
        msn_run(robots=4, controler={"k": 1.0})
    assert str(caught.value) == (
        "msn_scenario: controler: unknown key 'controler'; did you mean 'controller'?"
    )


# --- assert_reconnects --------------------------------------------------------------------


def test_assert_reconnects_passes_when_the_survivors_rejoin_in_time(chain):
    assert_reconnects(chain, within=TIMEOUT + PERIOD + 0.5)


def test_assert_reconnects_says_how_long_it_took(chain):
    message = failure(assert_reconnects, chain, within=0.2)
    assert "expected the running robots' graph connected again within 0.2 s of the crash of " in (
        message
    )
    assert "robot 2 at t = 10 s" in message
    # Robot 3 lists robot 1 at 10.998 s, robot 1 lists 3 at 11.011 s: mutual at the next sample.
    assert "but it took 1.5 s (split into up to 2 components, in one piece from t = 11.5 s)" in (
        message
    )
    assert "Look at: metrics n_components from t = 10 s" in message


def test_assert_reconnects_names_the_components_that_never_rejoined(bridge):
    message = failure(assert_reconnects, bridge, within=10)
    assert "but it never was: 2 components among 8 running robots at t = 20 s" in message
    assert "at the end: [0, 1, 2, 3] | [5, 6, 7, 8]" in message


def test_assert_reconnects_needs_a_fault_or_a_time(chain):
    quiet = replace(chain, tables={**chain.tables, "faults": chain.tables["faults"].iloc[:0]})
    assert "faults.parquet has no injection" in failure(assert_reconnects, quiet, within=5)
    assert_reconnects(quiet, within=2, after=11.0)


# --- assert_converges ---------------------------------------------------------------------


def test_assert_converges_by_the_verdict_and_after_the_fault():
    triangle = [[0.0, 0.0], [30.0, 0.0], [15.0, 25.0]]
    result = run(placed(triangle, faults=[crash(robots=2, at=5)], duration=30))
    assert_converges(result)
    assert_converges(result, within=15)


def test_assert_converges_reports_the_verdict_and_the_fastest_robot(chain):
    message = failure(assert_converges, chain)
    assert "expected the verdict 'converged'" in message
    assert "but it is 'undecided' (still moving at the end: " in message
    assert "running robots at or above 0.05 m/s, the fastest at" in message
    assert "); at the end robot" in message


def test_assert_converges_within_names_the_first_robot_still_moving(chain):
    message = failure(assert_converges, chain, within=1, speed_tol=0.01)
    assert "expected every running robot slower than 0.01 m/s from 1 s after the crash" in message
    states = chain.tables["states"]
    first = states[(states["t"] == 11.0) & states["alive"]]
    fastest = first.iloc[np.argmax(np.hypot(first["vx"], first["vy"]))]
    assert f"but at t = 11 s robot {int(fastest['robot'])} moved at" in message
    assert f"Look at: states of robot {int(fastest['robot'])} from t = 10 s" in message


def test_assert_converges_counts_from_the_end_of_a_fault_that_ends():
    cfg = placed(
        [[30.0 * i, 0.0] for i in range(4)],
        faults=[testing.mute(robots=1, at=5, duration=3)],
        duration=12,
    )
    message = failure(assert_converges, run(cfg), within=1, speed_tol=1e-6)
    assert "from 1 s after the end (t = 8 s) of the mute of robot 1 at t = 5 s" in message
    assert "but at t = 9 s robot " in message


def test_assert_converges_reports_divergence_and_a_run_too_short_to_tell(chain):
    reason = "energy exceeded 100x its value after warm-up; run stopped at t = 12 s"
    diverged = replace(
        chain, summary={**chain.summary, "verdict": "unstable", "verdict_reason": reason}
    )
    message = failure(assert_converges, diverged, within=1)
    assert f"expected a run that settles;\nbut it is unstable ({reason})" in message
    short = failure(assert_converges, chain, within=25)
    assert "from 25 s after the crash of robot 2 at t = 10 s to the end;" in short
    assert "but the run ended at t = 30 s" in short


# --- assert_settles -----------------------------------------------------------------------


def test_assert_settles_passes_and_says_how_long_it_took(chain):
    assert_settles(chain, within=TIMEOUT + PERIOD + 0.5)
    message = failure(assert_settles, chain, within=0.05)
    assert "expected the total energy settled (never rising again by more than 0.01 relative)" in (
        message
    )
    assert "within 0.05 s of the crash of robot 2 at t = 10 s" in message
    assert "but it took 1 s (peak " in message


def test_assert_settles_says_when_the_energy_never_stopped_rising(chain):
    metrics = chain.tables["metrics"].assign(total_energy=lambda m: m["t"])
    rising = replace(chain, tables={**chain.tables, "metrics": metrics})
    message = failure(assert_settles, rising, within=10)
    assert "but it never did before t = 30 s (peak 30 from 9.5 m²/s² at t = 30 s)" in message
    assert "Look at: metrics total_energy from t = 10 s" in message


# --- assert_no_collisions -----------------------------------------------------------------


def states(*rows):
    """Rows ``(t, robot, x, y, alive)`` of a states table."""
    return pd.DataFrame(rows, columns=["t", "robot", "x", "y", "alive"])


def test_assert_no_collisions_checks_running_robots_in_every_sample(chain):
    assert_no_collisions(chain, min_distance=1.0)
    close = replace(
        chain,
        tables={
            "states": states(
                (0.0, 0, 0.0, 0.0, True),
                (0.0, 1, 5.0, 0.0, True),
                (0.5, 0, 0.0, 0.0, True),
                (0.5, 1, 0.8, 0.0, True),
                (1.0, 0, 0.0, 0.0, True),
                (1.0, 1, 0.3, 0.4, True),  # 0.5 m
                (1.0, 2, 0.1, 0.0, False),  # stopped: only with include_stopped
            )
        },
    )
    message = failure(assert_no_collisions, close, min_distance=1.0)
    assert "expected no two running robots closer than 1 m in any sample" in message
    assert "collisions are not modelled: this is a minimum-separation check" in message
    assert "but 2 samples break it; the closest: robots 0 and 1 at 0.5 m at t = 1 s" in message
    assert "(first: robots 0 and 1, 0.8 m at t = 0.5 s)" in message
    stopped = failure(assert_no_collisions, close, min_distance=1.0, include_stopped=True)
    assert "the closest: robots 0 and 2 at 0.1 m at t = 1 s" in stopped


# --- assert_detected ----------------------------------------------------------------------


def test_assert_detected_passes_within_the_timeout_and_a_period(chain):
    assert_detected(chain, 2, within=TIMEOUT + PERIOD)
    assert_detected(chain, 2, within=TIMEOUT + PERIOD, by=[1, 3])
    # From the last packet heard the timeout bounds the delay from below too.
    assert_detected(
        chain, 2, within=TIMEOUT + PERIOD, by=[1, 3], since="last_heard", not_before=TIMEOUT
    )
    heard = detections(chain)
    assert (heard["t"] - heard["delay"] == 10.0).all()
    assert (heard["since_heard"] >= heard["delay"]).all()


def test_assert_detected_names_who_never_noticed(chain):
    message = failure(assert_detected, chain, 2, within=2, by=[1, 5])
    assert "expected robot 2 (crash at t = 10 s) detected within 2 s by [1, 5]" in message
    assert "but robot 5 never detected it (heard it before the fault?)" in message
    assert "(detections: robot " in message
    assert "Look at: faults.parquet rows of robot 2, topology rows with neighbour == 2" in message


def test_assert_detected_lists_late_detections_and_unknown_robots(chain):
    late = failure(assert_detected, chain, 2, within=0.5, by=3)
    delay = detections(chain).set_index("detector").loc[3, "delay"]
    assert f"but robot 3 after {delay:.3g} s" in late
    assert "by some robot;\nbut none was" in failure(assert_detected, chain, 2, within=0.5)
    unknown = failure(assert_detected, chain, 4, within=1)
    assert "but robot 4 has no fault injection (injected: [2])" in unknown


def test_assert_detected_by_all_holds_every_detection_to_the_bound(chain):
    assert_detected(chain, 2, within=TIMEOUT + PERIOD, by="all")
    seen = detections(chain)
    late = seen[seen["delay"] > 1.0].sort_values("detector")
    message = failure(assert_detected, chain, 2, within=1.0, by="all")
    assert f"detected within 1 s by {sorted(seen['detector'].tolist())}" in message
    assert (
        "but "
        + ", ".join(
            f"robot {d} after {v:.3g} s"
            for d, v in zip(late["detector"], late["delay"], strict=True)
        )
        in message
    )
    with pytest.raises(ValueError, match="'all'"):
        assert_detected(chain, 2, within=1.0, by="some")


# --- the pytest plugin --------------------------------------------------------------------


def test_the_plugin_is_registered_through_its_entry_point(request):
    points = metadata.entry_points(group="pytest11")
    assert any(p.name == "asyncmsn" and p.value == "asyncmsn.pytest_plugin" for p in points)
    assert request.config.pluginmanager.get_plugin("asyncmsn") is not None


def test_the_msn_run_fixture_runs_what_it_is_given(msn_run, msn_scenario):
    cfg = msn_scenario(robots=4, duration=2)
    first = msn_run(cfg)
    second = msn_run(robots=4, duration=2)
    assert first.summary == second.summary and first is not second
    with pytest.raises(TypeError, match="not both"):
        msn_run(cfg, robots=4)


def test_a_failing_test_reports_its_runs_and_writes_them_with_msn_out(pytester):
    pytester.makepyfile(
        """
        from asyncmsn.testing import assert_reconnects, crash

        def test_fails(msn_run):
            result = msn_run(robots=4, duration=4, faults=[crash(robots=1, at=1)])
            assert_reconnects(result, within=-1)
        """
    )
    outcome = pytester.runpytest("--msn-out", "runs")
    outcome.assert_outcomes(failed=1)
    outcome.stdout.fnmatch_lines(
        [
            "*asyncmsn runs*",
            "run 1: 4 robots, seed 0, 4 of 4 s; faults: crash of robot 1 at t = 1 s",
            "  verdict: *",
            "  recovery: episodes 1, *",
            "  results folder: runs/test_*_test_fails/1",
        ]
    )
    assert list(pytester.path.glob("runs/*/1/summary.json"))


def test_detections_fall_back_on_the_packets_for_the_age(chain):
    without_age = chain.tables["faults"].drop(columns="age")
    bare = replace(chain, tables={**chain.tables, "faults": without_age})
    assert np.allclose(detections(bare)["since_heard"], detections(chain)["since_heard"])
    none = replace(bare, tables={"faults": without_age})
    assert detections(none)["since_heard"].isna().all()
    with pytest.raises(ValueError, match="age column or the packets"):
        assert_detected(none, 2, within=2, since="last_heard")


def test_the_documented_example_passes(pytester):
    page = (Path(__file__).parents[1] / "docs" / "faults.md").read_text()
    section = page.split("## Failure-injection tests", 1)[1]
    code = re.search(r"```python\n(.*?)```", section, re.DOTALL).group(1)
    pytester.makepyfile(code)
    pytester.runpytest().assert_outcomes(passed=1)
