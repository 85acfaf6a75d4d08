"""A robot's own Voronoi cell from the positions it knows, and its exact centroid.

The cell of a robot at ``p`` among other robots ``q_j`` is

    V = {x : ‖x − p‖ <= ‖x − q_j‖ for every j} ∩ R ∩ D(p, r)

with ``R`` a convex region (optional) and ``D(p, r)`` the disc of radius ``r`` the robot can
see (the limited-range cell of Cortés, Martínez and Bullo, 2005; ``r = inf`` for none). The
polygon part ``V_poly = bisector half-planes ∩ R`` (or ∩ the square circumscribing the disc
when there is no region) is built by the half-plane clipping of
:mod:`asyncmsn.geometry.voronoi`; the disc then enters exactly, through the closed-form area
and first moment of a disc meeting a convex polygon
(:func:`asyncmsn.geometry.coverage.disc_polygon_moments`), so the centroid carries rounding
error only, no polygonal approximation of the circle.

:func:`local_cell_centroid` runs compiled (numba, :func:`cell_moments`): the half-plane
clipping of :func:`local_cell` and the disc moments of ``disc_polygon_moments`` in one loop,
the robots taken nearest first and stopped at the first that cannot reach the polygon; it
agrees with those numpy references to rounding (tested). A control update of the ``lloyd``
law spends most of its time here.

Robots coinciding with ``p`` have no bisector and are ignored. Only robots within ``2r`` can
cut ``V``, so the cell ∩ disc of radius ``R_radio / 2`` is exact from the robots heard within
the radio range ``R_radio``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from asyncmsn.geometry.coverage import Region, as_region
from asyncmsn.geometry.delaunay import GeometryError, as_points
from asyncmsn.geometry.voronoi import _cell_by_halfplanes
from asyncmsn.jit import njit

__all__ = ["cell_moments", "local_cell", "local_cell_centroid", "start_polygon"]


def start_polygon(
    own: NDArray[np.float64], region: Region | None, radius: float
) -> NDArray[np.float64]:
    """The convex polygon a cell is cut from: the region, else the square around the disc.

    Args:
        own: The robot's position, shape ``(2,)``, metres.
        region: The convex region, or ``None``.
        radius: Radius of the visibility disc, metres.

    Returns:
        Counter-clockwise vertices, shape ``(k, 2)``, float64, C-contiguous.

    Raises:
        GeometryError: If there is no region and the radius is infinite.
    """
    if region is not None:
        return np.ascontiguousarray(region.vertices, dtype=np.float64)
    if math.isinf(radius):
        raise GeometryError("a cell needs a region or a finite radius to be bounded")
    x, y = own
    r = radius
    return np.array([[x - r, y - r], [x + r, y - r], [x + r, y + r], [x - r, y + r]])


def local_cell(
    own: ArrayLike,
    others: ArrayLike,
    region: ArrayLike | Region | None = None,
    radius: float = math.inf,
) -> NDArray[np.float64]:
    """The polygon part of the cell: bisector half-planes ∩ region (or ∩ the disc's square).

    Args:
        own: The robot's position ``p``, shape ``(2,)``, metres.
        others: Positions of the robots it knows, shape ``(m, 2)``, metres.
        region: A convex region (see :func:`as_region`), or ``None``. Default ``None``.
        radius: Radius of the visibility disc in metres; ``inf`` (the default) for none.

    Returns:
        The convex polygon's vertices, counter-clockwise, shape ``(k, 2)``; ``(0, 2)`` when
        empty. It still has to be intersected with the disc (see :func:`local_cell_centroid`).

    Raises:
        GeometryError: If an input is malformed, or neither a region nor a finite radius bounds
            the cell.
    """
    p = as_points(np.asarray(own, dtype=np.float64).reshape(1, 2))[0]
    q = as_points(np.asarray(others, dtype=np.float64).reshape(-1, 2))
    r = float(radius)
    if not r > 0:
        raise GeometryError(f"the visibility radius must be > 0, got {radius}")
    reg = None if region is None else as_region(region)
    start = start_polygon(p, reg, r)
    if len(q) == 0:
        return np.array(start, dtype=np.float64)
    # Robots farther than 2r have bisectors outside the disc: they cannot cut its cell.
    if math.isfinite(r):
        gap = q - p
        q = q[np.einsum("ij,ij->i", gap, gap) < 4.0 * r * r]
    return _cell_by_halfplanes(0, np.vstack([p, q]), start)


@njit(cache=True)
def _clip(poly, count, nx, ny, offset, out):  # pragma: no cover - compiled
    """Clip ``poly[:count]`` to ``nx x + ny y <= offset`` into ``out``; twin of ``voronoi._clip``.

    Returns:
        The number of vertices written to ``out``.
    """
    written = 0
    for a in range(count):
        b = a + 1 if a + 1 < count else 0
        fa = poly[a, 0] * nx + poly[a, 1] * ny - offset
        fb = poly[b, 0] * nx + poly[b, 1] * ny - offset
        if fa <= 0:
            out[written, 0] = poly[a, 0]
            out[written, 1] = poly[a, 1]
            written += 1
        if (fa <= 0) != (fb <= 0):
            s = fa / (fa - fb)
            out[written, 0] = poly[a, 0] + s * (poly[b, 0] - poly[a, 0])
            out[written, 1] = poly[a, 1] + s * (poly[b, 1] - poly[a, 1])
            written += 1
    return written


@njit(cache=True)
def _disc_moments(poly, count, radius):  # pragma: no cover - compiled
    """Signed area and first moment of ``poly[:count] ∩ disc(0, radius)``.

    Compiled twin of ``coverage.disc_polygon_moments`` (relative to the centre, unnormalised).
    """
    area = 0.0
    mx = 0.0
    my = 0.0
    reach2 = 0.0
    for a in range(count):
        reach2 = max(reach2, poly[a, 0] * poly[a, 0] + poly[a, 1] * poly[a, 1])
    inside = reach2 <= radius * radius
    r3 = radius * radius * radius / 3.0
    for a in range(count):
        b = a + 1 if a + 1 < count else 0
        ax, ay, bx, by = poly[a, 0], poly[a, 1], poly[b, 0], poly[b, 1]
        if inside:
            cross = ax * by - bx * ay
            area += 0.5 * cross
            mx += (ax + bx) * cross / 6.0
            my += (ay + by) * cross / 6.0
            continue
        dx, dy = bx - ax, by - ay
        qa = dx * dx + dy * dy
        qb = ax * dx + ay * dy
        qc = ax * ax + ay * ay - radius * radius
        disc = qb * qb - qa * qc
        t1, t2 = 0.0, 0.0
        if disc > 0 and qa > 0:
            root = math.sqrt(disc)
            t1 = min(max((-qb - root) / qa, 0.0), 1.0)
            t2 = min(max((-qb + root) / qa, 0.0), 1.0)
        p1x, p1y = (ax + t1 * dx, ay + t1 * dy) if t1 > 0 else (ax, ay)
        p2x, p2y = (ax + t2 * dx, ay + t2 * dy) if t2 < 1 else (bx, by)
        triangle = 0.5 * (p1x * p2y - p1y * p2x)
        area += triangle
        mx += triangle * (p1x + p2x) / 3.0
        my += triangle * (p1y + p2y) / 3.0
        # The sectors a → p1 and p2 → b outside the circle (zero where the ends coincide).
        for ux, uy, vx, vy in ((ax, ay, p1x, p1y), (p2x, p2y, bx, by)):
            if ux == vx and uy == vy:
                continue
            angle = math.atan2(ux * vy - uy * vx, ux * vx + uy * vy)
            area += 0.5 * radius * radius * angle
            nu = math.sqrt(ux * ux + uy * uy)
            nv = math.sqrt(vx * vx + vy * vy)
            mx += r3 * (vy / nv - uy / nu)
            my += r3 * (ux / nu - vx / nv)
    return area, mx, my


@njit(cache=True)
def cell_moments(px, py, others, start, radius):  # pragma: no cover - compiled
    """Area and centroid of the cell of ``(px, py)`` (see the module docstring), compiled.

    Args:
        px: The robot's x, metres.
        py: The robot's y, metres.
        others: Positions of the robots it knows, shape (m, 2), metres.
        start: The convex polygon the cell is cut from (the region, or the square
            circumscribing the disc), counter-clockwise, shape (k, 2), metres.
        radius: Radius of the visibility disc, metres; ``inf`` for none.

    Returns:
        ``(area, cx, cy)``: m² and metres; the centroid is NaN when the area is 0.
    """
    m = others.shape[0]
    size = start.shape[0] + m + 1
    poly = np.empty((size, 2))
    spare = np.empty((size, 2))
    count = start.shape[0]
    for a in range(count):
        poly[a, 0] = start[a, 0] - px
        poly[a, 1] = start[a, 1] - py
    gap2 = np.empty(m)
    for j in range(m):
        dx, dy = others[j, 0] - px, others[j, 1] - py
        gap2[j] = dx * dx + dy * dy
    for j in np.argsort(gap2):
        if count == 0 or gap2[j] >= 4.0 * radius * radius:
            break
        reach2 = 0.0
        for a in range(count):
            reach2 = max(reach2, poly[a, 0] * poly[a, 0] + poly[a, 1] * poly[a, 1])
        # This robot and every farther one bisect beyond the polygon's farthest vertex.
        if 4.0 * reach2 <= gap2[j]:
            break
        if gap2[j] == 0.0:
            continue
        nx = others[j, 0] - px
        ny = others[j, 1] - py
        count = _clip(poly, count, nx, ny, 0.5 * gap2[j], spare)
        poly, spare = spare, poly
    if count < 3:
        return 0.0, math.nan, math.nan
    area, mx, my = _disc_moments(poly, count, radius)
    if area == 0.0:
        return 0.0, math.nan, math.nan
    return abs(area), px + mx / area, py + my / area


def local_cell_centroid(
    own: ArrayLike,
    others: ArrayLike,
    region: ArrayLike | Region | None = None,
    radius: float = math.inf,
) -> tuple[float, NDArray[np.float64]]:
    """Area and centroid of the cell ``V ∩ R ∩ D(own, radius)`` (see the module docstring).

    Args:
        own: The robot's position, shape ``(2,)``, metres.
        others: Positions of the robots it knows, shape ``(m, 2)``, metres.
        region: A convex region, or ``None``. Default ``None``.
        radius: Radius of the visibility disc in metres; ``inf`` (the default) for none.

    Returns:
        ``(area, centroid)``: m² and shape ``(2,)`` metres; the centroid is NaN when the cell
        has no area (the robot sees no part of the region).

    Raises:
        GeometryError: As :func:`local_cell`.
    """
    p = as_points(np.asarray(own, dtype=np.float64).reshape(1, 2))[0]
    q = as_points(np.asarray(others, dtype=np.float64).reshape(-1, 2))
    r = float(radius)
    if not r > 0:
        raise GeometryError(f"the visibility radius must be > 0, got {radius}")
    start = start_polygon(p, None if region is None else as_region(region), r)
    area, cx, cy = cell_moments(p[0], p[1], q, start, r)
    return area, np.array([cx, cy])
