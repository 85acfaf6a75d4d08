"""Radio realism: shadowing and burst loss against their closed forms, collisions, CSMA, config."""

import json
import math

import numpy as np
import pytest
import simpy

from asyncmsn.config import load_config
from asyncmsn.config.radio_models import (
    AlohaConfig,
    GilbertElliottLossConfig,
    ShadowingLossConfig,
)
from asyncmsn.radio.build import loss_model, mac_model
from asyncmsn.radio.channel import Channel, CopyStatus, PacketLog
from asyncmsn.radio.delay import ConstantDelay
from asyncmsn.radio.index import RangeIndex
from asyncmsn.radio.loss import CompositeLoss, GilbertElliott, IndependentLoss, LogDistanceShadowing
from asyncmsn.radio.mac import SPEED_OF_LIGHT, Aloha, Csma, aloha_spoiled_fraction
from asyncmsn.radio.packet import Packet
from asyncmsn.robot.state import Kinematics
from asyncmsn.simulation import Simulation, run
from tests.helpers import explicit, scenario
from tests.test_cli_errors import assert_error_lines, asyncmsn

AIRTIME = 32 * 8 / 250_000.0  # the default MAC's airtime, 1.024 ms


def beacon(src: int, t: float, x: float = 0.0, y: float = 0.0, listed=()) -> Packet:
    """A packet of a robot at rest sent at ``t``, stamped ``t`` (ideal clock)."""
    values = dict(src=src, seq=0, t_send=t, x=x, y=y, vx=0.0, vy=0.0, stamp=t, listed=listed)
    return Packet(**{name: value for name, value in values.items() if name in Packet._fields})


# --- log-distance shadowing -------------------------------------------------------------


def q_function(x: float) -> float:
    """Standard normal tail, written out independently of the model's scipy call."""
    return 0.5 * math.erfc(x / math.sqrt(2.0))


@pytest.mark.parametrize(
    "params",
    [{}, {"exponent": 2.2, "sigma_db": 6.0, "tx_power_dbm": 4.0, "reference_distance": 2.0}],
    ids=["defaults", "other"],
)
def test_shadowing_prr_matches_q_function(params):
    model = LogDistanceShadowing(**params)
    d = np.array([0.5, 5.0, 40.0, 70.0, 100.0, 120.0, 146.0, 180.0, 400.0])
    d0 = model.reference_distance
    expected = []
    for di in d:
        mean = (
            model.tx_power_dbm
            - model.reference_loss_db
            - 10 * model.exponent * math.log10(max(di, d0) / d0)
        )
        expected.append(q_function((model.sensitivity_dbm - mean) / model.sigma_db))
    np.testing.assert_allclose(model.prr(d), expected, rtol=1e-12, atol=1e-15)
    assert model.prr(model.distance_at(0.3)) == pytest.approx(0.3, abs=1e-12)


def test_shadowing_defaults_put_the_transitional_region_inside_the_range():
    model = LogDistanceShadowing()
    assert model.prr(100.0) == pytest.approx(0.5, abs=1e-12)
    assert 60 < model.distance_at(0.95) < model.distance_at(0.05) < 150
    assert model.prr(150.0) < 0.05
    # σ = 0 is a sharp disc at the distance where the mean power meets the sensitivity.
    sharp = LogDistanceShadowing(sigma_db=0.0)
    np.testing.assert_array_equal(sharp.prr(np.array([99.9, 100.0, 100.1])), [1.0, 1.0, 0.0])


def test_shadowing_empirical_prr_matches_closed_form_per_link():
    """Every directed link's delivered fraction matches PRR(d) within a binomial bound."""
    xs = [0.0, 55.0, 85.0, 100.0, 130.0]
    cfg = explicit(
        [[x, 0.0] for x in xs],
        seed=5,
        controller={"enabled": False},
        radio={"range": 200, "rate": 40, "jitter": 0.3, "loss": {"kind": "shadowing"}},
        logging={"packets": True},
        duration=50.0,
    )
    packets = run(cfg).tables["packets"]
    model = LogDistanceShadowing()
    links = packets.groupby(["src", "dst"], observed=True)["status"]
    received = links.apply(lambda s: (s == "delivered").mean())
    sizes = links.size()
    d = np.abs(
        np.take(xs, received.index.get_level_values(0))
        - np.take(xs, received.index.get_level_values(1))
    )
    p = model.prr(d)
    # 20 links at once: 4.5σ keeps the chance of a false alarm below 1e-4.
    tolerance = 4.5 * np.sqrt(p * (1 - p) / sizes.to_numpy()) + 1e-9
    assert (np.abs(received.to_numpy() - p) <= tolerance).all(), (received, p)
    assert sizes.min() > 1500
    assert 0.05 < p.min() and p.max() > 0.99  # the links span the transitional region


# --- Gilbert–Elliott --------------------------------------------------------------------


def ge_run(model: GilbertElliott, links: int, steps: int, seed: int = 0) -> np.ndarray:
    """Loss indicators, shape (steps, links): one broadcast of robot 0 to every link per step."""
    rng = np.random.default_rng(seed)
    receivers = np.arange(1, links + 1)
    where = np.zeros((links, 2))
    lost = np.empty((steps, links), dtype=bool)
    for k in range(steps):
        lost[k] = ~model.keep(0, receivers, np.zeros(2), where, float(k), rng)
    return lost


@pytest.mark.parametrize(
    ("p", "r", "e_g", "e_b"), [(0.05, 0.3, 0.0, 1.0), (0.2, 0.4, 0.1, 0.7), (0.01, 0.05, 0, 1)]
)
def test_gilbert_elliott_stationary_loss(p, r, e_g, e_b):
    model = GilbertElliott(p, r, e_g, e_b)
    links, steps = 1000, 400
    lost = ge_run(model, links, steps)
    pi_b = p / (p + r)
    assert model.stationary_loss == pytest.approx(e_g * r / (p + r) + e_b * p / (p + r))
    # Asymptotic variance of the mean of a loss indicator driven by a two-state chain: the
    # Bernoulli noise plus the state's autocovariance π_b π_g λ^|k| summed, λ = 1 − p − r.
    lam = 1 - p - r
    noise = (1 - pi_b) * e_g * (1 - e_g) + pi_b * e_b * (1 - e_b)
    variance = noise + (e_b - e_g) ** 2 * pi_b * (1 - pi_b) * (1 + lam) / (1 - lam)
    sigma = math.sqrt(variance / lost.size)
    assert abs(lost.mean() - model.stationary_loss) <= 5 * sigma
    # Each link starts in the stationary law: its first copy is lost with the stationary loss.
    first = model.stationary_loss
    assert abs(lost[0].mean() - first) <= 5 * math.sqrt(first * (1 - first) / links)
    assert model.links == links  # sparse state: one entry per link used


def test_gilbert_elliott_mean_burst_length():
    p, r = 0.05, 0.25
    model = GilbertElliott(p, r)
    lost = ge_run(model, links=500, steps=600, seed=1)
    bursts = []
    for chain in lost.T:
        edges = np.flatnonzero(np.diff(np.concatenate([[0], chain.astype(int), [0]])))
        starts, stops = edges[0::2], edges[1::2]
        # Bursts cut by the ends of the record are biased short; keep the complete ones.
        inner = (starts > 0) & (stops < len(chain))
        bursts.extend((stops - starts)[inner].tolist())
    bursts = np.array(bursts)
    # Bad sojourns are geometric: mean 1/r, variance (1 − r)/r².
    se = math.sqrt((1 - r) / r**2 / len(bursts))
    assert abs(bursts.mean() - 1 / r) <= 5 * se
    assert model.mean_bad_burst == 1 / r
    assert abs((bursts == 1).mean() - r) <= 5 * math.sqrt(r * (1 - r) / len(bursts))
    assert len(bursts) > 3000


def test_gilbert_elliott_links_are_independent_and_new_links_join():
    model = GilbertElliott(0.1, 0.2)
    rng = np.random.default_rng(3)
    model.keep(4, np.array([1, 7]), np.zeros(2), np.zeros((2, 2)), 0.0, rng)
    model.keep(4, np.array([2, 7, 9]), np.zeros(2), np.zeros((3, 2)), 0.1, rng)
    model.keep(7, np.array([4]), np.zeros(2), np.zeros((1, 2)), 0.2, rng)
    assert model.links == 5  # 4→1, 4→2, 4→7, 4→9, 7→4
    dst, _ = model._links[4]
    np.testing.assert_array_equal(dst, [1, 2, 7, 9])


@pytest.mark.parametrize("p", [0.0, 0.3, 1.0])
def test_independent_keep_draws_exactly_as_the_channel_always_did(p):
    """The no-MAC hot path: m uniforms against 1 − p, so old results stay bit-identical."""
    model = IndependentLoss(p)
    for m in (1, 7, 300):
        a_rng, b_rng = np.random.default_rng(m), np.random.default_rng(m)
        b = np.zeros((m, 2))
        old = a_rng.random(m) < model.delivery_probability(np.zeros(2), b)
        new = model.keep(0, np.arange(1, m + 1), np.zeros(2), b, 0.0, b_rng)
        np.testing.assert_array_equal(new, old)
        assert a_rng.random() == b_rng.random()  # and leave the stream in the same state


def test_composite_keeps_only_what_every_component_keeps():
    rng = np.random.default_rng(0)
    always_bad = GilbertElliott(p=1.0, r=1e-12)
    composite = CompositeLoss(IndependentLoss(0.0), always_bad)
    b = np.zeros((50, 2))
    assert not composite.keep(0, np.arange(1, 51), np.zeros(2), b, 0.0, rng).any()
    # A composite of stateless models draws as one model with the product probability.
    both = CompositeLoss(IndependentLoss(0.5), IndependentLoss(0.2))
    one = IndependentLoss(0.6)
    a_rng, b_rng = np.random.default_rng(7), np.random.default_rng(7)
    receivers = np.arange(1, 1001)
    np.testing.assert_array_equal(
        both.keep(0, receivers, np.zeros(2), np.zeros((1000, 2)), 0.0, a_rng),
        one.keep(0, receivers, np.zeros(2), np.zeros((1000, 2)), 0.0, b_rng),
    )


def test_simulated_burst_loss_matches_stationary_loss():
    cfg = scenario(
        seed=2,
        robots={"count": 12, "placement": {"kind": "uniform", "box": [0, 0, 60, 60]}},
        controller={"enabled": False},
        radio={"rate": 20, "jitter": 0.4, "loss": {"kind": "gilbert_elliott", "p": 0.1, "r": 0.3}},
        duration=20.0,
    )
    counts = run(cfg).summary["packets"]
    offered = sum(counts[k] for k in ("delivered", "lost", "in_flight"))
    p, r = 0.1, 0.3
    loss, lam = p / (p + r), 1 - p - r
    sigma = math.sqrt(loss * (1 - loss) * (1 + lam) / (1 - lam) / offered)
    assert abs(counts["lost"] / offered - loss) <= 5 * sigma


# --- collisions on hand-built geometries ------------------------------------------------


def medium_run(positions, radio_range, mac, schedule, latency=0.0, deferred=False, listed=None):
    """Broadcasts of ``(time, src)`` on a static line-up; returns {(src, dst): (status, t)}.

    ``listed`` maps a sender to the neighbour list its beacons carry.
    """
    env = simpy.Environment(0.0)  # float times, as a Simulation keeps them
    kin = Kinematics(np.array(positions, dtype=float))
    channel = Channel(
        env,
        RangeIndex(kin, radio_range),
        IndependentLoss(0.0),
        ConstantDelay(latency),
        np.random.default_rng(0),
        np.random.default_rng(1),
        PacketLog(),
        mac=mac,
    )
    channel.attach(lambda packet, receivers: None, deferred=deferred)

    def send(t, src):
        yield env.timeout(t)
        x, y = kin.p[src]
        channel.broadcast(beacon(src, t, x, y, (listed or {}).get(src, ())))

    for t, src in schedule:
        env.process(send(t, src))
    env.run()
    channel.flush(math.inf)
    cols = channel.log.columns()
    fates = {}
    for src, dst, status, t_recv in zip(
        cols["src"], cols["dst"], cols["status"], cols["t_recv"], strict=True
    ):
        fates[int(src), int(dst)] = (CopyStatus(int(status)).name.lower(), float(t_recv))
    return fates, channel


HIDDEN = [[0.0, 0.0], [50.0, 0.0], [100.0, 0.0]]  # 0 and 2 both reach 1, not each other


@pytest.mark.parametrize("deferred", [False, True], ids=["eager", "deferred"])
@pytest.mark.parametrize(
    ("offset", "collide"),
    [(0.0, True), (0.5, True), (0.999999, True), (1.0, False), (1.000001, False), (3.0, False)],
)
def test_copies_collide_exactly_when_airtimes_overlap(offset, collide, deferred):
    latency = 0.005  # the receiver's processing: it must not move the copies on the air
    fates, channel = medium_run(
        HIDDEN, 60.0, Aloha(), [(0.0, 0), (offset * AIRTIME, 2)], latency, deferred
    )
    assert set(fates) == {(0, 1), (2, 1)}
    status = "collided" if collide else "delivered"
    assert fates[0, 1][0] == fates[2, 1][0] == status
    # Delivered (or spoiled) at the end of reception plus the processing latency.
    assert fates[0, 1][1] == pytest.approx(AIRTIME + latency, abs=1e-15)
    assert fates[2, 1][1] == pytest.approx(offset * AIRTIME + AIRTIME + latency, abs=1e-15)
    counts = channel.status_counts()
    assert counts["collided"] == (2 if collide else 0)
    assert sum(counts.values()) == channel.broadcasts * 2


@pytest.mark.parametrize(("offset", "collide"), [(1.2, True), (1.5, False)])
def test_a_neighbour_list_lengthens_the_airtime(offset, collide):
    # Three listed ids add 1 + 3·4 bytes: 45 bytes are on the air for 1.44 ms, not 1.024 ms.
    airtime = 45 * 8 / 250_000.0
    mac = Aloha()
    fates, _ = medium_run(HIDDEN, 60.0, mac, [(0.0, 0), (offset * 1e-3, 2)], listed={0: (1, 2, 3)})
    assert mac.airtime_of(beacon(0, 0.0, listed=(1, 2, 3))) == airtime
    assert fates[0, 1] == ("collided" if collide else "delivered", airtime)
    assert fates[2, 1][1] == pytest.approx(offset * 1e-3 + AIRTIME)


@pytest.mark.parametrize(
    ("threshold", "fate_near"),
    [(None, "collided"), (3.0, "delivered"), (27.5, "delivered"), (28.5, "collided")],
)
def test_capture_lets_the_stronger_copy_survive(threshold, fate_near):
    # Receiver 1 is 10 m from sender 0 and 85 m from sender 2: with d^-3 powers the near copy
    # is 30·log10(8.5) = 27.9 dB stronger; the far one never survives.
    positions = [[0.0, 0.0], [10.0, 0.0], [95.0, 0.0]]
    mac = Aloha(capture_threshold_db=threshold)
    fates, _ = medium_run(positions, 90.0, mac, [(0.0, 0), (0.3 * AIRTIME, 2)])
    assert fates[0, 1][0] == fate_near
    assert fates[2, 1][0] == "collided"


@pytest.mark.parametrize(("threshold", "fate_near"), [(15.0, "delivered"), (20.0, "collided")])
def test_capture_uses_the_shadowing_mean_power(threshold, fate_near):
    # With η = 2 the near copy is 20·log10(8.5) = 18.6 dB stronger (27.9 dB with the d^-3
    # power the MAC would use without a shadowing model).
    shadowing = LogDistanceShadowing(exponent=2.0)
    setting = AlohaConfig(capture_threshold_db=threshold)
    mac = mac_model(setting, CompositeLoss(IndependentLoss(0.0), shadowing), None)
    positions = [[0.0, 0.0], [10.0, 0.0], [95.0, 0.0]]
    fates, _ = medium_run(positions, 90.0, mac, [(0.0, 0), (0.0, 2)])
    assert fates[0, 1][0] == fate_near


@pytest.mark.parametrize("deferred", [False, True], ids=["eager", "deferred"])
def test_half_duplex_a_transmitting_robot_cannot_receive(deferred):
    # 1 starts sending while 0's copy is still arriving: 1 loses 0's copy, 0 (still sending)
    # loses 1's copy, and 2, which hears only 1, gets it.
    fates, _ = medium_run(HIDDEN, 60.0, Aloha(), [(0.0, 0), (0.5 * AIRTIME, 1)], 0.0, deferred)
    assert fates == {
        (0, 1): ("collided", AIRTIME),
        (1, 0): ("collided", 1.5 * AIRTIME),
        (1, 2): ("delivered", 1.5 * AIRTIME),
    }
    fates, _ = medium_run(HIDDEN, 60.0, Aloha(), [(0.0, 0), (AIRTIME, 1)], 0.0, deferred)
    assert {fate for fate, _ in fates.values()} == {"delivered"}


def test_propagation_delay_separates_copies_on_the_air():
    # A 1 µs airtime; the two copies reach receiver 1 after 100 m and 1000 m of flight.
    positions = [[0.0, 0.0], [100.0, 0.0], [1100.0, 0.0]]
    fast = dict(packet_bytes=32, bitrate=256e6)
    airtime = 1e-6
    fates, _ = medium_run(positions, 1050.0, Aloha(**fast), [(0, 0), (0, 2)])
    assert fates[0, 1][0] == fates[2, 1][0] == "collided"
    fates, _ = medium_run(positions, 1050.0, Aloha(propagation=True, **fast), [(0, 0), (0, 2)])
    assert fates[0, 1] == ("delivered", pytest.approx(100 / SPEED_OF_LIGHT + airtime))
    assert fates[2, 1] == ("delivered", pytest.approx(1000 / SPEED_OF_LIGHT + airtime))


# --- CSMA -------------------------------------------------------------------------------

CLIQUE = [[0.0, 0.0], [20.0, 0.0], [0.0, 20.0]]


def test_csma_drops_a_beacon_after_max_backoffs():
    csma = Csma(np.random.default_rng(0), min_exponent=0, max_backoffs=0, turnaround=0.0)
    fates, channel = medium_run(CLIQUE, 50.0, csma, [(0.0, 0), (0.5 * AIRTIME, 1)])
    expected = dict(beacons=2, transmitted=1, dropped=1, abandoned=0, waiting=0, busy=1)
    assert channel.mac_counts() == expected
    assert fates == {(0, 1): ("delivered", AIRTIME), (0, 2): ("delivered", AIRTIME)}


@pytest.mark.parametrize("seed", range(5))
def test_csma_defers_until_the_medium_is_idle_and_the_wait_is_age(seed):
    csma = Csma(np.random.default_rng(seed), slot=AIRTIME / 4, min_exponent=0, max_backoffs=8)
    fates, channel = medium_run(CLIQUE, 50.0, csma, [(0.0, 0), (0.5 * AIRTIME, 1)])
    assert channel.status_counts()["collided"] == 0
    assert channel.mac_counts()["busy"] >= 1  # it did find the medium busy
    t_tx = fates[1, 0][1] - AIRTIME
    # Sent after the medium went idle, at a whole number of slots plus the turnaround.
    assert t_tx >= AIRTIME
    slots = (t_tx - 0.5 * AIRTIME - csma.turnaround) / csma.slot
    assert slots == pytest.approx(round(slots), abs=1e-9)


@pytest.mark.parametrize(("turnaround", "collide"), [(0.0, False), (192e-6, True)])
def test_csma_vulnerable_window_is_the_turnaround(turnaround, collide):
    # Two robots assess at the same instant: with a turnaround neither hears the other yet.
    csma = Csma(np.random.default_rng(0), min_exponent=0, turnaround=turnaround)
    _, channel = medium_run(CLIQUE, 50.0, csma, [(0.0, 0), (0.0, 1)])
    assert (channel.status_counts()["collided"] > 0) == collide


def test_csma_beacon_of_a_robot_that_fails_while_waiting_is_never_sent():
    env = simpy.Environment(0.0)  # float times, as a Simulation keeps them
    kin = Kinematics(np.array(CLIQUE))
    rng = np.random.default_rng(0)
    # Assesses at once and finds the medium idle, then fails during the turnaround.
    csma = Csma(rng, min_exponent=0, turnaround=192e-6)
    channel = Channel(
        env, RangeIndex(kin, 50.0), IndependentLoss(0.0), ConstantDelay(0.0), rng, rng, mac=csma
    )
    channel.broadcast(beacon(0, 0.0))
    kin.alive[0] = False
    env.run()
    assert channel.broadcasts == 0 and sum(channel.status_counts().values()) == 0
    assert channel.mac_counts()["beacons"] == channel.mac_counts()["abandoned"] == 1


# --- contention in whole runs -----------------------------------------------------------


def clique_run(mac, rate, n=20, duration=12.0, seed=3, **radio):
    # These runs check the all-or-nothing rule's closed forms.
    mac = {"kind": mac, "reception": "collision"} if isinstance(mac, str) else mac
    cfg = scenario(
        seed=seed,
        robots={"count": n, "placement": {"kind": "uniform", "box": [0, 0, 50, 50]}},
        controller={"enabled": False},
        radio={"range": 150, "rate": rate, "jitter": 0.5, "mac": mac, **radio},
        duration=duration,
    )
    summary = run(cfg).summary
    counts = summary["packets"]
    assert counts["out_of_range"] == 0  # a clique: everyone hears everyone
    return counts["collided"] / (summary["broadcasts"] * (n - 1)), summary


@pytest.mark.parametrize("rate", [2.0, 8.0, 20.0])
def test_aloha_collisions_match_the_pure_aloha_formula(rate):
    """In a clique a transmission is clean iff no other robot starts within ±airtime.

    With independent random phases each of the n − 1 others does so with probability
    2·airtime·rate, so the spoiled fraction is 1 − (1 − 2·airtime·rate)^(n − 1).
    """
    n = 20
    spoiled, summary = clique_run("aloha", rate, n=n)
    expected = 1 - (1 - 2 * AIRTIME * rate) ** (n - 1)
    assert aloha_spoiled_fraction(n - 1, rate, AIRTIME) == pytest.approx(expected, rel=1e-12)
    # All copies of a transmission share its fate, so the sample is the transmissions; they
    # are spoiled in pairs, which doubles the binomial variance.
    tx = summary["broadcasts"]
    sigma = math.sqrt(2 * expected * (1 - expected) / tx)
    assert abs(spoiled - expected) <= 5 * sigma, (spoiled, expected)


def test_higher_beacon_rate_costs_more_collisions():
    fractions = [clique_run(mac, rate)[0] for mac in ("aloha", "csma") for rate in (2, 8, 20)]
    aloha, csma = fractions[:3], fractions[3:]
    assert aloha[0] < aloha[1] < aloha[2]
    assert csma[0] < csma[1] < csma[2]


@pytest.mark.parametrize("rate", [8.0, 20.0])
def test_csma_collides_less_than_aloha_at_the_same_load(rate):
    aloha, _ = clique_run("aloha", rate)
    csma, summary = clique_run("csma", rate)
    assert csma < 0.5 * aloha
    mac = summary["mac"]
    assert mac["busy"] > 0
    assert mac["beacons"] == mac["transmitted"] + mac["dropped"] + mac["waiting"]
    assert mac["abandoned"] == 0 and mac["waiting"] >= 0


@pytest.mark.parametrize(
    "controller",
    [{"enabled": False}, {"enabled": True, "update": "periodic"}],
    ids=["off", "periodic"],
)
@pytest.mark.parametrize(
    "radio",
    [
        {"mac": {"kind": "aloha", "reception": "collision"}, "latency": 0.0},
        {"mac": {"kind": "aloha", "capture_threshold_db": 6, "propagation": True}},
        {
            "mac": {"kind": "csma", "reception": "collision"},
            "latency": {"kind": "uniform", "high": 0.01},
        },
        {
            "mac": {"kind": "csma", "min_exponent": 0, "turnaround": 0, "reception": "collision"},
            "latency": 0.002,
        },
    ],
    ids=["aloha", "aloha-capture-prop", "csma-uniform", "csma-eager-sense"],
)
def test_deferred_arrivals_equal_event_driven_delivery_with_a_mac(controller, radio):
    cfg = scenario(
        seed=11,
        robots={"count": 15, "placement": {"kind": "uniform", "box": [0, 0, 90, 90]}},
        controller=controller,
        radio={
            "rate": 15.0,
            "jitter": 0.1,
            "range": 60.0,
            "loss": [{"kind": "shadowing", "sigma_db": 4}, {"kind": "gilbert_elliott"}],
            **radio,
        },
        logging={"packets": True, "interval": 0.25},
        duration=5.0,
    )
    lazy = Simulation(cfg)
    assert lazy.channel.deferred
    eager = Simulation(cfg)
    eager.channel.deferred = False
    a, b = lazy.run(), eager.run()
    assert a.summary["packets"]["collided"] > 0
    assert json.dumps(a.summary, sort_keys=True) == json.dumps(b.summary, sort_keys=True)
    for name in a.tables:
        assert a.tables[name].equals(b.tables[name]), name
    again = Simulation(cfg).run()  # same seed, same bits
    assert again.tables["packets"].equals(a.tables["packets"])


def test_mac_runs_account_for_every_copy():
    cfg = scenario(
        seed=1,
        robots={"count": 25, "placement": {"kind": "uniform", "box": [0, 0, 200, 200]}},
        radio={
            "range": 80,
            "rate": 10,
            "jitter": 0.3,
            "mac": "csma",
            "loss": {"kind": "shadowing"},
        },
        faults=[{"kind": "crash", "robots": [3, 11], "at": 2.0}],
        logging={"packets": True},
        duration=4.0,
    )
    result = run(cfg)
    summary = result.summary
    assert sum(summary["packets"].values()) == summary["broadcasts"] * (summary["robots"] - 1)
    assert summary["packets"]["receiver_down"] > 0  # copies to the crashed robots
    mac = summary["mac"]
    assert mac["beacons"] == sum(mac[k] for k in ("transmitted", "dropped", "abandoned", "waiting"))
    packets = result.tables["packets"]
    delivered = packets[packets["status"] == "delivered"]
    # Age at delivery is at least the airtime: MAC waiting and airtime show up in ages.
    assert ((delivered["t_recv"] - delivered["t_send"]) >= AIRTIME - 1e-12).all()
    assert set(packets["status"].unique()) >= {"delivered", "lost", "collided"}


def test_compiled_mac_accounts_for_every_copy():
    """The compiled CSMA + SINR path (``radio.contention``) keeps the same books."""
    cfg = scenario(
        seed=1,
        robots={"count": 25, "placement": {"kind": "uniform", "box": [0, 0, 200, 200]}},
        controller={"enabled": False},
        radio={"range": 80, "rate": 25, "jitter": 0.3, "mac": "csma", "loss": 0.1,
               "latency": {"kind": "uniform", "high": 0.004}},
        duration=3.0,
    )  # fmt: skip
    sim = Simulation(cfg)
    summary = sim.run().summary
    assert sim.channel.contention is not None  # it ran compiled to the end
    counts, mac = summary["packets"], summary["mac"]
    assert sum(counts.values()) == summary["broadcasts"] * (summary["robots"] - 1)
    assert counts["collided"] > 0 and counts["lost"] > 0 and counts["in_flight"] > 0
    assert mac["busy"] > 0 and mac["transmitted"] == summary["broadcasts"]
    assert mac["beacons"] == sum(mac[k] for k in ("transmitted", "dropped", "abandoned", "waiting"))


# --- config -----------------------------------------------------------------------------


def test_loss_and_mac_settings_build_their_models(tmp_path):
    path = tmp_path / "radio.yaml"
    path.write_text(
        "radio:\n"
        "  loss:\n"
        "    - {kind: shadowing, sigma_db: 5}\n"
        "    - {kind: gilbert_elliott, p: 0.1, r: 0.2}\n"
        "    - 0.05\n"
        "  mac: {kind: csma, max_backoffs: 2, packet_bytes: 64}\n"
    )
    cfg = load_config(path)
    loss = loss_model(cfg.radio.loss)
    assert isinstance(loss, CompositeLoss)
    kinds = [type(model) for model in loss.models]
    assert kinds == [LogDistanceShadowing, GilbertElliott, IndependentLoss]
    assert loss.models[0].sigma_db == 5 and loss.models[2].p == 0.05
    assert cfg.radio.loss[1] == GilbertElliottLossConfig(p=0.1, r=0.2)
    sim = Simulation(cfg)
    assert isinstance(sim.channel.mac, Csma)
    assert sim.channel.mac.max_backoffs == 2
    assert sim.channel.mac.airtime == pytest.approx(64 * 8 / 250e3)
    assert load_config(overrides=["radio.mac=aloha"]).radio.mac.kind == "aloha"
    assert load_config(overrides=["radio.loss={kind: shadowing}"]).radio.loss == (
        ShadowingLossConfig()
    )
    assert Simulation(load_config()).channel.mac is None
    assert isinstance(loss_model(0.2), IndependentLoss)


@pytest.fixture
def bad_radio(tmp_path):
    files = {
        "bad_kind.yaml": "radio:\n  mac:\n    kind: csmaa\n",
        "bad_field.yaml": "duration: 5\nradio:\n  mac:\n    kind: csma\n    slot: -1\n",
        "order.yaml": "radio:\n  mac: {kind: csma, min_exponent: 4, max_exponent: 2}\n",
        "aloha_slot.yaml": "radio:\n  mac:\n    kind: aloha\n    slot: 0.001\n",
        "loss_kind.yaml": "radio:\n  rate: 2\n  loss:\n    kind: shadowin\n",
        "loss_list.yaml": (
            "radio:\n  loss:\n    - kind: shadowing\n      sigma_db: -2\n"
            "    - kind: gilbert_elliott\n      r: 0\n    - 1.5\n"
        ),
        "loss_number.yaml": "radio:\n  loss: 1.5\n",
        "loss_typo.yaml": "radio:\n  loss:\n    - 0.1\n    - kind: shadowing\n      sigma: 2\n",
    }
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    return tmp_path


@pytest.mark.parametrize(
    ("name", "expected", "message"),
    [
        ("bad_kind.yaml", ["bad_kind.yaml:3: radio.mac.kind"], "did you mean 'csma'?"),
        ("bad_field.yaml", ["bad_field.yaml:5: radio.mac.slot"], "greater than 0"),
        ("order.yaml", ["order.yaml:2: radio.mac"], "max_exponent must be >= min_exponent"),
        ("aloha_slot.yaml", ["aloha_slot.yaml:4: radio.mac.slot"], "unknown key 'slot'"),
        ("loss_kind.yaml", ["loss_kind.yaml:4: radio.loss.kind"], "did you mean 'shadowing'?"),
        (
            "loss_list.yaml",
            [
                "loss_list.yaml:4: radio.loss.0.sigma_db",
                "loss_list.yaml:6: radio.loss.1.r",
                "loss_list.yaml:7: radio.loss.2",
            ],
            "less than or equal to 1",
        ),
        ("loss_number.yaml", ["loss_number.yaml:2: radio.loss"], "(got 1.5)"),
        (
            "loss_typo.yaml",
            ["loss_typo.yaml:5: radio.loss.1.sigma"],
            "unknown key 'sigma'; did you mean 'sigma_db'?\n",
        ),
    ],
)
def test_bad_radio_settings_exit_2_with_file_line_key(bad_radio, name, expected, message):
    proc = asyncmsn("validate", name, cwd=bad_radio)
    assert_error_lines(proc, expected)
    assert message in proc.stderr
