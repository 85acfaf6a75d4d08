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

Robots coinciding with ``p`` have no bisector and are ignored. Only robots within ``2r`` can
cut ``V``, so the cell ∩ disc of radius ``R_radio / 2`` is exact from the robots heard within
the radio range ``R_radio``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from asyncmsn.geometry.coverage import Region, as_region, disc_polygon_moments
from asyncmsn.geometry.delaunay import GeometryError, as_points
from asyncmsn.geometry.voronoi import _cell_by_halfplanes

__all__ = ["local_cell", "local_cell_centroid"]


def _start_polygon(p: NDArray[np.float64], region: Region | None, radius: float):
    if region is not None:
        return region.vertices
    if math.isinf(radius):
        raise GeometryError("a cell needs a region or a finite radius to be bounded")
    x, y = p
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
    start = _start_polygon(p, reg, r)
    if len(q) == 0:
        return np.array(start, dtype=np.float64)
    # Robots farther than 2r have bisectors outside the disc: they cannot cut its cell.
    if math.isfinite(r):
        gap = q - p
        q = q[np.einsum("ij,ij->i", gap, gap) < 4.0 * r * r]
    return _cell_by_halfplanes(0, np.vstack([p, q]), start)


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
    poly = local_cell(own, others, region, radius)
    return disc_polygon_moments(poly, own, radius)
