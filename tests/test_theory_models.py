"""The exact models of ``asyncmsn.theory`` against a brute force written here, independently.

The brute force (:func:`brute_force`) is the linearised fleet simulated naively: a list of
timed events built up front (beacons, copies with their delays and losses, inner-loop
ticks), every robot advanced in closed form between consecutive events, a dict of held
packets, and ``u_i = -Σ_j K_ij z_j`` read off the stiffness matrix itself (``z_i`` the own
displacement, ``z_j`` the held, or dead-reckoned, position of neighbour j). It shares no code
with ``asyncmsn.theory.network`` (lazy per-robot flows, ``D``/``O`` blocks, arrays of pairs).
"""

import itertools
import math

import numpy as np
import pytest

from asyncmsn import theory
from asyncmsn.geometry import gabriel_edges
from asyncmsn.theory.equilibrium import relax
from asyncmsn.theory.lifted import SynchronousModel, tick_offsets
from asyncmsn.theory.loss import mean_square_contraction, second_moment_operator
from asyncmsn.theory.montecarlo import Delay, replicate
from asyncmsn.theory.network import LinearNetwork

K_GAIN, C, KV = 0.25, 40.0, 1.0


def random_equilibrium(n: int, seed: int, spread: float = 1.0):
    """A (stressed) equilibrium of the Gabriel graph of n random points, self-consistent.

    Random points are relaxed with their Gabriel graph held, the graph is rebuilt, and so on
    until it no longer changes; seeds are tried in turn from ``seed`` until that happens.
    """
    for attempt in itertools.count(seed):
        rng = np.random.default_rng(attempt)
        positions = rng.uniform(0, spread * C * math.sqrt(n), size=(n, 2))
        try:
            with np.errstate(divide="ignore", invalid="ignore"):
                for _ in range(10):
                    edges = gabriel_edges(positions)
                    positions = relax(positions, edges, K_GAIN, C).positions
                    if np.array_equal(gabriel_edges(positions), edges):
                        return positions, edges
        except ValueError:  # robots met: try the next seed
            continue


def network_of(positions, edges, radio_range):
    stiffness = theory.tangent_stiffness(positions, edges, K_GAIN, C)
    gaps = np.linalg.norm(positions[:, None] - positions[None, :], axis=2)
    hears = np.argwhere(np.triu(gaps <= radio_range, 1))
    return LinearNetwork.build(stiffness, edges, KV, hears=hears), stiffness


# --- the brute force -----------------------------------------------------------------------


def held_input(blocks, x, v, table, neighbours, hold, i, t):
    """Robot i's input at t: its own state now, its neighbours' held (or dead-reckoned) packets."""
    total = -blocks[i, :, i, :] @ x[i] - KV * v[i]
    for j in range(len(x)):
        if (i, j) in neighbours:
            pos, vel, stamp = table[(i, j)]
            if hold == "predict":
                pos = pos + (t - stamp) * vel
            total = total - blocks[i, :, j, :] @ pos
    return total


def brute_force(stiffness, neighbours, events, hold, x0, v0, u0, held, record):
    """Run the linearised fleet through ``events``; return (x, v) at the ``record`` times.

    Args:
        stiffness: K (2n, 2n).
        neighbours: Set of directed pairs (i, j): i holds a spring to j.
        events: (time, order, kind, data) tuples: ``("send", j)`` stores the packet of j under
            a key; ``("arrive", (i, j, key))``; ``("tick", None)``. Order breaks ties.
        hold: zoh, neighbours or predict.
        x0, v0, u0: Initial (n, 2) arrays.
        held: Dict (i, j) -> (position, velocity, stamp) at the start; also packets already
            in flight, keyed ("old", key) -> (position, velocity, stamp, sender).
        record: Sorted times at which to return (x, v).
    """
    n = len(x0)
    blocks = stiffness.reshape(n, 2, n, 2)
    x, v, u = x0.astype(float).copy(), v0.astype(float).copy(), u0.astype(float).copy()
    table = {key: value for key, value in held.items() if key[0] != "old"}
    packets = {key[1]: value for key, value in held.items() if key[0] == "old"}
    now, out, pending = 0.0, [], list(record)

    def advance(t):
        nonlocal x, v, now
        dt = t - now
        x = x + dt * v + 0.5 * dt * dt * u
        v = v + dt * u
        now = t

    def control(i, t):
        return held_input(blocks, x, v, table, neighbours, hold, i, t)

    for t, _, kind, data in sorted(events, key=lambda e: (e[0], e[1])):
        while pending and pending[0] <= t:
            advance(pending.pop(0))
            out.append((x.copy(), v.copy()))
        advance(t)
        if kind == "send":
            j, key = data
            packets[key] = (x[j].copy(), v[j].copy(), t, j)
        elif kind == "arrive":
            i, j, key = data
            pos, vel, stamp, sender = packets[key]
            assert sender == j
            if (i, j) in neighbours and stamp >= table[(i, j)][2]:
                table[(i, j)] = (pos, vel, stamp)
            u[i] = control(i, t)
        else:
            for i in range(n):
                u[i] = control(i, t)
    for t in pending:
        advance(t)
        out.append((x.copy(), v.copy()))
    return out


def synchronous_events(hears, h, tau, rate, periods, rounds_in_flight, delivered=None):
    """Beacons at k h, copies arriving at k h + τ, ticks at m / rate (None: no ticks)."""
    events = []
    for k in range(periods):
        for j in sorted({int(s) for _, s in hears}):
            events.append((k * h, 0, "send", (j, (k, j))))
    for k in range(-rounds_in_flight, periods):
        for i, j in hears:
            if delivered is None or delivered(k, i, j):
                events.append((k * h + tau, 1, "arrive", (int(i), int(j), (k, int(j)))))
    if rate is not None:
        for m in range(math.ceil(periods * h * rate)):
            events.append((m / rate, 2, "tick", None))
    return [e for e in events if e[0] < periods * h]


def lifted_start(model, rng):
    """A random lifted state and the brute force's matching initial condition."""
    net, layout = model.net, model.layout
    xi = rng.normal(size=layout.size)
    s = layout.slices
    x0, v0, u0 = (xi[s[key]].reshape(-1, 2) for key in ("x", "v", "u"))
    y = xi[s["y"]].reshape(-1, 2)
    w = xi[s["w"]].reshape(-1, 2) if "w" in s else np.zeros_like(y)
    # The held packet is older than every round in flight: stamp it -(q + 1) h, with the
    # position that dead-reckons to y at t = 0.
    stamp = -(layout.rounds + 1) * model.h
    held = {
        (int(i), int(j)): (y[p] + stamp * w[p], w[p], stamp)
        for p, (i, j) in enumerate(net.pairs.tolist())
    }
    for b in range(layout.rounds):  # round sent at -(b + 1) h
        bx = xi[s[f"bx{b}"]].reshape(-1, 2)
        bv = xi[s[f"bv{b}"]].reshape(-1, 2) if f"bv{b}" in s else np.zeros_like(bx)
        for j in range(net.n):
            held[("old", (-(b + 1), j))] = (bx[j], bv[j], -(b + 1) * model.h, j)
    return xi, x0, v0, u0, held


def directed(hears):
    return [(int(i), int(j)) for i, j in hears.tolist()]


SMALL = random_equilibrium(7, seed=3)


@pytest.fixture(scope="module")
def small():
    positions, edges = SMALL
    net, stiffness = network_of(positions, edges, 1.8 * C)
    assert len(net.hears) > len(net.pairs)  # some copies come from non-neighbours
    return net, stiffness


@pytest.mark.parametrize(
    ("hold", "tau_over_h", "ticks_per_period"),
    [
        ("zoh", 0.0, None),
        ("zoh", 0.3, None),
        ("zoh", 1.4, None),
        ("neighbours", 0.0, 7),
        ("neighbours", 0.3, 7),
        ("neighbours", 0.0, 7 / 3),  # the ticks drift: a cycle of 3 periods
        ("predict", 0.0, 6),
        ("predict", 1.4, 6),
    ],
)
def test_lifted_map_is_the_brute_force(small, hold, tau_over_h, ticks_per_period):
    net, stiffness = small
    h = 1.3
    tau = tau_over_h * h
    rate = None if ticks_per_period is None else ticks_per_period / h
    model = SynchronousModel(net, hold, h, tau, rate)
    periods = 6
    xi, x0, v0, u0, held = lifted_start(model, np.random.default_rng(1))
    events = synchronous_events(directed(net.hears), h, tau, rate, periods, model.q)
    neighbours = set(held) - {k for k in held if k[0] == "old"}
    record = [k * h for k in range(1, periods + 1)]
    states = brute_force(stiffness, neighbours, events, hold, x0, v0, u0, held, record)
    s = model.layout.slices
    for k, (x, v) in enumerate(states, start=1):
        xi = model.period_map(k - 1) @ xi
        expected = np.concatenate([x.ravel(), v.ravel()])
        got = np.concatenate([xi[s["x"]], xi[s["v"]]])
        assert np.linalg.norm(got - expected) <= 1e-9 * np.linalg.norm(expected)


def test_lifted_zoh_and_latency_are_the_closed_forms():
    lattice = theory.hex_patch(2, C)
    edges = gabriel_edges(lattice)
    net, stiffness = network_of(lattice, edges, 55.0)
    for h in (0.5, 1.0, 1.6):
        zoh = theory.predict(lattice, edges, K_GAIN, C, KV, h=h).contraction
        assert SynchronousModel(net, "zoh", h).contraction() == pytest.approx(zoh, rel=1e-9)
        for tau in (0.2, 1.3):
            closed = theory.latency_hold_contraction(stiffness, KV, h, tau)
            lifted = SynchronousModel(net, "zoh", h, tau).contraction()
            assert lifted == pytest.approx(closed, rel=1e-9)


def test_inner_loop_tends_to_the_continuous_neighbours_hold():
    lattice = theory.hex_patch(2, C)
    edges = gabriel_edges(lattice)
    net, stiffness = network_of(lattice, edges, 55.0)
    h = 2.0
    continuous = theory.neighbours_hold_spectral_radius(stiffness, KV, h)
    gaps = [
        abs(SynchronousModel(net, "neighbours", h, 0.0, rate).contraction() - continuous)
        for rate in (5.0, 10.0, 20.0)
    ]
    # A ZOH of the own state over 1 / rate: the error is first order in 1 / rate.
    assert gaps[0] > gaps[1] > gaps[2]
    assert gaps[1] / gaps[2] == pytest.approx(2.0, rel=0.15)


def test_tick_offsets_follow_the_global_clock():
    np.testing.assert_allclose(tick_offsets(1.0, 2.5, 0), [0.0, 0.4, 0.8])
    np.testing.assert_allclose(tick_offsets(1.0, 2.5, 1), [0.2, 0.6])
    np.testing.assert_allclose(tick_offsets(1.0, 2.5, 2), [0.0, 0.4, 0.8])
    assert tick_offsets(1.0, None).size == 0


# --- loss ----------------------------------------------------------------------------------


def exact_second_moment(net, stiffness, hold, h, tau, rate, keep, periods, rng):
    """E[(x, v)(x, v)ᵀ] after ``periods`` periods, every loss pattern enumerated."""
    model = SynchronousModel(net, hold, h, tau, rate)
    xi, x0, v0, u0, held = lifted_start(model, rng)
    copies = directed(net.hears)
    neighbours = set(held) - {k for k in held if k[0] == "old"}
    total = 0.0
    for pattern in itertools.product([False, True], repeat=len(copies) * periods):
        weight = 1.0
        lookup = {}
        for index, ok in enumerate(pattern):
            k, q = divmod(index, len(copies))
            weight *= keep[q] if ok else 1.0 - keep[q]
            lookup[(k, *copies[q])] = ok

        def delivered(k, i, j, lookup=lookup):
            return lookup.get((k, i, j), True)  # rounds sent before 0 arrive (latency 0 here)

        events = synchronous_events(copies, h, tau, rate, periods, model.q, delivered)
        (x, v) = brute_force(stiffness, neighbours, events, hold, x0, v0, u0, held, [periods * h])[
            0
        ]
        state = np.concatenate([x.ravel(), v.ravel()])
        total = total + weight * np.outer(state, state)
    return model, xi, total


@pytest.mark.parametrize(
    ("hold", "rate", "periods"),
    [("zoh", None, 2), pytest.param("predict", 3.0, 1, marks=pytest.mark.slow)],
)
def test_second_moment_recursion_is_the_enumerated_expectation(hold, rate, periods):
    # A square of springs (a mechanism) and its diagonals in range but not neighbours: the
    # diagonals' copies still re-evaluate their receivers.
    square = np.array([[0.0, 0.0], [C, 0.0], [C, C], [0.0, C]])
    positions = square + np.array([[0, 0], [1.0, 0], [0, 0.5], [0, 0]])
    edges = np.array([[0, 1], [1, 2], [2, 3], [0, 3]])
    positions = relax(positions, edges, K_GAIN, C).positions
    net, stiffness = network_of(positions, edges, 1.5 * C)
    if periods == 2:  # keep the enumeration small: a triangle
        positions = theory.hex_patch(1, C)[[0, 1, 3]]
        edges = np.array([[0, 1], [1, 2], [0, 2]])
        net, stiffness = network_of(positions, edges, 1.1 * C)
    keep = np.linspace(0.3, 0.9, len(net.hears))
    model, xi, expected = exact_second_moment(
        net, stiffness, hold, 1.1, 0.0, rate, keep, periods, np.random.default_rng(5)
    )
    step = second_moment_operator(model, keep, project=False)
    second = np.outer(xi, xi)
    for _ in range(periods):
        second = step(second)
    s = model.layout.slices
    rows = np.r_[s["x"], s["v"]]
    got = second[np.ix_(rows, rows)]
    assert np.abs(got - expected).max() <= 1e-9 * np.abs(expected).max()


def test_mean_square_without_loss_is_the_deterministic_radius(small):
    net, _ = small
    model = SynchronousModel(net, "zoh", 1.2, 0.3)
    ms = mean_square_contraction(model, np.ones(len(net.hears)))
    assert ms == pytest.approx(model.contraction(), rel=1e-7)


# --- jitter and random latency ----------------------------------------------------------------


def brute_lyapunov(net, stiffness, hold, h, jitter, delay, keep, rate, periods, burn_in, rng):
    """Mean log growth per period of one random realisation, by the brute force.

    The schedule is drawn up front; at every multiple of h the state (packets in flight
    included) loses its component along the kernel of K and is renormalised (a linear
    system: both commute with it, the kernel states being fixed points).
    """
    n = net.n
    blocks = stiffness.reshape(n, 2, n, 2)
    values, vectors = np.linalg.eigh(stiffness)
    kernel = vectors[:, np.abs(values) <= 1e-9 * np.abs(values).max()]
    total_periods = burn_in + periods
    copies = directed(net.hears)
    events, remaining = [], {}
    key = 0
    for j in range(n):
        t = rng.uniform(0, h) if jitter > 0 else 0.0
        while t < total_periods * h:
            events.append((t, 0, "send", (j, key)))
            remaining[key] = 0
            for q, (i, s) in enumerate(copies):
                if s == j and rng.random() < keep[q]:
                    arrival = t + float(delay.draw(rng, 1)[0])
                    events.append((arrival, 1, "arrive", (i, j, key)))
                    remaining[key] += 1
            key += 1
            t += h * (1 + jitter * (rng.random() - 0.5)) if jitter > 0 else h
    if rate is not None:
        events += [(m / rate, 2, "tick", None) for m in range(1, int(total_periods * h * rate) + 1)]
    events += [(k * h, 3, "measure", k) for k in range(1, total_periods + 1)]
    neighbours = {(int(i), int(j)) for i, j in net.pairs.tolist()}
    x, v, u = rng.normal(size=(n, 2)), rng.normal(size=(n, 2)), np.zeros((n, 2))
    table = {p: (x[p[1]].copy(), np.zeros(2), 0.0) for p in neighbours}
    packets = {}
    now, logs = 0.0, []

    def control(i, t):
        return held_input(blocks, x, v, table, neighbours, hold, i, t)

    for t, _, kind, data in sorted(events, key=lambda e: (e[0], e[1])):
        dt = t - now
        x, v = x + dt * v + 0.5 * dt * dt * u, v + dt * u
        now = t
        if kind == "send":
            j, key = data
            if remaining[key]:
                packets[key] = [x[j].copy(), v[j].copy(), t, j, remaining[key]]
        elif kind == "arrive":
            i, j, key = data
            pos, vel, stamp, _, _ = packets[key]
            if (i, j) in neighbours and stamp >= table[(i, j)][2]:
                table[(i, j)] = (pos.copy(), vel.copy(), stamp)
            u[i] = control(i, t)
            packets[key][4] -= 1
            if packets[key][4] == 0:
                del packets[key]
        elif kind == "tick":
            u = np.array([control(i, t) for i in range(n)])
        else:
            z = (kernel @ (kernel.T @ x.ravel())).reshape(n, 2)
            x = x - z
            table = {p: (pos - z[p[1]], vel, stamp) for p, (pos, vel, stamp) in table.items()}
            for packet in packets.values():
                packet[0] = packet[0] - z[packet[3]]
            parts = [x, v, u] + [a for entry in table.values() for a in entry[:2]]
            parts += [a for packet in packets.values() for a in packet[:2]]
            norm = math.sqrt(sum(float(np.sum(a * a)) for a in parts))
            if data > burn_in:
                logs.append(math.log(norm))
            x, v, u = x / norm, v / norm, u / norm
            table = {p: (pos / norm, vel / norm, stamp) for p, (pos, vel, stamp) in table.items()}
            for packet in packets.values():
                packet[0], packet[1] = packet[0] / norm, packet[1] / norm
    return float(np.mean(logs))


H_SMALL = theory.predict(*SMALL, K_GAIN, C, KV).critical_period
"""The synchronous ZOH critical period of the small network, s."""


@pytest.mark.parametrize(
    ("hold", "jitter", "delay", "loss", "rate"),
    [
        ("zoh", 0.6, Delay(), 0.0, None),
        pytest.param(
            "zoh",
            0.0,
            Delay("uniform", low=0.0, high=0.8 * 1.25 * H_SMALL),
            0.0,
            None,
            marks=pytest.mark.slow,
        ),
        pytest.param("predict", 0.4, Delay(value=0.3), 0.2, 3.0, marks=pytest.mark.slow),
    ],
)
def test_lyapunov_exponent_agrees_with_the_brute_force(small, hold, jitter, delay, loss, rate):
    net, stiffness = small
    # 1.25 times the synchronous critical period: the synchronous network diverges there.
    h = 1.25 * H_SMALL
    keep = np.full(len(net.hears), 1.0 - loss)
    reps, periods, burn_in = 6, 60, 10
    options = {"jitter": jitter, "delay": delay, "keep": keep, "control_rate": rate}
    model = replicate(net, hold, h, 11, reps, periods, burn_in, **options)
    root = np.random.SeedSequence(12345)
    brute = np.array(
        [
            brute_lyapunov(
                net,
                stiffness,
                hold,
                h,
                jitter,
                delay,
                keep,
                rate,
                periods,
                burn_in,
                np.random.default_rng(child),
            )
            for child in root.spawn(reps)
        ]
    )
    brute_se = brute.std(ddof=1) / math.sqrt(reps)
    band = 3 * math.hypot(model.stderr, brute_se)
    assert model.stderr > 0 and brute_se > 0
    assert abs(model.exponent - brute.mean()) < band
    if hold == "zoh":  # the test has the power to fail: the synchronous model is far off
        synchronous = SynchronousModel(net, hold, h, delay.value, rate).contraction()
        assert abs(math.log(synchronous) - brute.mean()) > 10 * band
    if delay.random:
        # Copies from robots in range that are not neighbours re-sample the receiver's own
        # state; a model without them is off by more than the band here.
        deaf = LinearNetwork.build(stiffness, SMALL[1], KV)
        without = replicate(deaf, hold, h, 11, reps, periods, burn_in, **options)
        assert abs(without.exponent - brute.mean()) > band


def test_lyapunov_of_a_deterministic_schedule_is_the_log_radius(small):
    net, _ = small
    h, tau = 1.2, 0.3
    exact = SynchronousModel(net, "zoh", h, tau).contraction()
    estimate = replicate(net, "zoh", h, seed=2, replications=2, periods=300, burn_in=100,
                         delay=Delay(value=tau))  # fmt: skip
    assert estimate.factor == pytest.approx(exact, abs=2e-3)
