"""Deployment panels drawn with matplotlib from arrays alone: the drawing half of the figures.

What a panel shows (the cells, the edges in use, the box) is worked out by
:mod:`asyncmsn.scene`, which needs pandas and scipy; this module needs numpy and matplotlib
only, so that the child :mod:`asyncmsn.picture` forks to draw a run's picture imports nothing
else. Everything draws on the Agg backend into files; nothing opens a window.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection, PolyCollection
from matplotlib.figure import Figure

RUNNING_STYLE = dict(linestyle="none", marker="o", color="tab:red", markersize=3.5, zorder=3)
"""How a running robot is drawn (``Axes.plot`` keywords)."""
STOPPED_STYLE = dict(linestyle="none", marker="x", color="black", markersize=5, zorder=3)
"""How a stopped (crashed) robot is drawn (``Axes.plot`` keywords)."""
EDGE_STYLE = dict(colors="tab:blue", linewidths=0.9)
"""How an edge both its ends use is drawn (``LineCollection`` keywords)."""
ONE_SIDED_STYLE = dict(colors="tab:orange", linewidths=0.8, linestyles=(0, (2, 2)))
"""How an edge only one of its ends uses is drawn (``LineCollection`` keywords)."""
WALL_COLOUR = "0.25"
"""Colour of walls and obstacles."""


def new_figure(**kwargs) -> Figure:
    """A figure drawn by Agg, outside pyplot (``Figure`` keywords: ``figsize``, ``dpi``, ...).

    pyplot is not needed to draw into files, and importing it is part of every run's start-up;
    nothing keeps the figure alive but the caller, so it needs no ``close``.
    """
    figure = Figure(**kwargs)
    FigureCanvasAgg(figure)
    return figure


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


def draw_outline(ax, outline: list[tuple[str, np.ndarray]]) -> None:
    """Draw the arena's walls and the obstacles (solid grey) of a world's outline.

    Args:
        ax: Matplotlib axes in metres.
        outline: ``World.obstacle_outline()``: ``(kind, shape)`` pairs, kind ``"arena"``,
            ``"polygon"``, ``"segment"`` (vertices) or a disc (``(x, y, r)``).
    """
    from matplotlib.patches import Circle, Polygon

    for kind, shape in outline:
        if kind == "arena":
            ax.add_patch(Polygon(shape, closed=True, fill=False, ec=WALL_COLOUR, lw=1.6))
        elif kind == "polygon":
            ax.add_patch(Polygon(shape, closed=True, fc="0.75", ec=WALL_COLOUR, lw=1.0))
        elif kind == "segment":
            ax.plot(*shape.T, color=WALL_COLOUR, lw=2.0, solid_capstyle="butt")
        else:
            ax.add_patch(Circle(shape[:2], shape[2], fc="0.75", ec=WALL_COLOUR, lw=1.0))


def render_deployment(
    ax,
    *,
    positions: np.ndarray,
    alive: np.ndarray,
    edges: np.ndarray,
    one_sided: np.ndarray | None,
    cells: list[np.ndarray] | None,
    box: tuple[float, float, float, float] | None,
    outline: list[tuple[str, np.ndarray]],
    title: str | None,
) -> None:
    """Draw a deployment panel that :func:`asyncmsn.scene.deployment` has worked out.

    Args:
        ax: Matplotlib axes.
        positions: Robot positions (n, 2), metres.
        alive: Running robots (n,); stopped ones are drawn as crosses.
        edges: Edges drawn solid, (m, 2) robot ids.
        one_sided: Edges drawn dashed, or ``None``.
        cells: Voronoi cells of the running robots (polygons), or ``None`` for none.
        box: The axes' limits ``(xmin, ymin, xmax, ymax)`` in metres, or ``None``.
        outline: The world's walls and obstacles (:func:`draw_outline`).
        title: Axes title, or ``None``.
    """
    running = positions[alive]
    draw_outline(ax, outline)
    if cells is not None:
        ax.add_collection(
            PolyCollection(cells, facecolors="none", edgecolors="0.6", linewidths=0.6)
        )
    if box is not None:
        ax.set_xlim(box[0], box[2])
        ax.set_ylim(box[1], box[3])
    ax.add_collection(LineCollection(edge_segments(positions, edges), **EDGE_STYLE))
    if one_sided is not None and len(one_sided):
        ax.add_collection(LineCollection(edge_segments(positions, one_sided), **ONE_SIDED_STYLE))
    ax.plot(*running.T, **RUNNING_STYLE)
    if (~alive).any():
        ax.plot(*positions[~alive].T, **STOPPED_STYLE)
    map_axes(ax, title)


def edge_legend(fig, edges: str | None = "used", **kwargs) -> None:
    """A figure legend for deployment panels: running and down robots, and their edges.

    Args:
        fig: The figure.
        edges: ``"used"`` (mutual solid, one-sided dashed), ``"dt"`` (Delaunay) or ``None``
            (no edges drawn), as :attr:`asyncmsn.scene.UsedGraph.drawn` says.
        **kwargs: ``Figure.legend`` keywords; default one row at the bottom centre.
    """
    from matplotlib.lines import Line2D

    def edge(style: dict, label: str) -> Line2D:
        return Line2D(
            [], [], color=style["colors"], lw=style["linewidths"], label=label,
            linestyle=style.get("linestyles", "solid"),
        )  # fmt: skip

    handles = [
        Line2D([], [], **RUNNING_STYLE, label="running"),
        Line2D([], [], **STOPPED_STYLE, label="down"),
    ]
    if edges == "used":
        handles += [edge(EDGE_STYLE, "mutual neighbours"), edge(ONE_SIDED_STYLE, "one-sided")]
    elif edges == "dt":
        handles.append(edge(EDGE_STYLE, "Delaunay (dt)"))
    kwargs = dict(loc="lower center", ncol=len(handles), fontsize=7, frameon=False) | kwargs
    fig.legend(handles=handles, **kwargs)


def save_final_deployment(path: Path, picture: dict) -> None:
    """Draw a run's final deployment, as :func:`asyncmsn.scene.final_deployment` has it.

    Args:
        path: The PNG file to write.
        picture: ``{"deployment": ..., "title": ..., "legend": ...}``: the panel's
            :func:`render_deployment` keywords, the figure's title and what its legend
            shows (:func:`edge_legend`).
    """
    fig = new_figure(figsize=(6, 6.3), dpi=110)
    ax = fig.subplots()
    render_deployment(ax, **picture["deployment"])
    ax.set_title(picture["title"])
    edge_legend(fig, picture["legend"])
    fig.tight_layout(rect=(0.0, 0.04, 1.0, 0.96))
    fig.savefig(path, format="png")
