"""Delaunay triangulation of robot positions, robust to every degenerate input.

Robots move continuously and may meet, line up or sit on a common circle, so the triangulation
must never raise on a valid set of finite points. :func:`delaunay_edges` wraps
:class:`scipy.spatial.Delaunay` (Qhull) and handles the cases Qhull either rejects or silently
leaves out:

* ``n < 2`` points: no edges; ``n == 2``: the single edge, even if the two points coincide.
* All points collinear (or all coincident): the chain of consecutive points along the line.
  Collinearity is a rank test, the second singular value of the centred points against the first
  with the relative tolerance :data:`COLLINEAR_RTOL`, so it does not depend on units or offsets.
* Coincident and near-coincident points are grouped, each group standing at the position of a
  representative. A group is a connected component of the relation "closer than
  :data:`NEAR_DUPLICATE_RTOL` times the extent of the point set" (exact duplicates included),
  represented by its member of smallest index; Qhull triangulates the representatives, and a
  representative it reports as *coplanar* (left out of the triangulation, attached to its nearest
  vertex) joins that vertex's group. The members of a group are joined in a chain in index order,
  and every member of a group is joined to every member of each group adjacent to it in the
  triangulation of the representatives. The graph therefore stays connected, and every robot
  keeps the neighbours of the place it occupies.
* Co-circular points (square corners, regular polygons, grids): any valid triangulation; Qhull
  triangulates the merged facets (option ``Qt``).
* Qhull failing anyway on a nearly flat set (``QhullError``): the collinear chain.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import Delaunay, QhullError, cKDTree

__all__ = [
    "COLLINEAR_RTOL",
    "NEAR_DUPLICATE_RTOL",
    "GeometryError",
    "as_points",
    "delaunay_edges",
    "delaunay_triangles",
    "local_delaunay_mask",
]

COLLINEAR_RTOL = 1e-10
"""Point sets whose second singular value is at most this fraction of the first are collinear.

Qhull still returns valid triangulations of sets about 1e-12 thick (relative), and garbage or
errors below about 1e-13, so 1e-10 leaves a safety margin while keeping genuinely thin
deployments two-dimensional.
"""

NEAR_DUPLICATE_RTOL = 1e-6
"""Distinct points closer than this fraction of the point set's extent are grouped as one.

Qhull's in-circle decisions lose their meaning below about the square root of the machine
epsilon times the set's extent: the triangulation of a tighter cluster is valid but arbitrary,
and filtering it by the exact Gabriel test can disconnect the cluster. Grouping such points
instead (robots within 0.1 mm of each other in a 100 m field) gives them the well-defined group
semantics, with a margin of two orders of magnitude in squared distance.
"""

_EMPTY_EDGES = np.empty((0, 2), dtype=np.int64)
_EMPTY_TRIANGLES = np.empty((0, 3), dtype=np.int64)


class GeometryError(ValueError):
    """Malformed geometric input: wrong shape, NaN or infinite coordinates, bad box."""


def as_points(points: ArrayLike) -> NDArray[np.float64]:
    """Convert ``points`` to a float64 array of shape ``(n, 2)``.

    Args:
        points: Anything ``numpy.asarray`` accepts, of shape ``(n, 2)``; an empty input of shape
            ``(0,)`` or ``(0, 2)`` gives ``n = 0``.

    Returns:
        A float64 array of shape ``(n, 2)``. It may share memory with ``points``; the geometry
        functions never write to it.

    Raises:
        GeometryError: If the input is not numeric, does not have shape ``(n, 2)``, or has NaN or
            infinite coordinates (the message gives the number of bad rows and the first one).
    """
    try:
        arr = np.asarray(points)
    except (TypeError, ValueError) as exc:
        raise GeometryError(f"points must be an (n, 2) array of numbers: {exc}") from None
    if arr.dtype.kind not in "iuf":
        try:
            # Object arrays of Python numbers are fine; bools, strings and complex are not.
            if arr.dtype.kind != "O":
                raise TypeError(f"dtype {arr.dtype} is not real-valued")
            arr = arr.astype(np.float64)
        except (TypeError, ValueError) as exc:
            raise GeometryError(f"points must be an (n, 2) array of numbers: {exc}") from None
    if arr.ndim == 1 and arr.size == 0:
        return np.empty((0, 2), dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise GeometryError(f"points must have shape (n, 2), got shape {arr.shape}")
    arr = arr.astype(np.float64, copy=False)
    bad = ~np.isfinite(arr).all(axis=1)
    if bad.any():
        raise GeometryError(
            f"points has {int(bad.sum())} row(s) with NaN or infinite coordinates "
            f"(first bad row: {int(np.argmax(bad))})"
        )
    return arr


def _as_point(point: ArrayLike) -> NDArray[np.float64]:
    """Convert one point to a finite float64 array of shape ``(2,)``.

    Raises:
        GeometryError: If the shape is not ``(2,)`` or a coordinate is not finite.
    """
    arr = np.asarray(point)
    if arr.shape != (2,):
        raise GeometryError(f"center must have shape (2,), got shape {arr.shape}")
    return as_points(arr[None, :])[0]


def _coincidence_groups(points: NDArray[np.float64]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Group exactly coincident points.

    Args:
        points: Array of shape ``(n, 2)`` with ``n >= 1``, as returned by :func:`as_points`.

    Returns:
        ``(first, inverse)``: ``first[g]`` is the smallest index of the points in group ``g``
        and ``inverse[i]`` is the group of point ``i``, so ``points[first][inverse] == points``.
    """
    n = len(points)
    # lexsort is stable, so within a run of equal rows the smallest index comes first.
    order = np.lexsort((points[:, 1], points[:, 0]))
    ordered = points[order]
    starts = np.empty(n, dtype=bool)
    starts[0] = True
    starts[1:] = np.any(ordered[1:] != ordered[:-1], axis=1)
    inverse = np.empty(n, dtype=np.int64)
    inverse[order] = np.cumsum(starts) - 1
    return order[starts].astype(np.int64), inverse


def _normalise_edges(i: NDArray[np.integer], j: NDArray[np.integer], n: int) -> NDArray[np.int64]:
    """Return edges as unique, lexicographically sorted rows ``(lo, hi)`` with ``lo < hi``."""
    lo = np.minimum(i, j).astype(np.int64)
    hi = np.maximum(i, j).astype(np.int64)
    keep = lo != hi
    # One int64 key per edge makes np.unique sort and deduplicate in a single 1-D pass.
    keys = np.unique(lo[keep] * n + hi[keep])
    return np.stack([keys // n, keys % n], axis=1) if len(keys) else _EMPTY_EDGES.copy()


def _chain(centred: NDArray[np.float64], direction: NDArray[np.float64]) -> NDArray[np.int64]:
    """Join consecutive points along ``direction``, ties broken by index."""
    # SVD leaves the sign of the direction arbitrary; fixing it makes the tie-break by index
    # reproducible (coincident points are then always chained in the same order).
    if direction[np.argmax(np.abs(direction))] < 0:
        direction = -direction
    projection = centred @ direction
    n = len(projection)
    order = np.lexsort((np.arange(n), projection))
    return _normalise_edges(order[:-1], order[1:], n)


def _normalised(points: NDArray[np.float64]) -> NDArray[np.float64]:
    """Scale into the unit square by a power of two, then centre.

    Scaling by a power of two is exact, so coincidences and orientations survive; centring
    removes the cancellation Qhull would otherwise suffer far from the origin.
    """
    biggest = float(np.abs(points).max())
    scaled = np.ldexp(points, -np.frexp(biggest)[1]) if biggest > 0 else points
    return scaled - scaled.mean(axis=0)


class _Triangulation(NamedTuple):
    """Result of :func:`_triangulate`."""

    edges: NDArray[np.int64]
    """Rows ``(i, j)``, ``i < j``, unique and sorted."""
    triangles: NDArray[np.int64] | None
    """Canonical triangles, or None when they were not asked for."""
    chain: bool
    """True if the edges are a chain along a line (collinear input, fewer than three points or
    Qhull failure) rather than a triangulation."""
    rep: NDArray[np.int64]
    """Per point, the index of the point whose position stands for its group (itself unless
    it was grouped)."""


def _near_groups(
    sites: NDArray[np.float64], first: NDArray[np.int64], radius: float
) -> NDArray[np.int64]:
    """Merge distinct sites closer than ``radius`` (transitively).

    Args:
        sites: Distinct points, shape ``(s, 2)``.
        first: Smallest original index of each site, shape ``(s,)``.
        radius: Merge distance.

    Returns:
        For each site, the site representing its group: the one of smallest original index.
    """
    rep = np.arange(len(sites), dtype=np.int64)
    pairs = cKDTree(sites).query_pairs(radius, output_type="ndarray")
    if len(pairs) == 0:
        return rep
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(sites),) * 2)
    _, label = connected_components(graph, directed=False)
    # Per component, the site whose original index is smallest represents it.
    order = np.lexsort((first, label))
    head = np.flatnonzero(np.r_[True, label[order[1:]] != label[order[:-1]]])
    leader = np.empty(label.max() + 1, dtype=np.int64)
    leader[label[order[head]]] = order[head]
    return leader[label]


def _triangulate(points: NDArray[np.float64], *, triangles: bool) -> _Triangulation:
    """Triangulate with the semantics of the module docstring.

    The triangles are only assembled when ``triangles`` is true; robots call the edge version
    in their inner loop.
    """
    n = len(points)
    no_triangles = _EMPTY_TRIANGLES.copy() if triangles else None
    itself = np.arange(n, dtype=np.int64)
    if n < 2:
        return _Triangulation(_EMPTY_EDGES.copy(), no_triangles, True, itself)
    if n == 2:
        return _Triangulation(np.array([[0, 1]], np.int64), no_triangles, True, itself)
    centred = _normalised(points)
    _, sing, vt = np.linalg.svd(centred, full_matrices=False)
    tri = None
    if sing[1] > COLLINEAR_RTOL * sing[0]:
        first, inverse = _coincidence_groups(points)
        extent = float(np.ptp(centred, axis=0).max())
        site_rep = _near_groups(centred[first], first, NEAR_DUPLICATE_RTOL * extent)
        reps = np.flatnonzero(site_rep == np.arange(len(first)))
        try:
            tri = Delaunay(centred[first[reps]])
        except QhullError:
            pass
    if tri is None:
        return _Triangulation(_chain(centred, vt[0]), no_triangles, True, itself)

    # Qhull works on the representatives; map its vertex numbers back to original indices.
    vertex_point = first[reps]
    simplices = vertex_point[tri.simplices]
    tris = _canonical_triangles(simplices, centred) if triangles else None
    if len(reps) == n and len(tri.coplanar) == 0:
        # Every point is a vertex: the edges are the sides of the triangles.
        edges = _normalise_edges(simplices.ravel(), simplices[:, [1, 2, 0]].ravel(), n)
        return _Triangulation(edges, tris, False, itself)

    # Group of each point, numbered by Qhull vertex: its representative's vertex, or the vertex
    # Qhull attached that representative to as coplanar.
    n_vert = len(reps)
    vertex_of = np.arange(n_vert, dtype=np.int64)
    if len(tri.coplanar):
        vertex_of[tri.coplanar[:, 0]] = tri.coplanar[:, 2]
    group = vertex_of[np.searchsorted(reps, site_rep)][inverse]

    members = np.lexsort((np.arange(n), group))
    same = group[members[1:]] == group[members[:-1]]
    chain_i, chain_j = members[:-1][same], members[1:][same]

    indptr, indices = tri.vertex_neighbor_vertices
    a = np.repeat(np.arange(n_vert), np.diff(indptr))
    keep = a < indices
    a, b = a[keep], indices[keep]
    count = np.bincount(group, minlength=n_vert)
    start = np.cumsum(count) - count
    # Complete bipartite join between adjacent groups, unrolled without a Python loop.
    sizes = count[a] * count[b]
    pair = np.repeat(np.arange(len(a)), sizes)
    offset = np.arange(int(sizes.sum())) - np.repeat(np.cumsum(sizes) - sizes, sizes)
    width = count[b][pair]
    cross_i = members[start[a][pair] + offset // width]
    cross_j = members[start[b][pair] + offset % width]

    edges = _normalise_edges(
        np.concatenate([chain_i, cross_i]), np.concatenate([chain_j, cross_j]), n
    )
    return _Triangulation(edges, tris, False, vertex_point[group])


def _canonical_triangles(
    simplices: NDArray[np.int64], centred: NDArray[np.float64]
) -> NDArray[np.int64]:
    """Orient triangles counter-clockwise, start each at its smallest index, sort the rows."""
    simplices = simplices.astype(np.int64)
    if len(simplices) == 0:
        return _EMPTY_TRIANGLES.copy()
    u = centred[simplices[:, 1]] - centred[simplices[:, 0]]
    v = centred[simplices[:, 2]] - centred[simplices[:, 0]]
    clockwise = u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0] < 0
    simplices[clockwise] = simplices[clockwise][:, [0, 2, 1]]
    # Rotating (not permuting) the columns keeps the orientation.
    shift = np.argmin(simplices, axis=1)
    rotated = simplices[np.arange(len(simplices))[:, None], (shift[:, None] + np.arange(3)) % 3]
    return rotated[np.lexsort(rotated.T[::-1])]


def delaunay_edges(points: ArrayLike) -> NDArray[np.int64]:
    """Edges of the Delaunay triangulation, robust to degenerate inputs.

    See the module docstring for the treatment of fewer than three points, collinear sets,
    coincident or near-coincident points and co-circular sets. Never raises on finite input.

    Args:
        points: Array-like of shape ``(n, 2)``.

    Returns:
        int64 array of shape ``(m, 2)``; each row ``(i, j)`` has ``i < j``, rows are unique and
        sorted lexicographically.

    Raises:
        GeometryError: If ``points`` is malformed (see :func:`as_points`).
    """
    return _triangulate(as_points(points), triangles=False).edges


def delaunay_triangles(points: ArrayLike) -> NDArray[np.int64]:
    """Triangles of the Delaunay triangulation of the group representatives.

    Coincident and Qhull-coplanar points are represented by the vertex Qhull kept for their
    group (see the module docstring), so every index in the result is such a representative.

    Args:
        points: Array-like of shape ``(n, 2)``.

    Returns:
        int64 array of shape ``(t, 3)`` of original point indices, each row counter-clockwise and
        starting at its smallest index, rows sorted. Empty when ``n < 3``, when the points are
        collinear, or when Qhull fails.

    Raises:
        GeometryError: If ``points`` is malformed (see :func:`as_points`).
    """
    tris = _triangulate(as_points(points), triangles=True).triangles
    assert tris is not None
    return tris


def local_delaunay_mask(center: ArrayLike, others: ArrayLike) -> NDArray[np.bool_]:
    """Which of ``others`` are Delaunay neighbours of ``center``.

    This is the local view a robot computes over its neighbour table: entry ``j`` is True iff
    ``others[j]`` is adjacent to ``center`` in ``delaunay_edges(np.vstack([center, others]))``.

    Args:
        center: Shape ``(2,)``.
        others: Shape ``(m, 2)``.

    Returns:
        Boolean array of length ``m`` (empty for ``m = 0``, ``[True]`` for ``m = 1``).

    Raises:
        GeometryError: If ``center`` or ``others`` is malformed.
    """
    c = _as_point(center)
    others = as_points(others)
    mask = np.zeros(len(others), dtype=bool)
    if len(others) == 0:
        return mask
    edges = delaunay_edges(np.vstack([c[None, :], others]))
    mask[edges[edges[:, 0] == 0, 1] - 1] = True
    return mask
