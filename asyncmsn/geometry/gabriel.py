"""Gabriel graph, both global (:func:`gabriel_edges`) and as a local test (:func:`gabriel_mask`).

Edge ``(i, j)`` is Gabriel iff no other point ``k`` lies strictly inside the circle with diameter
``p_i p_j``, i.e. iff no ``k`` has ``(p_k - p_i)·(p_k - p_j) < -GABRIEL_RTOL·|p_i - p_j|²``. The
tolerance is relative to the edge itself, so points on the circle (up to rounding) keep the edge,
and the global and local computations see the same number for the same triple of points.

Both functions evaluate that dot product with the same floating-point operations in the same
order. Swapping ``i`` and ``j`` only swaps the factors of each product, which IEEE arithmetic does
exactly, so the global graph and the local test at either endpoint agree bit for bit (on inputs
without groups of coincident points, see below).
"""

from __future__ import annotations

import itertools

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from asyncmsn.geometry.delaunay import _as_point, _triangulate, as_points

__all__ = ["GABRIEL_RTOL", "gabriel_edges", "gabriel_mask"]

GABRIEL_RTOL = 1e-10
"""Relative depth (in units of the squared edge length) a point must reach to block an edge."""


def _dot2(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """Row-wise 2-D dot product in a fixed operation order (see the module docstring)."""
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1]


def gabriel_edges(points: ArrayLike) -> NDArray[np.int64]:
    """Edges of the Gabriel graph, a subgraph of :func:`delaunay_edges`.

    Each Delaunay edge is tested against the points a k-d tree finds in a slightly enlarged ball
    around its midpoint; only those can be strictly inside its diametral circle. An edge between
    coincident points is kept (nothing is strictly inside a circle of radius zero), and duplicates
    of an endpoint never block an edge (their dot product is exactly zero).

    On degenerate inputs the result follows the conventions of :func:`delaunay_edges`:

    * A collinear chain is returned whole (consecutive points on a line are Gabriel).
    * Grouped (near-)coincident points are tested at their representative's position, so the
      chain inside a group is always kept and, of two adjacent groups, all or none of the edges
      between them are. This keeps the graph connected where the exact test on a cluster that
      Qhull cannot resolve would cut it.
    * Of a square's two diagonals (both Gabriel in the non-strict sense) only the one in the
      triangulation is returned, so the graph stays planar.

    Args:
        points: Array-like of shape ``(n, 2)``.

    Returns:
        int64 array of shape ``(m, 2)`` with rows ``(i, j)``, ``i < j``, unique and sorted.

    Raises:
        GeometryError: If ``points`` is malformed (see :func:`as_points`).
    """
    pts = as_points(points)
    structure = _triangulate(pts, triangles=False)
    edges = structure.edges
    if structure.chain or len(edges) == 0:
        # Consecutive points on a line pass the test in exact arithmetic; testing them would
        # only test rounding noise.
        return edges
    # Grouped points stand at their representative's position, as in the triangulation. With
    # no groups this is ``pts`` itself, bit for bit, which gabriel_mask relies on.
    pts = pts[structure.rep]
    pi, pj = pts[edges[:, 0]], pts[edges[:, 1]]
    d = pj - pi
    d2 = _dot2(d, d)
    mid = 0.5 * (pi + pj)
    radius = 0.5 * np.sqrt(d2)
    # The ball only preselects candidates; the exact test below decides. The slack covers the
    # rounding of the midpoint and of the tree's distances, so no blocking point is missed.
    slack = 1e-6 * radius + 64 * np.finfo(np.float64).eps * (np.abs(mid).max(axis=1) + radius)
    hits = cKDTree(pts).query_ball_point(mid, radius + slack, return_sorted=False)
    counts = np.fromiter((len(h) for h in hits), dtype=np.int64, count=len(hits))
    k = np.fromiter(itertools.chain.from_iterable(hits), dtype=np.int64, count=int(counts.sum()))
    e = np.repeat(np.arange(len(edges)), counts)
    pk = pts[k]
    inside = _dot2(pk - pi[e], pk - pj[e]) < -GABRIEL_RTOL * d2[e]
    inside &= (k != edges[e, 0]) & (k != edges[e, 1])
    blocked = np.bincount(e[inside], minlength=len(edges)) > 0
    return edges[~blocked]


def gabriel_mask(center: ArrayLike, others: ArrayLike) -> NDArray[np.bool_]:
    """Local Gabriel test of a robot at ``center`` over its neighbour table ``others``.

    Entry ``j`` is True iff no point of ``others`` (other than ``j``) and not ``center`` lies
    strictly inside the circle with diameter ``center``–``others[j]``. With ``A = others - center``
    the test is ``D[k, j] = A_k·(others_k - others_j) < -GABRIEL_RTOL·|A_j|²``, the same numbers
    :func:`gabriel_edges` computes. So for a point set ``P`` without coincident points, the mask
    of ``P[i]`` over its Delaunay neighbours equals ``i``'s neighbours in ``gabriel_edges(P)``
    (a point inside the diametral circle of a Delaunay edge implies an apex of one of its two
    triangles inside it); in general position so does the mask over all the other points.

    Args:
        center: Shape ``(2,)``.
        others: Shape ``(m, 2)``; ``m`` is expected to be small (the test builds ``m × m``).

    Returns:
        Boolean array of length ``m``. A neighbour coinciding with ``center`` is always True.

    Raises:
        GeometryError: If ``center`` or ``others`` is malformed.
    """
    c = _as_point(center)
    pts = as_points(others)
    if len(pts) == 0:
        return np.zeros(0, dtype=bool)
    a = pts - c
    # others_k - others_j rather than A_k - A_j: the same difference the global test takes.
    depth = _dot2(a[:, None, :], pts[:, None, :] - pts[None, :, :])
    inside = depth < -GABRIEL_RTOL * _dot2(a, a)[None, :]
    np.fill_diagonal(inside, False)
    return ~inside.any(axis=0)
