"""The ns-3 radio backend (``radio.backend: ns3``): timing, fates, motion, faults, seeds.

Every test here runs ns-3 (marked ``ns3``; skipped without the extra). They share one
process's ns-3 (the import alone takes about 20 s) and keep each run to a few frames.
"""

import importlib.util

import numpy as np
import pytest

pytestmark = pytest.mark.ns3

if importlib.util.find_spec("ns") is None or importlib.util.find_spec("cppyy") is None:
    pytest.skip("ns3 extra not installed (pip install -e '.[ns3]')", allow_module_level=True)

from asyncmsn.config.models import ScenarioConfig  # noqa: E402
from asyncmsn.config.ns3_models import Ns3Config  # noqa: E402
from asyncmsn.faults import Partition  # noqa: E402
from asyncmsn.radio.channel import CopyStatus, PacketLog  # noqa: E402
from asyncmsn.radio.ns3.channel import Ns3Channel  # noqa: E402
from asyncmsn.radio.ns3.sync import Ns3Environment, to_ns  # noqa: E402
from asyncmsn.radio.packet import Packet  # noqa: E402
from asyncmsn.robot.state import Kinematics  # noqa: E402
from asyncmsn.simulation import Simulation  # noqa: E402

AIRTIME_NS = 32 * 32_000
"""A 32-byte frame (6-byte SHR and PHR, 26-byte PSDU) at 250 kbit/s: 1.024 ms."""
C = 299792458.0


class Rig:
    """Robots as ns-3 nodes on a hand-driven engine: beacons at given times, arrivals logged."""

    def __init__(self, positions, mac="aloha", reacts=True, log=False, **ns3):
        self.env = Ns3Environment()
        self.kin = Kinematics(np.asarray(positions, dtype=float))
        self.log = PacketLog() if log else None
        self.channel = Ns3Channel(
            self.env, self.kin, Ns3Config(mac=mac, **ns3), np.random.default_rng(0), self.log
        )
        self.arrivals = []  # (engine time, src, seq, receiver, send time)
        self.channel.attach(self._sink, deferred=not reacts)
        self.seq = 0

    def _sink(self, packet, receivers):
        for r in receivers.tolist():
            self.arrivals.append((self.env.now, packet.src, packet.seq, r, packet.t_send))

    def send(self, src, times):
        def beacons():
            for t in times:
                yield self.env.timeout(t - self.env.now)
                x, y = self.kin.position_of(src, self.env.now)
                now = self.env.now
                self.channel.broadcast(Packet(src, self.seq, now, x, y, 0.0, 0.0, now))
                self.seq += 1

        self.env.process(beacons())

    def at(self, times, action):
        def run():
            for t in times:
                yield self.env.timeout(t - self.env.now)
                action()

        self.env.process(run())

    def run(self, until):
        self.env.run(until=until)
        return self.channel.status_counts()


@pytest.mark.parametrize("reacts", [True, False])
def test_two_robots_receive_at_airtime_plus_propagation(reacts):
    rig = Rig([[0.0, 0.0], [30.0, 40.0]], reacts=reacts)
    rig.send(0, [0.1, 0.35])
    rig.send(1, [0.2])
    counts = rig.run(1.0)
    delay_ns = rig.channel.ns3.DelayNs(0, 1)
    assert abs(delay_ns - 50.0 / C * 1e9) <= 1  # ns-3's own model, at 50 m
    expected = [(to_ns(t) + AIRTIME_NS + delay_ns) / 1e9 for t in (0.1, 0.2, 0.35)]
    assert [a[0] for a in rig.arrivals] == expected  # exact, to ns-3's nanosecond
    assert [(a[1], a[3]) for a in rig.arrivals] == [(0, 1), (1, 0), (0, 1)]
    assert counts["delivered"] == 3 and sum(counts.values()) == 3


def test_ns3_is_run_exactly_to_each_engine_event_and_no_further():
    rig = Rig([[0.0, 0.0], [30.0, 40.0]])
    rig.send(0, [0.1])
    arrival = (to_ns(0.1) + AIRTIME_NS + rig.channel.ns3.DelayNs(0, 1)) / 1e9
    probes = [0.1 + 1e-4, 0.1 + 1e-3, arrival - 1e-9, arrival + 1e-9, 0.3]
    seen = []
    rig.at(probes, lambda: seen.append((rig.env.now, rig.channel.now(), len(rig.arrivals))))
    rig.run(0.5)
    for t, ns3_now, arrived in seen:
        assert ns3_now == to_ns(t) / 1e9  # every ns-3 event before t has run, none after
        assert arrived == (1 if t >= arrival else 0)  # and nothing arrives in the past


def test_moving_robot_is_where_its_closed_form_motion_puts_it():
    rig = Rig([[0.0, 0.0], [100.0, 0.0]])
    kin = rig.kin
    kin.v[1] = (-20.0, 5.0)
    kin.u[1] = (3.0, -1.0)

    def new_command():  # the held input changes at t = 0.5, as a control update does
        kin.advance(1, rig.env.now)
        kin.u[1] = (-8.0, 2.0)

    rig.at([0.5], new_command)
    times = [0.3, 0.7, 0.9]
    rig.send(0, times)
    rig.run(1.2)
    for (arrived, *_), t in zip(rig.arrivals, times, strict=True):
        x, y = kin.position_of(1, t) if t > 0.5 else _before(t)
        expected = to_ns(t) + AIRTIME_NS + np.hypot(x, y) / C * 1e9
        assert abs(arrived * 1e9 - expected) <= 1.0


def _before(t):
    p = np.array([100.0, 0.0]) + t * np.array([-20.0, 5.0]) + 0.5 * t**2 * np.array([3.0, -1.0])
    return p


def test_fates_map_onto_the_packet_statuses():
    # 0 and 1 transmit at once (each is transmitting when the other's copy comes: collided),
    # 2 hears both overlapping, 3 is 5 km away (out of range), 4 is deaf, 5 cut off by a
    # partition from 0.
    positions = [[0, 0], [10, 0], [5, 5], [5000, 0], [5, -5], [0, 10]]
    rig = Rig(positions, log=True)
    rig.channel.set_listening(4, False)
    rig.channel.impairments.append(Partition(6, [0], [5]))
    rig.send(0, [0.1])
    rig.send(1, [0.1])
    counts = rig.run(0.5)
    fates = rig.log.columns()
    fate = {
        (s, d): int(st)
        for s, d, st in zip(fates["src"], fates["dst"], fates["status"], strict=True)
    }
    assert fate[(0, 1)] == fate[(1, 0)] == CopyStatus.COLLIDED
    assert (0, 3) not in fate and counts["out_of_range"] == 2  # counted, not logged
    assert fate[(0, 4)] == fate[(1, 4)] == CopyStatus.RECEIVER_DOWN
    assert fate[(0, 5)] == CopyStatus.BLOCKED
    # 2 locks on the first copy to arrive: the other one is dropped as a collision.
    assert sorted([fate[(0, 2)], fate[(1, 2)]])[1] == CopyStatus.COLLIDED
    assert len(fate) == 2 * 4 and sum(counts.values()) == 2 * 5
    assert counts["in_flight"] == 0


def test_weak_frames_are_lost_to_noise_at_the_edge_of_range():
    # At 115 m (log-distance, 0 dBm) the SNR is a few dB: ns-3's error model drops about
    # half the frames, with no other signal on the air.
    rig = Rig([[0.0, 0.0], [115.0, 0.0]])
    rig.send(0, 0.01 * np.arange(1, 101))
    counts = rig.run(1.2)
    assert counts["delivered"] + counts["lost"] == 100
    assert 20 <= counts["lost"] <= 80


def test_a_partition_cuts_links_only_while_it_lasts():
    rig = Rig([[0.0, 0.0], [20.0, 0.0]])
    cut = Partition(2, [0], [1])
    rig.at([0.25], lambda: rig.channel.impairments.append(cut))
    rig.at([0.55], lambda: rig.channel.impairments.remove(cut))
    rig.send(0, [0.1, 0.3, 0.5, 0.7])
    counts = rig.run(1.0)
    assert [a[2] for a in rig.arrivals] == [0, 3]
    assert counts["blocked"] == 2


def test_csma_frames_wait_their_backoff_and_count_at_the_mac():
    rig = Rig([[0.0, 0.0], [10.0, 0.0], [0.0, 10.0]], mac="csma")
    rig.send(0, [0.1, 0.3])
    rig.send(1, [0.1])
    rig.send(2, [0.1])
    counts = rig.run(1.0)
    mac = rig.channel.mac_counts()
    assert mac["beacons"] == 4 and mac["transmitted"] + mac["dropped"] == 4
    # CCA (8 symbols) and the RX-to-TX turnaround (12 symbols) come before any frame.
    floor = (8 + 12) * 16e-6 + AIRTIME_NS / 1e9
    assert rig.arrivals and all(a[0] - a[4] >= floor for a in rig.arrivals)
    assert sum(counts.values()) == mac["transmitted"] * 2


def scenario(seed=1, mac="csma", **faults):
    return ScenarioConfig.model_validate(
        dict(
            seed=seed,
            duration=1.0,
            robots=dict(count=6, placement=dict(kind="uniform", box=[0, 0, 40, 40])),
            radio=dict(rate=10.0, jitter=0.5, range=80.0, backend="ns3", ns3=dict(mac=mac)),
            coverage=dict(enabled=False),
            logging=dict(packets=True),
            **faults,
        )
    )


def test_reruns_are_bit_identical_and_seeds_matter():
    first, again = (Simulation(scenario()).run() for _ in range(2))
    other = Simulation(scenario(seed=2)).run()
    assert first.tables["packets"].equals(again.tables["packets"])
    assert first.tables["states"].equals(again.tables["states"])
    assert first.summary == again.summary
    assert not first.tables["packets"].equals(other.tables["packets"])
    packets = first.tables["packets"]
    assert len(packets) > 0 and (packets["t_recv"] > packets["t_send"]).all()


def test_faults_act_on_the_ns3_side():
    faults = [
        dict(kind="mute", robots=[0], at=0.0, duration=2.0),
        dict(kind="deaf", robots=[1], at=0.0, duration=2.0),
        dict(kind="crash", robots=[2], at=0.5),
    ]
    result = Simulation(scenario(faults=faults)).run()
    packets = result.tables["packets"]
    assert (packets["src"] != 0).all()  # mute: no frame from 0
    to_deaf = packets[packets["dst"] == 1]
    assert len(to_deaf) > 0 and (to_deaf["status"] == "receiver_down").all()
    late = packets[(packets["dst"] == 2) & (packets["t_send"] > 0.5)]
    assert len(late) > 0 and (late["status"] == "receiver_down").all()
    assert (packets[(packets["src"] == 2)]["t_send"] <= 0.5).all()


@pytest.mark.parametrize("dynamics", ["holonomic", "unicycle"])
def test_nodes_follow_the_robots_closed_form_motion(dynamics):
    cfg = scenario(mac="aloha").model_copy(deep=True)
    cfg = ScenarioConfig.model_validate(
        {**cfg.model_dump(), "robots": {**cfg.robots.model_dump(), "dynamics": dynamics}}
    )
    sim = Simulation(cfg)
    sim.env.run(until=0.73)  # mid-run: robots moving under held inputs
    channel = sim.channel
    channel.sync_motion()
    t = channel.now()
    assert t == pytest.approx(0.73, abs=1e-9) and np.abs(sim.kin.u).max() > 0
    there = np.array([list(channel.ns3.Position(i)) for i in range(channel.n)])
    np.testing.assert_allclose(there, sim.kin.positions_at(t), rtol=0, atol=1e-9)


def test_wifi_broadcast_takes_difs_airtime_and_propagation():
    rig = Rig([[0.0, 0.0], [30.0, 40.0]], mac="csma", device="wifi_adhoc")
    rig.send(0, [0.1, 0.35])
    rig.send(1, [0.2])
    counts = rig.run(1.0)
    airtime = rig.channel.device.AirtimeNs(15)
    assert airtime == 20_000 + 18 * 4_000 + 6_000  # ERP-OFDM: preamble + 18 symbols + ext.
    difs = 10_000 + 2 * 20_000  # 802.11g, long slots, idle medium: no backoff
    delay = rig.channel.ns3.DelayNs(0, 1)
    expected = [(to_ns(t) + difs + airtime + delay) / 1e9 for t in (0.1, 0.2, 0.35)]
    assert [a[0] for a in rig.arrivals] == expected
    assert counts["delivered"] == 3 and sum(counts.values()) == 3


def test_wifi_fates_map_onto_the_packet_statuses():
    positions = [[0, 0], [10, 0], [5, 5], [5000, 0], [5, -5], [0, 10]]
    rig = Rig(positions, mac="csma", device="wifi_adhoc")
    rig.channel.set_listening(4, False)
    rig.channel.impairments.append(Partition(6, [0], [5]))
    rig.send(0, [0.1])
    rig.send(1, [0.1])  # both find the medium idle and send at once
    counts = rig.run(0.5)
    assert counts["out_of_range"] == 2 and counts["receiver_down"] == 2
    assert counts["blocked"] == 1
    assert counts["collided"] >= 2 + 1  # each sender at the other, and at least one at 2
    assert sum(counts.values()) == 2 * 5 and counts["in_flight"] == 0


def test_wifi_runs_are_bit_identical():
    cfg = scenario(mac="csma").model_dump()
    cfg["radio"]["ns3"]["device"] = "wifi_adhoc"
    first, again = (Simulation(ScenarioConfig.model_validate(cfg)).run() for _ in range(2))
    assert first.tables["packets"].equals(again.tables["packets"])
    assert first.summary == again.summary and first.summary["packets"]["delivered"] > 0
