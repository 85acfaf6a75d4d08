"""Figures in the style of the paper: deployments with their DT and Voronoi diagram, energy.

Everything draws on the Agg backend into files; nothing opens a window.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.collections import LineCollection, PolyCollection

from asyncmsn.geometry import delaunay_edges, voronoi_cells

if TYPE_CHECKING:
    from asyncmsn.simulation import Result


def padded_box(positions: np.ndarray, pad: float) -> tuple[float, float, float, float]:
    """Bounding box of ``positions`` grown by ``pad`` metres on every side."""
    low = positions.min(axis=0) - pad
    high = positions.max(axis=0) + pad
    return (float(low[0]), float(low[1]), float(high[0]), float(high[1]))


def draw_deployment(
    ax,
    positions: np.ndarray,
    edges: np.ndarray | None = None,
    alive: np.ndarray | None = None,
    pad: float = 20.0,
    title: str | None = None,
) -> None:
    """Draw robots, the Voronoi diagram (clipped to a padded box) and a graph.

    Args:
        ax: Matplotlib axes.
        positions: Robot positions (n, 2), metres.
        edges: Graph to draw; the Delaunay triangulation of the running robots if omitted.
        alive: Running robots; stopped ones are drawn as crosses and left out of the cells.
        pad: Margin in metres around the robots for the Voronoi box. Default 20.
        title: Axes title.
    """
    alive = np.ones(len(positions), dtype=bool) if alive is None else np.asarray(alive)
    running = positions[alive]
    if edges is None:
        edges = np.flatnonzero(alive)[delaunay_edges(running)] if len(running) else np.zeros((0, 2))
    if len(running):
        box = padded_box(running, pad)
        cells = [cell for cell in voronoi_cells(running, box) if len(cell) >= 3]
        ax.add_collection(
            PolyCollection(cells, facecolors="none", edgecolors="0.6", linewidths=0.6)
        )
        ax.set_xlim(box[0], box[2])
        ax.set_ylim(box[1], box[3])
    edges = np.asarray(edges, dtype=int).reshape(-1, 2)
    segments = np.stack([positions[edges[:, 0]], positions[edges[:, 1]]], axis=1)
    ax.add_collection(LineCollection(segments, colors="tab:blue", linewidths=0.9))
    ax.plot(*running.T, "o", color="tab:red", markersize=3.5, zorder=3)
    if (~alive).any():
        ax.plot(*positions[~alive].T, "x", color="black", markersize=5, zorder=3)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    if title:
        ax.set_title(title)


def save_final_deployment(result: Result, path: Path) -> None:
    """The final deployment of a run with its Delaunay triangulation and Voronoi diagram."""
    fig, ax = plt.subplots(figsize=(6, 6), dpi=110)
    alive = result.tables["states"].query("t == t.max()")["alive"].to_numpy()
    draw_deployment(
        ax, result.final_positions, alive=alive, title="final deployment (DT + Voronoi)"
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


def plot_run(run_dir: str | Path) -> list[Path]:
    """Draw a results folder: initial and final deployments, and the energy curve.

    Args:
        run_dir: A folder written by ``asyncmsn run``.

    Returns:
        The PNG files written (``deployment.png``, ``energy.png``).
    """
    run_dir = Path(run_dir)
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
