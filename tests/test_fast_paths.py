"""Each compiled fast path gives bit for bit the results of the path it stands in for.

The beacon calendar (``robot.beacons``) against a SimPy process per robot; the compiled
broadcast (``radio.compiled``) against the generic one; copies taken in batches ahead of their
instants (``Fleet.receive_batch``) against one engine instant at a time; early flushes of
deferred copies against flushes by readers only; the radio calendar (``radio.calendar``, and
with it every path that uses SimPy's internals, ``asyncmsn.engine``) against an engine event
per arrival scheduled through SimPy's public API.
"""

import json

import numpy as np
import pytest

import asyncmsn.simulation as simulation_module
from asyncmsn import engine
from asyncmsn.radio.draws import BackoffBlock
from asyncmsn.simulation import Simulation
from tests.helpers import scenario


def run_with(
    cfg,
    monkeypatch,
    beacons=True,
    broadcast=True,
    batch=True,
    many=True,
    early_flush=None,
    engine_keys=True,
):
    with monkeypatch.context() as patch:
        if not beacons:
            patch.setattr(simulation_module, "beacon_calendar", lambda *args: None)
        if not engine_keys:
            # As if SimPy kept its queue and ids to itself: no calendar, no fast path on it.
            patch.setattr(engine, "has_keys", lambda env: False)
        sim = Simulation(cfg)
    if not broadcast:
        sim.channel._fast = None
    if not batch:
        sim.channel._sink_batch = None
    if not many:
        sim.channel._sink_many = None
    if early_flush is not None:
        sim.channel.early_flush = early_flush
    return sim, sim.run()


def assert_same(a, b):
    assert json.dumps(a.summary, sort_keys=True) == json.dumps(b.summary, sort_keys=True)
    for name, table in a.tables.items():
        assert table.equals(b.tables[name]), name


def static(faults=(), duration=3.0, clock=None, **radio):
    settings = dict(rate=10.0, range=80.0, jitter=0.3, loss=0.2, neighbour_timeout=0.5)
    settings.update(radio)
    settings.setdefault("latency", {"kind": "uniform", "high": 0.01})
    robots = {"count": 40, "placement": {"kind": "uniform", "box": [0, 0, 250, 250]}}
    if clock is not None:
        robots["clock"] = clock
    return scenario(
        seed=3,
        robots=robots,
        controller={"enabled": False},
        radio=settings,
        faults=list(faults),
        logging={"interval": 0.25},
        duration=duration,
    )


RADIOS = {
    "uniform": {},
    "constant": {"latency": 0.002, "loss": 0.0},
    "synchronous": {"jitter": 0.0, "latency": 0.001},  # every robot beacons at the same instants
    "zero-latency": {"latency": 0.0},
}


@pytest.mark.parametrize("radio", RADIOS.values(), ids=RADIOS.keys())
def test_beacon_calendar_equals_a_process_per_robot(radio, monkeypatch):
    sim, fast = run_with(static(**radio), monkeypatch)
    assert sim.robots[0].in_calendar  # the calendar ran them all
    _, slow = run_with(static(**radio), monkeypatch, beacons=False)
    assert fast.summary["broadcasts"] > 1000
    assert_same(fast, slow)
    assert [r.seq for r in sim.robots] == [int(s) for s in sim.robots[0]._beacons.seq]


def test_beacon_calendar_with_drifting_clocks(monkeypatch):
    cfg = static(clock={"offset_std": 0.05, "drift_std": 200.0})
    _, fast = run_with(cfg, monkeypatch)
    _, slow = run_with(cfg, monkeypatch, beacons=False)
    assert_same(fast, slow)


def test_robots_asked_for_their_process_before_the_start_keep_their_turn(monkeypatch):
    cfg = static(jitter=0.0)  # synchronous: the order of same-instant beacons shows
    with monkeypatch.context():
        sim = Simulation(cfg)
    for i in (0, 7, 39):
        assert sim.robots[i].process.is_alive and not sim.robots[i].in_calendar
    fast = sim.run()
    _, slow = run_with(cfg, monkeypatch, beacons=False)
    assert_same(fast, slow)


FAULTS = {
    "crash": [{"kind": "crash", "robots": [3, 17], "at": 1.05}],
    "mute": [{"kind": "mute", "robots": [5], "at": 0.5, "duration": 1.0}],
    "deaf": [{"kind": "deaf", "robots": [8, 9], "at": 0.7, "duration": 1.2}],
    "reboot": [{"kind": "reboot", "robots": [2], "at": 1.0, "duration": 0.5}],
    "byzantine": [{"kind": "byzantine", "robots": [1], "at": 0.4, "mode": "offset",
                   "offset": [7.0, -3.0]}],
    "clock_skew": [{"kind": "clock_skew", "robots": [4], "at": 0.9, "jump": 0.3}],
    "partition": [{"kind": "partition", "groups": [list(range(20)), list(range(20, 40))],
                   "at": 1.2, "duration": 0.6}],
    "latency_spike": [{"kind": "latency_spike", "at": 1.0, "duration": 0.5, "delay": 0.05}],
    "crash_mtbf": [{"kind": "crash", "fraction": 0.25, "mtbf": 2.0}],
}  # fmt: skip


@pytest.mark.parametrize("faults", FAULTS.values(), ids=FAULTS.keys())
def test_robots_leave_the_calendar_for_faults_exactly(faults, monkeypatch):
    """A fault hands its robots (or, for link faults, every robot) a process mid-run."""
    _, fast = run_with(static(faults), monkeypatch)
    _, slow = run_with(static(faults), monkeypatch, beacons=False)
    assert_same(fast, slow)
    assert len(fast.tables["faults"]) > 0


@pytest.mark.parametrize("faults", ["crash", "deaf", "reboot"])
def test_deferred_copies_applied_together_equal_one_instant_at_a_time(faults, monkeypatch):
    """With robots not listening, the copies to them end as receiver_down either way."""
    _, fast = run_with(static(FAULTS[faults]), monkeypatch)
    _, slow = run_with(static(FAULTS[faults]), monkeypatch, many=False)
    assert fast.summary["packets"]["receiver_down"] > 0
    assert_same(fast, slow)


@pytest.mark.parametrize("radio", RADIOS.values(), ids=RADIOS.keys())
def test_early_flushes_apply_deferred_copies_in_the_same_order(radio, monkeypatch):
    for beacons in (True, False):
        _, early = run_with(static(**radio), monkeypatch, beacons=beacons, early_flush=25)
        _, late = run_with(static(**radio), monkeypatch, beacons=beacons)
        assert_same(early, late)


def mobile(faults=(), **controller):
    settings = dict(enabled=True, k=0.25, c=40.0, kv=1.0, update="on_receive")
    settings.update(controller)
    return scenario(
        seed=5,
        robots={"count": 30, "placement": {"kind": "uniform", "box": [0, 0, 150, 150]}},
        controller=settings,
        neighbourhood={"kind": "pdt"},
        radio={"rate": 10.0, "range": 60.0, "jitter": 0.2, "loss": 0.1,
               "latency": {"kind": "uniform", "low": 0.0005, "high": 0.004}},
        faults=list(faults),
        duration=4.0,
    )  # fmt: skip


MOBILE = {
    "plain": mobile(),
    "deaf": mobile(FAULTS["deaf"]),  # not every robot listens: one instant at a time
    "freeze": mobile([{"kind": "freeze", "robots": [0], "at": 1.0, "duration": 1.0}]),
    # Silent robots: their neighbours' timeouts drop them, and detection records each drop.
    "crash": mobile([{"kind": "crash", "robots": [3, 11], "at": 1.0}]),
    "mute": mobile([{"kind": "mute", "robots": [6], "at": 0.8, "duration": 1.5}]),
    "speed_limit": mobile(max_speed=0.3),  # saturation events: one instant at a time
    "latency_spike": mobile(FAULTS["latency_spike"]),
}


@pytest.mark.parametrize("cfg", MOBILE.values(), ids=MOBILE.keys())
def test_copies_taken_in_batches_equal_one_instant_at_a_time(cfg, monkeypatch):
    _, fast = run_with(cfg, monkeypatch)
    _, slow = run_with(cfg, monkeypatch, batch=False)
    assert fast.summary["control_updates"] > 1000
    assert_same(fast, slow)


@pytest.mark.parametrize("cfg", [static(), mobile(), static(latency=0.002)], ids=str)
def test_compiled_broadcast_equals_the_generic_one(cfg, monkeypatch):
    _, fast = run_with(cfg, monkeypatch, beacons=False)
    _, slow = run_with(cfg, monkeypatch, beacons=False, broadcast=False)
    assert_same(fast, slow)
    assert np.isfinite(fast.final_positions).all()


@pytest.mark.parametrize(
    "cfg",
    [static(), static(latency=0.002, loss=0.0), static(FAULTS["crash"]), mobile(), MOBILE["deaf"]],
    ids=["static", "constant", "crash", "mobile", "mobile-deaf"],
)
def test_the_calendar_equals_an_engine_event_per_arrival(cfg, monkeypatch):
    """Without SimPy's internals a copy is an engine event (deferred: in the channel's heap)."""
    sim, fast = run_with(cfg, monkeypatch)
    assert sim.channel._calendar is not None
    slow_sim, slow = run_with(cfg, monkeypatch, engine_keys=False)
    assert slow_sim.channel._calendar is None and slow_sim.channel._fast is None
    assert not slow_sim.robots[0].in_calendar
    assert fast.summary["packets"]["delivered"] > 1000
    assert_same(fast, slow)


def logged(cfg):
    """``cfg`` with ``logging.packets`` on."""
    logging = cfg.logging.model_copy(update={"packets": True})
    return cfg.model_copy(update={"logging": logging})


PACKET_LOGS = {
    "radio": static(),  # loss and uniform latency: the beacon calendar, deferred copies
    "radio-constant": static(latency=0.002, loss=0.0),
    "radio-synchronous": static(jitter=0.0, latency=0.001),  # many copies per send time
    "radio-crash": static(FAULTS["crash"]),  # robots leave the calendar mid-run
    "radio-deaf": static(FAULTS["deaf"]),  # receiver_down rows
    "radio-partition": static(FAULTS["partition"]),  # blocked rows: the generic broadcast
    "mobile": mobile(),  # copies taken in batches at the calendar's wakes
    "mobile-deaf": MOBILE["deaf"],
    "mobile-crash": MOBILE["crash"],
}


@pytest.mark.parametrize("cfg", PACKET_LOGS.values(), ids=PACKET_LOGS.keys())
def test_the_packet_log_of_the_fast_paths_equals_the_generic_one(cfg, monkeypatch):
    """With ``logging.packets`` on the fast paths run (``radio.packetlog``) and log every copy
    as the generic SimPy process path does, an engine event per arrival: same tables."""
    cfg = logged(cfg)
    sim, fast = run_with(cfg, monkeypatch)
    assert sim.channel._calendar is not None and sim.channel._fast is not None
    if not cfg.controller.enabled and not cfg.faults:
        assert sim.robots[0].in_calendar  # the beacon calendar ran them, log and all
    if cfg.controller.enabled:
        assert sim.channel._sink_batch is not None  # copies taken in batches
    _, slow = run_with(cfg, monkeypatch, engine_keys=False)
    assert_same(fast, slow)
    packets = fast.tables["packets"]
    counts = fast.summary["packets"]
    logged_statuses = ("delivered", "lost", "receiver_down", "blocked", "collided")
    assert len(packets) == sum(counts[status] for status in logged_statuses)
    assert counts["delivered"] > 1000
    statuses = set(packets["status"].astype(str))
    assert "delivered" in statuses and ("lost" in statuses or cfg.radio.loss == 0.0)


def test_the_packet_log_leaves_the_other_tables_as_they_were(monkeypatch):
    """Logging packets changes nothing else (the fast paths run either way)."""
    for cfg in (static(FAULTS["deaf"]), mobile()):
        _, plain = run_with(cfg, monkeypatch)
        _, with_log = run_with(logged(cfg), monkeypatch)
        # The summary differs only by what the log adds (packets lost to faults).
        for key in ("packets", "broadcasts", "control_updates", "end_time", "topology_events"):
            assert plain.summary[key] == with_log.summary[key], key
        for name, table in plain.tables.items():
            assert table.equals(with_log.tables[name]), name
        assert "packets" in with_log.tables and "packets" not in plain.tables


# --- the compiled MAC (radio.contention) --------------------------------------------------

MACS = {
    "csma": {"mac": {"kind": "csma"}},  # loss and uniform latency
    "csma-dense": {"mac": {"kind": "csma"}, "rate": 40.0, "latency": 0.001, "loss": 0.0},
    "csma-propagation-fixed-rss": {
        "mac": {"kind": "csma", "propagation": True,
                "path_loss": {"kind": "fixed_rss", "rss_dbm": -75.0}},
    },
    "csma-no-waits": {"mac": {"kind": "csma", "min_exponent": 0, "max_exponent": 2,
                              "turnaround": 0.0}, "rate": 30.0},
    "aloha": {"mac": {"kind": "aloha"}, "rate": 30.0, "latency": 0.002},
    # Every robot beacons at the same instants: backoffs end together, engine ids decide.
    "csma-synchronous": {"mac": {"kind": "csma"}, "jitter": 0.0, "latency": 0.001},
}  # fmt: skip


@pytest.mark.parametrize("radio", MACS.values(), ids=MACS.keys())
def test_compiled_mac_equals_the_engine_timeouts(radio, monkeypatch):
    """``radio.contention`` against ``mac.Csma``/``Aloha`` on SimPy timeouts, bit for bit."""
    sim, fast = run_with(static(duration=2.0, **radio), monkeypatch)
    assert sim.channel.contention is not None and sim.robots[0].in_calendar
    sim_slow, slow = run_with(static(duration=2.0, **radio), monkeypatch, beacons=False)
    assert sim_slow.channel.contention is None  # the first beacon through Python ended it
    assert fast.summary["packets"]["collided"] > 0
    if radio["mac"]["kind"] == "csma":
        assert fast.summary["mac"]["busy"] > 0
    assert_same(fast, slow)


def test_compiled_mac_drops_beacons_after_too_many_busy_assessments(monkeypatch):
    radio = dict(MACS["csma-dense"], mac={"kind": "csma", "max_backoffs": 0}, rate=60.0)
    _, fast = run_with(static(duration=1.5, **radio), monkeypatch)
    _, slow = run_with(static(duration=1.5, **radio), monkeypatch, beacons=False)
    assert fast.summary["mac"]["dropped"] > 0
    assert_same(fast, slow)


MAC_FAULTS = ["crash", "deaf", "partition", "latency_spike"]


@pytest.mark.parametrize("faults", MAC_FAULTS)
def test_compiled_mac_hands_over_to_the_slow_path_exactly(faults, monkeypatch):
    """Mid-run, waiting backoffs become engine events and copies in flight join the queue."""
    cfg = static(FAULTS[faults], duration=2.0, **MACS["csma"])
    sim, fast = run_with(cfg, monkeypatch)
    _, slow = run_with(cfg, monkeypatch, beacons=False)
    assert_same(fast, slow)
    if faults == "latency_spike":  # changes the channel only: the robots stay compiled
        assert sim.channel.contention is not None
    else:
        assert sim.channel.contention is None and not sim.robots[0].in_calendar


def test_compiled_mac_grows_its_step_slots_exactly(monkeypatch):
    """More beacons waiting for the medium than step slots: the slots and their heap double."""
    from asyncmsn.radio.contention import Contention

    cfg = static(duration=1.5, **MACS["csma-dense"])
    with monkeypatch.context() as patch:
        patch.setattr(Contention.__init__, "__defaults__", (2,))
        sim, fast = run_with(cfg, monkeypatch)
    assert sim.channel.contention is not None and sim.channel.contention.capacity > 2
    _, slow = run_with(cfg, monkeypatch, beacons=False)
    assert_same(fast, slow)


def _moving(sim, robot, at, step):
    """Move ``robot`` by ``step`` metres at ``at`` s: less than the range index's margin (no
    rebuild, the candidates stay), and no process to hand the compiled MAC over to."""
    kin = sim.kin

    def move():
        yield sim.env.timeout(at)
        kin.p[robot] += step
        sim.index.note_change(robot, sim.env.now)

    sim.env.process(move())


def test_compiled_mac_pair_cache_follows_a_robot_that_moves(monkeypatch):
    """The power kept per pair (``radio.contention.PAIR_*``) is recomputed for a moved robot:
    the same tables as the slow path given the same move, which changes them."""
    cfg = static(duration=2.0, **MACS["csma"])
    results = []
    for beacons, step in ((True, 6.0), (False, 6.0), (True, 0.0)):
        with monkeypatch.context() as patch:
            if not beacons:
                patch.setattr(simulation_module, "beacon_calendar", lambda *args: None)
            sim = Simulation(cfg)
        _moving(sim, 11, 0.8, np.array([step, -step / 2]))
        results.append(sim.run())
        if beacons:
            assert sim.channel.contention is not None and sim.index.rebuilds == 1
    fast, slow, still = results
    assert_same(fast, slow)
    assert any(not table.equals(still.tables[name]) for name, table in fast.tables.items())


def test_compiled_mac_early_flushes_keep_the_order(monkeypatch):
    cfg = static(duration=2.0, **MACS["csma"])
    _, early = run_with(cfg, monkeypatch, early_flush=25)
    _, late = run_with(cfg, monkeypatch)
    assert_same(early, late)


def test_mac_with_moving_robots_is_unchanged_by_the_compiled_state(monkeypatch):
    """Controlled robots keep their processes; the compiled MAC's draws ahead are given back."""
    data = mobile().model_dump()
    data["radio"]["mac"] = {"kind": "csma"}
    data["duration"] = 2.0
    cfg = type(mobile()).model_validate(data)
    sim, with_state = run_with(cfg, monkeypatch)
    assert sim.channel.contention is None and with_state.summary["mac"]["transmitted"] > 0
    with monkeypatch.context() as patch:
        patch.setattr("asyncmsn.radio.contention.for_channel", lambda channel: None)
        _, without = run_with(cfg, monkeypatch)
    assert_same(with_state, without)


@pytest.mark.parametrize("seed", [0, 1])
def test_backoff_block_gives_the_streams_own_draws(seed):
    """``BackoffBlock`` words against ``rng.integers(2**k)`` one call at a time, with other
    draws of the stream between blocks (the generator's halved words included)."""
    exps = np.random.default_rng(seed + 10).integers(0, 33, 3000)
    reference = np.random.default_rng(seed)
    expected = [int(reference.integers(1 << int(k))) for k in exps[:1000]]
    expected.append(float(reference.random()))
    expected += [int(reference.integers(1 << int(k))) for k in exps[1000:]]
    rng = np.random.default_rng(seed)
    block = BackoffBlock(rng, size=64)
    got = []
    for q, k in enumerate(exps.tolist()):
        if q == 1000:
            block.release()
            got.append(float(rng.random()))
        if block.position[0] >= block.size:
            block.refill()
        if q % 97 == 0:
            block.refill()  # early: the words not used yet stay first
        word = int(block.values[block.position[0]]) if k else 0
        block.position[0] += bool(k)
        got.append(word >> (32 - k) if k else 0)
    block.release()
    assert got == expected
    assert rng.random() == reference.random()
