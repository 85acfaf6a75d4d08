"""Recovery metrics: known answers on hand-built tables, and a real crash that splits a chain."""

import math
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from asyncmsn.recovery import (
    episodes,
    recovery_summary,
    recovery_table,
    result_recovery,
)
from asyncmsn.simulation import run
from tests.helpers import explicit


def metrics(components, energy=None, coverage=None):
    n = len(components)
    data = dict(
        t=np.arange(n, dtype=float),
        n_components=components,
        total_energy=energy if energy is not None else np.linspace(10, 1, n),
    )
    if coverage is not None:
        data["coverage_area"] = coverage
    return pd.DataFrame(data)


def faults(*rows):
    """Rows ``(t, kind, robot, detector, event, delay)``."""
    frame = pd.DataFrame(rows, columns=["t", "kind", "robot", "detector", "event", "delay"])
    return frame.astype({"t": float, "robot": int, "detector": int, "delay": float})


def injected(t, kind="crash", *robots):
    return [(t, kind, robot, -1, "injected", math.nan) for robot in robots or (0,)]


def test_reconnection_waits_for_the_graph_to_stay_in_one_piece():
    # Split at 3, rejoined at 6, split again at 8: connected for good only from 9.
    table = recovery_table(metrics([1, 1, 1, 3, 2, 2, 1, 1, 2, 1, 1]), faults(*injected(3.0)))
    row = table.iloc[0]
    assert row["disconnected"] and row["max_components"] == 3
    assert row["reconnected"] and row["reconnected_at"] == 9.0 and row["time_to_reconnect"] == 6.0


def test_a_graph_split_at_the_end_never_reconnected_and_an_intact_one_at_once():
    split = recovery_table(metrics([1, 1, 2, 2, 1, 2]), faults(*injected(2.0))).iloc[0]
    assert not split["reconnected"] and split["reconnected_at"] is None
    intact = recovery_table(metrics([1, 1, 1, 1]), faults(*injected(1.0))).iloc[0]
    assert not intact["disconnected"] and intact["time_to_reconnect"] == 0.0


def test_a_later_fault_ends_the_window_of_an_earlier_one():
    table = recovery_table(
        metrics([1, 1, 1, 1, 1, 1, 2, 2, 1, 1]),
        faults(*injected(2.0, "crash", 4), *injected(6.0, "crash", 5)),
    )
    assert table["window_end"].tolist() == [6.0, 9.0]
    assert table["time_to_reconnect"].tolist() == [0.0, 2.0]
    assert table["robots"].tolist() == [[4], [5]]


def test_one_episode_per_injection_instant_and_kind():
    rows = faults(*injected(2.0, "crash", 1, 3), *injected(2.0, "mute", 4), *injected(5.0))
    found = episodes(rows, end=9.0)
    assert [(e.t, e.kind, e.robots) for e in found] == [
        (2.0, "crash", (1, 3)),
        (2.0, "mute", (4,)),
        (5.0, "crash", (0,)),
    ]


def test_energy_settles_when_it_never_rises_again_for_the_hold():
    energy = [10, 8, 6, 20, 30, 25, 15, 16, 10, 9, 8]
    table = metrics([1] * 11, energy=energy)
    row = recovery_table(table, faults(*injected(3.0))).iloc[0]
    # 15 at t = 6 is followed by 16 (more than 1 % above): settled from 16 at t = 7.
    assert row["energy_before"] == 6 and row["energy_peak"] == 30
    assert row["energy_settled"] and row["energy_settled_at"] == 7.0
    assert row["time_to_settle"] == 4.0
    loose = recovery_table(table, faults(*injected(3.0)), rtol=0.1).iloc[0]
    assert loose["energy_settled_at"] == 4.0  # 16 is within 10 % of 15
    strict = recovery_table(table, faults(*injected(3.0)), hold=5.0).iloc[0]
    assert not strict["energy_settled"] and strict["time_to_settle"] is None


def test_energy_still_rising_at_the_end_has_not_settled():
    rising = metrics([1] * 6, energy=[5, 4, 3, 4, 6, 9])
    row = recovery_table(rising, faults(*injected(2.0)), hold=0.0).iloc[0]
    # Only the last sample is never exceeded later; with no hold that is a (vacuous) settling.
    assert row["energy_settled_at"] == 5.0
    assert not recovery_table(rising, faults(*injected(2.0))).iloc[0]["energy_settled"]


def test_coverage_lost_and_regained_and_absent_without_the_column():
    area = [100, 100, 100, 60, 70, 90]
    row = recovery_table(metrics([1] * 6, coverage=area), faults(*injected(3.0))).iloc[0]
    assert (row["coverage_before"], row["coverage_min"], row["coverage_after"]) == (100, 60, 90)
    assert (row["coverage_lost"], row["coverage_regained"]) == (40, 30)
    bare = recovery_table(metrics([1] * 6), faults(*injected(3.0)))
    assert not {"coverage_lost", "coverage_before"} & set(bare.columns)


def packets(*rows):
    """Rows ``(t_send, t_recv, src, dst, status)``."""
    return pd.DataFrame(rows, columns=["t_send", "t_recv", "src", "dst", "status"])


def test_packets_lost_count_the_copies_the_fault_decided_in_its_interval():
    table = packets(
        (1.0, 1.0, 0, 2, "delivered"),
        (2.9, 2.9, 0, 2, "receiver_down"),  # before the fault: another cause
        (3.0, 3.0, 0, 2, "receiver_down"),
        (4.0, 4.0, 1, 2, "receiver_down"),
        (4.0, 4.0, 1, 3, "receiver_down"),  # not the fault's robot
        (4.5, math.nan, 1, 3, "blocked"),  # a status only faults give
        (5.0, 5.0, 0, 1, "lost"),
        (8.0, 8.0, 0, 2, "receiver_down"),  # after the deafness ended
    )
    rows = faults(*injected(3.0, "deaf", 2), (6.0, "deaf", 2, -1, "ended", math.nan))
    row = recovery_table(metrics([1] * 10), rows, table).iloc[0]
    assert row["active_until"] == 6.0
    assert row["packets_lost"] == 3
    assert recovery_table(metrics([1] * 10), rows).iloc[0]["packets_lost"] is None


def test_copies_that_never_arrive_count_at_their_send_time():
    nan = math.nan
    table = packets(
        (4.9, nan, 0, 1, "blocked"),  # before the burst: another fault's
        (5.0, nan, 0, 1, "blocked"),
        (5.5, nan, 1, 0, "blocked"),
        (5.6, nan, 1, 0, "lost"),  # the radio's own loss
        (5.7, 5.7, 1, 0, "delivered"),
        (6.5, nan, 1, 0, "blocked"),
    )
    rows = faults(*injected(5.0, "loss_burst", -1))
    cfg = [SimpleNamespace(kind="loss_burst", at=5.0, duration=1.0)]
    row = recovery_table(metrics([1] * 10), rows, table, cfg).iloc[0]
    assert row["robots"] == [] and row["active_until"] == 6.0
    assert row["packets_lost"] == 2


def test_durations_come_from_the_matching_scenario_entry():
    cfg = [
        SimpleNamespace(kind="mute", at=9.0, robots=[1], duration=1.0),
        SimpleNamespace(kind="mute", at=2.0, robots=[4], duration=3.0),
        SimpleNamespace(kind="mute", at=None, robots=None, duration=7.0),  # random: mtbf
    ]
    rows = faults(*injected(2.0, "mute", 4), *injected(4.0, "mute", 8))
    assert [e.active_until for e in episodes(rows, 20.0, cfg)] == [5.0, 11.0]
    assert [e.active_until for e in episodes(rows, 20.0)] == [20.0, 20.0]


def test_detections_are_matched_to_their_episode():
    rows = faults(
        *injected(2.0, "crash", 1),
        (3.1, "crash", 1, 0, "detected", 1.1),
        (3.2, "crash", 1, 2, "detected", 1.2),
        (3.3, "crash", 1, 2, "rejected", math.nan),
    )
    row = recovery_table(metrics([1] * 6), rows).iloc[0]
    assert row["detections"] == 2 and row["max_detection_delay"] == 1.2


def test_summary_section_is_empty_without_faults_and_builds_packets_only_with_them():
    def never():
        raise AssertionError("packets built without faults")

    assert recovery_summary(metrics([1, 1]), faults(), never) == {}
    area = [100, 100, 100, 60, 70, 90]
    table = metrics([1, 1, 2, 1, 1, 1], coverage=area, energy=[9, 8, 7, 6, 5, 4])
    section = recovery_summary(table, faults(*injected(2.0)), lambda: packets())["recovery"]
    assert section == dict(
        episodes=1,
        reconnected=True,
        max_time_to_reconnect=1.0,
        energy_settled=True,
        max_time_to_settle=0.0,
        max_coverage_lost=40.0,
        min_coverage_regained=30.0,
        packets_lost=0,
    )


def test_summary_times_are_none_when_some_episode_never_recovers():
    table = metrics([1, 1, 2, 1, 2, 2])
    section = recovery_summary(table, faults(*injected(1.0), *injected(3.0)))["recovery"]
    assert not section["reconnected"] and section["max_time_to_reconnect"] is None
    assert "packets_lost" not in section and "max_coverage_lost" not in section


TIMEOUT, RATE, LATENCY, JITTER = 1.0, 5.0, 0.02, 0.3


@pytest.fixture(scope="module")
def split_chain():
    # A compressed chain; the middle robot's crash cuts it in two until its neighbours forget
    # it and, no longer seeing it between them, take each other as Gabriel neighbours.
    cfg = explicit(
        [[30.0 * i, 0.0] for i in range(6)],
        seed=1,
        duration=30.0,
        radio={
            "rate": RATE,
            "jitter": JITTER,
            "range": 100.0,
            "neighbour_timeout": TIMEOUT,
            "latency": {"kind": "uniform", "low": 0.0, "high": LATENCY},
        },
        faults=[{"kind": "crash", "robots": [2], "at": 10.0}],
        logging={"packets": True, "interval": 0.1},
    )
    return run(cfg)


def test_a_crash_that_splits_a_chain_reconnects_after_the_timeout(split_chain):
    row = result_recovery(split_chain).iloc[0]
    assert row["kind"] == "crash" and row["robots"] == [2] and row["t"] == 10.0
    assert row["disconnected"] and row["max_components"] == 2 and row["reconnected"]
    # Robots 1 and 3 accept each other once both have forgotten 2: its last packet (at most a
    # period before the crash) has aged past the timeout at one of their own updates.
    period = (1 + JITTER / 2) / RATE
    assert TIMEOUT - period < row["time_to_reconnect"] <= TIMEOUT + period + LATENCY + 0.1
    metrics_table = split_chain.tables["metrics"]
    at = metrics_table.set_index("t")
    assert at.loc[row["reconnected_at"], "n_components"] == 1
    assert (metrics_table[metrics_table["t"] >= row["reconnected_at"]]["n_components"] == 1).all()
    before = metrics_table[metrics_table["t"] < 10.0]["coverage_area"].iloc[-1]
    assert row["coverage_before"] == before and row["coverage_lost"] > 0
    copies = split_chain.tables["packets"]
    missed = copies[(copies["dst"] == 2) & (copies["t_recv"] >= 10.0)]
    assert (missed["status"] == "receiver_down").all()
    assert row["packets_lost"] == len(missed) > 0
    assert row["energy_settled"] and row["time_to_settle"] < 20.0


def test_the_run_summary_carries_the_recovery_section(split_chain):
    section = split_chain.summary["recovery"]
    tables = split_chain.tables
    expected = recovery_summary(
        tables["metrics"], tables["faults"], tables["packets"], split_chain.config.faults
    )
    assert section == expected["recovery"]
    assert section["episodes"] == 1 and section["reconnected"]
