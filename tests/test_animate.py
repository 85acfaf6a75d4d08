"""``asyncmsn animate``: the graph replay, the GIF it writes, and its one-line errors."""

import math
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from PIL import Image

from asyncmsn import cli
from asyncmsn.animate import (
    RunAnimation,
    animate_run,
    draw_world,
    load_run,
    neighbour_graphs,
    split_edges,
)
from asyncmsn.recording.writer import write_run
from asyncmsn.simulation import Simulation
from asyncmsn.testing import crash, msn_scenario

DURATION, INTERVAL = 4.0, 0.5


def tiny(**overrides):
    """Seven robots for a few seconds, one crashing halfway: moving, a graph, one down."""
    sections = dict(
        faults=[crash(robots=[0], at=DURATION / 2)],
        duration=DURATION,
        logging={"interval": INTERVAL, "packets": False},
    )
    sections.update(overrides)
    return msn_scenario(7, **sections)


def record(cfg, folder):
    sim = Simulation(cfg)
    write_run(sim.run(), folder, picture=False)
    return sim


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """``(simulation after its run, its results folder)`` of the tiny scenario."""
    folder = tmp_path_factory.mktemp("run")
    return record(tiny(), folder), folder


def sample_times(folder):
    return np.unique(pd.read_parquet(folder / "states.parquet")["t"])


def gif_frames(path):
    """The frames of a GIF as RGB arrays."""
    with Image.open(path) as image:
        frames = []
        for k in range(image.n_frames):
            image.seek(k)
            frames.append(np.asarray(image.convert("RGB")))
    return frames


def middle(frame):
    """The central half of a frame: inside the axes, clear of the title and the legend."""
    h, w = frame.shape[:2]
    return frame[h // 4 : 3 * h // 4, w // 4 : 3 * w // 4]


# --- the graph replay -----------------------------------------------------------------------


def brute_force_sets(topology, robots, t):
    """Each robot's neighbour set at ``t``, replaying the events before ``t`` one by one."""
    sets = [set() for _ in range(robots)]
    for row in topology.itertuples():
        if row.t < t:
            if row.event == "gained":
                sets[row.robot].add(row.neighbour)
            else:
                sets[row.robot].discard(row.neighbour)
    return sets


def as_sets(adjacency):
    return [set(np.flatnonzero(row).tolist()) for row in adjacency]


def test_replay_ends_at_the_simulations_final_neighbour_sets(recorded):
    sim, folder = recorded
    topology = pd.read_parquet(folder / "topology.parquet")
    (final,) = neighbour_graphs(topology, len(sim.robots), [math.inf])
    assert as_sets(final) == [set(ids.tolist()) for ids in sim.fleet.neighbours]
    assert final.any()


def test_replay_matches_a_brute_force_replay_and_the_sampled_degrees(recorded):
    _, folder = recorded
    run = load_run(folder)
    graphs = list(neighbour_graphs(run.topology, run.robots, run.times))
    for t, adjacency in zip(run.times, graphs, strict=True):
        assert as_sets(adjacency) == brute_force_sets(run.topology, run.robots, t)
    # The states table recorded every robot's degree at each sample: the row sums.
    states = pd.read_parquet(folder / "states.parquet").sort_values(["t", "robot"])
    degrees = states["degree"].to_numpy().reshape(len(run.times), run.robots)
    np.testing.assert_array_equal([g.sum(axis=1) for g in graphs], degrees)


def test_replay_applies_events_of_one_instant_in_their_recorded_order():
    events = [
        (1.0, 0, 1, "gained"),
        (1.0, 0, 1, "lost"),  # gained and lost at one instant: gone
        (1.0, 0, 2, "lost"),
        (1.0, 0, 2, "gained"),  # lost then gained (a reboot's loss, then a new set): there
        (1.0, 2, 0, "gained"),
        (2.0, 2, 0, "lost"),  # at exactly a query time: not yet applied
        (3.0, 1, 2, "gained"),
    ]
    topology = pd.DataFrame(events, columns=["t", "robot", "neighbour", "event"])
    times = [0.0, 1.0, 1.5, 2.0, 2.5, 5.0]
    got = [as_sets(a) for a in neighbour_graphs(topology, 3, times)]
    assert got == [brute_force_sets(topology, 3, t) for t in times]
    assert got[2] == [{2}, set(), {0}]
    assert got[3] == [{2}, set(), {0}]
    assert got[4] == [{2}, set(), set()]
    assert got[5] == [{2}, {2}, set()]


def test_replay_rejects_decreasing_times():
    topology = pd.DataFrame(
        dict(t=[0.5], robot=[0], neighbour=[1], event=pd.Categorical(["gained"]))
    )
    with pytest.raises(ValueError, match="nondecreasing"):
        list(neighbour_graphs(topology, 2, [1.0, 0.0]))


def test_split_edges_mutual_one_sided_and_down_robots():
    adjacency = np.zeros((4, 4), dtype=bool)
    adjacency[0, 1] = adjacency[1, 0] = True  # both use it
    adjacency[0, 2] = True  # only 0 uses it
    adjacency[2, 3] = adjacency[3, 2] = True  # 3 is down: only 2 still uses it
    adjacency[3, 1] = True  # a down robot uses nothing
    alive = np.array([True, True, True, False])
    mutual, one_sided = split_edges(adjacency, alive)
    np.testing.assert_array_equal(mutual, [[0, 1]])
    np.testing.assert_array_equal(one_sided, [[0, 2], [2, 3]])


# --- the animation ------------------------------------------------------------------------


def test_gif_has_one_frame_per_sample_at_the_asked_size(recorded, tmp_path):
    _, folder = recorded
    out = animate_run(folder, tmp_path / "run.gif", size=(4.0, 3.0), dpi=50)
    times = sample_times(folder)
    assert len(times) == round(DURATION / INTERVAL) + 1
    with Image.open(out) as image:
        assert image.format == "GIF"
        assert image.n_frames == len(times)
        assert image.size == (4 * 50, 3 * 50)
    assert not list(tmp_path.glob(".tmp-*"))


@pytest.mark.parametrize("every", [2, 3, 100])
def test_every_nth_sample(recorded, tmp_path, every):
    _, folder = recorded
    out = animate_run(folder, tmp_path / "run.gif", every=every, dpi=30)
    with Image.open(out) as image:
        assert image.n_frames == math.ceil(len(sample_times(folder)) / every)


def test_frames_change_when_robots_move_and_not_when_they_stand_still(recorded, tmp_path):
    _, folder = recorded
    moving = gif_frames(animate_run(folder, tmp_path / "moving.gif", dpi=40))
    assert not np.array_equal(middle(moving[1]), middle(moving[-1]))

    # Control: still robots on a lossless radio keep one graph once everyone has beaconed.
    still_folder = tmp_path / "still"
    cfg = tiny(faults=[], controller={"enabled": False}, radio={"loss": 0.0})
    record(cfg, still_folder)
    still = gif_frames(animate_run(still_folder, tmp_path / "still.gif", dpi=40))
    later = still[round(1.0 / INTERVAL) :]
    assert all(np.array_equal(middle(later[0]), middle(frame)) for frame in later)
    # The titles (the time) still tell the frames apart.
    assert not np.array_equal(later[0], later[-1])


def test_frame_shows_the_recorded_state(recorded):
    _, folder = recorded
    run = load_run(folder)
    movie = RunAnimation(run)
    try:
        ax, running, down = movie.axes, movie.running, movie.down
        last = len(run.times) - 1
        movie.draw(last)
        alive = run.alive[last]
        assert (~alive).sum() == 1 and not alive[0]  # the crash of robot 0
        np.testing.assert_array_equal(np.column_stack(down.get_data()), run.positions[last, [0]])
        np.testing.assert_array_equal(
            np.column_stack(running.get_data()), run.positions[last][alive]
        )
        assert ax.get_title() == f"t = {run.times[last]:g} s, 1 of 7 down"
        # The axes hold the whole run, whatever the frame.
        x0, x1 = ax.get_xlim()
        y0, y1 = ax.get_ylim()
        xy = run.positions.reshape(-1, 2)
        assert x0 < xy[:, 0].min() and xy[:, 0].max() < x1
        assert y0 < xy[:, 1].min() and xy[:, 1].max() < y1
    finally:
        movie.close()


def test_run_without_topology_log_animates_without_a_graph(tmp_path):
    folder = tmp_path / "run"
    record(tiny(logging={"interval": 1.0, "packets": False, "topology": False}), folder)
    run = load_run(folder)
    assert run.topology is None
    out = animate_run(folder, dpi=30)
    assert out == folder / "run.gif"
    with Image.open(out) as image:
        assert image.n_frames == len(sample_times(folder))


def test_draw_world_does_nothing_without_a_world():
    class Axes:
        def __getattr__(self, name):
            raise AssertionError(f"draw_world used ax.{name}")

    draw_world(Axes(), object())
    draw_world(Axes(), None)


def test_mp4_through_the_video_extra(recorded, tmp_path):
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
    _, folder = recorded
    out = animate_run(folder, tmp_path / "run.mp4", every=4, fps=5, dpi=40)
    assert out.read_bytes()[4:8] == b"ftyp"
    frames = math.ceil(len(sample_times(folder)) / 4)
    assert imageio_ffmpeg.count_frames_and_secs(str(out)) == (frames, pytest.approx(frames / 5))


# --- errors -------------------------------------------------------------------------------


def animate_cli(capsys, *args):
    status = cli.main(["animate", *map(str, args)])
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def copy_files(source, target, *names):
    for name in names:
        (target / name).write_bytes((source / name).read_bytes())


def error_line(capsys, *args):
    """The one line ``asyncmsn animate ARGS`` prints on stderr, failing with status 2."""
    status, out, err = animate_cli(capsys, *args)
    assert (status, out) == (2, "")
    assert len(err.splitlines()) == 1 and err.endswith("\n")
    assert err.startswith("asyncmsn animate: ")
    return err.removeprefix("asyncmsn animate: ").removesuffix("\n")


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--fps", "0"], "--fps must be a positive number, got 0"),
        (["--every", "0"], "--every must be a positive number, got 0"),
        (["--dpi", "nan"], "--dpi must be a positive number, got nan"),
        (["--size", "6"], "--size must be WIDTHxHEIGHT in inches, e.g. 6x6, got '6'"),
        (["--size", "6x-1"], "--size must be positive, got '6x-1'"),
    ],
)
def test_bad_options(capsys, recorded, args, message):
    _, folder = recorded
    assert error_line(capsys, folder, *args) == message


def test_missing_and_non_run_folders(capsys, tmp_path):
    missing = tmp_path / "absent"
    assert error_line(capsys, missing) == f"{missing}: no such run folder"
    assert error_line(capsys, tmp_path) == f"{tmp_path}: not a run folder (no states.parquet)"
    assert not list(tmp_path.iterdir())


def test_unfinished_run_and_missing_topology(capsys, recorded, tmp_path):
    _, folder = recorded
    copy_files(folder, tmp_path, "manifest.json", "states.parquet")
    assert error_line(capsys, tmp_path) == f"{tmp_path}: an unfinished run (no summary.json)"
    copy_files(folder, tmp_path, "summary.json")
    assert error_line(capsys, tmp_path) == f"{tmp_path}: not a run folder (no topology.parquet)"
    assert not (tmp_path / "run.gif").exists()


def test_manifest_of_another_version(capsys, recorded, tmp_path):
    _, folder = recorded
    copy_files(folder, tmp_path, "states.parquet", "summary.json", "topology.parquet")
    manifest = tmp_path / "manifest.json"
    manifest.write_text('{"config": {"radio": {"rat": 2}}}')
    assert error_line(capsys, tmp_path) == (
        f"{manifest}: config not valid here: radio.rat: Extra inputs are not permitted"
    )
    manifest.write_text("{")
    assert error_line(capsys, tmp_path).startswith(f"{manifest}: unreadable (JSONDecodeError: ")


def test_broken_states_table(capsys, recorded, tmp_path):
    _, folder = recorded
    copy_files(folder, tmp_path, "manifest.json", "summary.json", "topology.parquet")
    states = tmp_path / "states.parquet"
    pd.read_parquet(folder / "states.parquet").iloc[1:].to_parquet(states)
    assert error_line(capsys, tmp_path) == f"{states}: not one row per robot per sample"
    states.write_text("not parquet")
    assert error_line(capsys, tmp_path).startswith(f"{states}: cannot read it")


def test_unknown_format(capsys, recorded, tmp_path):
    _, folder = recorded
    out = tmp_path / "run.png"
    assert error_line(capsys, folder, "--out", out) == (
        f"{out}: unknown format .png; use .gif or .mp4"
    )
    assert not out.exists()


def test_mp4_without_the_video_extra(capsys, recorded, tmp_path, monkeypatch):
    _, folder = recorded
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # import raises ImportError
    out = tmp_path / "run.mp4"
    message = error_line(capsys, folder, "--out", out)
    assert message.startswith(f"{out}: MP4 needs ffmpeg from the video extra")
    assert message.endswith("pip install 'asyncmsn[video]'")
    assert not out.exists()


def test_command_line_reports_without_traceback(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "asyncmsn", "animate", "absent"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert (proc.returncode, proc.stdout) == (2, "")
    assert proc.stderr == "asyncmsn animate: absent: no such run folder\n"
