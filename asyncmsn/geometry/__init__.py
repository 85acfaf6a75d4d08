"""Planar geometry of robot positions: Delaunay and Gabriel graphs, clipped Voronoi cells.

Every function takes positions as an ``(n, 2)`` array-like, validates it with :func:`as_points`
(raising :class:`GeometryError` on malformed input) and never raises on degenerate but finite
configurations: coincident, collinear or co-circular robots are all handled.
"""

from asyncmsn.geometry.delaunay import (
    COLLINEAR_RTOL,
    GeometryError,
    as_points,
    delaunay_edges,
    delaunay_triangles,
    local_delaunay_mask,
)
from asyncmsn.geometry.gabriel import GABRIEL_RTOL, gabriel_edges, gabriel_mask
from asyncmsn.geometry.voronoi import polygon_area, polygon_centroid, voronoi_cells

__all__ = [
    "COLLINEAR_RTOL",
    "GABRIEL_RTOL",
    "GeometryError",
    "as_points",
    "delaunay_edges",
    "delaunay_triangles",
    "gabriel_edges",
    "gabriel_mask",
    "local_delaunay_mask",
    "polygon_area",
    "polygon_centroid",
    "voronoi_cells",
]
