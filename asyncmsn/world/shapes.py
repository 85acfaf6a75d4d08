"""Plane geometry of walls: polygons, closest points on segments, and points in polygons."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from asyncmsn.geometry.delaunay import GeometryError, as_points


def _signed_area(vertices: NDArray[np.float64]) -> float:
    x, y = vertices[:, 0], vertices[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def cross(a: NDArray, b: NDArray) -> NDArray:
    """The z component of ``a × b`` over the last axis (broadcast): > 0 when b is left of a."""
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _point_segment_distance(c: NDArray, a: NDArray, b: NDArray) -> float:
    edge = b - a
    length2 = float(edge @ edge)
    along = min(max(float((c - a) @ edge) / length2, 0.0), 1.0) if length2 > 0 else 0.0
    return float(np.hypot(*(c - a - along * edge)))


def _segments_meet(p: NDArray, p2: NDArray, q: NDArray, q2: NDArray, tol: float) -> bool:
    """Whether closed segments ``p-p2`` and ``q-q2`` come within ``tol`` of each other."""
    r, s = p2 - p, q2 - q
    d1, d2 = cross(r, q - p), cross(r, q2 - p)
    d3, d4 = cross(s, p - q), cross(s, p2 - q)
    if d1 * d2 < 0 and d3 * d4 < 0:
        return True
    ends = ((p, q, q2), (p2, q, q2), (q, p, p2), (q2, p, p2))
    return min(_point_segment_distance(c, a, b) for c, a, b in ends) <= tol


def check_simple_polygon(vertices: ArrayLike) -> NDArray[np.float64]:
    """Validate a simple polygon and return its corners counter-clockwise, shape (k, 2).

    Raises:
        GeometryError: If it has fewer than three distinct corners, no area, or two edges
            that touch other than at their shared corner.
    """
    v = as_points(vertices)
    v = v[np.any(v != np.roll(v, -1, axis=0), axis=1)] if len(v) > 1 else v
    if len(v) < 3:
        raise GeometryError(f"a polygon needs at least 3 distinct corners, got {len(v)}")
    k = len(v)
    ends = np.roll(v, -1, axis=0)
    extent = float(np.ptp(v, axis=0).max())
    for i in range(k):
        # Neighbouring edges share a corner; every other pair must stay apart (by more than
        # rounding: a robot could never pass between them anyway).
        for j in range(i + 2, k - (i == 0)):
            if _segments_meet(v[i], ends[i], v[j], ends[j], 1e-9 * extent):
                raise GeometryError(f"the polygon's edges {i} and {j} cross (it is not simple)")
    area = _signed_area(v)
    if abs(area) <= 1e-12 * extent * extent:
        raise GeometryError("the polygon has no area (its corners are collinear)")
    return np.ascontiguousarray(v if area > 0 else v[::-1])


def arena_polygon(arena: ArrayLike) -> NDArray[np.float64]:
    """An arena given as a box ``(xmin, ymin, xmax, ymax)`` or corners, counter-clockwise.

    Raises:
        GeometryError: If the box is malformed or the polygon is not simple.
    """
    arr = np.asarray(arena, dtype=object)
    if arr.ndim == 1 and arr.shape == (4,):
        xmin, ymin, xmax, ymax = (float(x) for x in arena)
        if not all(np.isfinite([xmin, ymin, xmax, ymax])) or xmax <= xmin or ymax <= ymin:
            raise GeometryError("an arena box must be finite with xmax > xmin and ymax > ymin")
        return np.array([[xmin, ymin], [xmax, ymin], [xmax, ymax], [xmin, ymax]])
    return check_simple_polygon(arena)


def closest_on_segments(
    points: NDArray[np.float64], a: NDArray[np.float64], b: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Closest point of every segment ``a[j]-b[j]`` to every point, and its distance.

    Args:
        points: Shape (n, 2), metres.
        a: Segment starts, shape (m, 2), metres.
        b: Segment ends, shape (m, 2), metres; ``b[j] != a[j]``.

    Returns:
        ``(closest, distance)`` of shapes (n, m, 2) and (n, m).
    """
    edge = b - a
    rel = points[:, None, :] - a[None, :, :]
    along = np.einsum("nmk,mk->nm", rel, edge) / np.einsum("mk,mk->m", edge, edge)
    closest = a + np.clip(along, 0.0, 1.0)[..., None] * edge
    offset = points[:, None, :] - closest
    return closest, np.sqrt(np.einsum("nmk,nmk->nm", offset, offset))


def inside_polygon(vertices: NDArray[np.float64], points: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Which points lie strictly inside the polygon (even-odd rule), shape (n,).

    Points on the boundary may come out either way; callers that care measure the distance
    to the edges.
    """
    x, y = points[:, 0:1], points[:, 1:2]
    x1, y1 = vertices[:, 0], vertices[:, 1]
    x2, y2 = np.roll(x1, -1), np.roll(y1, -1)
    straddles = (y1 > y) != (y2 > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        crossing_x = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
    return ((straddles & (x < crossing_x)).sum(axis=1) % 2) == 1
