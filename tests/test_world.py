"""The world: wall geometry against brute force, contacts against closed forms, eq. 9."""

import math

import numpy as np
import pytest
import simpy
from hypothesis import given, settings
from hypothesis import strategies as st

from asyncmsn.config.world_models import WorldConfig
from asyncmsn.control.obstacles import ObstacleSprings
from asyncmsn.robot.state import Kinematics
from asyncmsn.robot.walls import WallContacts
from asyncmsn.world import impact
from asyncmsn.world.shapes import check_simple_polygon, closest_on_segments, inside_polygon
from asyncmsn.world.world import World, project_out

SQUARE = [[40.0, 40.0], [60.0, 40.0], [60.0, 60.0], [40.0, 60.0]]
EVERY_KIND = WorldConfig(
    arena=[0, 0, 100, 100],
    obstacles=[
        {"kind": "polygon", "vertices": SQUARE},
        {"kind": "segment", "a": [10, 80], "b": [30, 90]},
        {"kind": "disc", "centre": [80, 20], "radius": 8},
    ],
)

coord = st.floats(-50, 50, allow_nan=False)
small = st.floats(-5, 5, allow_nan=False)


def _brute_first_crossing(p, v, u, a, b, side, horizon=20.0, steps=50_001):
    """First sampled τ at which the parabola is on the solid side of the segment."""
    tau = np.linspace(0.0, horizon, steps)
    path = p + tau[:, None] * v + 0.5 * tau[:, None] ** 2 * u
    edge = b - a
    length = np.hypot(*edge)
    normal = np.array([-edge[1], edge[0]]) / length
    signed = (path - a) @ normal
    along = (path - a) @ edge / length
    start = np.sign(signed[0]) if side == 0 else side
    crossed = (np.sign(signed) != start) & (signed != 0)
    # A crossing counts where the path passes between two samples straddling the segment.
    hits = np.flatnonzero(crossed[1:] & ~crossed[:-1])
    for h in hits:
        if 0 <= along[h] <= length or 0 <= along[h + 1] <= length:
            return tau[h + 1], horizon / (steps - 1)
    return math.inf, horizon / (steps - 1)


@settings(max_examples=40, deadline=None)
@given(coord, coord, small, small, small, small, coord, coord, coord, coord)
def test_segment_impact_matches_dense_sampling(px, py, vx, vy, ux, uy, ax, ay, bx, by):
    a, b = np.array([ax, ay]), np.array([bx, by])
    if np.hypot(*(b - a)) < 1.0:
        return
    p, v, u = np.array([px, py]), np.array([vx, vy]), np.array([ux, uy])
    normal = np.array([-(b - a)[1], (b - a)[0]])
    if abs((p - a) @ normal) / np.hypot(*normal) < 1e-3:
        return  # starting on the wall
    tau, which = impact.segment_impact(px, py, vx, vy, ux, uy, a[None], b[None], np.array([0.0]))
    expected, step = _brute_first_crossing(p, v, u, a, b, side=0)

    def grazes(tau):
        # Passing exactly through an end, or touching the line tangentially (a double root),
        # is a graze: contact or not, samples may see it either way.
        where = p + tau * v + 0.5 * tau**2 * u
        speed = np.hypot(*v) + tau * np.hypot(*u)
        reach = 4 * step * speed + 1e-6
        at_end = min(np.hypot(*(where - a)), np.hypot(*(where - b))) < reach
        normal_speed = abs((v + tau * u) @ normal) / np.hypot(*normal)
        return at_end or normal_speed < 4 * step * np.hypot(*u) + 1e-6

    if math.isinf(expected):
        assert math.isinf(tau) or tau > 20.0 - step or grazes(tau)
    elif which != 0 or abs(tau - expected) > 2 * step:
        assert grazes(expected)


@settings(max_examples=40, deadline=None)
@given(coord, coord, small, small, small, small, coord, coord, st.floats(1, 20))
def test_disc_impact_matches_dense_sampling(px, py, vx, vy, ux, uy, cx, cy, r):
    p, v, u, c = np.array([px, py]), np.array([vx, vy]), np.array([ux, uy]), np.array([cx, cy])
    if np.hypot(*(p - c)) <= r + 1e-3:
        return
    tau, _ = impact.disc_impact(px, py, vx, vy, ux, uy, c[None], np.array([r]))
    grid = np.linspace(0.0, 20.0, 50_001)
    path = p + grid[:, None] * v + 0.5 * grid[:, None] ** 2 * u
    inside = np.flatnonzero(np.hypot(*(path - c).T) < r)
    if len(inside) == 0:
        assert math.isinf(tau) or tau > 20.0 - 1e-3 or _grazes(p, v, u, c, r, tau)
    else:
        assert tau == pytest.approx(grid[inside[0]], abs=1e-3)
        at = p + tau * v + 0.5 * tau**2 * u
        assert np.hypot(*(at - c)) == pytest.approx(r, abs=1e-6 * (1 + r))


def _grazes(p, v, u, c, r, tau):
    at = p + tau * v + 0.5 * tau**2 * u
    return abs(np.hypot(*(at - c)) - r) < 1e-6 * (1 + r)


def test_oriented_walls_count_only_crossings_into_the_solid():
    # Arena's bottom edge, free side up (left of a -> b); a robot below it moves up.
    a, b = np.array([[0.0, 0.0]]), np.array([[10.0, 0.0]])
    up = impact.segment_impact(5.0, -1.0, 0.0, 1.0, 0.0, 0.0, a, b, np.array([1.0]))
    down = impact.segment_impact(5.0, 1.0, 0.0, -1.0, 0.0, 0.0, a, b, np.array([1.0]))
    assert math.isinf(up[0])
    assert down == pytest.approx((1.0, 0))


def test_quadratic_hits_back_of_a_thin_wall_after_passing_its_end():
    # Thrown past the end of a vertical wall x = 0, y in [0, 10], then pulled back through it.
    a, b = np.array([[0.0, 0.0]]), np.array([[0.0, 10.0]])
    tau, which = impact.segment_impact(-1.0, 12.0, 2.0, -1.0, -2.0, 0.0, a, b, np.array([0.0]))
    # x(τ) = -1 + 2τ - τ² is negative everywhere but touches 0 at τ = 1: a graze at y = 11,
    # beyond the wall's end, so no contact.
    assert math.isinf(tau)
    tau, which = impact.segment_impact(-1.0, 12.0, 3.0, -1.0, -2.0, 0.0, a, b, np.array([0.0]))
    # x = -1 + 3τ - τ²: crosses 0 at τ = 0.382 (y = 11.6, past the end), back at τ = 2.618
    # (y = 9.38, on the wall).
    assert which == 0
    assert tau == pytest.approx((3 + math.sqrt(5)) / 2)


def test_closest_points_match_dense_boundary_sampling():
    world = World.from_config(EVERY_KIND)
    rng = np.random.default_rng(3)
    points = rng.uniform(0, 100, size=(100, 2))
    points = points[world.free(points, margin=0.1)]
    closest, distance = world.closest_points(points)
    assert closest.shape == (len(points), world.n_obstacles, 2)
    outlines = _dense_outlines(world)
    for owner, samples in enumerate(outlines):
        d = np.hypot(*(points[:, None, :] - samples[None]).T).T.min(axis=1)
        assert distance[:, owner] == pytest.approx(d, abs=2e-3)
        np.testing.assert_allclose(np.hypot(*(points - closest[:, owner]).T), distance[:, owner])


def _dense_outlines(world):
    """Every obstacle's boundary as dense points, in obstacle order."""
    outlines = [[] for _ in range(world.n_obstacles)]
    s = np.linspace(0, 1, 5_001)[:, None]
    for a, b, owner in zip(world.seg_a, world.seg_b, world.seg_owner, strict=True):
        outlines[owner].append(a + s * (b - a))
    theta = np.linspace(0, 2 * np.pi, 50_001)
    for c, r, owner in zip(world.disc_centre, world.disc_radius, world.disc_owner, strict=True):
        outlines[owner].append(c + r * np.column_stack([np.cos(theta), np.sin(theta)]))
    return [np.concatenate(parts) for parts in outlines]


def test_obstacle_numbering_and_free_space():
    world = World.from_config(EVERY_KIND)
    # 4 arena edges, then polygon, segment, disc.
    assert world.n_obstacles == 7
    free = world.free([[50, 50], [80, 20], [-1, 50], [20, 20], [20.0, 85.0]])
    assert free.tolist() == [False, False, False, True, False]
    # Named as the user's list names them, without the arena's edges counted first.
    assert world.blame([50, 50]) == "is inside world.obstacles.0 (a polygon)"
    assert world.obstacle_name(3) == "arena edge 3"
    assert world.obstacle_name(6) == "world.obstacles.2"
    assert world.blame([-1, 50]) == "is outside the arena"


@pytest.mark.parametrize("repulsive_only", [False, True])
@pytest.mark.parametrize("where", [[8.0, 20.0], [35.0, 50.0], [70.0, 30.0], [15.0, 70.0]])
def test_obstacle_force_is_minus_gradient_of_the_potential(where, repulsive_only):
    world = World.from_config(EVERY_KIND)
    springs = ObstacleSprings(k=0.3, c=12.0, repulsive_only=repulsive_only)

    def potential(p):
        return springs.potential(p, world.closest_points(p[None])[0][0])

    p = np.array(where)
    force = springs(p, world.closest_points(p[None])[0][0])
    h = 1e-5
    gradient = [(potential(p + h * e) - potential(p - h * e)) / (2 * h) for e in np.eye(2)]
    np.testing.assert_allclose(force, -np.array(gradient), rtol=1e-6, atol=1e-8)
    assert np.hypot(*force) > 0


def test_repulsive_only_never_pulls():
    springs = ObstacleSprings(k=1.0, c=10.0, repulsive_only=True)
    far = springs(np.array([0.0, 30.0]), np.array([[0.0, 0.0]]))
    near = springs(np.array([0.0, 4.0]), np.array([[0.0, 0.0]]))
    assert far.tolist() == [0.0, 0.0]
    np.testing.assert_allclose(near, [0.0, 6.0])  # k (c - d) away from the wall
    pulls = ObstacleSprings(k=1.0, c=10.0)(np.array([0.0, 30.0]), np.array([[0.0, 0.0]]))
    np.testing.assert_allclose(pulls, [0.0, -20.0])


def _one_robot(p, v, u, world_cfg):
    env = simpy.Environment(0.0)  # float times, as a Simulation keeps them
    kin = Kinematics(np.array([p], float))
    kin.v[0], kin.u[0] = v, u
    walls = WallContacts(env, kin, World.from_config(world_cfg))
    walls.schedule([0])
    return env, kin, walls


def test_contact_time_and_sliding_match_closed_form():
    # Falling onto the floor y = 0 of a box: y(t) = 10 - t²/2 * 2, x(t) = 1 t + t²/2 * 0.5.
    env, kin, walls = _one_robot(
        [5.0, 10.0], [1.0, 0.0], [0.5, -2.0], WorldConfig(arena=[0, 0, 100, 100])
    )
    t_hit = math.sqrt(10.0)
    env.run(until=t_hit + 2.0)
    assert walls.contacts.tolist() == [1]
    assert kin.t[0] == pytest.approx(t_hit)
    # After the contact: on the floor, gap above it, sliding with the tangential motion only.
    x_hit = 5.0 + t_hit + 0.25 * t_hit**2
    tau = 2.0
    pos = kin.positions_at(env.now)[0]
    assert pos[1] == pytest.approx(1e-6, abs=1e-12)
    assert pos[0] == pytest.approx(x_hit + (1.0 + 0.5 * t_hit) * tau + 0.25 * tau**2)
    assert kin.v[0, 1] == 0.0 and kin.u[0, 1] == 0.0


def test_robot_is_wedged_in_a_corner_and_never_leaves_the_arena():
    env, kin, walls = _one_robot(
        [5.0, 5.0], [-1.0, -2.0], [-1.0, -1.0], WorldConfig(arena=[0, 0, 10, 10])
    )
    env.run(until=10.0)
    pos = kin.positions_at(10.0)[0]
    np.testing.assert_allclose(pos, [1e-6, 1e-6], atol=1e-9)
    assert walls.contacts.tolist() == [2]
    assert not kin.v[0].any() and not kin.u[0].any()


def test_robot_glances_off_a_disc_without_entering():
    cfg = WorldConfig(obstacles=[{"kind": "disc", "centre": [0, 0], "radius": 5}])
    env, kin, walls = _one_robot([-20.0, 1.0], [4.0, 0.0], [0.0, 0.0], cfg)
    samples = []
    for t in np.linspace(0, 10, 2001):
        env.run(until=t) if t > 0 else None
        samples.append(kin.positions_at(t)[0])
    dist = np.hypot(*np.array(samples).T)
    assert dist.min() >= 5.0 - 1e-9
    assert walls.contacts.tolist() == [1]
    # Tangent slide: the radial part is gone at the contact point.
    contact_dir = np.array([-math.sqrt(24.0), 1.0]) / 5.0
    assert kin.v[0] @ contact_dir == pytest.approx(0.0, abs=1e-9)


def test_project_out_removes_only_inward_parts():
    normals = np.array([[0.0, 1.0]])
    np.testing.assert_allclose(project_out(np.array([3.0, -2.0]), normals), [3.0, 0.0])
    np.testing.assert_allclose(project_out(np.array([3.0, 2.0]), normals), [3.0, 2.0])
    # An acute corner: walls with normals 60 degrees apart wedge anything pushing into both.
    acute = np.array([[0.0, 1.0], [math.sin(math.radians(120)), math.cos(math.radians(120))]])
    assert not project_out(np.array([-1.0, -1.0]), acute).any()


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(coord, coord), min_size=3, max_size=7))
def test_simple_polygon_check_agrees_with_brute_force(corners):
    v = np.array(corners, float)
    try:
        ccw = check_simple_polygon(v)
    except ValueError:
        return
    # Accepted: no two non-adjacent edges meet (checked by dense sampling of each pair).
    k = len(ccw)
    s = np.linspace(0, 1, 400)[:, None]
    for i in range(k):
        for j in range(i + 2, k - (i == 0)):
            e1 = ccw[i] + s * (ccw[(i + 1) % k] - ccw[i])
            e2 = ccw[j] + s * (ccw[(j + 1) % k] - ccw[j])
            gap = np.hypot(*(e1[:, None] - e2[None]).T).min()
            assert gap > 1e-9 * np.ptp(ccw, axis=0).max()
    x, y = ccw[:, 0], ccw[:, 1]
    assert 0.5 * (x @ np.roll(y, -1) - y @ np.roll(x, -1)) > 0


def test_inside_polygon_and_closest_on_segments_on_a_square():
    sq = np.array(SQUARE)
    assert inside_polygon(sq, np.array([[50, 50], [39, 50], [61, 61]])).tolist() == [
        True,
        False,
        False,
    ]
    _, d = closest_on_segments(np.array([[0.0, 0.0]]), sq, np.roll(sq, -1, axis=0))
    assert d.min() == pytest.approx(math.hypot(40, 40))


@settings(max_examples=25, deadline=None)
@given(
    st.lists(st.tuples(small, small, st.floats(0.05, 3.0)), min_size=1, max_size=8),
    st.floats(5, 95),
    st.floats(5, 35),
)
def test_random_inputs_never_take_a_robot_through_a_wall(inputs, x0, y0):
    # A robot driven by random accelerations, each held for a random time, in a room with a
    # pillar, a crate and a thin wall: at no sampled instant is it outside free space.
    world = World.from_config(EVERY_KIND)
    if not world.free([[x0, y0]], margin=1e-3)[0]:
        return
    env = simpy.Environment(0.0)  # float times, as a Simulation keeps them
    kin = Kinematics(np.array([[x0, y0]]))
    walls = WallContacts(env, kin, world)
    scale = 8.0

    def driver():
        for ux, uy, hold in inputs:
            kin.advance(0, env.now)
            kin.u[0] = (scale * ux, scale * uy)
            walls.constrain([0])
            walls.schedule([0])
            yield env.timeout(hold)

    env.process(driver())
    end = sum(hold for *_, hold in inputs)
    samples = []
    for t in np.linspace(0.0, end, 400)[1:]:
        env.run(until=t)
        samples.append(kin.positions_at(t)[0])
    assert world.free(np.array(samples)).all()


def test_falling_onto_the_very_end_of_a_segment_is_a_contact():
    # Found by Hypothesis: straight down from rest onto the end (0, -3) of a wall.
    a, b = np.array([[0.0, -3.0]]), np.array([[1.0, 0.0]])
    tau, which = impact.segment_impact(0.0, 0.0, 0.0, 0.0, 0.0, -1.0, a, b, np.array([0.0]))
    assert which == 0
    assert tau == pytest.approx(math.sqrt(6.0))
