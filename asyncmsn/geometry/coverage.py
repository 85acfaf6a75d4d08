"""Coverage of a region by robots: bounded Voronoi cells, centroidal-Voronoi energy, sensed area.

The paper (Section IV-A) judges a deployment by how close it is to a centroidal Voronoi
configuration and by the area its sensors cover. For robots at ``p_i`` in a convex region ``R``
with Voronoi cells ``V_i`` (bounded by ``R``):

* the centroidal-Voronoi energy ``H = Σ_i ∫_{V_i} ‖q − p_i‖² dq``, in m⁴, from the exact second
  moment of each polygonal cell (Green's theorem, no sampling);
* the mean distance ``(1/n) Σ_i ‖p_i − C_i‖`` of the robots to the centroids ``C_i`` of their
  cells, in metres, 0 exactly for a centroidal Voronoi configuration;
* the area of ``R ∩ ⋃_i D(p_i, r)``, the union of sensing discs of radius ``r``, in m². It is
  exact: with equal radii the nearest robot of a covered point covers it, so the union splits
  along the Voronoi cells into the disjoint pieces ``D(p_i, r) ∩ V_i``, and the area of a disc
  meeting a convex polygon has a closed form (triangles and circular sectors, one per edge).
  Its only error is floating-point rounding, a relative 1e-12 or so (tested against the closed
  forms of separated discs and of a lens, and against Monte Carlo);
* the area of the convex hull of the robots, in m² (scipy's Qhull; 0 for fewer than three
  robots or collinear ones).

Every function takes positions as an ``(n, 2)`` array-like, checked by :func:`as_points` (NaN or
infinite coordinates raise :class:`GeometryError`). Robots may lie outside the region: their
cells are the parts of the region nearest to them, possibly empty. Coincident robots share one
cell, counted once in the sums; each of them is at the distance of its position from that cell's
centroid. No robots give zero areas and NaN energy and distance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import ConvexHull, QhullError

from asyncmsn.geometry.delaunay import (
    COLLINEAR_RTOL,
    GeometryError,
    _coincidence_groups,
    as_points,
)
from asyncmsn.geometry.voronoi import _as_bbox, _box_frame, _clip, _signed_area, voronoi_cells

__all__ = [
    "Coverage",
    "Region",
    "as_region",
    "bounded_voronoi_cells",
    "cell_centroids",
    "convex_hull_area",
    "coverage",
    "cvt_energy",
    "disc_polygon_area",
    "disc_polygon_moments",
    "disc_union_area",
    "mean_centroid_distance",
    "polygon_second_moment",
]

_CONVEX_RTOL = 1e-9
"""A polygon whose reflex turns are all below this fraction of its squared extent is convex."""

_EMPTY_RTOL = 1e-12
"""Cells smaller than this fraction of the region's area have no meaningful centroid."""


@dataclass(frozen=True, eq=False)
class Region:
    """A convex polygonal region of the plane.

    Attributes:
        vertices: Shape ``(k, 2)``, ``k >= 3``, counter-clockwise, metres.
        box: ``(xmin, ymin, xmax, ymax)`` when the region is that axis-aligned rectangle,
            else ``None``.
    """

    vertices: NDArray[np.float64]
    box: tuple[float, float, float, float] | None = None

    @property
    def area(self) -> float:
        """Area in m²."""
        return _signed_area(self.vertices)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """Bounding box ``(xmin, ymin, xmax, ymax)`` in metres."""
        lo, hi = self.vertices.min(axis=0), self.vertices.max(axis=0)
        return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])

    def contains(self, points: ArrayLike, atol: float = 0.0) -> NDArray[np.bool_]:
        """Which points lie in the closed region grown by ``atol`` metres."""
        normals, offsets = _half_planes(self.vertices)
        length = np.hypot(normals[:, 0], normals[:, 1])
        # Unit normals turn the edge values into distances, comparable with atol.
        values = (as_points(points) @ normals.T - offsets) / length
        return (values <= atol).all(axis=1)


def _edge_values(vertices: NDArray[np.float64], points: NDArray[np.float64]) -> NDArray[np.float64]:
    """``(m, k)``: positive where point ``m`` is strictly outside edge ``k`` of a CCW polygon."""
    normals, offsets = _half_planes(vertices)
    return points @ normals.T - offsets


def _half_planes(
    vertices: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Outward normals and offsets of a CCW polygon: inside is ``normal·x <= offset``."""
    edge = np.roll(vertices, -1, axis=0) - vertices
    normals = np.column_stack([edge[:, 1], -edge[:, 0]])
    return normals, np.einsum("ij,ij->i", normals, vertices)


def as_region(region: ArrayLike | Region) -> Region:
    """Validate a region given as a box or as the vertices of a convex polygon.

    Args:
        region: A :class:`Region`, a box ``(xmin, ymin, xmax, ymax)``, or the vertices
            ``[[x, y], ...]`` of a convex polygon in either orientation (repeated consecutive
            vertices and collinear vertices are allowed).

    Returns:
        The region, counter-clockwise; a polygon that is an axis-aligned rectangle gets its box.

    Raises:
        GeometryError: If the box is malformed, or the polygon has non-finite coordinates, fewer
            than three distinct vertices, no area, or is not convex.
    """
    if isinstance(region, Region):
        return region
    arr = np.asarray(region, dtype=object)
    if arr.ndim == 1 and arr.shape == (4,):
        box = _as_bbox(region)
        xmin, ymin, xmax, ymax = box
        square = [[xmin, ymin], [xmax, ymin], [xmax, ymax], [xmin, ymax]]
        return Region(np.array(square, dtype=np.float64), box)
    v = as_points(region)
    if len(v) > 1:
        v = v[np.any(v != np.roll(v, -1, axis=0), axis=1)]
    if len(v) < 3:
        raise GeometryError(f"a region polygon needs at least 3 distinct vertices, got {len(v)}")
    area = _signed_area(v)
    extent = float(np.ptp(v, axis=0).max())
    if abs(area) <= 1e-12 * extent * extent:
        raise GeometryError("the region polygon has no area (its vertices are collinear)")
    if area < 0:
        v = v[::-1]
    edge = np.roll(v, -1, axis=0) - v
    turn = edge[:, 0] * np.roll(edge[:, 1], -1) - edge[:, 1] * np.roll(edge[:, 0], -1)
    if (turn < -_CONVEX_RTOL * extent * extent).any():
        corner = v[(int(np.argmin(turn)) + 1) % len(v)]
        raise GeometryError(
            f"the region polygon is not convex (reflex turn at [{corner[0]:g}, {corner[1]:g}])"
        )
    # Left turns everywhere still allow a star that winds twice; a convex polygon turns once.
    winding = np.arctan2(turn, (edge * np.roll(edge, -1, axis=0)).sum(axis=1)).sum() / (2 * np.pi)
    if round(winding) != 1:
        raise GeometryError(f"the region polygon is not convex (it winds {winding:.0f} times)")
    v = np.ascontiguousarray(v)
    lo, hi = v.min(axis=0), v.max(axis=0)
    on_box = ((v == lo) | (v == hi)).any(axis=1).all()
    is_box = on_box and np.isclose(abs(area), np.prod(hi - lo), rtol=1e-12, atol=0) and len(v) >= 4
    if is_box:
        return as_region((lo[0], lo[1], hi[0], hi[1]))
    return Region(v)


class _Cells(NamedTuple):
    """Cells of the distinct robot positions, flattened for vectorised sums.

    ``sites[g]`` is the position of group ``g`` of coincident robots, ``first[g]`` its robot of
    smallest index, ``group[i]`` the group of robot ``i``; ``cells[g]`` its cell in the region
    (CCW, possibly empty). The flat arrays hold every cell's vertices relative to its site:
    ``w`` the vertices, ``wn`` their successors in the same cell, ``owner`` the group of each
    row.
    """

    sites: NDArray[np.float64]
    first: NDArray[np.int64]
    group: NDArray[np.int64]
    cells: list[NDArray[np.float64]]
    w: NDArray[np.float64]
    wn: NDArray[np.float64]
    owner: NDArray[np.int64]


def _clip_to(cell: NDArray[np.float64], region: Region) -> NDArray[np.float64]:
    """Clip a convex polygon to the region."""
    normals, offsets = _half_planes(region.vertices)
    for normal, offset in zip(normals, offsets, strict=True):
        if len(cell) == 0:
            break
        cell = _clip(cell, normal, offset)
    return cell


def _may_own(points: NDArray[np.float64], reg: Region) -> NDArray[np.bool_]:
    """Which points can own part of the region (a superset of those that do).

    Every point of the region is within ``U = min_i max_v ‖v − p_i‖`` of some robot (a convex
    region's farthest point from a robot is a vertex), so a robot farther than ``U`` from the
    region owns none of it; its largest signed distance to the region's edge lines is a lower
    bound on its distance. Leaving such robots out keeps the box of the Voronoi computation,
    and with it the rounding, on the scale of the region when a few robots are far away.
    """
    if len(points) == 0:
        return np.zeros(0, dtype=bool)
    v = reg.vertices
    reach = np.hypot(points[:, None, 0] - v[:, 0], points[:, None, 1] - v[:, 1]).max(axis=1).min()
    normals, offsets = _half_planes(v)
    gap = ((points @ normals.T - offsets) / np.hypot(normals[:, 0], normals[:, 1])).max(axis=1)
    # The margin only guards the comparison against rounding; a robot it admits owns nothing.
    return gap <= reach * (1 + 1e-9)


def _region_cells(points: ArrayLike, region: ArrayLike | Region) -> tuple[_Cells, Region]:
    """Voronoi cells of the distinct positions, bounded by the region, flattened."""
    pts = as_points(points)
    reg = as_region(region)
    may_own = _may_own(pts, reg)
    xmin, ymin, xmax, ymax = reg.bounds
    if may_own.any():
        # Voronoi cells need a box holding every robot that matters; the region then cuts them.
        near = pts[may_own]
        xmin, ymin = min(xmin, near[:, 0].min()), min(ymin, near[:, 1].min())
        xmax, ymax = max(xmax, near[:, 0].max()), max(ymax, near[:, 1].max())
    box = (float(xmin), float(ymin), float(xmax), float(ymax))
    if len(pts) == 0:
        first, group = np.zeros(0, np.int64), np.zeros(0, np.int64)
    else:
        # The same translation voronoi_cells applies, so that its coincidences are ours.
        first, group = _coincidence_groups(pts - _box_frame(box)[0])
    sites = pts[first]
    owners = np.flatnonzero(may_own[first])
    cells = [np.empty((0, 2), dtype=np.float64) for _ in range(len(sites))]
    for g, cell in zip(owners, voronoi_cells(sites[owners], box), strict=True):
        cells[g] = cell
    if box != reg.box:
        # Only the cells that stick out of the region need clipping.
        sizes = [len(c) for c in cells]
        flat = np.concatenate(cells) if cells else np.zeros((0, 2))
        out = (_edge_values(reg.vertices, flat) > 0).any(axis=1)
        sticks_out = np.bincount(np.repeat(np.arange(len(cells)), sizes)[out], minlength=len(cells))
        cells = [_clip_to(c, reg) if s else c for c, s in zip(cells, sticks_out, strict=True)]
    sizes = np.fromiter(map(len, cells), dtype=np.int64, count=len(cells))
    owner = np.repeat(np.arange(len(cells), dtype=np.int64), sizes)
    w = (np.concatenate(cells) if len(owner) else np.zeros((0, 2))) - sites[owner]
    starts = np.concatenate([[0], np.cumsum(sizes)])
    here = np.arange(len(owner))
    nxt = np.where(here + 1 == starts[owner + 1], starts[owner], here + 1)
    return _Cells(sites, first, group, cells, w, w[nxt], owner), reg


def bounded_voronoi_cells(points: ArrayLike, region: ArrayLike | Region) -> list[NDArray]:
    """Voronoi cell of every robot within a convex region.

    Args:
        points: Shape ``(n, 2)``, metres; robots may lie outside the region.
        region: A box ``(xmin, ymin, xmax, ymax)`` or a convex polygon (see :func:`as_region`).

    Returns:
        ``n`` arrays of shape ``(k, 2)``, each cell's vertices counter-clockwise. Cells
        partition the region. Of coincident robots the first gets the cell and the others an
        empty ``(0, 2)`` array; a robot whose cell misses the region also gets an empty one.

    Raises:
        GeometryError: If ``points`` or ``region`` is malformed.
    """
    cells, _ = _region_cells(points, region)
    out = [np.empty((0, 2), dtype=np.float64) for _ in range(len(cells.group))]
    for index, cell in zip(cells.first, cells.cells, strict=True):
        if len(cell) >= 3:
            out[int(index)] = cell
    return out


class _Moments(NamedTuple):
    """Per-cell sums over a :class:`_Cells`, all relative to the cell's site."""

    area: NDArray[np.float64]
    """Area of each cell, m²."""
    offset: NDArray[np.float64]
    """Centroid minus site, (g, 2), metres; NaN for cells without area."""
    second: NDArray[np.float64]
    """``∫_cell ‖q − site‖² dq``, m⁴."""


def _moments(cells: _Cells, region_area: float) -> _Moments:
    """Areas, centroids and polar second moments of every cell, by Green's theorem."""
    g = len(cells.sites)
    w, wn, owner = cells.w, cells.wn, cells.owner
    cross = w[:, 0] * wn[:, 1] - wn[:, 0] * w[:, 1]
    area2 = np.bincount(owner, weights=cross, minlength=g)
    first = np.column_stack(
        [np.bincount(owner, weights=(w[:, k] + wn[:, k]) * cross, minlength=g) for k in (0, 1)]
    )
    quad = (
        np.einsum("ij,ij->i", w, w) + np.einsum("ij,ij->i", w, wn) + np.einsum("ij,ij->i", wn, wn)
    )
    second = np.bincount(owner, weights=cross * quad, minlength=g) / 12.0
    solid = area2 > 2.0 * _EMPTY_RTOL * region_area
    offset = np.full((g, 2), np.nan)
    offset[solid] = first[solid] / (3.0 * area2[solid, None])
    return _Moments(0.5 * area2, offset, second)


def _sector_angle(u: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
    """Signed angle from ``u`` to ``v``, row by row (0 where either is zero)."""
    return np.arctan2(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0], np.einsum("ij,ij->i", u, v))


def _disc_edge_split(
    a: NDArray[np.float64], b: NDArray[np.float64], radius: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Where each edge ``a → b`` enters (``p1``) and leaves (``p2``) ``disc(0, radius)``.

    The edge splits into ``a → p1`` and ``p2 → b`` outside the circle (each subtending a
    circular sector of the disc) and ``p1 → p2`` inside it (a triangle with the centre). An
    edge whose line misses the circle has ``p1 = p2 = a``, leaving one sector ``a → b``.
    """
    d = b - a
    qa = np.einsum("ij,ij->i", d, d)
    qb = np.einsum("ij,ij->i", a, d)
    qc = np.einsum("ij,ij->i", a, a) - radius * radius
    disc = qb * qb - qa * qc
    meets = (disc > 0) & (qa > 0)
    root = np.sqrt(np.where(meets, disc, 0.0))
    safe = np.where(qa > 0, qa, 1.0)
    t1 = np.where(meets, np.clip((-qb - root) / safe, 0.0, 1.0), 0.0)
    t2 = np.where(meets, np.clip((-qb + root) / safe, 0.0, 1.0), 0.0)
    # Clamped ends are taken as the vertices themselves: a + 1·(b − a) is b only up to rounding,
    # and near the centre a rounding-sized gap subtends a large, spurious sector angle.
    p1 = np.where((t1 > 0)[:, None], a + t1[:, None] * d, a)
    p2 = np.where((t2 < 1)[:, None], a + t2[:, None] * d, b)
    return p1, p2


def _disc_edge_areas(
    a: NDArray[np.float64], b: NDArray[np.float64], radius: float
) -> NDArray[np.float64]:
    """Signed area of ``triangle(0, a, b) ∩ disc(0, radius)`` for each row."""
    p1, p2 = _disc_edge_split(a, b, radius)
    triangle = 0.5 * (p1[:, 0] * p2[:, 1] - p1[:, 1] * p2[:, 0])
    sectors = 0.5 * radius * radius * (_sector_angle(a, p1) + _sector_angle(p2, b))
    return triangle + sectors


def _unit(v: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rows scaled to unit length; zero rows stay zero."""
    norm = np.hypot(v[:, 0], v[:, 1])
    return v / np.where(norm > 0, norm, 1.0)[:, None]


def _sector_moment(u: NDArray[np.float64], v: NDArray[np.float64], radius: float):
    """First moment ``∫ q dq`` of the signed sector of ``disc(0, radius)`` from ``u`` to ``v``.

    For the sector from angle α to β it is ``(r³/3) (sin β − sin α, cos α − cos β)``, which
    needs only the directions of ``u`` and ``v``; equal rows give zero.
    """
    du, dv = _unit(u), _unit(v)
    return (radius**3 / 3.0) * np.column_stack([dv[:, 1] - du[:, 1], du[:, 0] - dv[:, 0]])


def disc_polygon_moments(
    vertices: ArrayLike, centre: ArrayLike, radius: float
) -> tuple[float, NDArray[np.float64]]:
    """Exact area and centroid of a disc intersected with a convex (or any simple) polygon.

    Each edge seen from the centre contributes its triangle inside the circle and its circular
    sectors outside it (as for :func:`disc_polygon_area`); a triangle ``(0, p, q)`` has first
    moment ``area · (p + q) / 3``, a sector the closed form of :func:`_sector_moment`.

    Args:
        vertices: Shape ``(k, 2)``, in either orientation.
        centre: The disc's centre, shape ``(2,)``.
        radius: The disc's radius, ``>= 0`` (``inf``: the polygon itself).

    Returns:
        ``(area, centroid)``: the area in the squared unit of the coordinates and the centroid,
        shape ``(2,)``; the centroid is NaN when the area is 0.

    Raises:
        GeometryError: If an input is malformed or the radius is negative or NaN.
    """
    v = as_points(vertices)
    r = float(radius)
    if not r >= 0:
        raise GeometryError(f"the disc radius must be >= 0, got {radius}")
    c = as_points(np.asarray(centre, dtype=np.float64).reshape(1, 2))[0]
    nan = np.full(2, np.nan)
    if len(v) < 3 or r == 0:
        return 0.0, nan
    w = v - c
    wn = np.roll(w, -1, axis=0)
    if math.isinf(r) or np.einsum("ij,ij->i", w, w).max() <= r * r:
        # The disc holds the whole (convex) polygon: the intersection is the polygon.
        cross = w[:, 0] * wn[:, 1] - wn[:, 0] * w[:, 1]
        area, first = 0.5 * cross.sum(), ((w + wn) * cross[:, None]).sum(axis=0) / 6.0
    else:
        p1, p2 = _disc_edge_split(w, wn, r)
        triangle = 0.5 * (p1[:, 0] * p2[:, 1] - p1[:, 1] * p2[:, 0])
        sectors = 0.5 * r * r * (_sector_angle(w, p1) + _sector_angle(p2, wn))
        area = float((triangle + sectors).sum())
        first = (triangle[:, None] * (p1 + p2)).sum(axis=0) / 3.0
        first = first + (_sector_moment(w, p1, r) + _sector_moment(p2, wn, r)).sum(axis=0)
    area = float(area)
    if area == 0.0:
        return 0.0, nan
    # The signs of area and moment both follow the orientation, so their ratio does not.
    return abs(area), c + first / area


def _check_radius(radius: float) -> float:
    r = float(radius)
    if not (np.isfinite(r) and r >= 0):
        raise GeometryError(f"the sensing radius must be finite and >= 0, got {radius}")
    return r


def disc_polygon_area(vertices: ArrayLike, centre: ArrayLike, radius: float) -> float:
    """Exact area of a disc intersected with a convex (or any simple) polygon.

    Args:
        vertices: Shape ``(k, 2)``, in either orientation.
        centre: The disc's centre, shape ``(2,)``.
        radius: The disc's radius, ``>= 0``.

    Returns:
        The area, in the squared unit of the coordinates.

    Raises:
        GeometryError: If an input is malformed or the radius is negative or not finite.
    """
    v = as_points(vertices)
    r = _check_radius(radius)
    c = as_points(np.asarray(centre, dtype=np.float64).reshape(1, 2))[0]
    if len(v) < 3:
        return 0.0
    w = v - c
    return abs(float(_disc_edge_areas(w, np.roll(w, -1, axis=0), r).sum()))


def polygon_second_moment(vertices: ArrayLike, about: ArrayLike) -> float:
    """Polar second moment ``∫_P ‖q − about‖² dq`` of a simple polygon, exactly.

    Args:
        vertices: Shape ``(k, 2)``, in either orientation.
        about: The reference point, shape ``(2,)``.

    Returns:
        The non-negative moment, in the fourth power of the coordinates' unit; 0 for fewer than
        three vertices.

    Raises:
        GeometryError: If an input is malformed.
    """
    v = as_points(vertices)
    p = as_points(np.asarray(about, dtype=np.float64).reshape(1, 2))[0]
    if len(v) < 3:
        return 0.0
    w = v - p
    wn = np.roll(w, -1, axis=0)
    cross = w[:, 0] * wn[:, 1] - wn[:, 0] * w[:, 1]
    quad = (w * w).sum(axis=1) + (w * wn).sum(axis=1) + (wn * wn).sum(axis=1)
    return abs(float((cross * quad).sum()) / 12.0)


class Coverage(NamedTuple):
    """Coverage figures of one configuration (see the module docstring)."""

    coverage_area: float
    """Area of the region covered by at least one sensing disc, m²."""
    hull_area: float
    """Area of the convex hull of the robots, m² (not cut by the region)."""
    cvt_energy: float
    """``H = Σ_i ∫_{V_i} ‖q − p_i‖² dq``, m⁴; NaN without robots."""
    mean_centroid_distance: float
    """Mean distance of the robots to their cells' centroids, metres; NaN if no robot has a
    cell of positive area in the region."""


def cell_centroids(points: ArrayLike, region: ArrayLike | Region) -> NDArray[np.float64]:
    """Centroid of every robot's Voronoi cell within the region.

    Args:
        points: Shape ``(n, 2)``, metres.
        region: A box or convex polygon (see :func:`as_region`).

    Returns:
        Shape ``(n, 2)``; coincident robots share their cell's centroid, and a robot whose cell
        has no area in the region gets NaN.

    Raises:
        GeometryError: If an input is malformed.
    """
    cells, reg = _region_cells(points, region)
    moments = _moments(cells, reg.area)
    return (cells.sites + moments.offset)[cells.group]


def _mean_distance(cells: _Cells, moments: _Moments) -> float:
    # Coincident robots stand at their group's site, so they share its distance.
    offset = moments.offset[cells.group]
    dist = np.hypot(offset[:, 0], offset[:, 1])
    dist = dist[np.isfinite(dist)]
    return float(dist.mean()) if len(dist) else float("nan")


def cvt_energy(points: ArrayLike, region: ArrayLike | Region) -> float:
    """Centroidal-Voronoi energy ``H = Σ_i ∫_{V_i} ‖q − p_i‖² dq`` in the region.

    Args:
        points: Shape ``(n, 2)``, metres.
        region: A box or convex polygon (see :func:`as_region`).

    Returns:
        H in m⁴; NaN for no robots.

    Raises:
        GeometryError: If an input is malformed.
    """
    cells, reg = _region_cells(points, region)
    if len(cells.sites) == 0:
        return float("nan")
    return float(_moments(cells, reg.area).second.sum())


def network_region(points: ArrayLike, pad: float, sides: int = 64) -> Region:
    """The region a network covers: its convex hull grown by ``pad`` metres.

    With ``pad`` half the spacing of the robots (``c / 2``), the outer robots' cells reach
    as far beyond them as the inner ones do between them, so a relaxed lattice is close to
    centroidal; a fixed box would give the outer cells whatever space is left.

    Args:
        points: Shape ``(n, 2)``, metres, at least one.
        pad: Growth in metres, > 0.
        sides: Each robot's disc of radius ``pad`` is taken as a regular polygon with this
            many sides circumscribing it. Default 64.

    Returns:
        A convex region.
    """
    pts = as_points(points)
    angle = np.pi * (2 * np.arange(sides) + 1) / sides
    # Circumscribed: the polygon's inscribed circle has radius pad.
    ring = pad / np.cos(np.pi / sides) * np.column_stack([np.cos(angle), np.sin(angle)])
    grown = (pts[:, None, :] + ring[None]).reshape(-1, 2)
    from scipy.spatial import ConvexHull

    return as_region(grown[ConvexHull(grown).vertices])


def mean_centroid_distance(points: ArrayLike, region: ArrayLike | Region) -> float:
    """Mean distance of the robots to the centroids of their Voronoi cells in the region.

    Args:
        points: Shape ``(n, 2)``, metres.
        region: A box or convex polygon (see :func:`as_region`).

    Returns:
        Metres, over the robots whose cell has positive area in the region (coincident robots
        share one); NaN if there is none.

    Raises:
        GeometryError: If an input is malformed.
    """
    cells, reg = _region_cells(points, region)
    return _mean_distance(cells, _moments(cells, reg.area))


def _union_area(cells: _Cells, radius: float) -> float:
    if len(cells.owner) == 0 or radius == 0:
        return 0.0
    pieces = np.bincount(
        cells.owner, weights=_disc_edge_areas(cells.w, cells.wn, radius), minlength=len(cells.sites)
    )
    # Cells are counter-clockwise, so every piece is non-negative up to rounding.
    return float(np.maximum(pieces, 0.0).sum())


def disc_union_area(points: ArrayLike, radius: float, region: ArrayLike | Region) -> float:
    """Exact area of the region covered by the union of discs of one radius.

    Args:
        points: Disc centres, shape ``(n, 2)``, metres.
        radius: Common radius in metres, ``>= 0``.
        region: A box or convex polygon (see :func:`as_region`).

    Returns:
        The covered area in m² (rounding error only, about 1e-12 relative).

    Raises:
        GeometryError: If an input is malformed or the radius is negative or not finite.
    """
    r = _check_radius(radius)
    cells, _ = _region_cells(points, region)
    return _union_area(cells, r)


def _chain_hull_area(points: NDArray[np.float64]) -> float:
    """Hull area by Andrew's monotone chain in exact rational arithmetic.

    For sets too thin for Qhull, e.g. a robot that has flown off far beyond the others, where
    floating-point turns seen from the far robot cancel catastrophically. Slow (Python
    fractions), so only the fallback.
    """
    p = np.unique(points, axis=0)
    if len(p) < 3:
        return 0.0
    rows = [(Fraction(x), Fraction(y)) for x, y in p.tolist()]

    def chain(seq: list[tuple[Fraction, Fraction]]) -> list[tuple[Fraction, Fraction]]:
        out: list[tuple[Fraction, Fraction]] = []
        for x, y in seq:
            while len(out) >= 2:
                (ax, ay), (bx, by) = out[-2], out[-1]
                if (bx - ax) * (y - ay) - (by - ay) * (x - ax) > 0:
                    break
                out.pop()
            out.append((x, y))
        return out

    hull = chain(rows)[:-1] + chain(rows[::-1])[:-1]
    twice = sum(
        (ax * by - bx * ay for (ax, ay), (bx, by) in zip(hull, hull[1:] + hull[:1], strict=True)),
        Fraction(0),
    )
    return float(abs(twice) / 2)


def convex_hull_area(points: ArrayLike) -> float:
    """Area of the convex hull of the points.

    Args:
        points: Shape ``(n, 2)``.

    Returns:
        The area; 0.0 for fewer than three points or collinear (or coincident) ones.

    Raises:
        GeometryError: If ``points`` is malformed.
    """
    pts = as_points(points)
    if len(pts) < 3:
        return 0.0
    centred = pts - pts.mean(axis=0)
    sv = np.linalg.svd(centred, compute_uv=False)
    if sv[0] == 0:
        return 0.0
    # Below COLLINEAR_RTOL Qhull fails or errs, as in the Delaunay triangulation.
    if not sv[1] > COLLINEAR_RTOL * sv[0]:
        return _chain_hull_area(pts)
    try:
        # In 2-D Qhull's "volume" is the area (and "area" the perimeter).
        return float(ConvexHull(centred).volume)
    except QhullError:
        return _chain_hull_area(pts)


def coverage(points: ArrayLike, region: ArrayLike | Region, sensing_radius: float) -> Coverage:
    """Every coverage figure of one configuration, from a single Voronoi computation.

    Args:
        points: Robot positions, shape ``(n, 2)``, metres.
        region: A box or convex polygon (see :func:`as_region`).
        sensing_radius: Radius of each robot's sensing disc in metres, ``>= 0``.

    Returns:
        The :class:`Coverage` figures.

    Raises:
        GeometryError: If an input is malformed or the radius is negative or not finite.
    """
    r = _check_radius(sensing_radius)
    cells, reg = _region_cells(points, region)
    moments = _moments(cells, reg.area)
    return Coverage(
        coverage_area=_union_area(cells, r),
        hull_area=convex_hull_area(cells.sites),
        cvt_energy=float(moments.second.sum()) if len(cells.sites) else float("nan"),
        mean_centroid_distance=_mean_distance(cells, moments),
    )
