"""Figures in the style of the paper: deployments with their DT and Voronoi diagram, energy.

Everything draws on the Agg backend into files; nothing opens a window.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.collections import LineCollection, PolyCollection

from asyncmsn.geometry import delaunay_edges, voronoi_cells
from asyncmsn.metrics import time_to_converge

if TYPE_CHECKING:
    from asyncmsn.config.world_models import WorldConfig
    from asyncmsn.simulation import Result
    from asyncmsn.world.world import World


RUNNING_STYLE = dict(linestyle="none", marker="o", color="tab:red", markersize=3.5, zorder=3)
"""How a running robot is drawn (``Axes.plot`` keywords)."""
STOPPED_STYLE = dict(linestyle="none", marker="x", color="black", markersize=5, zorder=3)
"""How a stopped (crashed) robot is drawn (``Axes.plot`` keywords)."""
EDGE_STYLE = dict(colors="tab:blue", linewidths=0.9)
"""How a graph edge is drawn (``LineCollection`` keywords)."""
WALL_COLOUR = "0.25"
"""Colour of walls and obstacles."""


def as_world(world: World | WorldConfig | None) -> World | None:
    """The walls of a ``world`` config section (or a built world), ``None`` for open space."""
    if world is None or hasattr(world, "seg_a"):
        return world
    from asyncmsn.world.world import World

    return World.from_config(world)


def draw_world(ax, world: World | WorldConfig | None) -> None:
    """Draw the arena's walls and the obstacles (solid grey); nothing for open space.

    Args:
        ax: Matplotlib axes in metres.
        world: A ``world`` config section or a built ``World``; ``None`` draws nothing.
    """
    world = as_world(world)
    if world is None:
        return
    from matplotlib.patches import Circle, Polygon

    for kind, shape in world.obstacle_outline():
        if kind == "arena":
            ax.add_patch(Polygon(shape, closed=True, fill=False, ec=WALL_COLOUR, lw=1.6))
        elif kind == "polygon":
            ax.add_patch(Polygon(shape, closed=True, fc="0.75", ec=WALL_COLOUR, lw=1.0))
        elif kind == "segment":
            ax.plot(*shape.T, color=WALL_COLOUR, lw=2.0, solid_capstyle="butt")
        else:
            ax.add_patch(Circle(shape[:2], shape[2], fc="0.75", ec=WALL_COLOUR, lw=1.0))


def world_box(world: World | WorldConfig | None) -> tuple[float, float, float, float] | None:
    """Bounding box of the arena in metres, ``None`` without one."""
    world = as_world(world)
    if world is None or world.arena is None:
        return None
    low, high = world.arena.min(axis=0), world.arena.max(axis=0)
    return (float(low[0]), float(low[1]), float(high[0]), float(high[1]))


def padded_box(positions: np.ndarray, pad: float) -> tuple[float, float, float, float]:
    """Bounding box of ``positions`` grown by ``pad`` metres on every side."""
    low = positions.min(axis=0) - pad
    high = positions.max(axis=0) + pad
    return (float(low[0]), float(low[1]), float(high[0]), float(high[1]))


def edge_segments(positions: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """The segments of a graph's edges for a ``LineCollection``.

    Args:
        positions: Robot positions (n, 2), metres.
        edges: Pairs of robot ids (m, 2); any shape that reshapes to it (an empty list too).

    Returns:
        Shape (m, 2, 2): for each edge, the positions of its two ends.
    """
    edges = np.asarray(edges, dtype=int).reshape(-1, 2)
    return np.stack([positions[edges[:, 0]], positions[edges[:, 1]]], axis=1)


def map_axes(ax, title: str | None = None) -> None:
    """Set up axes that show positions: equal scales, axes labelled in metres, a title."""
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    if title:
        ax.set_title(title)


def draw_deployment(
    ax,
    positions: np.ndarray,
    edges: np.ndarray | None = None,
    alive: np.ndarray | None = None,
    pad: float = 20.0,
    title: str | None = None,
    world: World | WorldConfig | None = None,
) -> None:
    """Draw robots, the Voronoi diagram (clipped to a padded box) and a graph.

    Args:
        ax: Matplotlib axes.
        positions: Robot positions (n, 2), metres.
        edges: Graph to draw; the Delaunay triangulation of the running robots if omitted.
        alive: Running robots; stopped ones are drawn as crosses and left out of the cells.
        pad: Margin in metres around the robots for the Voronoi box. Default 20.
        title: Axes title.
        world: Arena and obstacles to draw; the Voronoi box is then the arena's bounding box.
            Default none.
    """
    alive = np.ones(len(positions), dtype=bool) if alive is None else np.asarray(alive)
    running = positions[alive]
    if edges is None:
        edges = np.flatnonzero(alive)[delaunay_edges(running)] if len(running) else np.zeros((0, 2))
    draw_world(ax, world)
    if len(running):
        box = world_box(world) or padded_box(running, pad)
        cells = [cell for cell in voronoi_cells(running, box) if len(cell) >= 3]
        ax.add_collection(
            PolyCollection(cells, facecolors="none", edgecolors="0.6", linewidths=0.6)
        )
        ax.set_xlim(box[0], box[2])
        ax.set_ylim(box[1], box[3])
    ax.add_collection(LineCollection(edge_segments(positions, edges), **EDGE_STYLE))
    ax.plot(*running.T, **RUNNING_STYLE)
    if (~alive).any():
        ax.plot(*positions[~alive].T, **STOPPED_STYLE)
    map_axes(ax, title)


def save_final_deployment(result: Result, path: Path) -> None:
    """The final deployment of a run with its Delaunay triangulation and Voronoi diagram."""
    fig, ax = plt.subplots(figsize=(6, 6), dpi=110)
    alive = result.tables["states"].query("t == t.max()")["alive"].to_numpy()
    draw_deployment(
        ax,
        result.final_positions,
        alive=alive,
        title="final deployment (DT + Voronoi)",
        world=result.config.world,
    )
    fig.tight_layout()
    fig.savefig(path, format="png")
    plt.close(fig)


def draw_energy(ax, metrics: pd.DataFrame) -> None:
    """Potential, kinetic and total energy against time, log scale."""
    for column, style in (
        ("total_energy", "-"),
        ("potential_energy", "--"),
        ("kinetic_energy", ":"),
    ):
        values = metrics[column].clip(lower=1e-12)
        ax.semilogy(metrics["t"], values, style, label=column.replace("_", " "))
    ax.set_xlabel("t (s)")
    ax.set_ylabel("energy (m²/s²)")
    ax.legend()
    ax.grid(True, which="both", alpha=0.3)


def run_world(run_dir: Path) -> WorldConfig | None:
    """The ``world`` section of the scenario a results folder ran, ``None`` if it had none."""
    import json

    manifest = run_dir / "manifest.json"
    if not manifest.exists():
        return None
    from asyncmsn.config.world_models import WorldConfig

    world = json.loads(manifest.read_text()).get("config", {}).get("world")
    return None if world is None else WorldConfig.model_validate(world)


def plot_run(run_dir: str | Path) -> list[Path]:
    """Draw a results folder: initial and final deployments, and the energy curve.

    Args:
        run_dir: A folder written by ``asyncmsn run``.

    Returns:
        The PNG files written (``deployment.png``, ``energy.png``).
    """
    run_dir = Path(run_dir)
    world = run_world(run_dir)
    states = pd.read_parquet(run_dir / "states.parquet")
    metrics = pd.read_parquet(run_dir / "metrics.parquet")
    first = states[states["t"] == states["t"].min()].sort_values("robot")
    last = states[states["t"] == states["t"].max()].sort_values("robot")
    fig, axes = plt.subplots(1, 2, figsize=(11, 5.5), dpi=110)
    for ax, frame, label in ((axes[0], first, "initial"), (axes[1], last, "final")):
        positions = frame[["x", "y"]].to_numpy()
        draw_deployment(
            ax,
            positions,
            alive=frame["alive"].to_numpy(),
            title=f"{label} deployment, t = {frame['t'].iloc[0]:g} s",
            world=world,
        )
    fig.tight_layout()
    deployment = run_dir / "deployment.png"
    fig.savefig(deployment)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(7, 4), dpi=110)
    draw_energy(ax, metrics)
    fig.tight_layout()
    energy = run_dir / "energy.png"
    fig.savefig(energy)
    plt.close(fig)
    return [deployment, energy]


# --- analysis figures (analysis/ notebooks) -----------------------------------------------


def _frame_at(states: pd.DataFrame, t: float) -> pd.DataFrame:
    """The state sample closest to ``t``, one row per robot, sorted by robot."""
    times = states["t"].unique()
    nearest = times[np.argmin(np.abs(times - t))]
    return states[states["t"] == nearest].sort_values("robot")


def draw_snapshot(
    ax,
    states: pd.DataFrame,
    t: float,
    title: str | None = None,
    world: World | WorldConfig | None = None,
) -> None:
    """The deployment at the sample closest to ``t``, with its DT and Voronoi diagram.

    Args:
        ax: Matplotlib axes.
        states: A run's ``states`` table (``t``, ``robot``, ``x``, ``y``, ``alive``).
        t: Time in seconds.
        title: Axes title; default ``t = ... s``.
        world: Arena and obstacles to draw. Default none.
    """
    frame = _frame_at(states, t)
    draw_deployment(
        ax,
        frame[["x", "y"]].to_numpy(),
        alive=frame["alive"].to_numpy(bool),
        title=title or f"t = {frame['t'].iloc[0]:g} s",
        world=world,
    )


def draw_trajectories(
    ax,
    states: pd.DataFrame,
    title: str | None = "trajectories",
    world: World | WorldConfig | None = None,
) -> None:
    """Every robot's path: a circle at its start, a dot at its end (a cross if it stopped).

    Args:
        ax: Matplotlib axes.
        states: A run's ``states`` table.
        title: Axes title.
        world: Arena and obstacles to draw. Default none.
    """
    draw_world(ax, world)
    ordered = states.sort_values(["robot", "t"])
    paths = [group[["x", "y"]].to_numpy() for _, group in ordered.groupby("robot", sort=True)]
    ax.add_collection(LineCollection(paths, colors="0.45", linewidths=0.8))
    first = _frame_at(states, float(states["t"].min()))
    last = _frame_at(states, float(states["t"].max()))
    alive = last["alive"].to_numpy(bool)
    ax.plot(first["x"], first["y"], "o", mfc="none", mec="tab:blue", markersize=4, label="start")
    end = last[["x", "y"]].to_numpy()
    ax.plot(*end[alive].T, **RUNNING_STYLE, label="end")
    if (~alive).any():
        ax.plot(*end[~alive].T, **STOPPED_STYLE, label="stopped")
    ax.autoscale_view()
    ax.set_aspect("equal", adjustable="datalim")
    ax.set(xlabel="x (m)", ylabel="y (m)")
    ax.legend(fontsize=7, loc="best")
    if title:
        ax.set_title(title)


def draw_coverage(ax, metrics: pd.DataFrame) -> None:
    """Covered area (union of sensing discs) and convex-hull area against time, m²."""
    ax.plot(metrics["t"], metrics["coverage_area"], "-", color="tab:green", label="covered area")
    if "hull_area" in metrics:
        ax.plot(metrics["t"], metrics["hull_area"], "--", color="tab:olive", label="hull area")
    ax.set(xlabel="t (s)", ylabel="area (m²)")
    ax.legend(fontsize=7)
    ax.grid(True, alpha=0.3)


def mean_edge_length(positions: np.ndarray, alive: np.ndarray | None = None) -> float:
    """Mean length in metres of the Delaunay edges of the running robots (NaN if none)."""
    running = positions if alive is None else positions[np.asarray(alive, bool)]
    if len(running) < 2:
        return math.nan
    edges = np.asarray(delaunay_edges(running), dtype=int).reshape(-1, 2)
    if not len(edges):
        return math.nan
    return float(np.linalg.norm(running[edges[:, 0]] - running[edges[:, 1]], axis=1).mean())


def run_outcomes(states: pd.DataFrame, metrics: pd.DataFrame, speed_tol: float = 0.05) -> dict:
    """The measured outcomes of a deployment, from its ``states`` and ``metrics`` tables.

    Args:
        states: The run's ``states`` table.
        metrics: The run's ``metrics`` table.
        speed_tol: At-rest speed for :func:`time_to_converge`, m/s.

    Returns:
        ``initial_mean_edge`` and ``final_mean_edge`` (m, Delaunay edges of the running robots),
        ``final_energy`` (m²/s²), ``initial_coverage`` and ``final_coverage`` (m², when the
        metrics carry ``coverage_area``) and ``time_to_converge`` (s, NaN if never).
    """
    first = _frame_at(states, float(states["t"].min()))
    last = _frame_at(states, float(states["t"].max()))
    row = dict(
        initial_mean_edge=mean_edge_length(first[["x", "y"]].to_numpy(), first["alive"]),
        final_mean_edge=mean_edge_length(last[["x", "y"]].to_numpy(), last["alive"]),
        final_energy=float(metrics["total_energy"].iloc[-1]),
    )
    if "coverage_area" in metrics:
        row["initial_coverage"] = float(metrics["coverage_area"].iloc[0])
        row["final_coverage"] = float(metrics["coverage_area"].iloc[-1])
    row["time_to_converge"] = time_to_converge(metrics, speed_tol)
    return row


def paper_figure(
    states: pd.DataFrame,
    metrics: pd.DataFrame,
    title: str = "",
    snapshots: Sequence[float] = (),
    labels: Sequence[str] = (),
    world: World | WorldConfig | None = None,
):
    """A run in the paper's style: deployments with DT and Voronoi, trajectories, time series.

    Args:
        states: The run's ``states`` table.
        metrics: The run's ``metrics`` table.
        title: Figure title.
        snapshots: Times of extra deployment panels between the initial and the final one
            (e.g. just before each fault of Fig. 14).
        labels: A title for each snapshot panel (default ``deployment``); the time is added.
        world: Arena and obstacles to draw in the deployment and trajectory panels.

    Returns:
        The figure: a top row of deployments (initial, the snapshots, final), a bottom row
        of trajectories, energy and (when logged) covered area against time.
    """
    start, end = float(states["t"].min()), float(states["t"].max())
    times = [start, *snapshots, end]
    names = [
        "initial",
        *(list(labels) + ["deployment"] * len(snapshots))[: len(snapshots)],
        "final",
    ]
    box = world_box(world)
    if box is not None and (box[2] - box[0]) > 3 * (box[3] - box[1]):
        # A corridor: every map panel is a full-width strip, the time series below.
        strip = 12 * (box[3] - box[1]) / (box[2] - box[0]) + 0.9
        heights = [strip] * (len(times) + 1) + [3.2]
        fig = plt.figure(figsize=(12, sum(heights)), dpi=100)
        grid = fig.add_gridspec(len(heights), 2, height_ratios=heights)
        maps = [fig.add_subplot(grid[row, :]) for row in range(len(times) + 1)]
        bottom = [maps[-1], fig.add_subplot(grid[-1, 0]), fig.add_subplot(grid[-1, 1])]
    else:
        columns = max(len(times), 3)
        fig = plt.figure(figsize=(3.6 * columns, 7.4), dpi=100)
        grid = fig.add_gridspec(2, columns)
        maps = [fig.add_subplot(grid[0, i]) for i in range(len(times))]
        bottom = [fig.add_subplot(grid[1, i]) for i in range(3)]
    for ax, t, name in zip(maps, times, names, strict=False):
        frame_t = _frame_at(states, t)["t"].iloc[0]
        draw_snapshot(ax, states, t, title=f"{name}, t = {frame_t:g} s", world=world)
    draw_trajectories(bottom[0], states, world=world)
    draw_energy(bottom[1], metrics)
    if "coverage_area" in metrics:
        draw_coverage(bottom[2], metrics)
    else:
        bottom[2].set_axis_off()
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def draw_against(ax, frame: pd.DataFrame, x: str, y: str, label: str | None = None) -> None:
    """Mean of ``y`` for each value of ``x``, with the spread (±1 s.d.) and the single runs.

    Args:
        ax: Matplotlib axes.
        frame: One row per run.
        x: Column on the horizontal axis (e.g. robots lost).
        y: Column on the vertical axis; NaN rows are left out.
        label: Legend label; default ``y``.
    """
    rows = frame[[x, y]].dropna()
    ax.plot(rows[x], rows[y], ".", color="0.6", markersize=5)
    stats = rows.groupby(x)[y].agg(["mean", "std"]).reset_index()
    ax.errorbar(
        stats[x],
        stats["mean"],
        yerr=stats["std"].fillna(0.0),
        fmt="o-",
        capsize=3,
        label=label or y,
    )
    ax.set_xlabel(x.replace("_", " "))
    ax.grid(True, alpha=0.3)
