"""Deployments in a world: nobody passes a wall, contacts are counted, wrecks are sensed."""

import numpy as np
import pytest

from asyncmsn import cli
from asyncmsn.simulation import Simulation, run
from asyncmsn.world.world import World
from tests.helpers import explicit, scenario

FAST = dict(radio={"rate": 5.0, "range": 200.0}, coverage={"enabled": False})


def _states_xy(result):
    states = result.tables["states"]
    return states, states[["x", "y"]].to_numpy()


def test_thin_wall_stops_a_dispersing_crowd():
    # Twelve robots packed against a wall at x = 50; dispersal pushes them into it, and the
    # wall has no obstacle link (k = 0), so only contacts keep them on their side.
    rng = np.random.default_rng(5)
    start = np.column_stack([rng.uniform(40, 49, 12), rng.uniform(40, 60, 12)])
    cfg = explicit(
        start.tolist(),
        duration=30.0,
        logging={"interval": 0.05},
        world={
            "obstacles": [{"kind": "segment", "a": [50, -500], "b": [50, 500]}],
            "k_obstacle": 0.0,
        },
        **FAST,
    )
    result = run(cfg)
    states, xy = _states_xy(result)
    assert (xy[:, 0] < 50.0).all()
    assert result.summary["wall_contacts"] > 0
    assert result.summary["robots_that_touched_walls"] >= 2
    # It did disperse: spread along the wall.
    last = states[states.t == states.t.max()]
    assert np.ptp(last.y) > 2 * np.ptp(start[:, 1])


def test_robots_stay_in_the_arena_and_out_of_a_disc():
    cfg = scenario(
        duration=30.0,
        seed=2,
        robots={"count": 15, "placement": {"box": [30, 30, 70, 70]}},
        logging={"interval": 0.05},
        world={
            "arena": [0, 0, 100, 100],
            "obstacles": [{"kind": "disc", "centre": [50, 50], "radius": 10}],
            "k_obstacle": 0.0,
        },
        **FAST,
    )
    result = run(cfg)
    _, xy = _states_xy(result)
    world = World.from_config(cfg.world)
    assert world.free(xy).all()
    assert result.summary["wall_contacts"] > 0


@pytest.mark.parametrize("crashed", ["removed", "obstacle"])
def test_crashed_robot_is_sensed_only_when_left_as_an_obstacle(crashed):
    cfg = explicit(
        [[0.0, 0.0], [30.0, 0.0], [15.0, 25.0]],
        duration=6.0,
        faults=[{"kind": "crash", "robots": [2], "at": 1.0}],
        world={"sensing_range": 100.0, "crashed_robots": crashed},
        **FAST,
    )
    sim = Simulation(cfg)
    result = sim.run()
    wreck = result.final_positions[2]
    for survivor in (0, 1):
        readings = sim.sensing.readings[survivor]
        sensed = any(np.allclose(point, wreck) for point in readings)
        assert sensed == (crashed == "obstacle")


def test_obstacle_links_hold_robots_off_the_walls():
    # One robot between two walls 60 m apart, c_o = 20: pushed by both until balanced at the
    # middle (no spring neighbours, damping kv).
    cfg = explicit(
        [[100.0, 10.0]],
        duration=60.0,
        world={"arena": [0, 0, 200, 60], "sensing_range": 45.0, "repulsive_only": True},
        **FAST,
    )
    result = run(cfg)
    x, y = result.final_positions[0]
    # Only the floor (10 m away) is sensed at first; once above 15 m the ceiling is within
    # range and nothing is closer than c_o = 20 from y = 20 to 40.
    assert 20.0 - 1e-3 <= y <= 40.0 + 1e-3
    assert x == pytest.approx(100.0, abs=1e-9)
    assert result.summary["wall_contacts"] == 0


def test_same_world_same_seed_same_numbers():
    cfg = scenario(
        duration=8.0,
        seed=4,
        robots={"count": 10, "placement": {"box": [5, 5, 60, 55]}},
        world={"arena": [0, 0, 300, 60], "c_obstacle": 20.0},
        **FAST,
    )
    a, b = run(cfg), run(cfg)
    assert a.tables["states"].equals(b.tables["states"])
    assert a.summary == b.summary


def _validate(tmp_path, text, capsys):
    path = tmp_path / "world.yaml"
    path.write_text(text)
    status = cli.main(["validate", str(path)])
    return status, capsys.readouterr().err.strip()


def test_robot_placed_in_an_obstacle_is_a_config_error(tmp_path, capsys):
    status, err = _validate(
        tmp_path,
        "robots:\n  count: 2\n  placement:\n    kind: explicit\n    positions:\n"
        "      - [1, 1]\n      - [50, 50]\n"
        "world:\n  obstacles:\n    - {kind: disc, centre: [50, 52], radius: 5}\n",
        capsys,
    )
    assert status == 2
    assert err.endswith(
        "world.yaml:7: robots.placement.positions.1: [50.0, 50.0] is inside world.obstacles.0 "
        "(a disc)"
    )


def test_obstacles_are_named_by_the_users_index_not_after_the_arena_edges(tmp_path, capsys):
    # The only obstacle used to be "disc obstacle 4": the arena's four edges were counted first.
    status, err = _validate(
        tmp_path,
        "robots:\n  count: 2\n  placement:\n    kind: explicit\n    positions:\n"
        "      - [1, 1]\n      - [50, 50]\n"
        "world:\n  arena: [0, 0, 100, 100]\n"
        "  obstacles:\n    - {kind: disc, centre: [50, 52], radius: 5}\n",
        capsys,
    )
    assert status == 2
    assert err.endswith("[50.0, 50.0] is inside world.obstacles.0 (a disc)")


def test_self_crossing_polygon_is_a_config_error(tmp_path, capsys):
    status, err = _validate(
        tmp_path,
        "world:\n  obstacles:\n    - kind: polygon\n"
        "      vertices: [[0, 0], [10, 10], [10, 0], [0, 10]]\n",
        capsys,
    )
    assert status == 2
    assert "world.obstacles.0.polygon.vertices" in err or "world.obstacles.0.vertices" in err
    assert "not simple" in err
    assert len(err.splitlines()) == 1


def test_placement_box_without_free_space_is_a_config_error(tmp_path, capsys):
    status, err = _validate(
        tmp_path,
        "robots:\n  placement: {box: [200, 200, 300, 300]}\nworld:\n  arena: [0, 0, 100, 100]\n",
        capsys,
    )
    assert status == 2
    assert "robots.placement.box: has no free space" in err


def test_misspelt_world_key_gets_a_suggestion(tmp_path, capsys):
    status, err = _validate(tmp_path, "world:\n  sensing_rnage: 30\n", capsys)
    assert status == 2
    assert err.endswith("did you mean 'sensing_range'?")


def test_animation_and_figures_draw_the_world():
    import matplotlib.pyplot as plt

    from asyncmsn.animate import draw_world

    cfg = scenario(
        world={
            "arena": [0, 0, 300, 200],
            "obstacles": [
                {"kind": "disc", "centre": [120, 70], "radius": 15},
                {"kind": "polygon", "vertices": [[200, 120], [250, 120], [250, 160]]},
                {"kind": "segment", "a": [150, 200], "b": [150, 130]},
            ],
        }
    )
    fig, ax = plt.subplots()
    ax.set_xlim(50, 100)
    ax.set_ylim(50, 100)
    draw_world(ax, cfg)
    kinds = sorted(type(patch).__name__ for patch in ax.patches)
    assert kinds == ["Circle", "Polygon", "Polygon"]  # the disc, the crate, the arena
    assert len(ax.lines) == 1  # the thin wall
    # Widened to show the whole arena.
    assert ax.get_xlim() == (0.0, 300.0) and ax.get_ylim() == (0.0, 200.0)
    plt.close(fig)
