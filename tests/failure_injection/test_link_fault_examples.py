"""Faults of the channel rather than the robots: partitions, jamming, loss bursts, delays.

One example per kind, written with ``asyncmsn.testing`` as a user would; each runs a 12-robot
deployment for 40 s (well under a second).
"""

import numpy as np

from asyncmsn.recovery import result_recovery
from asyncmsn.testing import (
    assert_converges,
    assert_reconnects,
    assert_settles,
    blackout,
    latency_spike,
    loss_burst,
    partition,
)

ROBOTS, DURATION, AT = 12, 40.0, 10.0
LEFT, RIGHT = list(range(6)), list(range(6, 12))
EVERYWHERE = [-1000.0, -1000.0, 1000.0, 1000.0]


def copies_sent(result, t0, t1):
    copies = result.tables["packets"]
    return copies[(copies["t_send"] >= t0) & (copies["t_send"] < t1)]


def test_a_partition_delivers_nothing_across_and_the_halves_rejoin_after_it(msn_scenario, msn_run):
    cut = partition(groups=[LEFT, RIGHT], at=AT, duration=3)
    cfg = msn_scenario(robots=ROBOTS, faults=[cut], duration=DURATION)
    result = msn_run(cfg)
    during = copies_sent(result, AT, AT + 3)
    across = np.isin(during["src"], LEFT) != np.isin(during["dst"], LEFT)
    delivered = during["status"] == "delivered"
    assert not (across & delivered).any() and (~across & delivered).any()
    assert (during.loc[across, "status"] != "delivered").all()
    assert result.summary["recovery"]["packets_lost"] == result.summary["packets"]["blocked"]
    assert result_recovery(result)["disconnected"].all()
    # Links are back at 13 s; a robot takes a neighbour back at its first packet.
    period = (1 + cfg.radio.jitter / 2) / cfg.radio.rate
    assert_reconnects(result, within=3 + period + cfg.logging.interval)
    assert_settles(result, within=10)


def test_a_two_second_blackout_does_not_destabilise_the_network_at_2_hz(msn_run):
    result = msn_run(
        robots=ROBOTS,
        faults=[blackout(region=EVERYWHERE, at=AT, duration=2)],
        duration=DURATION,
        radio={"rate": 2.0, "neighbour_timeout": 2.0},
    )
    assert (copies_sent(result, AT, AT + 2)["status"] != "delivered").all()
    assert_reconnects(result, within=5)
    assert_settles(result, within=15)
    assert result.summary["verdict"] != "unstable"


def test_a_loss_burst_drops_most_copies_and_the_network_holds(msn_run):
    burst = loss_burst(at=AT, duration=3, loss=0.8)
    result = msn_run(robots=ROBOTS, faults=[burst], duration=DURATION)
    during = copies_sent(result, AT, AT + 3)
    in_range = during[during["status"] != "out_of_range"]
    assert 0.7 < (in_range["status"] != "delivered").mean() < 0.95
    assert_reconnects(result, within=5)
    assert_settles(result, within=10)


def test_a_latency_spike_delays_copies_and_the_network_settles_after_it(msn_run):
    spike = latency_spike(at=AT, duration=3, delay=0.5)
    result = msn_run(robots=ROBOTS, faults=[spike], duration=DURATION)
    delivered = copies_sent(result, AT, AT + 3).query("status == 'delivered'")
    delay = delivered["t_recv"] - delivered["t_send"]
    assert delay.between(0.5, 0.52 + 1e-9).all()
    assert_reconnects(result, within=1)
    assert_converges(result, within=15, speed_tol=0.5)
