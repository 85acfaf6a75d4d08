"""The linear stability theory against closed forms and independent integrations."""

import math

import numpy as np
import pytest
import scipy.linalg
from helpers import explicit, scenario
from scipy.integrate import solve_ivp

from asyncmsn import theory
from asyncmsn.control.spring import graph_forces
from asyncmsn.geometry import delaunay_edges, gabriel_edges

K_GAIN, C, KV = 0.25, 40.0, 1.0
TRIANGLE_EDGES = np.array([[0, 1], [0, 2], [1, 2]])


def triangle(side: float) -> np.ndarray:
    return np.array([[0.0, 0.0], [side, 0.0], [side / 2, side * math.sqrt(3) / 2]])


def random_configuration(seed: int, n: int = 9) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    positions = rng.uniform(0.0, 100.0, size=(n, 2))
    return positions, gabriel_edges(positions)


def rotation_field(positions: np.ndarray) -> np.ndarray:
    """Velocity of a unit-rate rigid rotation about the origin, flattened (x0, y0, x1, ...)."""
    return np.column_stack([-positions[:, 1], positions[:, 0]]).ravel()


# --- the tangent stiffness ----------------------------------------------------------------


@pytest.mark.parametrize("seed", range(5))
def test_stiffness_is_symmetric_and_translation_invariant(seed):
    positions, edges = random_configuration(seed)
    stiffness = theory.tangent_stiffness(positions, edges, K_GAIN, C)
    n = len(positions)
    assert stiffness.shape == (2 * n, 2 * n)
    np.testing.assert_allclose(stiffness, stiffness.T, rtol=0, atol=1e-15)
    scale = np.abs(stiffness).max()
    for axis in range(2):
        translation = np.zeros((n, 2))
        translation[:, axis] = 1.0
        np.testing.assert_allclose(stiffness @ translation.ravel(), 0.0, atol=1e-13 * scale)


@pytest.mark.parametrize(
    "positions", [theory.hex_patch(2, C), triangle(C)], ids=["hexagon", "triangle"]
)
def test_rotation_is_a_zero_mode_at_equilibrium(positions):
    edges = gabriel_edges(positions)
    stiffness = theory.tangent_stiffness(positions, edges, K_GAIN, C)
    rotation = rotation_field(positions + 7.0)  # about a point other than the centroid
    assert np.abs(stiffness @ rotation).max() < 1e-12 * np.abs(rotation).max()
    # Off equilibrium it is not: rotation equivariance F(Rp) = R F(p) gives K r = -Ω F.
    stretched = positions * 1.1
    off = theory.tangent_stiffness(stretched, edges, K_GAIN, C) @ rotation_field(stretched)
    forces = graph_forces(stretched, edges, K_GAIN, C)
    expected = -np.column_stack([-forces[:, 1], forces[:, 0]]).ravel()
    assert np.abs(off).max() > 1.0
    np.testing.assert_allclose(off, expected, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("seed", range(5))
def test_stiffness_is_minus_the_jacobian_of_the_forces(seed):
    positions, edges = random_configuration(seed)
    stiffness = theory.tangent_stiffness(positions, edges, K_GAIN, C)
    step = 1e-5
    jacobian = np.zeros_like(stiffness)
    for column in range(positions.size):
        delta = np.zeros(positions.size)
        delta[column] = step
        plus = graph_forces(positions + delta.reshape(-1, 2), edges, K_GAIN, C).ravel()
        minus = graph_forces(positions - delta.reshape(-1, 2), edges, K_GAIN, C).ravel()
        jacobian[:, column] = (plus - minus) / (2 * step)
    np.testing.assert_allclose(stiffness, -jacobian, rtol=0, atol=1e-8)
    # Far from equilibrium the transverse terms (1 - c/d) matter: the check is not vacuous.
    lengths = np.hypot(*(positions[edges[:, 0]] - positions[edges[:, 1]]).T)
    longitudinal = sum(
        theory.tangent_stiffness(positions, [edge], K_GAIN, length)  # S = k ê êᵀ when d = c
        for edge, length in zip(edges, lengths, strict=True)
    )
    assert np.abs(-jacobian - longitudinal).max() > 0.1


def test_equilateral_triangle_spectrum():
    # Three equal springs at rest: three rigid modes, a degenerate pair at 3k/2, breathing 3k.
    eigenvalues = np.linalg.eigvalsh(theory.tangent_stiffness(triangle(C), TRIANGLE_EDGES, 0.5, C))
    np.testing.assert_allclose(eigenvalues, [0, 0, 0, 0.75, 0.75, 1.5], atol=1e-14)


def test_stiffness_rejects_degenerate_edges():
    with pytest.raises(ValueError):
        theory.tangent_stiffness(np.zeros((2, 2)), [[0, 1]], K_GAIN, C)
    with pytest.raises(ValueError):
        theory.tangent_stiffness(triangle(C), [[1, 1]], K_GAIN, C)


# --- synchronous zero-order hold -------------------------------------------------------------


@pytest.mark.parametrize(("lam", "kv", "h"), [(0.3, 1.0, 0.7), (2.0, 0.5, 1.3), (0.0, 1.0, 0.4)])
def test_mode_matrix_is_the_exact_one_period_map(lam, kv, h):
    # State (x, v, u) with u constant: the nilpotent generator, integrated by expm.
    generator = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]])
    flow = scipy.linalg.expm(h * generator)
    law = np.array([[1.0, 0.0], [0.0, 1.0], [-lam, -kv]])  # (x, v) -> (x, v, u)
    np.testing.assert_allclose(theory.zoh_mode_matrix(lam, kv, h), flow[:2] @ law, atol=1e-14)


@pytest.mark.parametrize(
    ("lam", "kv", "binding"),
    [(0.5, 1.0, "2/kv"), (0.9, 1.0, "2/kv"), (2.0, 1.0, "2kv/lam"), (1.3167, 1.0, "2kv/lam")],
)
def test_spectral_radius_crosses_one_at_the_critical_period(lam, kv, binding):
    critical = theory.zoh_critical_period(lam, kv)
    expected = 2 / kv if binding == "2/kv" else 2 * kv / lam
    assert critical == pytest.approx(expected, rel=1e-15)
    assert min(2 / kv, 2 * kv / lam) == pytest.approx(expected, rel=1e-15)  # it binds
    assert theory.zoh_spectral_radius(lam, kv, critical) == pytest.approx(1.0, abs=1e-7)
    for below in (0.1, 0.5, 0.9, 0.999):
        assert theory.zoh_spectral_radius(lam, kv, below * critical) < 1.0
    for above in (1.001, 1.1, 1.5):
        assert theory.zoh_spectral_radius(lam, kv, above * critical) > 1.0
    # The kind of crossing: a real root through -1, or a complex pair on the unit circle.
    roots = np.linalg.eigvals(theory.zoh_mode_matrix(lam, kv, critical))
    if binding == "2/kv":
        assert np.min(np.abs(roots + 1.0)) < 1e-6
    else:
        assert np.all(np.abs(roots.imag) > 1e-3)
        np.testing.assert_allclose(np.abs(roots), 1.0, atol=1e-12)


def test_critical_period_edge_cases():
    assert theory.zoh_critical_period(-0.1, 1.0) == 0.0  # negative stiffness: never stable
    assert all(theory.zoh_spectral_radius(-0.1, 1.0, h) > 1 for h in (1e-3, 0.1, 1.0))
    assert theory.zoh_critical_period(1.0, 0.0) == 0.0  # undamped: never asymptotically stable
    assert theory.zoh_spectral_radius(1.0, 0.0, 0.1) > 1.0
    assert theory.zoh_critical_period(0.0, 2.0) == 1.0  # zero mode: its velocity part only


# --- latency ---------------------------------------------------------------------------------


@pytest.mark.parametrize(("lam", "kv", "h"), [(0.3, 1.0, 0.7), (1.3, 1.0, 1.4), (2.0, 0.5, 1.3)])
def test_zero_latency_is_the_zoh(lam, kv, h):
    lifted = theory.latency_mode_matrix(lam, kv, h, 0.0)
    assert lifted.shape == (3, 3)
    np.testing.assert_allclose(lifted[:2, :2], theory.zoh_mode_matrix(lam, kv, h), atol=1e-15)
    np.testing.assert_allclose(lifted[:2, 2], 0.0, atol=0)
    assert theory.latency_spectral_radius(lam, kv, h, 0.0) == pytest.approx(
        theory.zoh_spectral_radius(lam, kv, h), rel=1e-12
    )


def delayed_trajectory(lam, kv, h, tau, x, v, periods):
    """Piecewise exact integration, inputs from a queue: the latency model written out."""
    held = 0.0  # what is applied before the first packet arrives
    arrivals = []  # (time, input)
    for step in range(periods):
        arrivals.append((step * h + tau, -lam * x - kv * v))
        t, end = step * h, (step + 1) * h
        while t < end:
            if arrivals and arrivals[0][0] <= t:
                held = arrivals.pop(0)[1]
                continue
            stop = min(end, arrivals[0][0]) if arrivals else end
            dt = stop - t
            x, v, t = x + v * dt + held * dt * dt / 2, v + held * dt, stop
    return x, v


@pytest.mark.parametrize("tau_over_h", [0.0, 0.3, 0.95, 1.0, 1.7])
def test_latency_map_matches_a_direct_integration(tau_over_h):
    lam, kv, h = 0.8, 1.0, 0.6
    tau = tau_over_h * h
    lifted = theory.latency_mode_matrix(lam, kv, h, tau)
    for x0, v0 in [(1.0, 0.0), (0.0, 1.0)]:
        state = np.zeros(len(lifted))
        state[:2] = (x0, v0)
        for periods in (1, 2, 7):
            predicted = np.linalg.matrix_power(lifted, periods) @ state
            direct = delayed_trajectory(lam, kv, h, tau, x0, v0, periods)
            np.testing.assert_allclose(predicted[:2], direct, rtol=1e-12, atol=1e-12)


def test_latency_radius_is_continuous_across_a_whole_period_and_grows():
    lam, kv, h = 0.8, 1.0, 0.6
    below = theory.latency_spectral_radius(lam, kv, h, h * (1 - 1e-9))
    at = theory.latency_spectral_radius(lam, kv, h, h)
    assert below == pytest.approx(at, abs=1e-6)
    radii = [theory.latency_spectral_radius(lam, kv, h, f * h) for f in (0.0, 0.5, 1.0, 2.0)]
    assert radii == sorted(radii)  # for this mode latency only hurts
    with pytest.raises(ValueError):
        theory.latency_mode_matrix(lam, kv, h, -0.1)


# --- the neighbours hold ---------------------------------------------------------------------


def tethered_stiffness(anchors: np.ndarray, robot: np.ndarray) -> np.ndarray:
    """K of one robot on springs to fixed anchors: its own 2 × 2 block, O = 0."""
    positions = np.vstack([robot, anchors])
    edges = np.array([[0, j] for j in range(1, len(positions))])
    return theory.tangent_stiffness(positions, edges, K_GAIN, C)[:2, :2]


def test_tethered_robot_is_continuous_time_stable_for_any_period():
    anchors = triangle(2 * C)  # the springs are stretched: positive transverse stiffness
    stiffness = tethered_stiffness(anchors, anchors.mean(axis=0) + np.array([3.0, -2.0]))
    assert np.all(np.linalg.eigvalsh(stiffness) > 0)
    generator = np.block([[np.zeros((2, 2)), np.eye(2)], [-stiffness, -KV * np.eye(2)]])
    slowest = np.max(np.linalg.eigvals(generator).real)
    for h in (0.1, 1.0, 5.0, 50.0, 500.0):
        radius = theory.neighbours_hold_spectral_radius(stiffness, KV, h)
        assert radius < 1.0
        assert radius == pytest.approx(math.exp(slowest * h), rel=1e-9)
    # whereas the ZOH of the same robot loses stability past its critical period
    lam_max = np.linalg.eigvalsh(stiffness).max()
    critical = theory.zoh_critical_period(lam_max, KV)
    assert theory.zoh_spectral_radius(lam_max, KV, 1.5 * critical) > 1


def test_neighbours_hold_map_matches_a_direct_integration():
    rng = np.random.default_rng(3)
    positions = triangle(C) + rng.normal(scale=4.0, size=(3, 2))  # off equilibrium
    stiffness = theory.tangent_stiffness(positions, TRIANGLE_EDGES, K_GAIN, C)
    diagonal = scipy.linalg.block_diag(*[stiffness[2 * i : 2 * i + 2, 2 * i : 2 * i + 2]
                                         for i in range(3)])  # fmt: skip
    off = stiffness - diagonal
    assert np.abs(off).max() > 0.1
    h = 1.7
    mapping = theory.neighbours_hold_map(stiffness, KV, h)
    for column in range(12):
        start = np.eye(12)[column]
        held = start[:6]

        def rhs(_t, y, held=held):
            x, v = y[:6], y[6:]
            return np.concatenate([v, -diagonal @ x - KV * v - off @ held])

        end = solve_ivp(rhs, (0.0, h), start, method="DOP853", rtol=1e-12, atol=1e-13).y[:, -1]
        np.testing.assert_allclose(mapping[:, column], end, rtol=0, atol=1e-9)


def test_neighbours_hold_projects_out_exactly_the_zero_modes():
    positions = theory.hex_patch(2, C)
    stiffness = theory.tangent_stiffness(positions, gabriel_edges(positions), K_GAIN, C)
    h = 1.0
    mapping = theory.neighbours_hold_map(stiffness, KV, h)
    moduli = np.sort(np.abs(np.linalg.eigvals(mapping)))[::-1]
    np.testing.assert_allclose(moduli[:3], 1.0, atol=1e-8)  # 2 translations + the rotation
    radius = theory.neighbours_hold_spectral_radius(stiffness, KV, h)
    assert radius == pytest.approx(moduli[3], rel=1e-8)
    assert radius < 0.99
    # A zero mode's displacement is a fixed point of the map.
    translation = np.concatenate(
        [np.tile([1.0, 0.0], len(positions)), np.zeros(2 * len(positions))]
    )
    np.testing.assert_allclose(mapping @ translation, translation, atol=1e-12)


# --- loss ------------------------------------------------------------------------------------


@pytest.mark.parametrize(("lam", "h"), [(0.3, 0.7), (1.3167, 1.2), (2.0, 0.9)])
def test_worst_case_loss(lam, h):
    assert theory.worst_case_loss_radius(lam, KV, h, 0) == theory.zoh_spectral_radius(lam, KV, h)
    assert theory.worst_case_loss_radius(lam, KV, h, 2) == theory.zoh_spectral_radius(
        lam, KV, 3 * h
    )
    critical = theory.zoh_critical_period(lam, KV)
    tolerated = math.ceil(critical / h) - 2  # the largest m with (m + 1) h < h*
    assert (tolerated + 1) * h < critical < (tolerated + 2) * h
    assert theory.worst_case_loss_radius(lam, KV, h, tolerated) < 1.0
    assert theory.worst_case_loss_radius(lam, KV, h, tolerated + 1) > 1.0
    with pytest.raises(ValueError):
        theory.worst_case_loss_radius(lam, KV, h, -1)


# --- predictions -----------------------------------------------------------------------------


def test_predict_on_the_lattice():
    positions = theory.hex_patch(2, C)
    edges = gabriel_edges(positions)
    assert len(positions) == 19 and len(edges) == 42
    pred = theory.predict(positions, edges, K_GAIN, C, KV)
    assert (pred.n_zero, pred.n_negative, pred.max_length_error) == (3, 0, pytest.approx(0))
    assert pred.lambda_max > KV**2  # so 2 kv / lambda_max binds
    assert pred.critical_period == pytest.approx(2 * KV / pred.lambda_max, rel=1e-12)
    assert pred.critical_rate == pytest.approx(1 / pred.critical_period)
    assert pred.contraction is None and pred.stable is None
    below = theory.predict(positions, edges, K_GAIN, C, KV, h=0.99 * pred.critical_period)
    above = theory.predict(positions, edges, K_GAIN, C, KV, h=1.01 * pred.critical_period)
    assert below.stable and below.contraction < 1
    assert not above.stable and above.contraction > 1
    lam = pred.lambda_max
    assert above.contraction == pytest.approx(
        theory.zoh_spectral_radius(lam, KV, 1.01 * pred.critical_period), rel=1e-12
    )


def test_scenario_prediction_of_an_explicit_triangle():
    k = 0.5
    cfg = explicit(
        triangle(C).tolist(),
        controller={"k": k, "c": C, "kv": KV},
        radio={"range": 55, "rate": 1.0},
    )
    pred = theory.scenario_prediction(cfg)
    np.testing.assert_allclose(pred.eigenvalues, [0, 0, 0, 1.5 * k, 1.5 * k, 3 * k], atol=1e-14)
    assert pred.period == 1.0
    assert pred.critical_period == pytest.approx(2 * KV / (3 * k))
    roots = [theory.zoh_spectral_radius(lam, KV, 1.0) for lam in (1.5 * k, 3 * k)]
    assert pred.contraction == pytest.approx(max([*roots, abs(1 - KV * 1.0)]), rel=1e-12)
    # Out of range, nobody is connected: only the rigid-body velocity bound 2/kv remains.
    far = theory.scenario_prediction(
        explicit(triangle(C).tolist(), controller={"k": k}, radio={"range": 30, "rate": 1.0})
    )
    assert far.n_zero == 6 and far.critical_period == pytest.approx(2 / KV)


def test_scenario_prediction_uses_the_simulators_placement():
    from asyncmsn.simulation import Simulation

    cfg = scenario(
        seed=4,
        robots={"count": 12, "placement": {"kind": "uniform", "box": [0, 0, 200, 200]}},
        neighbourhood={"kind": "dt"},
        radio={"range": 80},
    )
    pred = theory.scenario_prediction(cfg)
    positions = Simulation(cfg).initial_positions
    edges = theory.scenario_edges(cfg, positions)
    assert 0 < len(edges) < len(delaunay_edges(positions))  # the range filter is active
    lengths = np.hypot(*(positions[edges[:, 0]] - positions[edges[:, 1]]).T)
    assert lengths.max() <= 80
    ctl = cfg.controller
    expected = theory.predict(positions, edges, ctl.k, ctl.c, ctl.kv, h=1 / cfg.radio.rate)
    np.testing.assert_array_equal(pred.eigenvalues, expected.eigenvalues)
    assert pred.contraction == expected.contraction


# --- the hexagonal patch -------------------------------------------------------------------


@pytest.mark.parametrize("radius", [0, 1, 2, 3])
def test_hex_patch_is_a_lattice_at_equilibrium(radius):
    positions = theory.hex_patch(radius, C)
    assert len(positions) == 3 * radius * (radius + 1) + 1
    np.testing.assert_allclose(positions.mean(axis=0), 0.0, atol=1e-12)
    if radius == 0:
        return
    gaps = np.linalg.norm(positions[:, None] - positions[None, :], axis=2)
    np.fill_diagonal(gaps, np.inf)
    np.testing.assert_allclose(gaps.min(axis=1), C, rtol=1e-12)
    edges = gabriel_edges(positions)
    lengths = np.hypot(*(positions[edges[:, 0]] - positions[edges[:, 1]]).T)
    np.testing.assert_allclose(lengths, C, rtol=1e-12)  # Gabriel = lattice edges
    assert len(edges) == 3 * radius * (3 * radius + 1)


# --- latency as the simulator realises it ----------------------------------------------------


def off_equilibrium_triangle():
    rng = np.random.default_rng(5)
    positions = triangle(C) + rng.normal(scale=4.0, size=(3, 2))
    return theory.tangent_stiffness(positions, TRIANGLE_EDGES, K_GAIN, C)


def test_latency_hold_map_at_zero_latency_is_the_zoh():
    stiffness = off_equilibrium_triangle()
    h, size = 0.8, 6
    mapping = theory.latency_hold_map(stiffness, KV, h, 0.0)
    assert mapping.shape == (18, 18)
    eye = np.eye(size)
    u = np.hstack([-stiffness, -KV * eye])
    zoh = np.block([[eye, h * eye], [0 * eye, eye]]) + np.vstack([h * h / 2 * u, h * u])
    np.testing.assert_allclose(mapping[: 2 * size, : 2 * size], zoh, atol=1e-15)
    np.testing.assert_allclose(mapping[:, 2 * size :], 0.0, atol=0)  # u_old plays no part
    positions = theory.hex_patch(2, C)
    edges = gabriel_edges(positions)
    lattice = theory.tangent_stiffness(positions, edges, K_GAIN, C)
    for h in (0.5, 1.4, 1.7):
        expected = theory.predict(positions, edges, K_GAIN, C, KV, h=h).contraction
        assert theory.latency_hold_contraction(lattice, KV, h, 0.0) == pytest.approx(
            expected, rel=1e-9
        )


def latency_hold_trajectory(stiffness, h, tau, start, periods):
    """The simulator's rule written out: own state at arrival, neighbours' as sent."""
    size = len(stiffness)
    diagonal = scipy.linalg.block_diag(
        *[stiffness[2 * i : 2 * i + 2, 2 * i : 2 * i + 2] for i in range(size // 2)]
    )
    off = stiffness - diagonal
    q = math.floor(tau / h)
    x, v, held = start[:size], start[size : 2 * size], start[2 * size : 3 * size]
    sent = {-lag: start[(2 + lag) * size : (3 + lag) * size] for lag in range(1, q + 1)}
    t = 0.0
    for k in range(periods):
        sent[k] = x.copy()
        arrival = k * h + tau - q * h  # the arrival inside [kh, (k+1)h): of the packet k - q
        for stop in (arrival, (k + 1) * h):
            dt = stop - t
            x, v, t = x + v * dt + held * dt * dt / 2, v + held * dt, stop
            if stop == arrival:
                held = -diagonal @ x - KV * v - off @ sent[k - q]
    return x, v


@pytest.mark.parametrize("tau_over_h", [0.0, 0.3, 0.95, 1.4, 2.2])
def test_latency_hold_map_matches_a_direct_integration(tau_over_h):
    stiffness = off_equilibrium_triangle()
    h = 0.9
    tau = tau_over_h * h
    mapping = theory.latency_hold_map(stiffness, KV, h, tau)
    rng = np.random.default_rng(1)
    for _ in range(3):
        start = rng.normal(size=len(mapping))
        for periods in (1, 2, 6):
            predicted = np.linalg.matrix_power(mapping, periods) @ start
            direct = latency_hold_trajectory(stiffness, h, tau, start, periods)
            np.testing.assert_allclose(predicted[:12], np.concatenate(direct), atol=1e-10)


def test_latency_hold_is_continuous_in_tau_and_not_the_per_mode_model():
    positions = theory.hex_patch(2, C)
    edges = gabriel_edges(positions)
    stiffness = theory.tangent_stiffness(positions, edges, K_GAIN, C)
    h = 1.0
    below = theory.latency_hold_contraction(stiffness, KV, h, h * (1 - 1e-9))
    assert below == pytest.approx(theory.latency_hold_contraction(stiffness, KV, h, h), abs=1e-6)
    # Own damping acts at once here; delayed whole inputs hurt more.
    eigenvalues = np.linalg.eigvalsh(stiffness)
    per_mode = max(theory.latency_spectral_radius(lam, KV, h, 0.5) for lam in eigenvalues[3:])
    assert per_mode > theory.latency_hold_contraction(stiffness, KV, h, 0.5) + 0.01
    with pytest.raises(ValueError):
        theory.latency_hold_map(stiffness, KV, h, -1.0)


# --- critical periods without a closed form ---------------------------------------------------


def test_critical_period_scan_finds_the_closed_form():
    lam = 1.3167
    found = theory.critical_period(lambda h: theory.zoh_spectral_radius(lam, KV, h), 0.01, 5.0)
    assert found == pytest.approx(theory.zoh_critical_period(lam, KV), rel=1e-6)
    assert theory.critical_period(lambda h: 1.5, 0.1, 1.0) == 0.0
    assert theory.critical_period(lambda h: 0.5, 0.1, 1.0) == math.inf


def test_latency_critical_period():
    positions = theory.hex_patch(2, C)
    edges = gabriel_edges(positions)
    stiffness = theory.tangent_stiffness(positions, edges, K_GAIN, C)
    zoh = theory.predict(positions, edges, K_GAIN, C, KV).critical_period
    assert theory.latency_critical_period(stiffness, KV) == pytest.approx(zoh, rel=1e-12)
    assert theory.latency_critical_period(stiffness, KV, lost_rounds=2) == pytest.approx(zoh / 3)
    tau = 0.3
    found = theory.latency_critical_period(stiffness, KV, tau)
    assert 0.5 * zoh < found < zoh
    for factor, stable in ((0.99, True), (1.01, False)):
        radius = theory.latency_hold_contraction(stiffness, KV, factor * found, tau)
        assert (radius < 1) == stable
    halved = theory.latency_critical_period(stiffness, KV, tau, lost_rounds=1)
    assert halved == pytest.approx(found / 2, rel=1e-5)
    compressed = theory.tangent_stiffness(triangle(0.5 * C), TRIANGLE_EDGES, K_GAIN, C)
    assert theory.latency_critical_period(compressed, KV) == 0.0


def test_equilibrium_stiffness_keeps_the_zero_modes_of_a_perturbed_lattice():
    lattice = theory.hex_patch(2, C)
    edges = gabriel_edges(lattice)
    at_rest = theory.equilibrium_stiffness(lattice, edges, K_GAIN)
    np.testing.assert_allclose(
        at_rest, theory.tangent_stiffness(lattice, edges, K_GAIN, C), atol=1e-14
    )
    moved = lattice + np.random.default_rng(2).normal(scale=0.05, size=lattice.shape)
    tangent = np.linalg.eigvalsh(theory.tangent_stiffness(moved, edges, K_GAIN, C))
    # The rotation is no longer a zero mode of the tangent stiffness (its sign depends on
    # the perturbation: compressed springs push it negative).
    assert np.count_nonzero(np.abs(tangent) <= theory.zero_mode_tolerance(tangent)) == 2
    eigenvalues = np.linalg.eigvalsh(theory.equilibrium_stiffness(moved, edges, K_GAIN))
    tol = theory.zero_mode_tolerance(eigenvalues)
    assert np.count_nonzero(np.abs(eigenvalues) <= tol) == 3 and eigenvalues.min() > -tol
    np.testing.assert_allclose(eigenvalues[-1], np.linalg.eigvalsh(at_rest)[-1], rtol=1e-2)


def test_near_an_equilibrium_the_prediction_takes_the_equilibrium_stiffness():
    lattice = theory.hex_patch(2, C)
    edges = gabriel_edges(lattice)
    rng = np.random.default_rng(4)
    shaken = lattice + rng.normal(0.0, 0.2, lattice.shape)
    at_start = theory.predict(shaken, edges, K_GAIN, C, KV, h=1.0)
    nearby = theory.predict(shaken, edges, K_GAIN, C, KV, h=1.0, near_equilibrium=0.05)
    exact = theory.predict(lattice, edges, K_GAIN, C, KV, h=1.0)
    assert at_start.about == "the configuration" and nearby.about == "the nearby equilibrium"
    # The shaken lattice's own K turns its rigid rotation into a spurious mode; the nearby
    # equilibrium keeps three zero modes, and its h* is the lattice's to first order.
    assert at_start.n_zero < 3
    assert nearby.n_negative == 0 and nearby.n_zero == 3
    assert nearby.critical_period == pytest.approx(exact.critical_period, rel=0.02)
    far = theory.predict(shaken * 1.2, edges, K_GAIN, C, KV, h=1.0, near_equilibrium=0.05)
    assert far.about == "the configuration"
