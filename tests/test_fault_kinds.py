"""Each fault kind's exact effect on the tables (issue: failure injection)."""

import numpy as np
import pytest

from asyncmsn.simulation import Simulation, run
from tests.helpers import explicit, scenario

# Six robots on a line 20 m apart, all in range of each other; 10 Hz synchronous beacons.
LINE = [[20.0 * i, 0.0] for i in range(6)]
AT, FOR = 2.0, 1.5


def static(*faults, controller=False, duration=5.0, **sections):
    return explicit(
        LINE,
        controller={"enabled": controller},
        radio={"rate": 10.0, "range": 150.0, "jitter": 0.0, "latency": 0.001,
               "neighbour_timeout": 0.5},
        logging={"packets": True, "interval": 0.1},
        faults=list(faults),
        duration=duration,
        **sections,
    )  # fmt: skip


def sends(packets, src):
    return np.unique(packets.loc[packets["src"] == src, "t_send"].to_numpy())


def window(times, start=AT, stop=AT + FOR):
    return times[(times >= start - 1e-9) & (times < stop - 1e-9)]


def events(result):
    faults = result.tables["faults"]
    return list(zip(faults["t"], faults["event"], faults["robot"], strict=True))


def test_mute_stops_packets_at_the_instant_and_resumes_at_the_end():
    # The controller runs so that robots update and forget the silent one.
    result = run(
        static({"kind": "mute", "robots": [2], "at": AT, "duration": FOR}, controller=True)
    )
    times = sends(result.tables["packets"], 2)
    assert len(window(times)) == 0
    assert times[times < AT].max() == pytest.approx(AT - 0.1)
    assert times[times >= AT].min() == pytest.approx(AT + FOR)
    assert (AT, "injected", 2) in events(result) and (AT + FOR, "ended", 2) in events(result)
    assert result.summary["muted_beacons"] == 15
    # Everybody else forgot robot 2 through the timeout (0.5 s).
    detected = result.tables["faults"].query("event == 'detected'")
    assert sorted(detected["detector"]) == [0, 1, 3, 4, 5]
    # The last packet left 0.1 s before the mute; it is forgotten at the first update after
    # it is older than the timeout, which the others' beacons bring within a period.
    assert ((detected["age"] > 0.5) & (detected["age"] <= 0.5 + 0.1 + 0.001)).all()
    np.testing.assert_allclose(detected["delay"], detected["age"] - 0.1, atol=1e-9)


def test_deaf_robot_receives_nothing_and_its_table_ages():
    sim = Simulation(static({"kind": "deaf", "robots": [3], "at": AT, "duration": FOR}))
    sim.env.run(until=AT + 0.4)
    sim.channel.flush(sim.env.now)
    stamps = sim.fleet.tables.data_of(3)[:, 0]
    assert stamps.max() < AT
    assert sim.fleet.tables.data_of(0)[:, 0].max() >= AT + 0.3 - 1e-9
    result = sim.run()
    packets = result.tables["packets"]
    to_3 = packets[(packets["dst"] == 3) & (packets["src"] != 3)]
    inside = to_3[(to_3["t_send"] >= AT) & (to_3["t_recv"] < AT + FOR)]
    assert len(inside) and (inside["status"] == "receiver_down").all()
    assert (to_3[to_3["t_send"] >= AT + FOR]["status"] == "delivered").all()
    # It still transmits.
    assert len(window(sends(packets, 3))) == 15


def test_frozen_robot_stays_put_but_keeps_beaconing():
    cfg = static({"kind": "freeze", "robots": [0], "at": AT, "duration": FOR}, controller=True)
    result = run(cfg)
    states = result.tables["states"]
    robot = states[states["robot"] == 0]
    frozen = robot[(robot["t"] >= AT) & (robot["t"] <= AT + FOR)]
    assert frozen["x"].nunique() == 1 and (frozen[["vx", "vy", "ux", "uy"]] == 0).all().all()
    assert robot[robot["t"] > AT + FOR + 0.3]["x"].nunique() > 1  # moves again afterwards
    assert robot[robot["t"] < AT]["x"].nunique() > 1
    assert len(window(sends(result.tables["packets"], 0))) == 15


def test_reboot_goes_silent_then_restarts_with_an_empty_table():
    cfg = static({"kind": "reboot", "robots": [4], "at": AT, "duration": FOR}, controller=True)
    sim = Simulation(cfg)
    sim.env.run(until=AT + FOR)  # the engine stops before the restart at this instant
    assert not sim.kin.alive[4] and sim.fleet.tables.size[4] > 0
    sim.env.run(until=AT + FOR + 1e-6)
    assert sim.kin.alive[4] and sim.fleet.tables.size[4] == 0
    result = sim.run()
    times = sends(result.tables["packets"], 4)
    assert len(window(times)) == 0 and times[times >= AT].min() == pytest.approx(AT + FOR)
    assert (AT + FOR, "ended", 4) in events(result)
    # Its sequence numbers keep increasing, so receivers take the new packets.
    assert result.tables["states"].query("robot == 4 and t > @AT + @FOR + 0.5")["degree"].min() > 0


def test_byzantine_offset_reaches_the_tables_and_the_range_check_rejects_it():
    fault = {"kind": "byzantine", "robots": [1], "at": AT, "mode": "offset", "offset": [7.0, -3.0]}
    sim = Simulation(static(fault))
    sim.env.run(until=AT + 0.55)
    sim.channel.flush(sim.env.now)
    np.testing.assert_allclose(sim.fleet.tables.get(0, 1)[1:3], [20.0 + 7.0, -3.0])
    guarded = Simulation(static(fault, controller=True, robust={"range_tolerance": 2.0}))
    result = guarded.run()
    rejected = result.tables["faults"].query("event == 'rejected'")
    assert len(rejected) and (rejected["robot"] == 1).all() and (rejected["t"] >= AT).all()
    assert set(rejected["detector"]) == {0, 2, 3, 4, 5}
    assert result.summary["packets_rejected"] == len(rejected)
    assert guarded.fleet.tables.get(0, 1) is None  # the last true row timed out


def test_byzantine_frozen_and_noise_modes():
    frozen = Simulation(static({"kind": "byzantine", "robots": [5], "at": AT, "mode": "frozen"},
                               controller=True, duration=8.0))  # fmt: skip
    frozen.env.run(until=7.9)
    frozen.channel.flush(7.9)
    row = frozen.fleet.tables.get(0, 5)
    truth = frozen.kin.position_of(5, 7.9)
    assert row[3] == row[4] == 0.0 and np.hypot(row[1] - truth[0], row[2] - truth[1]) > 1.0
    noisy = Simulation(static({"kind": "byzantine", "robots": [5], "at": 0.0, "mode": "noise",
                               "noise": 3.0}, duration=20.0))  # fmt: skip
    errors = []
    original = noisy.channel.broadcast

    def spy(packet):
        if packet.src == 5:
            errors.append(packet.x - 100.0)
        original(packet)

    noisy.channel.broadcast = spy
    noisy.run()
    assert np.std(errors) == pytest.approx(3.0, rel=0.15)


def test_clock_skew_shifts_the_stamps_and_the_computed_ages():
    sim = Simulation(static({"kind": "clock_skew", "robots": [2], "at": AT, "jump": 0.3}))
    sim.env.run(until=AT + 0.05)
    sim.channel.flush(sim.env.now)
    assert sim.fleet.tables.get(0, 2)[0] == pytest.approx(AT + 0.3)
    assert sim.fleet.local_time(2, AT + 0.05) == pytest.approx(AT + 0.05 + 0.3)


def test_partition_delivers_nothing_across_and_everything_within():
    fault = {"kind": "partition", "groups": [[0, 1, 2], [3, 4, 5]], "at": AT, "duration": FOR}
    packets = run(static(fault)).tables["packets"]
    during = packets[(packets["t_send"] >= AT) & (packets["t_send"] < AT + FOR - 1e-9)]
    across = (during["src"] < 3) != (during["dst"] < 3)
    assert (during[across]["status"] == "blocked").all() and across.any()
    assert (during[~across]["status"] == "delivered").all()
    after = packets[packets["t_send"] >= AT + FOR]
    assert (after["status"] == "delivered").all()


def test_blackout_region_gets_nothing_inside():
    fault = {"kind": "blackout", "region": [30.0, -5.0, 70.0, 5.0], "at": AT, "duration": FOR}
    packets = run(static(fault)).tables["packets"]
    during = packets[(packets["t_send"] >= AT) & (packets["t_send"] < AT + FOR - 1e-9)]
    inside = during["dst"].isin([2, 3])  # x = 40, 60
    assert (during[inside]["status"] == "blocked").all()
    assert (during[~inside]["status"] == "delivered").all()


def test_loss_burst_drops_its_fraction_of_copies():
    fault = {"kind": "loss_burst", "at": 1.0, "duration": 30.0, "loss": 0.3}
    packets = run(static(fault, duration=32.0)).tables["packets"]
    during = packets[(packets["t_send"] >= 1.0) & (packets["t_send"] < 31.0 - 1e-9)]
    m = len(during)
    blocked = int((during["status"] == "blocked").sum())
    assert abs(blocked - 0.3 * m) <= 4 * np.sqrt(m * 0.3 * 0.7)


def test_latency_spike_adds_its_delay_to_copies_sent_during_it():
    fault = {"kind": "latency_spike", "at": AT, "duration": FOR, "delay": 0.25}
    packets = run(static(fault)).tables["packets"]
    delivered = packets[packets["status"] == "delivered"]
    delay = delivered["t_recv"] - delivered["t_send"]
    spiked = (delivered["t_send"] >= AT) & (delivered["t_send"] < AT + FOR - 1e-9)
    np.testing.assert_allclose(delay[spiked], 0.251, atol=1e-9)
    np.testing.assert_allclose(delay[~spiked], 0.001, atol=1e-9)


def test_random_targets_and_times_are_seeded():
    cfg = scenario(
        robots={"count": 20},
        faults=[{"kind": "crash", "fraction": 0.25, "mtbf": 5.0}],
        duration=100.0,
        radio={"rate": 2.0},
        controller={"enabled": False},
    )
    a = run(cfg).tables["faults"].query("event == 'injected'")
    b = run(cfg).tables["faults"].query("event == 'injected'")
    assert len(a) == 5 and a["t"].nunique() == 5
    assert a[["t", "robot"]].equals(b[["t", "robot"]])
    other = run(cfg.model_copy(update={"seed": 9})).tables["faults"].query("event == 'injected'")
    assert (
        not a[["t", "robot"]]
        .reset_index(drop=True)
        .equals(other[["t", "robot"]].reset_index(drop=True))
    )


def test_region_faults_strike_the_robots_inside_at_that_time():
    fault = {"kind": "crash", "region": [-1.0, -1.0, 45.0, 1.0], "at": AT}
    injected = run(static(fault)).tables["faults"].query("event == 'injected'")
    assert sorted(injected["robot"]) == [0, 1, 2]


@pytest.mark.parametrize(
    "fault, key",
    [
        ({"kind": "mute", "robots": [1]}, "faults.0.at"),
        ({"kind": "mute", "robots": [1], "fraction": 0.5, "at": 1}, "faults.0.robots"),
        ({"kind": "partition", "groups": [[1, 2], [2, 3]], "at": 1}, "faults.0.groups"),
        ({"kind": "partition", "groups": [[1], [9]], "at": 1}, "faults.0.groups"),
        ({"kind": "mute", "region": [0, 0, 1, 1], "mtbf": 3}, "faults.0.region"),
        ({"kind": "reboot", "robots": [1], "at": 1}, "faults.0.reboot.duration"),
    ],
)
def test_bad_schedules_name_the_key(fault, key):
    from asyncmsn.config.loader import ConfigError, load_config

    with pytest.raises(ConfigError) as info:
        load_config(None, [f"faults=[{_flow(fault)}]", "robots.count=5", "duration=10"])
    assert key.replace(".reboot", "") in str(info.value)


def _flow(mapping: dict) -> str:
    import json

    return json.dumps(mapping)


def test_faults_reach_robots_as_interrupts_with_the_fault_as_cause():
    cfg = static(
        {"kind": "mute", "robots": [2], "at": AT, "duration": FOR},
        {"kind": "crash", "robots": [4], "at": AT},
    )
    sim = Simulation(cfg)
    causes = {}
    for robot_id in (2, 4):
        process = sim.robots[robot_id].process
        original = process.interrupt

        def spy(cause, original=original, robot_id=robot_id):
            causes.setdefault(robot_id, []).append((sim.env.now, cause))
            original(cause)

        process.interrupt = spy
    sim.run()
    (t0, begins), (t1, ends) = causes[2]
    assert (t0, t1) == (AT, AT + FOR)
    assert begins.fault.kind == ends.fault.kind == "mute" and begins.begins and not ends.begins
    ((t, crash),) = causes[4]
    assert t == AT and crash.kind == "crash"
    assert not sim.robots[4].process.is_alive and sim.robots[2].process.is_alive


@pytest.mark.parametrize(
    "faults, key, words",
    [
        (
            [{"kind": "crash", "robots": [1], "at": 2}, {"kind": "mute", "robots": [1], "at": 3}],
            "faults.1.at",
            "crashed for good",
        ),
        (
            [
                {"kind": "mute", "robots": [1], "at": 3},
                {"kind": "crash", "robots": [0, 1], "at": 2},
            ],
            "faults.0.at",
            "crash for good",
        ),
        (
            [
                {"kind": "mute", "robots": [1, 2], "at": 1, "duration": 3},
                {"kind": "mute", "robots": [2], "at": 2},
            ],
            "faults.1.at",
            "already under mute",
        ),
    ],
)
def test_contradictory_schedules_are_config_errors(faults, key, words):
    from asyncmsn.config.loader import ConfigError, load_config

    with pytest.raises(ConfigError) as info:
        load_config(None, [f"faults={_flow(faults)}", "robots.count=5", "duration=10"])
    assert key in str(info.value) and words in str(info.value)


def test_compatible_schedules_pass():
    scenario(
        robots={"count": 5},
        duration=10.0,
        faults=[
            {"kind": "mute", "robots": [1, 2], "at": 1, "duration": 1},
            {"kind": "mute", "robots": [2], "at": 2},
            {"kind": "deaf", "robots": [1], "at": 1.5, "duration": 1},
            {"kind": "crash", "robots": [3], "at": 5},
        ],
    )


def test_clock_drift_change_changes_the_beacon_rate_from_then_on():
    fault = {"kind": "clock_skew", "robots": [1], "at": 1.0, "drift": 100_000.0}  # +10 %
    times = sends(run(static(fault, duration=21.0)).tables["packets"], 1)
    before, after = np.diff(times[times <= 1.0]), np.diff(times[times >= 1.2])
    np.testing.assert_allclose(before, 0.1, rtol=1e-9)
    np.testing.assert_allclose(after, 0.1 / 1.1, rtol=1e-9)
