"""Robots that misbehave without crashing: frozen, mute, deaf, lying, with a skewed clock.

One example per fault kind, written with ``asyncmsn.testing`` as a user would; each runs a
12-robot deployment for 40 s (well under a second).
"""

import numpy as np

from asyncmsn.recovery import result_recovery
from asyncmsn.testing import (
    assert_converges,
    assert_detected,
    assert_no_collisions,
    assert_reconnects,
    assert_settles,
    byzantine,
    clock_skew,
    deaf,
    detections,
    freeze,
    mute,
)

ROBOTS, DURATION, AT = 12, 40.0, 10.0


def track(result, robot, t0, t1):
    states = result.tables["states"]
    return states[(states["robot"] == robot) & (states["t"] >= t0) & (states["t"] <= t1)]


def test_a_frozen_robot_stays_put_while_the_others_keep_deploying(msn_run):
    result = msn_run(
        robots=ROBOTS, faults=[freeze(robots=[3], at=AT, duration=5)], duration=DURATION
    )
    stuck = track(result, 3, AT, AT + 5)
    assert stuck["x"].nunique() == 1 and stuck["y"].nunique() == 1
    assert track(result, 3, AT + 5, DURATION)["x"].nunique() > 1  # released, it moves again
    assert_reconnects(result, within=1)
    assert_settles(result, within=15)
    assert_no_collisions(result, min_distance=1.0)


def test_a_muted_robot_is_noticed_and_heard_again_once_its_radio_is_back(msn_scenario, msn_run):
    cfg = msn_scenario(
        robots=ROBOTS, faults=[mute(robots=[3], at=AT, duration=5)], duration=DURATION
    )
    result = msn_run(cfg)
    period = (1 + cfg.radio.jitter / 2) / cfg.radio.rate
    timeout = cfg.radio.neighbour_timeout_seconds
    assert_detected(result, 3, within=timeout + period, by="all")
    copies = result.tables["packets"]
    sent = copies.loc[copies["src"] == 3, "t_send"]
    assert not ((sent >= AT) & (sent < AT + 5)).any() and (sent >= AT + 5).any()
    # Still hearing, it keeps its neighbours, but they drop it: one-sided edges do not
    # connect, so the graph is split until it is heard again (a period after the mute).
    assert result_recovery(result).iloc[0]["disconnected"]
    assert_reconnects(result, within=5 + period + 0.5)
    assert_settles(result, within=10)


def test_a_deaf_robot_loses_every_copy_and_its_table_empties(msn_scenario, msn_run):
    cfg = msn_scenario(
        robots=ROBOTS, faults=[deaf(robots=[3], at=AT, duration=5)], duration=DURATION
    )
    result = msn_run(cfg)
    copies = result.tables["packets"]
    down = copies[(copies["dst"] == 3) & (copies["status"] == "receiver_down")]
    assert down["t_recv"].between(AT, AT + 5).all()
    assert result.summary["recovery"]["packets_lost"] == len(down) > 0
    degree = track(result, 3, AT + cfg.radio.neighbour_timeout_seconds + 0.5, AT + 4.5)["degree"]
    assert (degree == 0).all()
    assert track(result, 3, AT + 6, AT + 6)["degree"].iloc[0] > 0
    # The others still hear it, but a one-sided edge does not connect: split while deaf.
    assert result_recovery(result).iloc[0]["disconnected"]
    assert_reconnects(result, within=5 + 1)
    assert_settles(result, within=10)


def test_a_lying_robot_disturbs_the_network_and_the_range_check_limits_it(msn_scenario, msn_run):
    liar = [byzantine(robots=[3], at=AT, duration=20, mode="offset", offset=[25, 0])]
    honest = msn_run(msn_scenario(robots=ROBOTS, duration=DURATION))
    fooled = msn_run(msn_scenario(robots=ROBOTS, faults=liar, duration=DURATION))
    guarded = msn_run(
        msn_scenario(robots=ROBOTS, faults=liar, duration=DURATION, robust={"range_tolerance": 5})
    )

    def error(result):
        metrics = result.tables["metrics"]
        during = metrics[(metrics["t"] >= AT) & (metrics["t"] < AT + 20)]
        return during["mean_abs_distance_error"].mean()

    assert error(fooled) > 1.2 * error(honest)
    assert error(guarded) < 1.05 * error(honest)
    assert fooled.summary["packets_rejected"] == 0 < guarded.summary["packets_rejected"]
    # Once the lie stops (t = 30 s), the unprotected network settles back too.
    assert_converges(fooled, within=8, speed_tol=0.5)


def test_a_small_clock_jump_leaves_the_robot_in_the_network(msn_run):
    result = msn_run(
        robots=ROBOTS, faults=[clock_skew(robots=[3], at=AT, jump=0.3)], duration=DURATION
    )
    # 0.3 s is well inside the 1 s timeout: its packets still look fresh, nobody forgets it.
    assert len(detections(result)) == 0
    assert_reconnects(result, within=0)
    assert_settles(result, within=5)
    assert np.isfinite(result.summary["final_total_energy"])
