"""Voronoi cells clipped to an axis-aligned box, and polygon area and centroid.

The cells come from the reflection trick: the points are mirrored across the four sides of the
box and :class:`scipy.spatial.Voronoi` is computed for the points and their mirror images. For a
point inside the box its mirror images are never closer to a location inside the box than the
point itself, so the cells of the original points are bounded, lie in the box and are exactly
the clipped cells. Only the points whose cells can reach a side are mirrored across it (see
:func:`_mirror_images`), which for spread-out points leaves about ``n + O(√n)`` points for Qhull
instead of ``5n``.

Cells that Qhull cannot deliver that way (a point on a side coincides with its own mirror image,
Qhull merges near-coincident points into one region, or near-coincident points make its
vertices inaccurate) are rebuilt by clipping the box with the bisector half-planes of the other
points, nearest first, which needs no triangulation at all.
"""

from __future__ import annotations

import itertools

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import QhullError, Voronoi, cKDTree

from asyncmsn.geometry.delaunay import (
    NEAR_DUPLICATE_RTOL,
    GeometryError,
    _coincidence_groups,
    as_points,
)

__all__ = ["polygon_area", "polygon_centroid", "voronoi_cells"]

_CONTAINS_RTOL = 1e-9


def _as_bbox(bbox: ArrayLike) -> tuple[float, float, float, float]:
    """Validate ``(xmin, ymin, xmax, ymax)``.

    Raises:
        GeometryError: If the box is not four finite numbers with ``xmin < xmax``, ``ymin < ymax``.
    """
    try:
        box = np.asarray(bbox, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise GeometryError(f"bbox must be (xmin, ymin, xmax, ymax): {exc}") from None
    if box.shape != (4,) or not np.isfinite(box).all():
        raise GeometryError(
            f"bbox must be four finite numbers (xmin, ymin, xmax, ymax), got {bbox}"
        )
    xmin, ymin, xmax, ymax = (float(v) for v in box)
    if not (xmin < xmax and ymin < ymax):
        raise GeometryError(f"bbox must satisfy xmin < xmax and ymin < ymax, got {bbox}")
    return xmin, ymin, xmax, ymax


def _signed_area(vertices: NDArray[np.float64]) -> float:
    """Shoelace area, positive for counter-clockwise vertices."""
    if len(vertices) < 3:
        return 0.0
    # Relative to the first vertex, so far-from-origin polygons do not cancel catastrophically.
    w = vertices - vertices[0]
    wn = np.roll(w, -1, axis=0)
    return 0.5 * float(np.sum(w[:, 0] * wn[:, 1] - wn[:, 0] * w[:, 1]))


def polygon_area(vertices: ArrayLike) -> float:
    """Area of a simple polygon by the shoelace formula.

    Args:
        vertices: Shape ``(k, 2)``, in either orientation.

    Returns:
        The non-negative area; 0.0 for fewer than three vertices.

    Raises:
        GeometryError: If ``vertices`` is malformed (see :func:`as_points`).
    """
    return abs(_signed_area(as_points(vertices)))


def polygon_centroid(vertices: ArrayLike) -> NDArray[np.float64]:
    """Centroid (centre of mass) of a simple polygon.

    Args:
        vertices: Shape ``(k, 2)`` with ``k >= 1``, in either orientation.

    Returns:
        Shape ``(2,)``. For a polygon of zero area (fewer than three vertices, or all collinear)
        the mean of the vertices.

    Raises:
        GeometryError: If ``vertices`` is malformed or empty.
    """
    v = as_points(vertices)
    if len(v) == 0:
        raise GeometryError("the centroid of a polygon without vertices is undefined")
    w = v - v[0]
    wn = np.roll(w, -1, axis=0)
    cross = w[:, 0] * wn[:, 1] - wn[:, 0] * w[:, 1]
    area2 = float(cross.sum())
    extent = float(np.ptp(v, axis=0).max())
    if len(v) < 3 or abs(area2) <= 1e-14 * extent * extent:
        return v.mean(axis=0)
    return v[0] + ((w + wn) * cross[:, None]).sum(axis=0) / (3.0 * area2)


def _box_polygon(box: tuple[float, float, float, float]) -> NDArray[np.float64]:
    """The box as a counter-clockwise polygon."""
    xmin, ymin, xmax, ymax = box
    return np.array([[xmin, ymin], [xmax, ymin], [xmax, ymax], [xmin, ymax]], dtype=np.float64)


def _clip(
    poly: NDArray[np.float64], normal: NDArray[np.float64], offset: float
) -> NDArray[np.float64]:
    """Clip a convex polygon to the half-plane ``normal·x <= offset`` (Sutherland–Hodgman)."""
    f = poly @ normal - offset
    inside = f <= 0
    if inside.all():
        return poly
    if not inside.any():
        return poly[:0]
    out = []
    k = len(poly)
    for a in range(k):
        b = (a + 1) % k
        if inside[a]:
            out.append(poly[a])
        if inside[a] != inside[b]:
            out.append(poly[a] + (f[a] / (f[a] - f[b])) * (poly[b] - poly[a]))
    return np.array(out)


def _cell_by_halfplanes(
    site: int, sites: NDArray[np.float64], box_poly: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Voronoi cell of ``sites[site]`` in the box, by clipping with bisector half-planes."""
    g = sites[site]
    # Relative to the generator the bisector with q is normal·x <= |normal|²/2, normal = q - g,
    # which stays well conditioned even for a near-duplicate q.
    normal = np.delete(sites, site, axis=0) - g
    offset = 0.5 * (normal[:, 0] ** 2 + normal[:, 1] ** 2)
    poly = box_poly - g
    alive = np.ones(len(normal), dtype=bool)
    while len(poly):
        cuts = alive & ((poly @ normal.T).max(axis=0) > offset)
        if not cuts.any():
            break
        # The nearest cutting site first: it removes the most, so few clips are needed.
        pick = np.flatnonzero(cuts)[np.argmin(offset[cuts])]
        poly = _clip(poly, normal[pick], offset[pick])
        alive[pick] = False
    return poly + g


def _qhull_cells(
    vor: Voronoi,
    k: int,
    generators: NDArray[np.float64],
    centre: NDArray[np.float64],
    half: NDArray[np.float64],
    box: tuple[float, float, float, float],
) -> tuple[
    NDArray[np.bool_], NDArray[np.float64], NDArray[np.bool_], NDArray[np.int64], NDArray[np.bool_]
]:
    """Check and orient the regions of the first ``k`` Voronoi input points, all at once.

    Args:
        vor: Voronoi diagram of the generators followed by their mirror images.
        k: Number of generators.
        generators: Shape ``(k, 2)``, relative to ``centre``.
        centre: Centre of the box; the diagram is computed relative to it.
        half: Half-widths ``(hx, hy)`` of the box.
        box: The box ``(xmin, ymin, xmax, ymax)`` itself, for the final clamp.

    Returns:
        ``(good, vertices, keep, starts, reverse)``: cell ``i`` is usable iff ``good[i]``; its
        vertices, in box coordinates and clamped to the box, are those of
        ``vertices[starts[i]:starts[i + 1]]`` where ``keep`` is true (a vertex equal to its
        successor is dropped), to be reversed iff ``reverse[i]`` to make them counter-clockwise.
    """
    region_of = np.asarray(vor.point_region)
    # Qhull gives the points it merged (duplicates, near-duplicates) the region of their vertex,
    # or no region at all (-1).
    counts = np.bincount(region_of[region_of >= 0], minlength=len(vor.regions))
    shared = (region_of[:k] < 0) | (counts[np.maximum(region_of[:k], 0)] > 1)
    regions = [vor.regions[r] if r >= 0 else [] for r in region_of[:k]]
    lens = np.fromiter(map(len, regions), dtype=np.int64, count=k)
    flat = np.fromiter(itertools.chain.from_iterable(regions), dtype=np.int64, count=lens.sum())
    starts = np.concatenate([[0], np.cumsum(lens)])
    seg = np.repeat(np.arange(k), lens)
    here = np.arange(len(flat))
    nxt = np.where(here + 1 == starts[seg + 1], starts[seg], here + 1)
    unbounded = np.bincount(seg[flat < 0], minlength=k) > 0
    # Vertices of the original cells lie in the box up to rounding; clamp that rounding away.
    v = np.clip(vor.vertices[np.maximum(flat, 0)], -half, half)
    w = v - v[starts[seg]]
    wn = w[nxt]
    area2 = np.bincount(seg, weights=w[:, 0] * wn[:, 1] - wn[:, 0] * w[:, 1], minlength=k)
    edge = v[nxt] - v
    to_g = generators[seg] - v
    side = (edge[:, 0] * to_g[:, 1] - edge[:, 1] * to_g[:, 0]) * np.sign(area2)[seg]
    diag2 = 4.0 * float(half @ half)
    misses = np.bincount(seg[side < -_CONTAINS_RTOL * diag2], minlength=k) > 0
    good = ~shared & (lens >= 3) & ~unbounded & (area2 != 0) & ~misses
    out = np.clip(v + centre, box[:2], box[2:])
    keep = np.any(out != out[nxt], axis=1)
    return good, out, keep, starts, area2 < 0


def _tidy(cell: NDArray[np.float64], box: tuple[float, float, float, float]) -> NDArray[np.float64]:
    """Clamp a cell to the box and drop vertices equal to their successor."""
    xmin, ymin, xmax, ymax = box
    cell = np.clip(cell, [xmin, ymin], [xmax, ymax])
    if len(cell) > 1:
        cell = cell[np.any(cell != np.roll(cell, -1, axis=0), axis=1)]
    return cell


def _ill_conditioned(
    vor: Voronoi, sites: NDArray[np.float64], half: NDArray[np.float64]
) -> NDArray[np.bool_]:
    """Flag the cells whose Qhull vertices cannot be trusted.

    Where two sites (or a site and its mirror image, for a site next to a side) are closer than
    ``NEAR_DUPLICATE_RTOL`` times the box diagonal, the Voronoi vertices they share with a third
    site are circumcentres of needle triangles, which Qhull computes with a relative error of
    about the machine epsilon times the needle's aspect ratio. Those sites and their Voronoi
    neighbours are flagged.

    Args:
        vor: Voronoi diagram of the sites followed by their mirror images.
        sites: Shape ``(k, 2)``, relative to the centre of the box.
        half: Half-widths ``(hx, hy)`` of the box.

    Returns:
        Boolean mask over the sites.
    """
    k = len(sites)
    tol = NEAR_DUPLICATE_RTOL * 2.0 * float(np.hypot(*half))
    suspect = np.zeros(k, dtype=bool)
    suspect[cKDTree(sites).query_pairs(tol, output_type="ndarray").ravel()] = True
    suspect |= (half - np.abs(sites)).min(axis=1) < tol / 2
    if not suspect.any():
        return suspect
    a, b = vor.ridge_points.T
    flagged = suspect.copy()
    for u, v in ((a, b), (b, a)):
        hit = (u < k) & (v < k)
        hit[hit] = suspect[u[hit]]
        flagged[v[hit]] = True
    return flagged


def _box_frame(
    box: tuple[float, float, float, float],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Centre and half-widths of the box."""
    xmin, ymin, xmax, ymax = box
    centre = np.array([(xmin + xmax) / 2, (ymin + ymax) / 2])
    half = np.array([(xmax - xmin) / 2, (ymax - ymin) / 2])
    return centre, half


def _mirror_images(s: NDArray[np.float64], half: NDArray[np.float64]) -> NDArray[np.float64]:
    """Mirror images, across each side of the box, of the sites whose cells can reach that side.

    A cell reaches a side only at points of the side that are nearest to its site, so only sites
    within ``D`` of the side need mirroring across it, where ``D`` bounds the distance from any
    point of the side to its nearest site. That distance is 1-Lipschitz along the side, so its
    maximum over samples ``h`` apart, plus ``h/2``, is such a bound. Each cell is still cut by
    its own site's mirror across every side it reaches, which keeps it inside the box, and the
    mirrors left out are never nearest inside the box, so no cell changes.

    Args:
        s: Distinct sites relative to the centre of the box, shape ``(k, 2)``.
        half: Half-widths ``(hx, hy)`` of the box.

    Returns:
        The mirror images, shape ``(m, 2)``, ``m <= 4k``.
    """
    tree = cKDTree(s)
    samples = max(2, int(4 * np.sqrt(len(s))))
    # A margin far above rounding, so that a site the bound only just admits is not lost.
    margin = 1e-9 * float(np.hypot(*half))
    images = []
    for axis in (0, 1):
        along = 1 - axis
        t = np.linspace(-half[along], half[along], samples)
        for side in (-half[axis], half[axis]):
            points = np.empty((samples, 2))
            points[:, axis] = side
            points[:, along] = t
            reach = tree.query(points)[0].max() + 0.5 * (t[1] - t[0]) + margin
            near = s[np.abs(side - s[:, axis]) <= reach]
            image = near.copy()
            image[:, axis] = 2 * side - near[:, axis]
            images.append(image)
    return np.vstack(images)


def _site_cells(
    s: NDArray[np.float64], box: tuple[float, float, float, float]
) -> list[NDArray[np.float64]]:
    """Clipped Voronoi cells of distinct sites (at least two) inside ``box``.

    Args:
        s: Distinct sites relative to the centre of the box, shape ``(k, 2)``.
        box: The box ``(xmin, ymin, xmax, ymax)``.

    Returns:
        The cells in box coordinates, one per site.
    """
    centre, half = _box_frame(box)
    hx, hy = half
    k = len(s)
    try:
        vor = Voronoi(np.vstack([s, _mirror_images(s, half)]))
    except QhullError:
        good = np.zeros(k, dtype=bool)
    else:
        good, verts, keep, starts, reverse = _qhull_cells(vor, k, s, centre, half, box)
        good &= ~_ill_conditioned(vor, s, half)
    box_poly = _box_polygon((-hx, -hy, hx, hy))
    cells = []
    for i in range(k):
        if good[i]:
            span = slice(starts[i], starts[i + 1])
            cell = verts[span][keep[span]]
            cells.append(cell[::-1] if reverse[i] else cell)
        else:
            cells.append(_tidy(_cell_by_halfplanes(i, s, box_poly) + centre, box))
    return cells


def voronoi_cells(points: ArrayLike, bbox: ArrayLike) -> list[NDArray[np.float64]]:
    """Voronoi cell of every point, clipped to an axis-aligned box.

    Args:
        points: Shape ``(n, 2)``; every point must lie in the closed box.
        bbox: ``(xmin, ymin, xmax, ymax)`` with ``xmin < xmax`` and ``ymin < ymax``.

    Returns:
        A list of ``n`` float64 arrays of shape ``(k, 2)``, the vertices of each cell in
        counter-clockwise order. Of coincident points the first (lowest index) gets the cell and
        the others an empty ``(0, 2)`` array; points only an ulp or so apart, which coincide once
        translated to the box centre, count as coincident. A single point gets the whole box.

    Raises:
        GeometryError: If ``points`` or ``bbox`` is malformed, or a point lies outside the box.
    """
    pts = as_points(points)
    box = _as_bbox(bbox)
    xmin, ymin, xmax, ymax = box
    outside = (pts[:, 0] < xmin) | (pts[:, 0] > xmax) | (pts[:, 1] < ymin) | (pts[:, 1] > ymax)
    if outside.any():
        raise GeometryError(
            f"{int(outside.sum())} point(s) lie outside bbox {box} "
            f"(first: row {int(np.argmax(outside))})"
        )
    cells = [np.empty((0, 2), dtype=np.float64) for _ in range(len(pts))]
    if len(pts) == 0:
        return cells
    # All the work happens relative to the box centre, which keeps Qhull's coordinates small
    # whatever the box offset; points that this translation makes coincide count as duplicates.
    centred = pts - _box_frame(box)[0]
    first, _ = _coincidence_groups(centred)
    if len(first) == 1:
        cells[int(first[0])] = _box_polygon(box)
        return cells
    for index, cell in zip(first, _site_cells(centred[first], box), strict=True):
        cells[int(index)] = cell
    return cells
