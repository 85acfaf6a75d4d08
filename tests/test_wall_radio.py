"""Radio through walls: the crossings of a path against brute force, the loss against counts."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from asyncmsn.config.world_models import WorldConfig
from asyncmsn.radio.loss import CompositeLoss, IndependentLoss, WallShadowing
from asyncmsn.simulation import run
from asyncmsn.world.world import World
from tests.helpers import explicit

# A non-convex arena (an L), a square block, a lone wall and a pillar.
L_ARENA = [[0, 0], [100, 0], [100, 40], [40, 40], [40, 100], [0, 100]]
ROOM = WorldConfig(
    arena=L_ARENA,
    obstacles=[
        {"kind": "polygon", "vertices": [[60, 10], [75, 10], [75, 25], [60, 25]]},
        {"kind": "segment", "a": [10, 50], "b": [30, 70]},
        {"kind": "disc", "centre": [20, 20], "radius": 6},
    ],
)
WORLD = World.from_config(ROOM)


def _crossings_by_solving(world: World, a: np.ndarray, b: np.ndarray) -> int:
    """Crossings counted another way: a 2 × 2 solve per wall, the distance test per disc."""
    count = 0
    if np.array_equal(a, b):
        return count
    for q0, q1 in zip(world.seg_a, world.seg_b, strict=True):
        matrix = np.column_stack([b - a, q0 - q1])
        if abs(np.linalg.det(matrix)) < 1e-12:
            continue  # parallel: no proper crossing
        t, s = np.linalg.solve(matrix, q0 - a)
        count += bool(0 < t < 1 and 0 < s < 1)
    for centre, radius in zip(world.disc_centre, world.disc_radius, strict=True):
        # Both ends are outside: the path cuts the circle twice iff it passes within r.
        along = np.clip((centre - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0)
        count += 2 * bool(np.hypot(*(a + along * (b - a) - centre)) < radius)
    return count


def _free_points(draw_xy):
    points = np.array(draw_xy, dtype=float)
    return points[WORLD.free(points, margin=1e-3)]


xy = st.tuples(st.floats(0, 100, allow_nan=False), st.floats(0, 100, allow_nan=False))


@settings(max_examples=80, deadline=None)
@given(xy, st.lists(xy, min_size=1, max_size=20))
def test_crossings_match_an_independent_count(start, ends):
    a = np.array(start, dtype=float)
    b = _free_points(ends)
    if not WORLD.free(a[None], margin=1e-3)[0] or not len(b):
        return
    expected = [_crossings_by_solving(WORLD, a, end) for end in b]
    np.testing.assert_array_equal(WORLD.walls_crossed(a, b), expected)
    # The path back crosses the same walls.
    for end, count in zip(b, expected, strict=True):
        assert WORLD.walls_crossed(end, a[None])[0] == count


def test_crossings_on_chosen_paths():
    block = World.from_config(
        WorldConfig(obstacles=[{"kind": "polygon", "vertices": [[0, 0], [1, 0], [1, 1], [0, 1]]}])
    )
    cases = {
        ((-1.0, 0.5), (2.0, 0.5)): 2,  # straight through
        ((-1.0, 2.0), (2.0, 2.0)): 0,  # above it
        ((-1.0, -1.0), (2.0, 2.0)): 2,  # through two opposite corners: in once, out once
        ((-1.0, 0.5), (-0.5, 0.5)): 0,  # stops short of it
        ((-1.0, 1.0), (2.0, 1.0)): 0,  # along its top edge, which it never crosses
    }
    for (a, b), count in cases.items():
        assert block.walls_crossed(np.array(a), np.array([b]))[0] == count, (a, b)
    # Touching a corner only: the two edges there are crossed together or not at all.
    touch = block.walls_crossed(np.array([-1.0, 1.0]), np.array([[1.0, -1.0]]))[0]
    assert touch in (0, 2)
    # The L-shaped arena: the path across its missing corner leaves and comes back.
    assert WORLD.walls_crossed(np.array([90.0, 30.0]), np.array([[30.0, 90.0]]))[0] == 2
    # The pillar in the way of a path that misses every wall: two crossings of its circle.
    assert WORLD.walls_crossed(np.array([5.0, 20.0]), np.array([[35.0, 20.0]]))[0] == 2
    # Grazing the pillar is not crossing it.
    assert WORLD.walls_crossed(np.array([5.0, 26.0]), np.array([[35.0, 26.0]]))[0] == 0
    assert WORLD.walls_crossed(np.array([5.0, 5.0]), np.empty((0, 2))).shape == (0,)


@pytest.mark.parametrize("penetration", [0.0, 0.3, 1.0])
def test_delivery_probability_is_penetration_to_the_walls_crossed(penetration):
    model = WallShadowing(WORLD, penetration)
    a = np.array([5.0, 20.0])
    b = np.array([[35.0, 20.0], [5.0, 35.0], [90.0, 30.0]])  # pillar; nothing; arena corner
    crossings = WORLD.walls_crossed(a, b)
    assert list(crossings) == [2, 0, 2]
    np.testing.assert_array_equal(model.delivery_probability(a, b), penetration**crossings)
    assert model.lossless == (penetration == 1.0)
    composite = CompositeLoss(model, IndependentLoss(0.25))
    np.testing.assert_allclose(
        composite.delivery_probability(a, b), 0.75 * penetration**crossings, rtol=1e-15
    )
    with pytest.raises(ValueError, match="penetration"):
        WallShadowing(WORLD, 1.5)


def _pair_across_a_wall(penetration, extra_loss=0.0, duration=60.0):
    """Two robots 30 m apart with a thin wall between them, and a third in sight of both."""
    world = {
        "obstacles": [{"kind": "polygon", "vertices": [[49, -20], [51, -20], [51, 20], [49, 20]]}]
    }
    loss = [{"kind": "walls", "penetration": penetration}]
    if extra_loss:
        loss.append({"kind": "independent", "p": extra_loss})
    return explicit(
        [[35.0, 0.0], [65.0, 0.0], [50.0, 40.0]],
        world=world,
        controller={"enabled": False},
        radio={"range": 100.0, "rate": 10.0, "loss": loss, "latency": 0.0, "jitter": 0.1},
        logging={"packets": True, "interval": 1.0},
        duration=duration,
    )


def test_a_wall_between_two_robots_stops_their_packets():
    result = run(_pair_across_a_wall(0.0))
    copies = result.tables["packets"]
    across = copies[copies["src"].isin([0, 1]) & copies["dst"].isin([0, 1])]
    in_sight = copies[(copies["src"] == 2) | (copies["dst"] == 2)]
    assert len(across) > 500 and (across["status"] == "lost").all()
    assert (in_sight["status"] == "delivered").all()
    topology = result.tables["topology"]
    assert not ((topology["robot"].isin([0, 1])) & (topology["neighbour"].isin([0, 1]))).any()


@pytest.mark.parametrize(("penetration", "extra"), [(0.5, 0.0), (0.7, 0.2)])
def test_copies_through_a_wall_get_through_at_the_rate_of_the_model(penetration, extra):
    copies = run(_pair_across_a_wall(penetration, extra)).tables["packets"]
    across = copies[copies["src"].isin([0, 1]) & copies["dst"].isin([0, 1])]
    n = len(across)
    rate = (1.0 - extra) * penetration**2  # the block has two walls on the way
    delivered = int((across["status"] == "delivered").sum())
    # Within 4 binomial standard deviations.
    assert abs(delivered - n * rate) < 4 * math.sqrt(n * rate * (1 - rate))
    in_sight = copies[(copies["src"] == 2) | (copies["dst"] == 2)]
    assert abs((in_sight["status"] == "delivered").mean() - (1 - extra)) < 0.05


def test_walls_without_a_world_is_a_config_error_at_its_line(tmp_path):
    from asyncmsn.config import ConfigError, load_config

    path = tmp_path / "open.yaml"
    path.write_text(
        "radio:\n  range: 100\n  loss:\n    - 0.1\n    - {kind: walls, penetraton: 0.5}\n"
    )
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert info.value.lines == [
        f"{path}:5: radio.loss.1.penetraton: unknown key 'penetraton'; did you mean 'penetration'?"
    ]
    path.write_text("radio:\n  range: 100\n  loss:\n    - 0.1\n    - {kind: walls}\n")
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert info.value.lines == [
        f"{path}:5: radio.loss.1.kind: 'walls' needs a world with walls (world.arena, obstacles)"
    ]
