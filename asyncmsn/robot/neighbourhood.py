"""Neighbour selection: which robots a robot's control law takes into account.

Local strategies see only what the robot has heard (its table, already filtered to fresh
entries within range) plus its own position. The ``dt`` strategy is the centralised oracle
of the paper's Fig. 11(b): it triangulates the true positions of every running robot.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from asyncmsn.geometry import delaunay_edges, local_delaunay_mask
from asyncmsn.kernels import gabriel_keep, nearest
from asyncmsn.radio.packet import Packet
from asyncmsn.robot.state import Kinematics


class Neighbourhood(Protocol):
    """Interface of a neighbour-selection strategy."""

    oracle: bool
    """True when the strategy ignores the table and uses true positions."""
    compiled_selection: tuple[int, bool] | None
    """``(knn, gabriel)`` when ``kernels.spring_update`` can run the whole update (``knn`` 0
    means all candidates), ``None`` when the strategy needs the generic path."""

    def select(
        self, robot_id: int, t: float, own: np.ndarray, ids: np.ndarray, pos: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Neighbour ids and the positions the springs use, from candidates ``ids, pos``."""
        ...


class PartialDelaunay:
    """The paper's PDT: keep j iff no other known robot is inside the circle on diameter ij.

    This is the Gabriel test the paper takes from its ref. [28]; it needs one-hop information
    only and keeps a subset of the Delaunay edges.
    """

    oracle = False
    compiled_selection = (0, True)

    def select(self, robot_id, t, own, ids, pos):
        """Gabriel-test the candidates against each other and the robot itself."""
        if len(ids) <= 1:
            return ids, pos
        keep = gabriel_keep(own[0], own[1], pos)
        return ids[keep], pos[keep]


class PartialDelaunayKNN:
    """PDT over only the ``knn`` closest candidates (the paper's adjustable visibility).

    Args:
        knn: How many closest table entries take part (dimensionless). Default 8.
    """

    oracle = False

    def __init__(self, knn: int = 8):
        self.knn = int(knn)
        self.compiled_selection = (self.knn, True)

    def select(self, robot_id, t, own, ids, pos):
        """Gabriel test restricted to the ``knn`` nearest candidates (ties by id)."""
        if len(ids) > self.knn:
            pick = nearest(own[0], own[1], pos, ids, self.knn)
            ids, pos = ids[pick], pos[pick]
        if len(ids) <= 1:
            return ids, pos
        keep = gabriel_keep(own[0], own[1], pos)
        return ids[keep], pos[keep]


class AllInRange:
    """Every candidate: all fresh table entries within range (the disc graph).

    What the ``repulsive`` law's source assumes (every robot within sensing range pushes), and
    what gives the ``lloyd`` law its exact limited-range cell.
    """

    oracle = False
    compiled_selection = (0, False)

    def select(self, robot_id, t, own, ids, pos):
        """The candidates themselves."""
        return ids, pos


class LocalDelaunay:
    """Delaunay triangulation of the robot and its candidates; its incident edges."""

    oracle = False
    compiled_selection = None

    def select(self, robot_id, t, own, ids, pos):
        """Neighbours of the robot in the local triangulation."""
        if len(ids) <= 1:
            return ids, pos
        keep = local_delaunay_mask(own, pos)
        return ids[keep], pos[keep]


class GlobalDelaunayOracle:
    """Centralised baseline: global DT of the true positions of all running robots.

    The triangulation is cached per instant, so robots updating at the same time (e.g.
    synchronous beacons) share one triangulation.

    Args:
        kinematics: The true robot state.
    """

    oracle = True
    compiled_selection = None

    def __init__(self, kinematics: Kinematics):
        self.kin = kinematics
        self._cached_t: float | None = None

    def _graph(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if self._cached_t != t:
            alive = np.flatnonzero(self.kin.alive)
            positions = self.kin.positions_at(t, alive)
            local = delaunay_edges(positions)
            edges = alive[local]
            both = np.concatenate([edges, edges[:, ::-1]])
            order = np.lexsort((both[:, 1], both[:, 0]))
            both = both[order]
            self._indptr = np.searchsorted(both[:, 0], np.arange(len(self.kin) + 1))
            self._nbrs = both[:, 1]
            self._positions = self.kin.positions_at(t)
            self._cached_t = t
        return self._indptr, self._nbrs, self._positions

    def select(self, robot_id, t, own, ids, pos):
        """DT neighbours of ``robot_id`` and their true positions at ``t``."""
        indptr, nbrs, positions = self._graph(t)
        chosen = nbrs[indptr[robot_id] : indptr[robot_id + 1]]
        return chosen, positions[chosen]


class MutualConsistency:
    """Keep edge i–j only while j's latest packet lists i (the paper's Section II-B).

    A local strategy run on partial information can give inconsistent edges: i keeps j while
    j, which knows other robots, does not keep i. The paper removes them "by communicating
    with neighbours": here every beacon carries the sender's *candidate* set (what the wrapped
    strategy selected at its last update, before this filter: filtering what is advertised
    would let an edge that nobody lists yet never appear), and robot i keeps a candidate j
    only if j's newest packet in i's table lists i. It costs ``1 + 4 m`` bytes per packet for
    m candidates (``radio.packet.listed_bytes``) and runs on the generic (Python) update path.

    Args:
        inner: The strategy whose edges are made mutual.
        n: Number of robots.
    """

    oracle = False
    compiled_selection = None

    def __init__(self, inner: Neighbourhood, n: int):
        if inner.oracle:
            raise ValueError("the global oracle is consistent already; use it without a filter")
        self.inner = inner
        self._candidates: list[tuple[int, ...]] = [()] * n
        self._heard: list[dict[int, tuple[int, tuple[int, ...]]]] = [{} for _ in range(n)]

    def advertise(self, robot_id: int) -> tuple[int, ...]:
        """The candidate set robot ``robot_id`` puts in its next packet."""
        return self._candidates[robot_id]

    def heard(self, packet: Packet, receivers: np.ndarray) -> None:
        """Note the list each receiver got in ``packet`` unless it holds a newer one."""
        for r in receivers.tolist():
            held = self._heard[r].get(packet.src)
            if held is None or packet.seq > held[0]:
                self._heard[r][packet.src] = (packet.seq, packet.listed)

    def select(self, robot_id, t, own, ids, pos):
        """The inner strategy's choice, less the candidates that do not list the robot."""
        ids, pos = self.inner.select(robot_id, t, own, ids, pos)
        self._candidates[robot_id] = tuple(ids.tolist())
        heard = self._heard[robot_id]
        keep = np.array([robot_id in heard.get(j, (0, ()))[1] for j in ids.tolist()], dtype=bool)
        return ids[keep], pos[keep]

    def forget(self, robot_id: int, senders: np.ndarray) -> None:
        """Drop the lists of senders whose packets robot ``robot_id`` no longer holds."""
        heard = self._heard[robot_id]
        for sender in senders.tolist():
            heard.pop(sender, None)


def make_neighbourhood(
    kind: str, knn: int, kinematics: Kinematics, consistency: str = "none"
) -> Neighbourhood:
    """Build the strategy a ``neighbourhood`` section names."""
    if kind == "pdt":
        strategy = PartialDelaunay()
    elif kind == "pdt_knn":
        strategy = PartialDelaunayKNN(knn)
    elif kind == "local_dt":
        strategy = LocalDelaunay()
    elif kind == "all_in_range":
        strategy = AllInRange()
    elif kind == "dt":
        strategy = GlobalDelaunayOracle(kinematics)
    else:
        raise ValueError(f"unknown neighbourhood kind {kind!r}")
    if consistency == "mutual":
        return MutualConsistency(strategy, len(kinematics))
    return strategy
