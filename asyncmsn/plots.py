"""Figures in the style of the paper: deployments with the graph in use, Voronoi diagram, energy.

A deployment panel draws the edges the robots were using at that instant, replayed from the
run's ``topology`` table (``asyncmsn.recording.replay``, shared with the animation): an edge
both ends use solid, an edge only one end uses dashed. The global Delaunay triangulation is
drawn only where it is that graph, for the ``dt`` oracle whose topology was not logged; any
other kind without a topology table is drawn without edges and says so. Time series mark
every fault injection (the ``faults`` table). Everything draws on the Agg backend into files;
nothing opens a window.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd
from matplotlib.collections import LineCollection

from asyncmsn.geometry import delaunay_edges
from asyncmsn.metrics import time_to_converge
from asyncmsn.render import (
    EDGE_STYLE,
    ONE_SIDED_STYLE,
    RUNNING_STYLE,
    STOPPED_STYLE,
    draw_outline,
    edge_legend,
    edge_segments,
    map_axes,
    new_figure,
    render_deployment,
)
from asyncmsn.render import save_final_deployment as save_final_picture
from asyncmsn.scene import (
    UsedGraph,
    deployment,
    extent,
    final_deployment,
    snapshot,
    world_box,
    world_outline,
)
from asyncmsn.scene import frame_at as _frame_at

if TYPE_CHECKING:
    from asyncmsn.config.models import ScenarioConfig
    from asyncmsn.config.world_models import WorldConfig
    from asyncmsn.result import Result
    from asyncmsn.world.world import World


FAULT_COLOUR = "tab:red"
"""Colour of the fault marks on time series."""
ENERGY_FLOOR = 1e-12
"""Smallest energy drawn on the log axis, m²/s² (an exact 0 is drawn there)."""


def draw_world(ax, world: World | WorldConfig | None) -> None:
    """Draw the arena's walls and the obstacles (solid grey); nothing for open space.

    Args:
        ax: Matplotlib axes in metres.
        world: A ``world`` config section or a built ``World``; ``None`` draws nothing.
    """
    draw_outline(ax, world_outline(world))


def draw_deployment(ax, positions: np.ndarray, **panel) -> None:
    """Draw robots, the Voronoi diagram (clipped to a box) and a graph.

    Args:
        ax: Matplotlib axes.
        positions: Robot positions (n, 2), metres.
        **panel: The keywords of :func:`asyncmsn.scene.deployment` (``edges``, ``alive``,
            ``pad``, ``title``, ``world``, ``one_sided``, ``box``), with its defaults.
    """
    render_deployment(ax, **deployment(positions, **panel))


def save_final_deployment(result: Result, path: Path) -> None:
    """The final deployment of a run with the graph in use and the Voronoi diagram."""
    save_final_picture(path, final_deployment(result))


def informative(metrics: pd.DataFrame) -> pd.DataFrame:
    """The samples from the first one with a positive total energy on (all if none has).

    Before any robot has heard a neighbour the energy is exactly 0 (no springs yet): on a
    log axis such a sample says nothing and would stretch the axis down to the floor.
    """
    positive = np.flatnonzero(metrics["total_energy"].to_numpy(float) > 0)
    return metrics.iloc[positive[0] :] if len(positive) else metrics


def draw_faults(ax, faults: pd.DataFrame | None) -> None:
    """Mark every fault injection on a time axis: a dotted line and the fault's name.

    Args:
        ax: Axes whose horizontal axis is time in seconds.
        faults: A run's ``faults`` table (``t, kind, robot, event``); only ``injected``
            rows are drawn, one mark per instant and kind, naming the robots hit (``None``
            or no injection draws nothing).
    """
    if faults is None or not len(faults):
        return
    injected = faults[faults["event"] == "injected"]
    for (t, kind), rows in injected.groupby(["t", "kind"], sort=True, observed=True):
        robots = sorted(int(r) for r in rows["robot"] if r >= 0)
        ax.axvline(t, color=FAULT_COLOUR, linestyle=":", linewidth=1.0, zorder=1)
        name = f"{kind} {', '.join(map(str, robots))}" if robots else str(kind)
        ax.annotate(
            name,
            (t, 1.0),
            xycoords=("data", "axes fraction"),
            xytext=(2, -2),
            textcoords="offset points",
            rotation=90,
            va="top",
            fontsize=6,
            color=FAULT_COLOUR,
        )


def draw_energy(ax, metrics: pd.DataFrame, faults: pd.DataFrame | None = None) -> None:
    """Potential, kinetic and total energy against time, log scale, faults marked.

    The curves start at the first informative sample (:func:`informative`); an energy
    that reaches exactly 0 is drawn at :data:`ENERGY_FLOOR`.
    """
    shown = informative(metrics)
    for column, style in (
        ("total_energy", "-"),
        ("potential_energy", "--"),
        ("kinetic_energy", ":"),
    ):
        values = shown[column].clip(lower=ENERGY_FLOOR)
        ax.semilogy(shown["t"], values, style, label=column.replace("_", " "))
    ax.set_xlim(float(metrics["t"].min()), float(metrics["t"].max()))
    draw_faults(ax, faults)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("energy (m²/s²)")
    ax.legend(fontsize=7)
    ax.grid(True, which="both", alpha=0.3)


def run_config(run_dir: Path) -> ScenarioConfig | None:
    """The scenario a results folder ran (from ``manifest.json``), ``None`` if unreadable."""
    import json

    from pydantic import ValidationError

    from asyncmsn.config.models import ScenarioConfig

    try:
        data = json.loads((run_dir / "manifest.json").read_text())["config"]
        return ScenarioConfig.model_validate(data)
    except (OSError, ValueError, KeyError, TypeError, ValidationError):
        return None


def run_world(run_dir: Path) -> WorldConfig | None:
    """The ``world`` section of the scenario a results folder ran, ``None`` if it had none."""
    cfg = run_config(run_dir)
    return None if cfg is None else cfg.world


def _optional_table(path: Path) -> pd.DataFrame | None:
    return pd.read_parquet(path) if path.is_file() else None


def plot_run(run_dir: str | Path) -> list[Path]:
    """Draw a results folder: initial and final deployments, the energy, a formation's sweep.

    The deployments draw the graph in use (:class:`UsedGraph`) on one shared scale, the
    initial one at the first sample after one beacon period; the energy marks the faults.

    Args:
        run_dir: A folder written by ``asyncmsn run``.

    Returns:
        The PNG files written: ``deployment.png``, ``energy.png`` and, for a run following
        a ``controller.reference``, ``formation.png`` (:func:`draw_formation`).
    """
    run_dir = Path(run_dir)
    cfg = run_config(run_dir)
    world = None if cfg is None else cfg.world
    states = pd.read_parquet(run_dir / "states.parquet")
    metrics = pd.read_parquet(run_dir / "metrics.parquet")
    faults = _optional_table(run_dir / "faults.parquet")
    topology = _optional_table(run_dir / "topology.parquet")
    graph = UsedGraph.of_run(cfg, topology) if cfg is not None else UsedGraph(topology)
    times = states["t"].unique()
    box = world_box(world) or extent(states[["x", "y"]].to_numpy(), minimum=20.0)
    # Two panels of that box side by side: the figure's height follows its aspect.
    aspect = (box[3] - box[1]) / (box[2] - box[0])
    fig = new_figure(figsize=(11, min(max(5.2 * aspect + 1.4, 3.0), 7.0)), dpi=110)
    axes = fig.subplots(1, 2)
    for ax, t, label in (
        (axes[0], graph.start(times), "initial"),
        (axes[1], float(times.max()), "final"),
    ):
        draw_snapshot(ax, states, t, world=world, graph=graph, box=box)
        ax.set_title(f"{label} deployment, {ax.get_title()}")
    edge_legend(fig, graph.drawn)
    fig.tight_layout(rect=(0.0, 0.04, 1.0, 0.96))
    written = [run_dir / "deployment.png"]
    fig.savefig(written[-1])
    fig = new_figure(figsize=(7, 4), dpi=110)
    ax = fig.subplots()
    draw_energy(ax, metrics, faults)
    fig.tight_layout()
    written.append(run_dir / "energy.png")
    fig.savefig(written[-1])
    if cfg is not None and cfg.controller.reference is not None:
        fig = formation_figure(cfg, states, metrics, graph)
        written.append(run_dir / "formation.png")
        fig.savefig(written[-1])
    return written


# --- sweeping formations ------------------------------------------------------------------


def swept_raster(states: pd.DataFrame, sensing_radius: float, cell: float):
    """The swept-area raster of a run, rebuilt from its ``states`` samples.

    The run's own ``swept_area`` metric paints the same capsules (each robot's disc moved
    straight between consecutive samples, ``asyncmsn.formation.SweepObserver``), so the
    area of this raster is that metric's final value.

    Returns:
        The ``asyncmsn.geometry.sweep.SweptRaster``.
    """
    from asyncmsn.formation import SweepObserver

    ordered = states.sort_values(["t", "robot"], kind="stable")
    n = int(ordered["robot"].max()) + 1
    observer = SweepObserver(n, sensing_radius, cell)
    for t, frame in ordered.groupby("t", sort=True):
        observer.observe(float(t), frame[["x", "y"]].to_numpy(float), frame["alive"].to_numpy())
    return observer.raster


def draw_swept(ax, raster, colour: str = "tab:green", alpha: float = 0.35) -> None:
    """Shade the set cells of a ``SweptRaster`` (one image over its tiles' bounding box)."""
    from matplotlib.colors import ListedColormap

    from asyncmsn.geometry.sweep import TILE

    if not raster.tiles:
        return
    keys = np.array(list(raster.tiles), dtype=np.int64)
    (tx0, ty0), (tx1, ty1) = keys.min(axis=0), keys.max(axis=0)
    image = np.zeros(((ty1 - ty0 + 1) * TILE, (tx1 - tx0 + 1) * TILE), dtype=np.uint8)
    for (tx, ty), tile in raster.tiles.items():
        # A tile is indexed [i (x), j (y)]; an image is [row (y), column (x)].
        rows, columns = (ty - ty0) * TILE, (tx - tx0) * TILE
        image[rows : rows + TILE, columns : columns + TILE] = tile.T
    side = TILE * raster.cell
    ax.imshow(
        np.ma.masked_equal(image, 0),
        origin="lower",
        extent=(tx0 * side, (tx1 + 1) * side, ty0 * side, (ty1 + 1) * side),
        cmap=ListedColormap([colour]),
        alpha=alpha,
        interpolation="nearest",
        zorder=0,
    )


def draw_reference(ax, reference) -> None:
    """The reference path of a ``controller.reference`` section: dashed, arrows on its legs."""
    path = np.asarray(reference.waypoints, dtype=float)
    ax.plot(*path.T, "--", color="black", lw=1.2, label="reference path", zorder=2)
    for a, b in itertools.pairwise(path):
        mid = (a + b) / 2
        ax.annotate(
            "", mid + (b - a) * 0.02, mid, arrowprops=dict(arrowstyle="->", color="black", lw=1.2)
        )


def formation_figure(
    cfg: ScenarioConfig, states: pd.DataFrame, metrics: pd.DataFrame, graph: UsedGraph
):
    """A sweeping formation: the area swept, the reference path, the trajectories, the error.

    Left, the map: the swept area (the union of the sensing discs over the run, the raster
    of the ``swept_area`` metric), the reference path, every robot's trajectory and the
    formation at the start and at the end with the graph in use. Right, the swept area and
    the formation error against time.
    """
    raster = swept_raster(states, cfg.coverage.sensing_radius, cfg.coverage.swept_cell)
    fig = new_figure(figsize=(12, 5), dpi=100)
    grid = fig.add_gridspec(2, 3)
    ax = fig.add_subplot(grid[:, :2])
    draw_swept(ax, raster)
    draw_world(ax, cfg.world)
    draw_reference(ax, cfg.controller.reference)
    ordered = states.sort_values(["robot", "t"])
    paths = [group[["x", "y"]].to_numpy() for _, group in ordered.groupby("robot", sort=True)]
    ax.add_collection(LineCollection(paths, colors="0.45", linewidths=0.6, label="trajectories"))
    times = states["t"].unique()
    for t in (graph.start(times), float(times.max())):
        frame = _frame_at(states, t)
        positions, alive = frame[["x", "y"]].to_numpy(), frame["alive"].to_numpy(bool)
        mutual, one_sided = graph.edges(float(frame["t"].iloc[0]), positions, alive)
        ax.add_collection(LineCollection(edge_segments(positions, mutual), **EDGE_STYLE))
        ax.add_collection(LineCollection(edge_segments(positions, one_sided), **ONE_SIDED_STYLE))
        ax.plot(*positions[alive].T, **RUNNING_STYLE)
    ax.autoscale_view()
    map_axes(
        ax, f"swept area {raster.area:.0f} m² (sensing radius {cfg.coverage.sensing_radius:g} m)"
    )
    from matplotlib.patches import Patch

    swept = Patch(color="tab:green", alpha=0.35, label="swept area")
    handles = [swept, *ax.get_legend_handles_labels()[0]]
    ax.legend(handles=handles, fontsize=7, loc="best")
    area = fig.add_subplot(grid[0, 2])
    area.plot(metrics["t"], metrics["swept_area"], color="tab:green")
    area.set(ylabel="swept area (m²)")
    area.grid(True, alpha=0.3)
    error = fig.add_subplot(grid[1, 2], sharex=area)
    error.plot(metrics["t"], metrics["formation_error"], color="tab:purple")
    error.set(xlabel="t (s)", ylabel="formation error (m)")
    error.grid(True, alpha=0.3)
    fig.tight_layout()
    return fig


# --- analysis figures (analysis/ notebooks) -----------------------------------------------


def draw_snapshot(ax, states: pd.DataFrame, t: float, **panel) -> None:
    """The deployment at the sample closest to ``t``, with a graph and the Voronoi diagram.

    Args:
        ax: Matplotlib axes.
        states: A run's ``states`` table (``t``, ``robot``, ``x``, ``y``, ``alive``).
        t: Time in seconds.
        **panel: The keywords of :func:`asyncmsn.scene.snapshot` (``title``, ``world``,
            ``graph``, ``box``), with its defaults.
    """
    render_deployment(ax, **snapshot(states, t, **panel))


def draw_trajectories(
    ax,
    states: pd.DataFrame,
    title: str | None = "trajectories",
    world: World | WorldConfig | None = None,
    box: tuple[float, float, float, float] | None = None,
) -> None:
    """Every robot's path: a circle at its start, a dot at its end (a cross if it stopped).

    Args:
        ax: Matplotlib axes.
        states: A run's ``states`` table.
        title: Axes title.
        world: Arena and obstacles to draw. Default none.
        box: Axes limits ``(xmin, ymin, xmax, ymax)`` in metres (the deployment panels'
            to share their scale); default the paths' own extent.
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
    if box is None:
        ax.autoscale_view()
        ax.set_aspect("equal", adjustable="datalim")
    else:
        ax.set_xlim(box[0], box[2])
        ax.set_ylim(box[1], box[3])
        ax.set_aspect("equal")
    ax.set(xlabel="x (m)", ylabel="y (m)")
    ax.legend(fontsize=7, loc="best")
    if title:
        ax.set_title(title)


def draw_coverage(ax, metrics: pd.DataFrame, faults: pd.DataFrame | None = None) -> None:
    """Covered area (union of sensing discs) and hull area against time, m², faults marked."""
    ax.plot(metrics["t"], metrics["coverage_area"], "-", color="tab:green", label="covered area")
    if "hull_area" in metrics:
        ax.plot(metrics["t"], metrics["hull_area"], "--", color="tab:olive", label="hull area")
    draw_faults(ax, faults)
    ax.set(xlabel="t (s)", ylabel="area (m²)")
    ax.legend(fontsize=7)
    ax.grid(True, alpha=0.3)


def mean_edge_length(
    positions: np.ndarray, alive: np.ndarray | None = None, edges: np.ndarray | None = None
) -> float:
    """Mean length in metres of a graph's edges (NaN without an edge).

    Args:
        positions: Robot positions (n, 2), metres.
        alive: Running robots; default all. Without ``edges`` stopped robots are left out.
        edges: The edges (m, 2) as robot ids, e.g. the graph in use
            (:meth:`UsedGraph.edges`); default the Delaunay triangulation of the running
            robots (the ``dt`` oracle's graph).
    """
    positions = np.asarray(positions, dtype=float)
    if edges is None:
        running = positions if alive is None else positions[np.asarray(alive, bool)]
        if len(running) < 2:
            return math.nan
        edges = np.asarray(delaunay_edges(running), dtype=int).reshape(-1, 2)
        positions = running
    edges = np.asarray(edges, dtype=int).reshape(-1, 2)
    if not len(edges):
        return math.nan
    return float(np.linalg.norm(positions[edges[:, 0]] - positions[edges[:, 1]], axis=1).mean())


def _graph_mean_edge(states: pd.DataFrame, t: float, graph: UsedGraph | None) -> float:
    frame = _frame_at(states, t)
    positions, alive = frame[["x", "y"]].to_numpy(), frame["alive"].to_numpy(bool)
    if graph is None:
        return mean_edge_length(positions, alive)
    mutual, one_sided = graph.edges(float(frame["t"].iloc[0]), positions, alive)
    return mean_edge_length(positions, edges=np.concatenate([mutual, one_sided]))


def run_outcomes(
    states: pd.DataFrame,
    metrics: pd.DataFrame,
    speed_tol: float = 0.05,
    graph: UsedGraph | None = None,
) -> dict:
    """The measured outcomes of a deployment, from its ``states`` and ``metrics`` tables.

    Args:
        states: The run's ``states`` table.
        metrics: The run's ``metrics`` table.
        speed_tol: At-rest speed for :func:`time_to_converge`, m/s.
        graph: The graph in use (:class:`UsedGraph`): the mean edges are of its edges
            (mutual and one-sided), the initial one at :meth:`UsedGraph.start`. Default
            none: the Delaunay triangulation of the running robots at the first and last
            samples.

    Returns:
        ``initial_mean_edge`` and ``final_mean_edge`` (m), ``final_energy`` (m²/s²),
        ``initial_coverage`` and ``final_coverage`` (m², when the metrics carry
        ``coverage_area``) and ``time_to_converge`` (s, NaN if never).
    """
    times = states["t"].unique()
    start = float(times.min()) if graph is None else graph.start(times)
    row = dict(
        initial_mean_edge=_graph_mean_edge(states, start, graph),
        final_mean_edge=_graph_mean_edge(states, float(times.max()), graph),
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
    graph: UsedGraph | None = None,
    faults: pd.DataFrame | None = None,
):
    """A run in the paper's style: deployments with the graph in use, trajectories, time series.

    Every map panel (the deployments and the trajectories) shares one scale: the arena, or
    the box of every position of the run.

    Args:
        states: The run's ``states`` table.
        metrics: The run's ``metrics`` table.
        title: Figure title.
        snapshots: Times of extra deployment panels between the initial and the final one
            (e.g. just before each fault of Fig. 14).
        labels: A title for each snapshot panel (default ``deployment``); the time is added.
        world: Arena and obstacles to draw in the deployment and trajectory panels.
        graph: The graph in use (:class:`UsedGraph`); the initial panel is then drawn at
            its :meth:`UsedGraph.start`. Default the Delaunay triangulation of each sample.
        faults: The run's ``faults`` table, marked on the time series. Default none.

    Returns:
        The figure: a top row of deployments (initial, the snapshots, final) and the
        trajectories, a bottom row of energy and (when logged) covered area against time;
        for a corridor (an arena over 3 times longer than wide) one strip per map.
    """
    all_times = states["t"].unique()
    start = float(all_times.min()) if graph is None else graph.start(all_times)
    times = [start, *snapshots, float(all_times.max())]
    names = [
        "initial",
        *(list(labels) + ["deployment"] * len(snapshots))[: len(snapshots)],
        "final",
    ]
    box = world_box(world) or extent(states[["x", "y"]].to_numpy(), minimum=20.0)
    corridor = (box[2] - box[0]) > 3 * (box[3] - box[1])
    if corridor:
        strip = 12 * (box[3] - box[1]) / (box[2] - box[0]) + 0.9
        heights = [strip] * (len(times) + 1) + [3.2]
        fig = new_figure(figsize=(12, sum(heights) + 0.4), dpi=100)
        grid = fig.add_gridspec(len(heights), 2, height_ratios=heights)
        maps = [fig.add_subplot(grid[row, :]) for row in range(len(times) + 1)]
        series = [fig.add_subplot(grid[-1, 0]), fig.add_subplot(grid[-1, 1])]
    else:
        columns = len(times) + 1
        fig = new_figure(figsize=(3.6 * max(columns, 3), 7.8), dpi=100)
        grid = fig.add_gridspec(2, 2 * columns)
        maps = [fig.add_subplot(grid[0, 2 * i : 2 * i + 2]) for i in range(columns)]
        series = [fig.add_subplot(grid[1, :columns]), fig.add_subplot(grid[1, columns:])]
    for ax, t, name in zip(maps, times, names, strict=False):
        draw_snapshot(ax, states, t, world=world, graph=graph, box=box)
        ax.set_title(f"{name}{', ' if corridor else chr(10)}{ax.get_title()}", fontsize=9)
    draw_trajectories(maps[-1], states, world=world, box=box)
    draw_energy(series[0], metrics, faults)
    if "coverage_area" in metrics:
        draw_coverage(series[1], metrics, faults)
    else:
        series[1].set_axis_off()
    if title:
        fig.suptitle(title)
    # The legend sits under the title, above the panels.
    top = 1.0 - 0.75 / fig.get_figheight()
    edge_legend(
        fig,
        "dt" if graph is None else graph.drawn,
        loc="upper center",
        bbox_to_anchor=(0.5, 1.0 - 0.4 / fig.get_figheight()),
    )
    fig.tight_layout(rect=(0.0, 0.0, 1.0, top))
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
