"""Animations of a recorded run: robots, the graph each one uses, and the robots that are down.

``asyncmsn animate RUN_DIR`` reads a results folder (``asyncmsn run --out``) and draws one
frame per state sample: the robots where they were, the graph replayed from the topological
events up to that instant (``neighbour_graphs``), robots that are down as crosses, the time in
the title, on axes that cover the whole run. A ``.gif`` goes through Pillow (a dependency of
matplotlib); an ``.mp4`` through ffmpeg, taken from the optional ``video`` extra
(``imageio-ffmpeg``). Static figures are in ``asyncmsn.plots``, whose styles this shares.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pyarrow
from matplotlib.animation import AbstractMovieWriter, FFMpegWriter, FuncAnimation, PillowWriter
from matplotlib.collections import LineCollection
from pydantic import ValidationError

from asyncmsn.config.models import ScenarioConfig
from asyncmsn.plots import (
    EDGE_STYLE,
    ONE_SIDED_STYLE,
    RUNNING_STYLE,
    STOPPED_STYLE,
    edge_legend,
    edge_segments,
    extent,
    map_axes,
    world_box,
)
from asyncmsn.plots import draw_world as draw_walls
from asyncmsn.recording.replay import neighbour_graphs, split_edges
from asyncmsn.recording.writer import atomic_write, unfinished

__all__ = [
    "AnimateError",
    "RecordedRun",
    "RunAnimation",
    "animate_run",
    "draw_world",
    "load_run",
    "neighbour_graphs",
    "split_edges",
]

FORMATS = (".gif", ".mp4")
"""Output suffixes ``animate_run`` knows."""


class AnimateError(Exception):
    """An expected problem with the input (not a run folder, a missing extra), one line."""


@dataclass(frozen=True)
class RecordedRun:
    """A run folder's tables in the shape an animation needs.

    Attributes:
        times: Sample times (T,), seconds, increasing.
        positions: Positions at each sample (T, n, 2), metres.
        alive: Whether each robot was running at each sample (T, n).
        topology: The ``topology`` table (``t, robot, neighbour, event``), ``None`` when the
            run did not log it (``logging.topology: false``).
        config: The scenario that ran (from ``manifest.json``).
    """

    times: np.ndarray
    positions: np.ndarray
    alive: np.ndarray
    topology: pd.DataFrame | None
    config: ScenarioConfig

    @property
    def robots(self) -> int:
        """Number of robots."""
        return self.positions.shape[1]


def _read_parquet(path: Path) -> pd.DataFrame:
    try:
        return pd.read_parquet(path)
    except (OSError, pyarrow.ArrowException) as exc:
        raise AnimateError(f"{path}: cannot read it ({exc})") from exc


def load_run(run_dir: str | Path) -> RecordedRun:
    """Read what an animation needs from a results folder.

    Args:
        run_dir: A folder written by ``asyncmsn run``: ``states.parquet``,
            ``manifest.json``, ``summary.json`` and, when topology was logged,
            ``topology.parquet``.

    Returns:
        The run's samples, topological events and config.

    Raises:
        AnimateError: ``run_dir`` is missing, is not a (finished) run folder, or its files do
            not read.
    """
    run_dir = Path(run_dir)
    problem = unfinished(run_dir, ("states.parquet", "manifest.json"))
    if problem:
        raise AnimateError(problem)
    path = run_dir / "manifest.json"
    try:
        config = ScenarioConfig.model_validate(json.loads(path.read_text())["config"])
    except ValidationError as exc:
        # A run recorded by another version of asyncmsn, with keys this one does not know.
        first = exc.errors()[0]
        key = ".".join(str(part) for part in first["loc"])
        raise AnimateError(f"{path}: config not valid here: {key}: {first['msg']}") from exc
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise AnimateError(f"{path}: unreadable ({type(exc).__name__}: {exc})") from exc
    states = _read_parquet(run_dir / "states.parquet")
    missing = {"t", "robot", "x", "y", "alive"} - set(states.columns)
    if missing or not len(states):
        what = f"no column {sorted(missing)[0]!r}" if missing else "no samples"
        raise AnimateError(f"{run_dir / 'states.parquet'}: {what}")
    states = states.sort_values(["t", "robot"], kind="stable")
    times = np.unique(states["t"].to_numpy(float))
    n = len(states) // len(times)
    # Every sample holds every robot (Recorder.sample_states); anything else is not a run.
    if (
        n * len(times) != len(states)
        or (states["robot"].to_numpy() != np.tile(np.arange(n), len(times))).any()
    ):
        raise AnimateError(f"{run_dir / 'states.parquet'}: not one row per robot per sample")
    positions = states[["x", "y"]].to_numpy(float).reshape(len(times), n, 2)
    alive = states["alive"].to_numpy(bool).reshape(len(times), n)
    topology = None
    if config.logging.topology:
        if not (run_dir / "topology.parquet").is_file():
            raise AnimateError(f"{run_dir}: not a run folder (no topology.parquet)")
        topology = _read_parquet(run_dir / "topology.parquet")
    return RecordedRun(times, positions, alive, topology, config)


def draw_world(ax, cfg) -> None:
    """Draw the arena and the obstacles of the scenario's ``world`` section.

    Called after the axis limits are set, so it may widen them to show the whole arena.

    Args:
        ax: Matplotlib axes in metres.
        cfg: The scenario; nothing is drawn when it has no ``world`` attribute (or it is
            ``None``).
    """
    world = getattr(cfg, "world", None)
    if world is None:
        return
    draw_walls(ax, world)
    box = world_box(world)
    if box is not None:
        (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
        ax.set_xlim(min(x0, box[0]), max(x1, box[2]))
        ax.set_ylim(min(y0, box[1]), max(y1, box[3]))


class RunAnimation:
    """The animation of a recorded run, one frame per ``every``-th state sample.

    The figure and its artists are made once; ``draw(number)`` moves them to a frame.

    Args:
        run: The run (``load_run``).
        every: Take every ``every``-th sample, starting with the first. Default 1.
        fps: Frames per second of playback. Default 10.
        size: Figure width and height in inches. Default 6 × 6.
        dpi: Pixels per inch; a frame is ``size · dpi`` pixels. Default 80.

    Attributes:
        samples: The sample index of each frame.
        figure: The figure; ``close()`` when done.
        axes: Its axes, in metres, covering every position of the run.
    """

    def __init__(
        self,
        run: RecordedRun,
        every: int = 1,
        fps: float = 10.0,
        size: tuple[float, float] = (6.0, 6.0),
        dpi: float = 80.0,
    ):
        if every < 1:
            raise ValueError(f"every must be >= 1, got {every}")
        self.run, self.fps = run, fps
        self.samples = np.arange(0, len(run.times), every)
        self._graphs = None
        if run.topology is not None:
            replay = neighbour_graphs(run.topology, run.robots, run.times[self.samples])
            self._graphs = [
                split_edges(adjacency, run.alive[k])
                for adjacency, k in zip(replay, self.samples, strict=True)
            ]
        self.figure, ax = plt.subplots(figsize=size, dpi=dpi)
        self.axes = ax
        box = extent(run.positions)
        ax.set_xlim(box[0], box[2])
        ax.set_ylim(box[1], box[3])
        map_axes(ax)
        draw_world(ax, run.config)
        self.mutual = ax.add_collection(LineCollection([], **EDGE_STYLE))
        self.one_sided = ax.add_collection(LineCollection([], **ONE_SIDED_STYLE))
        (self.running,) = ax.plot([], [], **RUNNING_STYLE)
        (self.down,) = ax.plot([], [], **STOPPED_STYLE)
        edge_legend(self.figure, "used" if self._graphs is not None else None)
        self.title = ax.set_title(" ")
        self.figure.tight_layout(rect=(0.0, 0.04, 1.0, 1.0))

    def __len__(self) -> int:
        return len(self.samples)

    def draw(self, number: int) -> tuple:
        """Show frame ``number`` (0-based); returns the artists changed."""
        run, k = self.run, self.samples[number]
        positions, alive = run.positions[k], run.alive[k]
        self.running.set_data(*positions[alive].T)
        self.down.set_data(*positions[~alive].T)
        if self._graphs is not None:
            both, one = self._graphs[number]
            self.mutual.set_segments(edge_segments(positions, both))
            self.one_sided.set_segments(edge_segments(positions, one))
        n = run.robots
        stopped = n - int(alive.sum())
        status = f", {stopped} of {n} down" if stopped else f", {n} robots"
        note = "" if self._graphs is not None else " (graph not logged)"
        self.title.set_text(f"t = {run.times[k]:g} s{status}{note}")
        return self.running, self.down, self.mutual, self.one_sided, self.title

    def animation(self) -> FuncAnimation:
        """A matplotlib ``FuncAnimation`` playing every frame once at ``fps``."""
        return FuncAnimation(
            self.figure,
            self.draw,
            frames=len(self),
            interval=1000.0 / self.fps,
            blit=False,
            repeat=False,
        )

    def close(self) -> None:
        """Release the figure."""
        plt.close(self.figure)


def _writer(path: Path, fps: float) -> tuple[AbstractMovieWriter, dict]:
    """The movie writer for ``path``'s suffix and the matplotlib settings it needs."""
    suffix = path.suffix.lower()
    if suffix == ".gif":
        return PillowWriter(fps=fps), {}
    if suffix == ".mp4":
        try:
            import imageio_ffmpeg

            ffmpeg = imageio_ffmpeg.get_ffmpeg_exe()
        except (ImportError, RuntimeError) as exc:
            raise AnimateError(
                f"{path}: MP4 needs ffmpeg from the video extra ({exc}); "
                "pip install 'asyncmsn[video]'"
            ) from exc
        return FFMpegWriter(fps=fps), {"animation.ffmpeg_path": ffmpeg}
    raise AnimateError(f"{path}: unknown format {suffix or '(no suffix)'}; use .gif or .mp4")


def animate_run(
    run_dir: str | Path,
    out: str | Path | None = None,
    every: int = 1,
    fps: float = 10.0,
    size: tuple[float, float] = (6.0, 6.0),
    dpi: float = 80.0,
) -> Path:
    """Animate a results folder into a GIF or an MP4 file.

    Args:
        run_dir: A folder written by ``asyncmsn run``.
        out: The file to write, ``.gif`` or ``.mp4``; default ``run_dir/run.gif``. Written
            under a temporary name and renamed, so no half-written file is left behind.
        every: Take every ``every``-th state sample. Default 1.
        fps: Frames per second. Default 10.
        size: Figure width and height in inches. Default 6 × 6.
        dpi: Pixels per inch. Default 80.

    Returns:
        The file written.

    Raises:
        AnimateError: Not a run folder, an unknown suffix, or MP4 without the video extra.
    """
    out = Path(run_dir) / "run.gif" if out is None else Path(out)
    writer, settings = _writer(out, fps)
    movie = RunAnimation(load_run(run_dir), every=every, fps=fps, size=size, dpi=dpi)
    try:
        animation = movie.animation()
        with matplotlib.rc_context(settings):
            atomic_write(out, lambda tmp: animation.save(tmp, writer=writer, dpi=dpi))
    finally:
        movie.close()
    return out
