"""Losing robots: do the survivors notice, reconnect and redeploy? (``asyncmsn.testing``)

These are written the way a user of asyncmsn would write them: build a scenario with a fault
schedule, run it with the ``msn_run`` fixture (the asyncmsn pytest plugin), assert on it.
"""

import pytest

from asyncmsn.recovery import result_recovery
from asyncmsn.testing import (
    assert_converges,
    assert_detected,
    assert_no_collisions,
    assert_reconnects,
    assert_settles,
    crash,
    pick_robots,
    reboot,
)


def beacon_bounds(cfg):
    """``(timeout, longest beacon period, largest latency)`` of a scenario, s."""
    radio = cfg.radio
    return radio.neighbour_timeout_seconds, (1 + radio.jitter / 2) / radio.rate, radio.latency.high


# The same scenario as the documented example (docs/faults.md), which the default suite runs
# through pytester (tests/test_testing_toolkit.py) with the same reconnection check.
@pytest.mark.slow
def test_if_ten_percent_of_the_robots_crash_the_network_reconnects_within_30_s(msn_run):
    result = msn_run(robots=20, faults=[crash(fraction=0.1, at=20)], duration=50)
    assert result.summary["faults_injected"] == 2
    assert_reconnects(result, within=30)
    assert_settles(result, within=30)


@pytest.mark.parametrize("lost", [1, 2, 4])
def test_losing_robots_the_survivors_notice_reconnect_and_reconverge(msn_scenario, msn_run, lost):
    crashed = pick_robots(20, lost / 20)
    cfg = msn_scenario(robots=20, faults=[crash(robots=crashed, at=10)], duration=80)
    result = msn_run(cfg)
    assert result.summary["recovery"]["episodes"] == 1
    assert_reconnects(result, within=30)
    assert_converges(result)
    assert_no_collisions(result, min_distance=1.0)
    timeout, period, latency = beacon_bounds(cfg)
    for robot in crashed:
        # A neighbour forgets the crashed robot at its first own update after the last packet
        # it heard has aged past the timeout: within one beacon period of that. That packet was
        # sent at the crash at the latest, so from the crash the delay is at most the timeout
        # plus a period (latency only delays an arrival, not the stamp); it can be shorter
        # when the last packet came well before the crash (lost copies, or a robot that was
        # near the edge of its range).
        assert_detected(
            result, robot, within=timeout + period, by="all", since="last_heard", not_before=timeout
        )
        assert_detected(result, robot, within=timeout + period + latency, by="all")


def test_a_rebooted_robot_is_noticed_while_down_and_rejoins(msn_scenario, msn_run):
    cfg = msn_scenario(robots=12, faults=[reboot(robots=[5], at=10, duration=3)], duration=40)
    result = msn_run(cfg)
    timeout, period, latency = beacon_bounds(cfg)
    assert_detected(result, 5, within=timeout + period + latency, by="all")
    # Back after 3 s with an empty table: it hears its neighbours within a period or two.
    assert_reconnects(result, within=3 + 2 * period + 0.5)
    assert_settles(result, within=10)
    assert result.tables["metrics"]["n_alive"].iloc[-1] == 12


def test_losing_a_corner_of_the_field_leaves_a_connected_network_and_a_hole(msn_run):
    # Every robot in the lower-left corner at t = 20 s crashes (the region is resolved then).
    result = msn_run(robots=20, faults=[crash(region=[-100, -100, 20, 20], at=20)], duration=50)
    (episode,) = result_recovery(result).itertuples()
    assert len(episode.robots) == result.summary["faults_injected"] >= 2
    assert_reconnects(result, within=5)
    assert_settles(result, within=30)
    # The springs keep their natural length: the survivors do not spread into the hole.
    assert episode.coverage_lost > 0 and episode.coverage_regained < 0.5 * episode.coverage_lost


@pytest.mark.slow
def test_random_crashes_over_a_long_run_are_each_recovered_from(msn_run):
    # Each of 6 robots fails after an exponential time of mean 40 s (later than the run: never).
    result = msn_run(robots=30, faults=[crash(fraction=0.2, mtbf=40)], duration=180)
    assert result.summary["faults_injected"] == 6
    assert_reconnects(result, within=30)
    assert_settles(result, within=40)
