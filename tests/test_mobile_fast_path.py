"""The controlled robots' compiled calendar (``robot.mobile``) against a process per robot.

Every table and the summary, bit for bit, against the process path (a SimPy process per
robot, the channel's wakes delivering copies through ``Fleet.receive_batch``): on holonomic
fleets it covers, and on those it does not (unicycles, walls and obstacles), which must run
the process path untouched; and with faults that hand the robots over to processes mid-run.
"""

import json

import pytest

import asyncmsn.recording.recorder as recorder_module
import asyncmsn.simulation as simulation_module
from asyncmsn.recording import columns
from asyncmsn.recording.columns import ColumnLog
from asyncmsn.robot.mobile import MobileBeacons
from asyncmsn.simulation import Simulation
from tests.helpers import scenario
from tests.test_fast_paths import FAULTS as BEACON_FAULTS


def run_with(cfg, monkeypatch, calendar=True):
    """``(simulation, the robots' calendar at the start or None, result)``."""
    with monkeypatch.context() as patch:
        if not calendar:
            patch.setattr(simulation_module, "beacon_calendar", lambda *args: None)
        sim = Simulation(cfg)
    return sim, sim.robots[0]._beacons, sim.run()


def assert_same(a, b):
    assert json.dumps(a.summary, sort_keys=True) == json.dumps(b.summary, sort_keys=True)
    assert a.tables.keys() == b.tables.keys()
    for name, table in a.tables.items():
        assert table.equals(b.tables[name]), name


def mobile_cfg(faults=(), robots=None, radio=None, **sections):
    settings = dict(rate=10.0, range=60.0, jitter=0.2, loss=0.1, neighbour_timeout=0.35)
    settings["latency"] = {"kind": "uniform", "low": 0.0005, "high": 0.004}
    settings.update(radio or {})
    fleet = {"count": 40, "placement": {"kind": "uniform", "box": [0, 0, 170, 170]}}
    fleet.update(robots or {})
    controller = dict(enabled=True, k=0.25, c=40.0, kv=1.0, update="on_receive")
    controller.update(sections.pop("controller", {}))
    return scenario(
        seed=5,
        robots=fleet,
        controller=controller,
        neighbourhood=sections.pop("neighbourhood", {"kind": "pdt"}),
        radio=settings,
        faults=list(faults),
        logging=sections.pop("logging", {"interval": 0.25}),
        duration=sections.pop("duration", 4.0),
        **sections,
    )


COVERED = {
    "plain": mobile_cfg(),
    # Tables grow past their first capacity; the topology log fills chunks of 4, then 64 rows.
    "dense": mobile_cfg(robots={"placement": {"box": [0, 0, 50, 50]}}),
    "synchronous": mobile_cfg(radio={"jitter": 0.0, "latency": 0.001}),
    "constant-lossless": mobile_cfg(radio={"latency": 0.002, "loss": 0.0}),
    "zero-latency": mobile_cfg(radio={"latency": 0.0}),
    "drifting-clocks": mobile_cfg(robots={"clock": {"offset_std": 0.05, "drift_std": 200.0}}),
    "pdt_knn": mobile_cfg(neighbourhood={"kind": "pdt_knn", "knn": 3, "consistency": "none"}),
    "predict-hold": mobile_cfg(controller={"hold": "predict", "control_rate": 20.0}),
    "no-topology-log": mobile_cfg(logging={"interval": 0.1, "topology": False}),
    # Its 16 000 rows outgrow the log's first chunk (4096 rows).
    "packet-log": mobile_cfg(logging={"interval": 0.25, "packets": True}),
}  # fmt: skip

NOT_COVERED = {
    "unicycle": mobile_cfg(robots={"dynamics": "unicycle"}, duration=2.0),
    "mutual-consistency": mobile_cfg(neighbourhood={"kind": "pdt_knn", "knn": 3}, duration=2.0),
    "csma": mobile_cfg(radio={"mac": {"kind": "csma"}}, duration=2.0),
    "walls-and-obstacles": mobile_cfg(
        duration=2.0,
        world={
            "arena": [0, 0, 150, 150],
            "obstacles": [{"kind": "disc", "centre": [75, 75], "radius": 12}],
            "sensing_range": 30.0,
        },
    ),
}


@pytest.mark.parametrize("cfg", COVERED.values(), ids=COVERED.keys())
def test_mobile_calendar_equals_a_process_per_robot(cfg, monkeypatch):
    monkeypatch.setattr(recorder_module, "ColumnLog", lambda width: ColumnLog(width, 4))
    monkeypatch.setattr(columns, "CHUNK", 64)
    sim, beacons, fast = run_with(cfg, monkeypatch)
    assert isinstance(beacons, MobileBeacons) and beacons.active  # it ran them to the end
    assert all(robot.in_calendar for robot in sim.robots)
    slow_sim, none, slow = run_with(cfg, monkeypatch, calendar=False)
    assert none is None
    assert fast.summary["control_updates"] > 2000
    assert fast.summary["topology_events"] > 50
    assert_same(fast, slow)
    assert [r.seq for r in sim.robots] == [r.seq for r in slow_sim.robots]
    if cfg is COVERED["dense"]:  # the compiled calls asked for room, and got it
        assert sim.fleet.tables.capacity > 16 and len(sim.recorder.topology_log._full) > 2
    if cfg is COVERED["packet-log"]:
        assert len(fast.tables["packets"]) > 4096 and sim.channel.log._full


@pytest.mark.parametrize("cfg", NOT_COVERED.values(), ids=NOT_COVERED.keys())
def test_mobile_calendar_leaves_uncovered_fleets_to_the_process_path(cfg, monkeypatch):
    sim, beacons, fast = run_with(cfg, monkeypatch)
    assert not isinstance(beacons, MobileBeacons)
    assert all(not robot.in_calendar for robot in sim.robots)
    *_, slow = run_with(cfg, monkeypatch, calendar=False)
    assert fast.summary["control_updates"] > 1000
    assert_same(fast, slow)


# test_fast_paths' faults (a fleet of 40 there and here), and a stuck actuator.
FAULTS = {
    name: BEACON_FAULTS[name]
    for name in ("crash", "mute", "byzantine", "reboot", "clock_skew", "partition", "crash_mtbf")
}
FAULTS["freeze"] = [{"kind": "freeze", "robots": [0], "at": 1.0, "duration": 1.0}]


@pytest.mark.parametrize("faults", FAULTS.values(), ids=FAULTS.keys())
def test_mobile_calendar_hands_over_to_processes_exactly(faults, monkeypatch):
    """A fault mid-run hands every robot a process and the copies to the channel's wakes."""
    sim, beacons, fast = run_with(mobile_cfg(faults), monkeypatch)
    assert isinstance(beacons, MobileBeacons) and not beacons.active
    assert not any(robot.in_calendar for robot in sim.robots)
    *_, slow = run_with(mobile_cfg(faults), monkeypatch, calendar=False)
    assert_same(fast, slow)
    assert len(fast.tables["faults"]) > 0


def test_a_latency_spike_stays_in_the_calendar(monkeypatch):
    """The spike's extra delay is read at every call: the calendar keeps the robots."""
    faults = [{"kind": "latency_spike", "at": 1.0, "duration": 0.5, "delay": 0.05}]
    sim, beacons, fast = run_with(mobile_cfg(faults), monkeypatch)
    assert beacons.active and all(robot.in_calendar for robot in sim.robots)
    *_, slow = run_with(mobile_cfg(faults), monkeypatch, calendar=False)
    assert_same(fast, slow)


def test_stale_neighbours_are_reported_at_their_own_times(monkeypatch):
    """Drops noted in compiled calls reach ``Fleet.on_drop`` after them, in order, each timed."""
    cfg = mobile_cfg(duration=3.0, radio={"neighbour_timeout": 0.25, "loss": 0.3})
    heard = {}
    for calendar in (True, False):
        with monkeypatch.context() as patch:
            if not calendar:
                patch.setattr(simulation_module, "beacon_calendar", lambda *args: None)
            sim = Simulation(cfg)
        calls = heard[calendar] = []
        sim.fleet.on_drop = lambda *call, calls=calls: calls.append(call)
        sim.run()
    assert len(heard[True]) > 100
    assert heard[True] == heard[False]


def test_robots_asked_for_their_process_before_the_start_all_leave_in_turn(monkeypatch):
    """Asking one robot's process before t = 0 hands every robot its own, started in turn."""
    cfg = mobile_cfg(radio={"jitter": 0.0, "latency": 0.001})  # same-instant beacons
    with monkeypatch.context():
        sim = Simulation(cfg)
    beacons = sim.robots[0]._beacons
    assert sim.robots[7].process.is_alive
    assert not beacons.active and not any(robot.in_calendar for robot in sim.robots)
    fast = sim.run()
    *_, slow = run_with(cfg, monkeypatch, calendar=False)
    assert_same(fast, slow)
