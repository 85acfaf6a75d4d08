"""Network-level metrics and the stability verdict.

Energy is the paper's eq. 6 with each edge counted once, on the graph the robots are actually
using (the union of every running robot's current neighbour set):

    V = ½ Σ_edges k (d - c)² + ½ Σ_i |v_i|²

so that, with continuous communication and a fixed graph, ``dV/dt = -k_v Σ |v_i|² ≤ 0``.
Under another ``controller.kind`` the potential term is that law's ``potential_energy`` on the
same graph (the repulsive pair potential; 0 for ``lloyd``, whose objective is the coverage
column ``cvt_energy``).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from asyncmsn.control.spring import edge_lengths
from asyncmsn.geometry.coverage import Region, coverage


def used_edges(neighbour_sets: list[np.ndarray], alive: np.ndarray) -> np.ndarray:
    """Undirected edges ``(i, j)``, ``i < j``, that some running robot is using.

    Args:
        neighbour_sets: Each robot's current neighbour ids.
        alive: Running robots; edges touching a stopped robot are left out.

    Returns:
        Unique sorted rows, shape (m, 2), int64.
    """
    sizes = np.array([len(ids) for ids in neighbour_sets], dtype=np.intp)
    if sizes.sum() == 0:
        return np.zeros((0, 2), dtype=np.int64)
    src = np.repeat(np.arange(len(neighbour_sets)), sizes)
    dst = np.concatenate(neighbour_sets).astype(np.int64)
    keep = alive[src] & alive[dst] & (src != dst)
    pairs = np.column_stack([np.minimum(src, dst), np.maximum(src, dst)])[keep]
    return np.unique(pairs, axis=0).astype(np.int64)


def components(alive: np.ndarray, edges: np.ndarray) -> int:
    """Connected components of the running robots joined by ``edges`` (0 if none runs).

    Args:
        alive: Running robots, (n,).
        edges: Undirected edges between running robots, (m, 2).
    """
    running = np.flatnonzero(alive)
    if not len(running):
        return 0
    rank = np.full(len(alive), -1, dtype=np.int64)
    rank[running] = np.arange(len(running))
    ends = rank[np.asarray(edges, dtype=np.int64).reshape(-1, 2)]
    if (ends < 0).any():
        raise ValueError("an edge has a robot that is not running")
    graph = coo_matrix(
        (np.ones(len(ends), dtype=bool), (ends[:, 0], ends[:, 1])), shape=(len(running),) * 2
    )
    return int(connected_components(graph, directed=False, return_labels=False))


def network_metrics(
    t: float,
    positions: np.ndarray,
    velocities: np.ndarray,
    alive: np.ndarray,
    edges: np.ndarray,
    degrees: np.ndarray,
    ages: np.ndarray,
    k: float,
    c: float,
    potential: float | None = None,
) -> dict[str, float]:
    """One row of ``metrics.parquet``.

    Args:
        t: Sample time in seconds.
        positions: True positions of all robots, (n, 2), metres.
        velocities: True velocities, (n, 2), m/s.
        alive: Running robots, (n,).
        edges: Edges in use (``used_edges``).
        degrees: Each robot's own neighbour count, (n,).
        ages: Age in seconds of every fresh table entry of every running robot.
        k: Spring gain, 1/s².
        c: Natural length, metres.
        potential: The control law's potential energy of ``edges``, m²/s²; ``None`` (the
            default) for the spring law's ``½ Σ_edges k (d - c)²``.

    Returns:
        ``t, potential_energy, kinetic_energy, total_energy, mean_abs_distance_error,
        n_components, mean_degree, mean_age_of_information, n_edges, n_alive``.
    """
    lengths = edge_lengths(positions, edges) if len(edges) else np.zeros(0)
    if potential is None:
        potential = float(0.5 * k * np.sum((lengths - c) ** 2))
    speeds2 = np.einsum("ij,ij->i", velocities[alive], velocities[alive])
    kinetic = float(0.5 * np.sum(speeds2))
    n_alive = int(alive.sum())
    return dict(
        t=float(t),
        potential_energy=potential,
        kinetic_energy=kinetic,
        total_energy=potential + kinetic,
        mean_abs_distance_error=float(np.mean(np.abs(lengths - c))) if len(lengths) else math.nan,
        n_components=components(alive, edges),
        mean_degree=float(np.mean(degrees[alive])) if n_alive else math.nan,
        mean_age_of_information=float(np.mean(ages)) if len(ages) else math.nan,
        n_edges=len(edges),
        n_alive=n_alive,
        max_speed=float(np.sqrt(speeds2.max())) if len(speeds2) else 0.0,
    )


COVERAGE_COLUMNS = ("coverage_area", "hull_area", "cvt_energy", "mean_centroid_distance")
"""The coverage columns of ``metrics.parquet``, in m², m², m⁴ and m."""


def coverage_metrics(
    positions: np.ndarray, alive: np.ndarray, region: Region, sensing_radius: float
) -> dict[str, float]:
    """The coverage columns of one row of ``metrics.parquet``.

    Args:
        positions: True positions of all robots, (n, 2), metres.
        alive: Running robots, (n,); only they cover, own cells and span the hull.
        region: The region cells and covered area are bounded by.
        sensing_radius: Radius of each sensing disc, metres.

    Returns:
        ``coverage_area, hull_area, cvt_energy, mean_centroid_distance`` (see
        ``asyncmsn.geometry.coverage``); all NaN if a running robot's position is not finite.
    """
    running = positions[alive]
    if not np.isfinite(running).all():
        # A diverged run: its energy is non-finite too and the verdict says so; raising here
        # would end the run before it could.
        return dict.fromkeys(COVERAGE_COLUMNS, math.nan)
    return coverage(running, region, sensing_radius)._asdict()


def time_to_converge(metrics: pd.DataFrame, speed_tol: float = 0.05) -> float:
    """Earliest sample time from which every robot stays slower than ``speed_tol`` (m/s).

    Args:
        metrics: A run's ``metrics`` table (``t``, ``max_speed``).
        speed_tol: Speed in m/s below which a robot is at rest (the verdict's default).

    Returns:
        The time in seconds, or NaN if the last sample still moves (or nothing was sampled).
    """
    if not len(metrics):
        return math.nan
    moving = (metrics["max_speed"] >= speed_tol).to_numpy()
    if moving[-1]:
        return math.nan
    last_moving = np.flatnonzero(moving)
    start = last_moving[-1] + 1 if len(last_moving) else 0
    return float(metrics["t"].iloc[start])
