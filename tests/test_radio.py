import json

import numpy as np
import pytest
import simpy
from scipy import stats

from asyncmsn.radio.channel import Channel, CopyStatus, PacketLog
from asyncmsn.radio.delay import ConstantDelay, ExponentialDelay, UniformDelay
from asyncmsn.radio.index import RangeIndex
from asyncmsn.radio.loss import CompositeLoss, IndependentLoss
from asyncmsn.radio.packet import Packet
from asyncmsn.robot.state import Kinematics
from asyncmsn.simulation import Simulation, run
from tests.helpers import scenario


def brute_force_in_range(positions, i, radio_range):
    d = np.linalg.norm(positions - positions[i], axis=1)
    d[i] = np.inf
    return np.flatnonzero(d <= radio_range)


def test_range_index_stays_exact_under_motion():
    """Random inputs changed at random times: the index always matches brute force."""
    rng = np.random.default_rng(3)
    n = 120
    kin = Kinematics(rng.uniform(0, 400, size=(n, 2)))
    kin.v[:] = rng.normal(scale=3.0, size=(n, 2))
    index = RangeIndex(kin, radio_range=60.0, margin=5.0)
    t = 0.0
    for _ in range(600):
        t += rng.exponential(0.05)
        i = int(rng.integers(n))
        kin.advance(i, t)
        kin.u[i] = rng.normal(scale=2.0, size=2)
        index.note_change(i, t)
        sender = int(rng.integers(n))
        got, where = index.within_range(sender, t)
        truth = kin.positions_at(t)
        np.testing.assert_array_equal(got, brute_force_in_range(truth, sender, 60.0))
        np.testing.assert_allclose(where, truth[got])
    assert index.rebuilds > 1  # motion forced fresh snapshots


@pytest.mark.parametrize("n", [0, 1, 2, 300])
def test_range_index_rows_are_the_lexsorted_pairs(n):
    """The index's candidate rows: every pair within range + 2 margins, by sender then
    receiver (as ``np.lexsort`` orders them, which the index no longer calls)."""
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(n)
    kin = Kinematics(rng.uniform(0, 400, size=(n, 2)))
    index = RangeIndex(kin, radio_range=60.0, margin=5.0)
    pairs = cKDTree(kin.positions_at(index.t_ref)).query_pairs(70.0, output_type="ndarray")
    src = np.concatenate([pairs[:, 0], pairs[:, 1]])
    dst = np.concatenate([pairs[:, 1], pairs[:, 0]])
    order = np.lexsort((dst, src))
    assert index.indices.dtype == np.int64 and index.indptr.dtype == np.intp
    np.testing.assert_array_equal(index.indices, dst[order])
    np.testing.assert_array_equal(index.indptr, np.searchsorted(src[order], np.arange(n + 1)))
    assert n < 300 or len(index.indices) > 1000


def test_static_robots_never_rebuild_the_index():
    cfg = scenario(
        robots={"count": 40, "placement": {"kind": "uniform", "box": [0, 0, 300, 300]}},
        controller={"enabled": False},
        radio={"rate": 10, "jitter": 0.3},
        duration=3,
    )
    result = run(cfg)
    assert result.summary["index_rebuilds"] == 1


def packet_run(loss, latency, n=30, duration=4.0, rate=10.0, seed=1):
    cfg = scenario(
        seed=seed,
        robots={"count": n, "placement": {"kind": "uniform", "box": [0, 0, 250, 250]}},
        controller={"enabled": False},
        radio={"range": 100, "rate": rate, "jitter": 0.5, "loss": loss, "latency": latency},
        logging={"packets": True},
        duration=duration,
    )
    return run(cfg)


@pytest.mark.parametrize("loss", [0.0, 0.1, 0.5])
def test_delivered_fraction_matches_loss_within_binomial_tolerance(loss):
    result = packet_run(loss, 0.0)
    counts = result.summary["packets"]
    in_range = counts["delivered"] + counts["lost"] + counts["in_flight"] + counts["receiver_down"]
    delivered = counts["delivered"] + counts["in_flight"]
    sigma = np.sqrt(in_range * loss * (1 - loss))
    assert abs(delivered - (1 - loss) * in_range) <= 4 * sigma + 1e-9
    assert in_range > 2000


def test_every_copy_is_accounted_for_and_nothing_out_of_range_arrives():
    cfg = scenario(
        seed=4,
        robots={"count": 30, "placement": {"kind": "uniform", "box": [0, 0, 250, 250]}},
        controller={"enabled": False},
        radio={
            "range": 100,
            "rate": 10,
            "jitter": 0.5,
            "loss": 0.2,
            "latency": {"kind": "uniform", "low": 0.0, "high": 0.05},
        },
        logging={"packets": True},
        duration=4,
    )
    sim = Simulation(cfg)
    result = sim.run()
    summary = result.summary
    assert sum(summary["packets"].values()) == summary["broadcasts"] * (summary["robots"] - 1)
    packets = result.tables["packets"]
    positions = result.initial_positions  # robots are static
    d = np.linalg.norm(positions[packets["src"]] - positions[packets["dst"]], axis=1)
    assert (d <= 100.0).all()
    # Conversely every in-range receiver got each broadcast: logged, or still in the air.
    offered = sum(
        robot.seq * len(brute_force_in_range(positions, robot.id, 100.0)) for robot in sim.robots
    )
    assert len(packets) + summary["packets"]["in_flight"] == offered
    delivered = packets[packets["status"] == "delivered"]
    assert (delivered["t_recv"] >= delivered["t_send"]).all()
    assert packets.loc[packets["status"] == "lost", "t_recv"].isna().all()


def latency_samples(latency):
    result = packet_run(0.0, latency, n=25, duration=3.0)
    packets = result.tables["packets"]
    delivered = packets[packets["status"] == "delivered"]
    return (delivered["t_recv"] - delivered["t_send"]).to_numpy()


def test_constant_latency_is_exact():
    samples = latency_samples(0.004)
    np.testing.assert_allclose(samples, 0.004, atol=1e-12)


def test_uniform_latency_matches_distribution():
    samples = latency_samples({"kind": "uniform", "low": 0.002, "high": 0.03})
    assert samples.min() >= 0.002 - 1e-12 and samples.max() <= 0.03 + 1e-12
    assert stats.kstest(samples, stats.uniform(0.002, 0.028).cdf).pvalue > 1e-3


def test_exponential_latency_matches_distribution():
    samples = latency_samples({"kind": "exponential", "mean": 0.01})
    assert stats.kstest(samples, stats.expon(scale=0.01).cdf).pvalue > 1e-3
    assert samples.mean() == pytest.approx(0.01, rel=0.1)


def test_failed_receiver_gets_nothing():
    env = simpy.Environment(0.0)  # float times, as a Simulation keeps them
    kin = Kinematics(np.array([[0.0, 0.0], [10.0, 0.0], [20.0, 0.0]]))
    channel = Channel(
        env,
        RangeIndex(kin, 50.0),
        IndependentLoss(0.0),
        ConstantDelay(0.01),
        np.random.default_rng(0),
        np.random.default_rng(1),
        PacketLog(),
    )
    received = []
    channel.attach(lambda packet, receivers: received.extend(receivers.tolist()))
    channel.broadcast(Packet(0, 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    channel.set_listening(2, False)  # fails while the copy is in the air
    env.run()
    assert received == [1]
    counts = channel.status_counts()
    assert counts["delivered"] == 1 and counts["receiver_down"] == 1
    assert counts["in_flight"] == 0


def test_delay_models_reference_values():
    rng = np.random.default_rng(5)
    a, b = np.zeros(2), np.zeros((4, 2))
    np.testing.assert_array_equal(ConstantDelay(0.5).delay(a, b, rng), 0.5)
    samples = UniformDelay(1.0, 2.0).delay(a, np.zeros((20000, 2)), rng)
    assert samples.mean() == pytest.approx(1.5, abs=0.01)
    samples = ExponentialDelay(0.2).delay(a, np.zeros((20000, 2)), rng)
    assert samples.mean() == pytest.approx(0.2, rel=0.03)
    both = CompositeLoss(IndependentLoss(0.5), IndependentLoss(0.2))
    np.testing.assert_allclose(both.delivery_probability(a, b), 0.4)
    assert CopyStatus.DELIVERED == 0


@pytest.mark.parametrize(
    "controller",
    [{"enabled": False}, {"enabled": True, "update": "periodic"}],
    ids=["off", "periodic"],
)
@pytest.mark.parametrize("latency", [0.0, 0.2, {"kind": "uniform", "high": 0.3}], ids=str)
def test_deferred_arrivals_equal_event_driven_delivery(controller, latency):
    """Arrivals applied lazily at the next read give exactly the event-driven tables."""
    cfg = scenario(
        seed=9,
        robots={"count": 15, "placement": {"kind": "uniform", "box": [0, 0, 90, 90]}},
        controller=controller,
        radio={"rate": 4.0, "jitter": 0.0, "loss": 0.2, "latency": latency, "range": 50.0},
        logging={"packets": True, "interval": 0.25},
        duration=6.0,
    )
    lazy = Simulation(cfg)
    assert lazy.channel.deferred
    eager = Simulation(cfg)
    eager.channel.deferred = False
    a, b = lazy.run(), eager.run()
    assert json.dumps(a.summary, sort_keys=True) == json.dumps(b.summary, sort_keys=True)
    for name in a.tables:
        assert a.tables[name].equals(b.tables[name]), name
