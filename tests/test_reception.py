"""SINR reception: preamble lock, half duplex, the O-QPSK error model, chunked SINR."""

import itertools
import json
import math

import numpy as np
import pytest

from asyncmsn.config.models import ScenarioConfig
from asyncmsn.radio.error_model import chunk_success, oqpsk_ber
from asyncmsn.radio.loss import LogDistanceShadowing
from asyncmsn.radio.propagation import FixedRss, LogDistance
from asyncmsn.radio.reception import (
    ALL_ZERO,
    COLLIDED,
    MEMO,
    WEAK,
    SinrMedium,
    _ber,
    _ber_memo,
    _survives,
    dbm_to_mw,
)
from asyncmsn.simulation import Simulation

AIRTIME = 32 * 8 / 250e3
NOISE_DBM = -106.99


def ber_by_hand(sinr):
    """The standard's formula written out term by term (IEEE 802.15.4 annex E)."""
    total = sum(
        (-1) ** k * math.comb(16, k) * math.exp(20 * sinr * (1 / k - 1)) for k in range(2, 17)
    )
    return min(max(8 / 15 / 16 * total, 0.0), 0.5)


def medium(n=4, **kw):
    return SinrMedium(n, np.random.default_rng(0), **kw)


def send(m, src, t, rx_dbm):
    """One broadcast from ``src`` at ``t``: ``rx_dbm`` maps receivers to received powers."""
    receivers = list(rx_dbm)
    return m.transmit(src, t, AIRTIME, receivers, [t] * len(receivers), list(rx_dbm.values()))


# --- the error model --------------------------------------------------------------------


@pytest.mark.parametrize("db", [-10, -5, -2, 0, 1, 2, 3, 5, 8])
def test_ber_is_the_standards_formula(db):
    g = 10 ** (db / 10)
    assert oqpsk_ber(g) == pytest.approx(ber_by_hand(g), rel=1e-9, abs=1e-15)
    assert _ber(g) == pytest.approx(ber_by_hand(g), rel=1e-9, abs=1e-15)
    assert chunk_success(g, 100) == pytest.approx((1 - ber_by_hand(g)) ** 100, rel=1e-9)


def test_ber_shortcut_and_memo_give_the_sums_own_bits():
    """Above ``ALL_ZERO`` every term of the sum is exactly 0; the memo returns what it stored."""
    high = np.array([ALL_ZERO + 1e-9, 80.0, 1e3, 1e9])
    assert np.all(oqpsk_ber(high) == 0.0) and all(ber_by_hand(g) == 0.0 for g in high)
    assert all(_ber(g) == 0.0 for g in high)
    memo = np.full((MEMO, 2), np.nan)
    g = np.concatenate([np.random.default_rng(2).uniform(0, 80, 5000), [0.0, ALL_ZERO]])
    first = [_ber_memo(x, memo) for x in g]
    again = [_ber_memo(x, memo) for x in g]  # hits, or recomputed after a clash
    assert first == again == [_ber(x) for x in g]
    assert np.count_nonzero(memo[:, 0] == memo[:, 0]) > 1000  # it does remember


def test_ber_limits():
    assert oqpsk_ber(0.0) == pytest.approx(0.5)  # no signal: a coin per bit
    g = np.logspace(-2, 1, 200)
    assert np.all(np.diff(oqpsk_ber(g)) <= 1e-15)  # more SINR, fewer errors
    assert oqpsk_ber(10.0) < 1e-40


# --- hand-built cases -------------------------------------------------------------------


def test_a_lone_frame_at_high_snr_is_delivered():
    m = medium()
    codes = send(m, 0, 0.0, {1: -60.0})
    assert codes[0] >= 0  # locked
    assert m.success_probability(codes)[0] == pytest.approx(1.0, abs=1e-12)
    collided, lost = m.fates(codes)
    assert not collided[0] and not lost[0]


def test_a_lone_frame_below_the_lock_threshold_is_lost_not_collided():
    m = medium()
    codes = send(m, 0, 0.0, {1: NOISE_DBM - 6.0})  # SNR −6 dB < −5 dB
    assert codes[0] == WEAK
    collided, lost = m.fates(codes)
    assert lost[0] and not collided[0]


def test_a_stronger_second_frame_during_a_lock_is_lost_no_relock():
    m = medium()
    first = send(m, 0, 0.0, {2: -85.0})
    second = send(m, 1, 0.3e-3, {2: -50.0})  # 35 dB stronger, mid-reception
    assert first[0] >= 0 and second[0] == COLLIDED
    # The first is swamped for the rest of its reception; the second was never received.
    assert m.success_probability(first)[0] < 1e-12
    assert m.fates(second)[0][0]
    assert m.fates(first)[0][0]
    # The receiver is free again after the first frame's end, though the second still plays.
    third = send(m, 3, 1.1e-3, {2: -40.0})
    assert third[0] >= 0


def test_a_frame_starting_during_the_receivers_transmission_is_lost():
    m = medium()
    send(m, 1, 0.0, {})  # robot 1 transmits [0, 1.024 ms), nobody in range
    codes = send(m, 0, 0.5e-3, {1: -40.0})
    assert codes[0] == COLLIDED
    # Also in the TX-to-RX turnaround after it, and not after that.
    assert send(m, 2, 1.1e-3, {1: -40.0})[0] == COLLIDED
    assert send(m, 3, 1.024e-3 + 192e-6 + 2 * AIRTIME, {1: -40.0})[0] >= 0


def test_transmitting_during_a_lock_loses_the_locked_frame():
    m = medium()
    codes = send(m, 0, 0.0, {1: -40.0})
    assert codes[0] >= 0
    send(m, 1, 0.5e-3, {})  # the receiver starts its own transmission
    assert m.success_probability(codes)[0] == 0.0
    collided, lost = m.fates(codes)
    assert collided[0] and not lost[0]


def test_three_frame_overlap_is_the_product_over_chunks_worked_by_hand():
    """C starts first while the receiver is deaf, A locks, B joins, C ends, A ends.

    Receiver 9 transmits on [−1.6, −0.576) ms, so it cannot lock C (starting at −0.5 ms, in
    its TX-to-RX turnaround). A (−90 dBm) starts at 0 against C (−90.5 dBm) and noise: +0.4 dB,
    it locks. B (−92 dBm) starts at 0.3 ms; C ends at 0.524 ms; A ends at 1.024 ms.
    """
    m = medium(n=10)
    send(m, 9, -1.6e-3, {})
    c = send(m, 5, -0.5e-3, {9: -90.5})
    a = send(m, 6, 0.0, {9: -90.0})
    b = send(m, 7, 0.3e-3, {9: -92.0})
    assert c[0] == COLLIDED and a[0] >= 0 and b[0] == COLLIDED
    pa, pb, pc, noise = (10 ** (x / 10) for x in (-90.0, -92.0, -90.5, NOISE_DBM))
    end_c = -0.5e-3 + AIRTIME
    chunks = [
        (0.3e-3, pc),  # [0, 0.3 ms): C
        (end_c - 0.3e-3, pb + pc),  # [0.3, 0.524 ms): B and C
        (AIRTIME - end_c, pb),  # [0.524, 1.024 ms): B
    ]
    factors = [(1 - ber_by_hand(pa / (noise + i))) ** (sec * 250e3) for sec, i in chunks]
    assert all(f < 0.9999 for f in factors)  # a case where every chunk matters
    expected = math.prod(factors)
    assert m.success_probability(a)[0] == pytest.approx(expected, rel=1e-9)


def test_sensing_busy_by_energy_lock_and_transmission():
    m = medium()
    send(m, 0, 0.0, {1: -90.0, 2: -100.0})  # 1 locks; 2 locks too (SNR 7 dB)
    assert m.busy(1, 0.5e-3) and m.busy(0, 0.5e-3)
    assert not m.busy(3, 0.5e-3)
    m2 = medium(cca_threshold_dbm=-96.58)
    send(m2, 1, 0.0, {})
    send(m2, 0, 0.1e-3, {1: -99.0, 2: -99.0})  # 1 is deaf (transmitting), 2 locks
    assert m2.busy(2, 0.5e-3)
    m3 = medium(lock_threshold_db=20.0)  # nothing locks: sensing by energy alone
    send(m3, 0, 0.0, {1: -99.0, 2: -90.0})
    assert not m3.busy(1, 0.5e-3) and m3.busy(2, 0.5e-3)
    m4 = medium(lock_threshold_db=20.0, cca_threshold_dbm=None)
    send(m4, 0, 0.0, {1: -99.0})
    assert m4.busy(1, 0.5e-3) and not m4.busy(1, 1.1e-3)


def test_tables_and_records_grow_without_changing_outcomes():
    """A receiver with more copies on the air than its table holds, more locks than records."""
    rng = np.random.default_rng(5)
    events = [(int(rng.integers(1, 40)), float(t)) for t in np.sort(rng.uniform(0, 0.01, 60))]
    probs = []
    for width_grows in (False, True):
        m = medium(n=40)
        if width_grows:
            m.rec = np.zeros((2, m.rec.shape[1]))  # tiny ring: forces growth
        codes = [send(m, src, t, {0: -80.0 - src % 7}) for src, t in events]
        probs.append(np.concatenate([m.success_probability(c) for c in codes]))
    np.testing.assert_array_equal(probs[0], probs[1])


def test_the_survival_bounds_decide_as_exp_does():
    """``_survives(u, x)`` is ``u < exp(x)``: draws far from exp(x), at it and next to it."""
    rng = np.random.default_rng(8)
    logs = np.concatenate(
        [
            -(10.0 ** rng.uniform(-300, 3, 4000)),  # as a lock's log: −1e-300 .. −1000
            -rng.uniform(0, 2, 2000),
            [0.0, -0.0, -1e-320, -5e-324, -1e-17, -1e-16, -1.0, -2.0, -745.0, -746.0, -1e300],
        ]
    )
    cases = []
    for x in logs.tolist():
        e = math.exp(x)
        near = [e, math.nextafter(e, 0.0), math.nextafter(e, 1.0), 1.0 + x, 1.0 + x + x * x / 2]
        near += [e + k * 2.0**-45 for k in (-3, -1, 1, 3)] + rng.uniform(0, 1, 4).tolist()
        cases += [(u, x) for u in near if 0.0 <= u < 1.0]
    cases += [(float(u), -float(rng.exponential(0.05))) for u in rng.uniform(0, 1, 20000)]
    assert [_survives(u, x) for u, x in cases] == [u < math.exp(x) for u, x in cases]


def test_deliveries_are_the_fates_masks():
    """``deliveries`` of groups gives ``fates``' outcomes, draw for draw, and their receivers."""
    rng = np.random.default_rng(9)
    n = 12
    times = np.sort(rng.uniform(0, 0.03, 80))
    transmissions = [(int(rng.integers(n)), float(t)) for t in times]
    powers = rng.uniform(-115, -80, (n, n))
    listening = rng.uniform(size=n) < 0.7
    heard = [
        np.array([j for j in range(n) if j != s and rng.uniform() < 0.8]) for s, _ in transmissions
    ]
    results = []
    for batched in (False, True):
        m = medium(n=n)
        groups = []
        for (src, t), receivers in zip(transmissions, heard, strict=True):
            if len(receivers):
                codes = m.transmit(src, t, AIRTIME, receivers, [t] * len(receivers),
                                   powers[src, receivers])  # fmt: skip
                groups.append((receivers, codes))
        for everyone in (True, False):
            picked = groups[: len(groups) // 2] if everyone else groups[len(groups) // 2 :]
            receivers = np.concatenate([r for r, _ in picked])
            codes = np.concatenate([c for _, c in picked])
            sizes = np.array([len(r) for r, _ in picked])
            if batched:
                kept, offsets, counts = m.deliveries(
                    codes, receivers, sizes, None if everyone else listening
                )
                results.append((kept.tolist(), offsets.tolist(), counts.tolist()))
                continue
            spoiled, faded = m.fates(codes)
            keep = ~(spoiled | faded)
            down = keep & ~listening[receivers] if not everyone else np.zeros_like(keep)
            keep &= ~down
            ends = np.cumsum(sizes)
            offsets = [0] + [int(np.count_nonzero(keep[:e])) for e in ends]
            counts = [int(np.count_nonzero(x)) for x in (spoiled, faded, down, keep)]
            results.append((receivers[keep].tolist(), offsets, counts))
    assert results[:2] == results[2:]
    assert all(c > 0 for c in results[0][2][:2] + results[1][2][:3])  # every outcome occurs


# --- against a brute-force implementation of the same rule --------------------------------


def brute_force(transmissions, powers_dbm, n, noise_dbm=NOISE_DBM, threshold=-5.0, turn=192e-6):
    """Success probability of every copy by the rule, from the whole schedule at once.

    ``transmissions``: (src, t) in time order; ``powers_dbm[src][dst]``: received power.
    Returns {(index of transmission, dst): probability}. Each receiver's copies are taken
    in arrival order and every quantity is summed over the whole schedule (no windows, no
    state carried between copies but the lock), so it shares nothing with the medium's
    bookkeeping.
    """
    noise = 10 ** (noise_dbm / 10)
    powers_dbm = np.asarray(powers_dbm, dtype=float)
    senders = np.array([s for s, _ in transmissions], dtype=int)
    starts = np.array([t for _, t in transmissions], dtype=float)
    ends = starts + AIRTIME
    result = {}
    for j in range(n):
        arriving = np.flatnonzero(senders != j)  # transmission indices, in time order
        s_all, e_all = starts[arriving], ends[arriving]
        mw_all = 10 ** (powers_dbm[senders[arriving], j] / 10)
        own_s, own_e = starts[senders == j], ends[senders == j]
        cut_points = np.concatenate([s_all, e_all])

        def interference(t, skip, s_all=s_all, e_all=e_all, mw_all=mw_all):
            on = (s_all <= t) & (t < e_all)
            on[skip] = False
            return mw_all[on].sum()

        lock_end = -math.inf
        for position, k in enumerate(arriving.tolist()):
            start, end, p = s_all[position], e_all[position], mw_all[position]
            deaf = bool(np.any((own_s < end) & (start < own_e + turn)))
            if start < lock_end or deaf:
                result[(k, j)] = 0.0
                continue
            if 10 * math.log10(p / (noise + interference(start, position))) <= threshold:
                result[(k, j)] = 0.0
                continue
            lock_end = end
            inside = cut_points[(start < cut_points) & (cut_points < end)]
            cuts = np.unique(np.concatenate([[start, end], inside]))
            prob = 1.0
            for lo, hi in itertools.pairwise(cuts):
                sinr = p / (noise + interference(lo, position))
                prob *= (1 - ber_by_hand(sinr)) ** ((hi - lo) * 250e3)
            # The receiver transmitting during the lock spoils it.
            if np.any((start < own_s) & (own_s < end)):
                prob = 0.0
            result[(k, j)] = prob
    return result


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_compiled_bookkeeping_equals_brute_force_on_random_schedules(seed):
    rng = np.random.default_rng(seed)
    n = 6
    # Dense traffic: many overlaps, locks, half-duplex cases.
    times = np.sort(rng.uniform(0, 0.02, 40))
    transmissions = [(int(rng.integers(n)), float(t)) for t in times]
    powers = rng.uniform(-100, -80, (n, n))
    m = medium(n=n)
    codes = []
    for src, t in transmissions:
        receivers = [j for j in range(n) if j != src]
        codes.append(
            m.transmit(src, t, AIRTIME, receivers, [t] * len(receivers), powers[src, receivers])
        )
    expected = brute_force(transmissions, powers, n)
    for k, (src, _) in enumerate(transmissions):
        got = m.success_probability(codes[k])
        receivers = [j for j in range(n) if j != src]
        want = [expected[(k, j)] for j in receivers]
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12)


# --- whole runs -------------------------------------------------------------------------


def clique(mac, rate, duration=6.0, seed=4, packets=False, **extra):
    return ScenarioConfig.model_validate(
        dict(
            seed=seed,
            duration=duration,
            robots=dict(count=20, placement=dict(kind="uniform", box=[0, 0, 10, 10])),
            controller=dict(enabled=False),
            radio=dict(range=150, rate=rate, jitter=0.5, mac=dict(kind=mac, **extra)),
            logging=dict(packets=packets),
            coverage=dict(enabled=False),
        )
    )


def test_clique_delivered_count_matches_brute_force_probabilities():
    """ALOHA transmits at creation, so the packet log's send times are the schedule.

    The brute force gives every copy's success probability from the schedule; the delivered
    count is a sum of independent Bernoulli draws with those probabilities.
    """
    cfg = clique(
        "aloha", 20.0, duration=3.0, packets=True, path_loss=dict(kind="fixed_rss", rss_dbm=-70)
    )
    result = Simulation(cfg).run()
    log = result.tables["packets"]
    sends = log.drop_duplicates(["src", "t_send"]).sort_values("t_send")
    transmissions = list(zip(sends["src"].astype(int), sends["t_send"].astype(float), strict=True))
    powers = np.full((20, 20), -70.0)
    expected = brute_force(transmissions, powers, 20)
    done = log[log["status"] != "in_flight"]
    index = {(s, t): k for k, (s, t) in enumerate(transmissions)}
    probs = np.array(
        [
            expected[(index[(s, t)], d)]
            for s, t, d in zip(done["src"], done["t_send"], done["dst"], strict=True)
        ]
    )
    delivered = int((done["status"] == "delivered").sum())
    mean, sd = probs.sum(), math.sqrt((probs * (1 - probs)).sum())
    assert 0.05 < 1 - mean / len(probs) < 0.6  # enough contention for the test to matter
    assert abs(delivered - mean) <= 4 * sd + 1, (delivered, mean, sd)
    # Equal powers: a good share of overlapped copies survive (0 dB SINR, spreading gain).
    assert result.summary["packets"]["delivered"] > 0


def test_sinr_delivers_more_than_the_collision_rule_at_equal_power():
    sinr = Simulation(clique("csma", 20.0, path_loss=dict(kind="fixed_rss", rss_dbm=-60))).run()
    old = Simulation(clique("csma", 20.0, reception="collision")).run()
    assert sinr.summary["mac"]["transmitted"] > 0
    frac = [r.summary["packets"]["delivered"] / (r.summary["broadcasts"] * 19) for r in (sinr, old)]
    assert frac[0] > frac[1]


def test_sinr_runs_are_bit_identical():
    cfg = clique("csma", 20.0, duration=3.0, packets=True)
    a, b = Simulation(cfg).run(), Simulation(cfg).run()
    assert json.dumps(a.summary, sort_keys=True) == json.dumps(b.summary, sort_keys=True)
    assert a.tables["packets"].equals(b.tables["packets"])


@pytest.mark.parametrize("packets", [True, False], ids=["logged", "batched"])
def test_deferred_arrivals_equal_event_driven_delivery_under_sinr(packets):
    """Without a packet log, deferred copies are settled a batch at once (``_flush_sinr``)."""
    cfg = ScenarioConfig.model_validate(
        dict(
            seed=11,
            duration=4.0,
            robots=dict(count=15, placement=dict(kind="uniform", box=[0, 0, 90, 90])),
            controller=dict(enabled=True, update="periodic"),
            radio=dict(
                rate=15.0,
                jitter=0.1,
                range=60.0,
                loss=dict(kind="shadowing", sigma_db=4),
                mac=dict(kind="csma", propagation=True),
                latency=dict(kind="uniform", high=0.01),
            ),
            logging=dict(packets=packets, interval=0.25),
        )
    )
    lazy = Simulation(cfg)
    assert lazy.channel.deferred
    eager = Simulation(cfg)
    eager.channel.deferred = False
    a, b = lazy.run(), eager.run()
    assert a.summary["packets"]["collided"] > 0 and a.summary["packets"]["lost"] > 0
    assert json.dumps(a.summary, sort_keys=True) == json.dumps(b.summary, sort_keys=True)
    for name in a.tables:
        assert a.tables[name].equals(b.tables[name]), name


# --- powers -----------------------------------------------------------------------------


def test_log_distance_defaults_are_ns3s():
    model = LogDistance()
    d = np.array([0.5, 1.0, 10.0, 100.0])
    np.testing.assert_allclose(model.rx_power_dbm(d), [-46.6777, -46.6777, -76.6777, -106.6777])
    assert FixedRss(-70.0).rx_power_dbm(d).tolist() == [-70.0] * 4
    assert dbm_to_mw(-30.0) == pytest.approx(1e-3)


def test_shadowing_draw_decides_existence_and_power_consistently():
    model = LogDistanceShadowing(sigma_db=4.0)
    a = np.zeros(2)
    b = np.column_stack([np.linspace(50, 150, 4000), np.zeros(4000)])
    kept_ref = model.keep(0, np.arange(4000), a, b, 0.0, np.random.default_rng(3))
    kept, power = model.keep_with_power(a, b, np.random.default_rng(3))
    np.testing.assert_array_equal(kept, kept_ref)  # the same draws, the same copies
    np.testing.assert_array_equal(kept, power > model.sensitivity_dbm)
    z = (power - model.mean_rx_power_dbm(b[:, 0])) / 4.0
    assert abs(z.mean()) < 0.1 and abs(z.std() - 1) < 0.05


def test_reception_config_defaults_and_errors():
    from asyncmsn.config.radio_models import AlohaConfig, CsmaConfig

    assert CsmaConfig().reception_kind == "sinr" and AlohaConfig().reception_kind == "sinr"
    assert AlohaConfig(capture_threshold_db=6).reception_kind == "collision"
    with pytest.raises(ValueError, match="needs reception: collision"):
        CsmaConfig(reception="sinr", capture_threshold_db=6)
