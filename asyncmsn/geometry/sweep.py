"""The area swept by discs: an occupancy raster of a union of discs and capsules.

A capsule is the set of points within ``r`` of a segment ``ab`` (a disc when ``a = b``): the
region a disc of radius ``r`` sweeps moving straight from ``a`` to ``b``. The raster is a
square grid of cell ``h`` aligned on the origin (cell ``(i, j)`` is
``[i h, (i + 1) h) × [j h, (j + 1) h)``); a cell is set once its centre lies in some capsule,
and the area is the number of set cells times ``h²``. Cells live in square tiles allocated
on first touch, so memory grows with the area swept (one byte per cell), not with its
bounding box.

**Error bound.** Let ``U`` be the union of the capsules, with boundary of total length ``P``
made of ``m`` closed curves. A point that is in ``U`` but in an unset cell (or the reverse)
is at most the half-diagonal ``h/√2`` from that cell's centre, which lies on the other side,
so it is within ``h/√2`` of ``∂U``. The set of points within ``w`` of a curve of length ``ℓ``
has area at most ``2 w ℓ + π w²`` (a disc swept along it adds at most ``2w`` of new area per
unit length), hence

    |raster area − area(U)| ≤ √2 h P + m π h² / 2.

This is a worst case (every boundary cell wrong in the same direction); over random grid
offsets the raster is unbiased (the expected number of lattice points in a translated set is
its area over ``h²``) and errors are far smaller: for a 10 m disc at ``h = 0.1`` m, RMS
0.07 m² and at most 0.15 m² over 200 random centres, against a bound of 8.9 m².

**Cost.** A sample of n capsules of radius r costs about ``n (2r/h)²`` distance tests in one
compiled loop per touched tile: 0.2 ms at n = 7, 0.8 ms at 50 and 15 ms at 1000 robots
(r = 30 m, h = 0.5 m, robots 1 m apart between samples).
"""

from __future__ import annotations

import math

import numpy as np

from asyncmsn.jit import njit

TILE = 128
"""Cells per side of a tile (one byte per cell: 16 KiB a tile)."""


def raster_error_bound(cell: float, perimeter: float, curves: int = 1) -> float:
    """``√2 h P + m π h² / 2``: the worst-case raster error for a set with that boundary, m².

    Args:
        cell: Cell size h in metres.
        perimeter: Total length P of the set's boundary in metres.
        curves: Number m of closed curves the boundary consists of. Default 1.
    """
    return math.sqrt(2.0) * cell * perimeter + curves * math.pi * cell**2 / 2.0


def capsule_cell_bounds(
    starts: np.ndarray, ends: np.ndarray, cell: float, radius: float
) -> np.ndarray:
    """Inclusive cell-index bounding boxes of capsules, rows ``(i0, i1, j0, j1)``, int64."""
    lo = np.minimum(starts, ends) - radius
    hi = np.maximum(starts, ends) + radius
    columns = [lo[:, 0], hi[:, 0], lo[:, 1], hi[:, 1]]
    return np.column_stack([np.floor(v / cell) for v in columns]).astype(np.int64)


@njit(cache=True)
def paint_tile(tile, i0, j0, cell, radius, starts, ends, bounds):  # pragma: no cover - compiled
    """Set the cells of one tile whose centres lie within ``radius`` of some segment.

    The numpy twin is :func:`paint_tile_numpy` (same operations in the same order).

    Args:
        tile: Occupancy of the tile's cells, uint8 (T, T), indexed ``[i - i0, j - j0]``.
        i0: Global x index of the tile's first column.
        j0: Global y index of the tile's first row.
        cell: Cell size in metres.
        radius: Capsule radius in metres.
        starts: Segment starts, (m, 2), metres.
        ends: Segment ends, (m, 2), metres.
        bounds: Each capsule's ``capsule_cell_bounds`` row.

    Returns:
        How many cells were newly set.
    """
    size = tile.shape[0]
    r2 = radius * radius
    new = 0
    for s in range(starts.shape[0]):
        lo_i = max(bounds[s, 0] - i0, 0)
        hi_i = min(bounds[s, 1] - i0, size - 1)
        lo_j = max(bounds[s, 2] - j0, 0)
        hi_j = min(bounds[s, 3] - j0, size - 1)
        if lo_i > hi_i or lo_j > hi_j:
            continue
        ax, ay = starts[s, 0], starts[s, 1]
        dx, dy = ends[s, 0] - ax, ends[s, 1] - ay
        length2 = dx * dx + dy * dy
        for a in range(lo_i, hi_i + 1):
            px = (i0 + a + 0.5) * cell - ax
            for b in range(lo_j, hi_j + 1):
                if tile[a, b]:
                    continue
                py = (j0 + b + 0.5) * cell - ay
                t = 0.0
                if length2 > 0.0:
                    t = min(max((px * dx + py * dy) / length2, 0.0), 1.0)
                ex, ey = px - t * dx, py - t * dy
                if ex * ex + ey * ey <= r2:
                    tile[a, b] = 1
                    new += 1
    return new


def paint_tile_numpy(tile, i0, j0, cell, radius, starts, ends, bounds) -> int:
    """:func:`paint_tile` in plain numpy (the reference the compiled kernel is tested on)."""
    size = tile.shape[0]
    before = int(tile.sum())
    a = np.arange(size)
    px_all = (i0 + a + 0.5) * cell
    py_all = (j0 + a + 0.5) * cell
    for s in range(len(starts)):
        lo_i, hi_i = max(bounds[s, 0] - i0, 0), min(bounds[s, 1] - i0, size - 1)
        lo_j, hi_j = max(bounds[s, 2] - j0, 0), min(bounds[s, 3] - j0, size - 1)
        if lo_i > hi_i or lo_j > hi_j:
            continue
        ax, ay = starts[s]
        dx, dy = ends[s, 0] - ax, ends[s, 1] - ay
        length2 = dx * dx + dy * dy
        px = (px_all[lo_i : hi_i + 1] - ax)[:, None]
        py = (py_all[lo_j : hi_j + 1] - ay)[None, :]
        t = np.zeros(np.broadcast_shapes(px.shape, py.shape))
        if length2 > 0.0:
            t = np.minimum(np.maximum((px * dx + py * dy) / length2, 0.0), 1.0)
        ex, ey = px - t * dx, py - t * dy
        inside = ex * ex + ey * ey <= radius * radius
        tile[lo_i : hi_i + 1, lo_j : hi_j + 1] |= inside.astype(np.uint8)
    return int(tile.sum()) - before


class SweptRaster:
    """The union of every capsule painted so far, rasterised.

    Args:
        cell: Cell size h in metres, > 0.
        radius: Radius r of the discs in metres, > 0.
    """

    def __init__(self, cell: float, radius: float):
        if not (cell > 0 and radius > 0):
            raise ValueError("cell and radius must be > 0")
        self.cell, self.radius = float(cell), float(radius)
        self.tiles: dict[tuple[int, int], np.ndarray] = {}
        """Allocated tiles by tile index ``(tx, ty)``, uint8 (TILE, TILE) each."""
        self.cells = 0
        """Cells set so far."""

    @property
    def area(self) -> float:
        """Area of the set cells, m²."""
        return self.cells * self.cell**2

    def paint(self, starts: np.ndarray, ends: np.ndarray) -> int:
        """Add the capsules from ``starts[k]`` to ``ends[k]`` (both (m, 2), metres).

        Returns:
            How many cells were newly set.
        """
        starts = np.ascontiguousarray(starts, dtype=float).reshape(-1, 2)
        ends = np.ascontiguousarray(ends, dtype=float).reshape(-1, 2)
        if len(starts) == 0:
            return 0
        bounds = capsule_cell_bounds(starts, ends, self.cell, self.radius)
        touched = set()
        for k, (tx0, tx1, ty0, ty1) in enumerate((bounds // TILE).tolist()):
            if (tx1 - tx0) * (ty1 - ty0) <= 1:  # the usual short capsule: up to 2 × 2 tiles
                touched.update((tx, ty) for tx in range(tx0, tx1 + 1) for ty in range(ty0, ty1 + 1))
            else:
                touched.update(self._tiles_near(starts[k], ends[k], (tx0, tx1, ty0, ty1)))
        new = 0
        for key in sorted(touched):
            tile = self.tiles.get(key)
            fresh = tile is None
            if fresh:
                tile = np.zeros((TILE, TILE), dtype=np.uint8)
            i0, j0 = key[0] * TILE, key[1] * TILE
            painted = paint_tile(tile, i0, j0, self.cell, self.radius, starts, ends, bounds)
            if fresh and painted:  # tiles the capsules only graze are not kept
                self.tiles[key] = tile
            new += painted
        self.cells += new
        return new

    def _tiles_near(self, a: np.ndarray, b: np.ndarray, tile_box: tuple[int, ...]) -> list:
        """Tiles of ``tile_box`` that a long capsule from ``a`` to ``b`` may reach."""
        tx0, tx1, ty0, ty1 = tile_box
        side = TILE * self.cell
        tx, ty = np.meshgrid(np.arange(tx0, tx1 + 1), np.arange(ty0, ty1 + 1), indexing="ij")
        centres = np.column_stack([tx.ravel(), ty.ravel()]) * side + side / 2
        d = b - a
        t = np.clip((centres - a) @ d / max(float(d @ d), 1e-300), 0.0, 1.0)
        gap = np.hypot(*(centres - a - t[:, None] * d).T)
        near = gap <= self.radius + side / math.sqrt(2.0)
        return list(zip(tx.ravel()[near].tolist(), ty.ravel()[near].tolist(), strict=True))
