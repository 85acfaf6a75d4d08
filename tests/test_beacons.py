"""Robot clocks (offset, drift) and event-triggered beaconing."""

import itertools

import numpy as np
import pytest

from asyncmsn.simulation import Simulation, run
from tests.helpers import explicit, scenario


def static_pair(clock=None, rate=5.0, timeout=2.0, trigger=None, **sections):
    radio = {"rate": rate, "jitter": 0.0, "latency": 0.0, "neighbour_timeout": timeout}
    return explicit(
        [[0.0, 0.0], [30.0, 0.0]],
        robots={"clock": clock or {}},
        controller={"enabled": False},
        radio=radio | ({"trigger": trigger} if trigger else {}),
        **sections,
    )


@pytest.mark.parametrize(
    "offset, drift_ppm", [(0.0, 0.0), (0.3, 0.0), (0.0, 2000.0), (-0.1, -500.0)]
)
def test_receiver_clock_changes_computed_ages_by_offset_plus_drift(offset, drift_ppm):
    # Robot 0 (the receiver) has the odd clock; robot 1 is ideal and beacons at k / 5 s.
    sim = Simulation(static_pair({"offsets": [offset, 0.0], "drifts": [drift_ppm, 0.0]}))
    t = 10.05
    sim.env.run(until=t)
    sim.channel.flush(t)
    stamp = sim.fleet.tables.get(0, 1)[0]
    true_send = round(t * 5) / 5  # the ideal sender's last beacon, 10.0 s
    assert stamp == pytest.approx(true_send, abs=1e-9)
    computed = sim.table_ages(t) if offset == 0 else None
    expected = offset + (1 + drift_ppm * 1e-6) * t - true_send
    ages = sim.fleet.tables.ages(sim.fleet.clock[:, 0] + sim.fleet.clock[:, 1] * t, np.array([0]))
    assert ages[0] == pytest.approx(expected, abs=1e-9)
    assert ages[0] - (t - true_send) == pytest.approx(offset + drift_ppm * 1e-6 * t, abs=1e-9)
    if computed is not None:
        assert computed.min() == pytest.approx(min(expected, t - true_send), abs=1e-9)


def test_sender_clock_offset_shifts_its_stamps():
    sim = Simulation(static_pair({"offsets": [0.0, 0.25]}))
    sim.env.run(until=1.01)
    sim.channel.flush(1.01)
    assert sim.fleet.tables.get(0, 1)[0] == pytest.approx(1.0 + 0.25)


def test_clock_ahead_by_more_than_the_timeout_sees_every_entry_stale():
    # Robot 0's clock runs 3 s ahead: every packet it hears looks 3 s old, past the 2 s
    # timeout, so it never keeps a neighbour; robot 1 (ideal) does. Controller on, dt-free.
    cfg = explicit(
        [[0.0, 0.0], [40.0, 0.0]],
        robots={"clock": {"offsets": [3.0, 0.0]}},
        neighbourhood={"kind": "pdt"},
        radio={"rate": 5.0, "jitter": 0.0, "neighbour_timeout": 2.0},
        duration=3.0,
    )
    sim = Simulation(cfg)
    sim.run()
    assert sim.fleet.degrees.tolist() == [0, 1]


def test_drifting_clock_beacons_at_its_own_rate():
    drift = 50_000.0  # 5 %: large, so the count difference is unmistakable
    cfg = static_pair({"drifts": [drift, 0.0]}, rate=10.0, duration=20.0, logging={"packets": True})
    packets = run(cfg).tables["packets"]
    sent = packets.drop_duplicates(["src", "t_send"]).groupby("src").size()
    assert sent[1] == 200
    assert sent[0] == pytest.approx(200 * (1 + drift * 1e-6), abs=1)


def test_random_clocks_are_drawn_from_their_own_stream():
    cfg = scenario(robots={"count": 30, "clock": {"offset_std": 0.01, "drift_std": 20.0}})
    a, b = Simulation(cfg).fleet.clock, Simulation(cfg).fleet.clock
    np.testing.assert_array_equal(a, b)
    assert np.std(a[:, 0]) == pytest.approx(0.01, rel=0.5)
    assert np.std((a[:, 1] - 1) * 1e6) == pytest.approx(20.0, rel=0.5)
    other = Simulation(cfg.model_copy(update={"seed": 1})).fleet.clock
    assert not np.array_equal(a, other)
    # The clock stream is separate: placement does not change with the clock settings.
    ideal = Simulation(scenario(robots={"count": 30})).initial_positions
    np.testing.assert_array_equal(Simulation(cfg).initial_positions, ideal)


# --- event-triggered beaconing ------------------------------------------------------------


def send_times(packets, src: int) -> np.ndarray:
    return np.unique(packets.loc[packets["src"] == src, "t_send"].to_numpy())


def test_static_robots_beacon_only_at_the_maximum_interval():
    period, max_interval = 0.1, 1.0
    cfg = static_pair(
        rate=1 / period,
        duration=10.0,
        logging={"packets": True},
        trigger={"distance": 1.0, "max_interval": max_interval},
    )
    result = run(cfg)
    summary = result.summary
    for src in (0, 1):
        times = send_times(result.tables["packets"], src)
        assert times[0] == 0.0
        gaps = np.diff(times)
        assert np.all(gaps >= max_interval - 1e-9) and np.all(gaps <= max_interval + period + 1e-9)
    always = run(static_pair(rate=1 / period, duration=10.0)).summary
    assert summary["broadcasts"] + summary["beacons_suppressed"] == always["broadcasts"]
    assert summary["broadcasts"] <= 2 * 11


def test_moving_robots_beacon_when_they_have_moved_enough():
    delta, max_interval = 2.0, 5.0
    cfg = scenario(
        robots={"count": 8, "placement": {"kind": "uniform", "box": [0, 0, 30, 30]}},
        radio={"rate": 20.0, "trigger": {"distance": delta, "max_interval": max_interval}},
        duration=15.0,
        logging={"packets": True, "interval": 0.05},
    )
    result = run(cfg)
    packets, states = result.tables["packets"], result.tables["states"]
    assert result.summary["beacons_suppressed"] > 0 and result.summary["broadcasts"] > 8
    sent = packets.drop_duplicates(["src", "t_send"])
    for src, rows in sent.groupby("src"):
        times = rows["t_send"].to_numpy()
        track = states[states["robot"] == src].set_index("t")[["x", "y"]]
        # Every send after the first had a reason: enough motion or enough silence.
        for before, after in itertools.pairwise(times):
            if after - before >= max_interval - 1e-9:
                continue
            here = (
                np.interp(after, track.index, track["x"]),
                np.interp(after, track.index, track["y"]),
            )
            there = (
                np.interp(before, track.index, track["x"]),
                np.interp(before, track.index, track["y"]),
            )
            assert np.hypot(here[0] - there[0], here[1] - there[1]) > delta - 0.05
