"""The graph a recorded run's robots used, replayed from its ``topology`` table.

Each robot keeps its own neighbour set, so the graph is directed: an edge both ends use is
*mutual*, one only one end uses is *one-sided* (a spring only one robot pulls on, e.g. a
``pdt_knn`` robot whose neighbour ranks it beyond its ``knn`` closest). The animation
(``asyncmsn.animate``) and the static figures (``asyncmsn.plots``) draw this graph.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence

import numpy as np
import pandas as pd

__all__ = ["neighbour_graphs", "split_edges"]


def neighbour_graphs(
    topology: pd.DataFrame, robots: int, times: Sequence[float]
) -> Iterator[np.ndarray]:
    """Every robot's neighbour set at each of ``times``, replayed from its topological events.

    An event at exactly one of ``times`` is not yet in that instant's graph: the simulation
    samples each instant before the robots act on it (``Simulation``), so the graph of a
    sample time is the one its ``states`` row saw (its ``degree`` column is the row sums).

    Args:
        topology: A ``topology`` table: ``t`` (s), ``robot``, ``neighbour``, ``event``
            (``gained`` or ``lost``), in the order recorded.
        robots: Number of robots n.
        times: Instants in seconds, nondecreasing.

    Yields:
        For each time, a fresh adjacency matrix (n, n), bool: row i, column j is true when j
        is in robot i's neighbour set. Not symmetric in general (each robot has its own).

    Raises:
        ValueError: ``times`` decrease.
    """
    times = np.asarray(times, dtype=float)
    if np.any(np.diff(times) < 0):
        raise ValueError("times must be nondecreasing")
    order = np.argsort(topology["t"].to_numpy(float), kind="stable")
    t = topology["t"].to_numpy(float)[order]
    keys = (
        topology["robot"].to_numpy(np.int64)[order] * robots
        + topology["neighbour"].to_numpy(np.int64)[order]
    )
    gained = (topology["event"] == "gained").to_numpy(bool)[order]
    adjacency = np.zeros((robots, robots), dtype=bool)
    start = 0
    for end in np.searchsorted(t, times, side="left").tolist():
        if end > start:
            # The last event of a pair decides it: one instant may see a gain and a loss.
            backwards = keys[start:end][::-1]
            pairs, first = np.unique(backwards, return_index=True)
            adjacency.flat[pairs] = gained[end - 1 - first]
            start = end
        yield adjacency.copy()


def split_edges(adjacency: np.ndarray, alive: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The undirected edges running robots use, split into mutual and one-sided ones.

    Unlike ``metrics.used_edges`` an edge from a running robot to one that is down is kept
    (as one-sided): the running robot still pulls on its stale entry until it times out.

    Args:
        adjacency: Neighbour sets as an (n, n) bool matrix (``neighbour_graphs``).
        alive: Running robots (n,); a robot that is down uses no edge.

    Returns:
        ``(mutual, one_sided)``, each (m, 2) int64 rows ``(i, j)`` with ``i < j``, sorted:
        edges both ends use, and edges only one end uses.
    """
    used = adjacency & np.asarray(alive, dtype=bool)[:, None]
    both = np.triu(used & used.T, 1)
    one = np.triu(used ^ used.T, 1)
    return np.argwhere(both).astype(np.int64), np.argwhere(one).astype(np.int64)
