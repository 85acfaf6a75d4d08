"""Network-level metrics.

Energy is the paper's eq. 6 with each edge counted once, on the graph the robots are actually
using (the union of every running robot's current neighbour set):

    V = ½ Σ_edges k (d - c)² + ½ Σ_i |v_i|²

so that, with continuous communication and a fixed graph, ``dV/dt = -k_v Σ |v_i|² ≤ 0``.
Under another ``controller.kind`` the potential term is that law's ``potential_energy`` on the
same graph (the repulsive pair potential; 0 for ``lloyd``, whose objective is the coverage
column ``cvt_energy``). Connectivity (``n_components``) is judged on the mutual graph, the
edges both ends are using: a one-sided edge carries information one way only.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from asyncmsn.control.spring import edge_lengths
from asyncmsn.geometry.coverage import Region, coverage

NeighbourSets = list[np.ndarray] | tuple[np.ndarray, np.ndarray]
"""Each robot's current neighbour ids: one array per robot, or ``(ids, counts)``, robot i's
being ``ids[i, :counts[i]]`` (``Fleet.neighbour_rows``: no array per robot)."""


def _listed_keys(neighbour_sets: NeighbourSets, alive: np.ndarray) -> tuple[np.ndarray, int]:
    """Every listing of a neighbour as the key ``min id * n + max id``, once per end listing it.

    One integer per pair, so that sorting and counting them is a 1-D sort (many times faster
    than ``np.unique(pairs, axis=0)``) in the same lexicographic order. The listings come in
    robot order, each robot's in its set's order, whichever form the sets take.

    Returns:
        The keys and ``n``, the number of robots.
    """
    if isinstance(neighbour_sets, tuple):
        ids, counts = neighbour_sets
        n = len(counts)
        held = np.arange(ids.shape[1]) < counts[:, None]
        src = np.broadcast_to(np.arange(n, dtype=np.int64)[:, None], ids.shape)[held]
        dst = ids[held].astype(np.int64)
    else:
        n = len(neighbour_sets)
        sizes = np.array([len(ids) for ids in neighbour_sets], dtype=np.intp)
        if sizes.sum() == 0:
            return np.zeros(0, dtype=np.int64), n
        src = np.repeat(np.arange(n, dtype=np.int64), sizes)
        dst = np.concatenate(neighbour_sets).astype(np.int64)
    keep = alive[src] & alive[dst] & (src != dst)
    src, dst = src[keep], dst[keep]
    return np.minimum(src, dst) * n + np.maximum(src, dst), n


def _runs(keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``np.unique(keys, return_counts=True)`` of int64 keys, by a sort and its runs.

    The same arrays, faster: numpy 2.4's ``unique`` took 3.5 ms for the 38 000 keys of a
    10 000-robot graph, this 0.3 ms.
    """
    if len(keys) == 0:
        return keys, np.zeros(0, dtype=np.intp)
    keys = np.sort(keys)
    starts = np.flatnonzero(np.concatenate(([True], keys[1:] != keys[:-1])))
    return keys[starts], np.diff(np.append(starts, len(keys)))


def _pairs(keys: np.ndarray, n: int) -> np.ndarray:
    return np.column_stack([keys // n, keys % n]).astype(np.int64).reshape(-1, 2)


def used_edges(neighbour_sets: NeighbourSets, alive: np.ndarray) -> np.ndarray:
    """Undirected edges ``(i, j)``, ``i < j``, that some running robot is using.

    Args:
        neighbour_sets: Each robot's current neighbour ids (``NeighbourSets``).
        alive: Running robots; edges touching a stopped robot are left out.

    Returns:
        Unique sorted rows, shape (m, 2), int64.
    """
    keys, n = _listed_keys(neighbour_sets, alive)
    return _pairs(_runs(keys)[0], n)


def mutual_edges(neighbour_sets: NeighbourSets, alive: np.ndarray) -> np.ndarray:
    """Undirected edges ``(i, j)``, ``i < j``, that both running ends are using.

    The graph connectivity is judged on: a one-sided edge (``j`` in ``i``'s set but not ``i``
    in ``j``'s, as after one end timed the other out) carries information one way only.

    Args:
        neighbour_sets: Each robot's current neighbour ids (``NeighbourSets``; each id at
            most once per set).
        alive: Running robots; edges touching a stopped robot are left out.

    Returns:
        Unique sorted rows, shape (m, 2), int64.
    """
    keys, n = _listed_keys(neighbour_sets, alive)
    keys, counts = _runs(keys)
    return _pairs(keys[counts == 2], n)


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
    mutual: np.ndarray | None = None,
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
        mutual: The edges both ends use (``mutual_edges``), which ``n_components`` counts
            on; ``None`` (the default) for ``edges``.

    Returns:
        ``t, potential_energy, kinetic_energy, total_energy, mean_abs_distance_error,
        n_components, mean_degree, mean_age_of_information, n_edges, n_mutual_edges,
        n_alive, max_speed``.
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
        n_components=components(alive, edges if mutual is None else mutual),
        mean_degree=float(np.mean(degrees[alive])) if n_alive else math.nan,
        mean_age_of_information=float(np.mean(ages)) if len(ages) else math.nan,
        n_edges=len(edges),
        n_mutual_edges=len(edges if mutual is None else mutual),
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
