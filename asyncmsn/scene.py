"""What a deployment panel shows, worked out without matplotlib: the drawing's other half.

The edges in use at an instant (replayed from the run's ``topology`` table by
:class:`UsedGraph`), the Voronoi cells of the running robots in the panel's box, the world's
walls: plain arrays that :func:`asyncmsn.render.render_deployment` draws. The split lets
:mod:`asyncmsn.picture` compute a run's picture here, beside the simulation, and draw it in a
child that never imports pandas or scipy.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from asyncmsn.geometry import delaunay_edges, voronoi_cells
from asyncmsn.recording.replay import neighbour_graphs, split_edges

if TYPE_CHECKING:
    from asyncmsn.config.models import ScenarioConfig
    from asyncmsn.config.world_models import WorldConfig
    from asyncmsn.result import Result
    from asyncmsn.world.world import World


def as_world(world: World | WorldConfig | None) -> World | None:
    """The walls of a ``world`` config section (or a built world), ``None`` for open space."""
    if world is None or hasattr(world, "seg_a"):
        return world
    from asyncmsn.world.world import World

    return World.from_config(world)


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


def extent(points: np.ndarray, margin: float = 0.05, minimum: float = 1.0) -> tuple:
    """A box holding every finite point, grown by ``margin`` of its span (at least ``minimum``).

    Args:
        points: Positions of any shape ending in 2 (e.g. a whole run, (T, n, 2)), metres.
        margin: Fraction of the larger side added on every side. Default 0.05.
        minimum: Smallest margin in metres. Default 1.

    Returns:
        ``(xmin, ymin, xmax, ymax)``; ``(-1, -1, 1, 1)`` without a finite point.
    """
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    points = points[np.isfinite(points).all(axis=1)]
    if not len(points):
        return (-1.0, -1.0, 1.0, 1.0)
    span = float(np.ptp(points, axis=0).max())
    return padded_box(points, max(margin * span, minimum))


@dataclass(frozen=True)
class UsedGraph:
    """The graph a run's robots used, at any instant, and how it is drawn.

    Attributes:
        topology: The run's ``topology`` table (``t, robot, neighbour, event``); ``None``
            when the run did not log it.
        kind: ``neighbourhood.kind`` of the run; without a topology table the global
            Delaunay triangulation stands in for ``dt`` only (it is that oracle's graph).
        settle: Seconds after the start from which the graph is complete enough to judge:
            one beacon period (``1 / radio.rate``), by when every robot has beaconed once.
            Before it the tables are still filling (at t = 0 they are empty). Default 0.
    """

    topology: pd.DataFrame | None
    kind: str = "dt"
    settle: float = 0.0

    @classmethod
    def of_run(cls, cfg: ScenarioConfig, topology: pd.DataFrame | None) -> UsedGraph:
        """The graph of a run of ``cfg`` whose topology table is ``topology`` (or ``None``)."""
        return cls(topology, cfg.neighbourhood.kind, 1.0 / cfg.radio.rate)

    @property
    def known(self) -> bool:
        """Whether the edges can be drawn (a topology table, or the ``dt`` oracle)."""
        return self.topology is not None or self.kind == "dt"

    def edges(
        self, t: float, positions: np.ndarray, alive: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(mutual, one_sided)`` edges in use at time ``t`` (s), each (m, 2) int64.

        Replayed from the topology table (events at exactly ``t`` not yet applied, as the
        ``states`` row of that instant saw them, see ``neighbour_graphs``); without one, the
        Delaunay triangulation of the running robots for ``dt`` and no edges otherwise.
        """
        alive = np.asarray(alive, dtype=bool)
        if self.topology is not None:
            (adjacency,) = neighbour_graphs(self.topology, len(alive), [t])
            return split_edges(adjacency, alive)
        none = np.zeros((0, 2), dtype=np.int64)
        if self.kind == "dt" and alive.sum() >= 2:
            ids = np.flatnonzero(alive)
            return ids[np.asarray(delaunay_edges(positions[alive]), int).reshape(-1, 2)], none
        return none, none

    def start(self, times: np.ndarray) -> float:
        """The first sample time at or after ``settle`` (the last sample if none is)."""
        times = np.sort(np.asarray(times, dtype=float))
        later = times[times >= times[0] + self.settle - 1e-9]
        return float(later[0] if len(later) else times[-1])

    @property
    def drawn(self) -> str | None:
        """``"used"`` (replayed), ``"dt"`` (the oracle's triangulation) or ``None`` (no edges)."""
        if self.topology is not None:
            return "used"
        return "dt" if self.kind == "dt" else None

    def label(self) -> str:
        """What the edges of a panel are, for its title."""
        return {"used": "graph in use", "dt": "DT"}.get(self.drawn, "graph not logged")


def frame_at(states: pd.DataFrame, t: float) -> pd.DataFrame:
    """The state sample closest to ``t``, one row per robot, sorted by robot."""
    times = states["t"].unique()
    nearest = times[np.argmin(np.abs(times - t))]
    return states[states["t"] == nearest].sort_values("robot")


def world_outline(world: World | WorldConfig | None) -> list[tuple[str, np.ndarray]]:
    """The arena's walls and the obstacles to draw (``World.obstacle_outline()``), or none."""
    world = as_world(world)
    return [] if world is None else list(world.obstacle_outline())


def deployment(
    positions: np.ndarray,
    edges: np.ndarray | None = None,
    alive: np.ndarray | None = None,
    pad: float = 20.0,
    title: str | None = None,
    world: World | WorldConfig | None = None,
    one_sided: np.ndarray | None = None,
    box: tuple[float, float, float, float] | None = None,
) -> dict:
    """A deployment panel: robots, the Voronoi diagram (clipped to a box) and a graph.

    Args:
        positions: Robot positions (n, 2), metres.
        edges: Edges to draw solid (both ends use them); the Delaunay triangulation of the
            running robots if omitted (the ``dt`` oracle's graph).
        alive: Running robots; stopped ones are drawn as crosses and left out of the cells.
        pad: Margin in metres around the robots for the Voronoi box when neither ``box``
            nor an arena is given. Default 20.
        title: Axes title.
        world: Arena and obstacles to draw. Default none.
        one_sided: Edges only one end uses, drawn dashed. Default none.
        box: ``(xmin, ymin, xmax, ymax)`` in metres: the axes' limits and the Voronoi box
            (panels that are compared pass the same). Default the arena's bounding box, else
            the running robots padded by ``pad``.

    Returns:
        The keywords of :func:`asyncmsn.render.render_deployment`.
    """
    alive = np.ones(len(positions), dtype=bool) if alive is None else np.asarray(alive, bool)
    running = positions[alive]
    if edges is None:
        edges = np.flatnonzero(alive)[delaunay_edges(running)] if len(running) else np.zeros((0, 2))
    cells = None
    if len(running):
        box = box or world_box(world) or padded_box(running, pad)
        cells = [cell for cell in voronoi_cells(running, box) if len(cell) >= 3]
    return dict(
        positions=positions,
        alive=alive,
        edges=edges,
        one_sided=one_sided,
        cells=cells,
        box=box,
        outline=world_outline(world),
        title=title,
    )


def snapshot(
    states: pd.DataFrame,
    t: float,
    title: str | None = None,
    world: World | WorldConfig | None = None,
    graph: UsedGraph | None = None,
    box: tuple[float, float, float, float] | None = None,
) -> dict:
    """The deployment panel at the sample closest to ``t``, with a graph and the cells.

    Args:
        states: A run's ``states`` table (``t``, ``robot``, ``x``, ``y``, ``alive``).
        t: Time in seconds.
        title: Axes title; default ``t = ... s`` and what the edges are.
        world: Arena and obstacles to draw. Default none.
        graph: The graph in use (:class:`UsedGraph`); default the Delaunay triangulation of
            the sample (right for ``dt`` runs only).
        box: Axes limits and Voronoi box, as for :func:`deployment`.

    Returns:
        The keywords of :func:`asyncmsn.render.render_deployment`.
    """
    frame = frame_at(states, t)
    sample = float(frame["t"].iloc[0])
    positions, alive = frame[["x", "y"]].to_numpy(), frame["alive"].to_numpy(bool)
    mutual = one_sided = None
    what = "DT"
    if graph is not None:
        mutual, one_sided = graph.edges(sample, positions, alive)
        what = graph.label()
    return deployment(
        positions,
        edges=mutual,
        alive=alive,
        title=title or f"t = {sample:g} s, {what}",
        world=world,
        one_sided=one_sided,
        box=box,
    )


def final_deployment(result: Result) -> dict:
    """A run's picture: its last sample with the graph in use and the Voronoi diagram.

    Args:
        result: A finished run (its config, ``states`` and ``topology`` tables, and final
            positions: the axes' extent when the world has no arena).

    Returns:
        What :func:`asyncmsn.render.save_final_deployment` draws.
    """
    cfg, states, topology = result.config, result.tables["states"], result.tables.get("topology")
    graph = UsedGraph.of_run(cfg, topology)
    panel = snapshot(
        states,
        float(states["t"].max()),
        world=cfg.world,
        graph=graph,
        box=world_box(cfg.world) or extent(result.final_positions, minimum=20.0),
    )
    return {
        "deployment": panel,
        "title": f"final deployment, {panel['title']}",
        "legend": graph.drawn,
    }
