"""The world: an arena and solid obstacles, as walls robots sense and cannot pass.

Every obstacle is stored as what a point robot can touch: straight walls (segments) and
discs. The arena's edges are walls whose free side is the inside; a polygon's edges are
walls whose free side is the outside; a lone segment is free on both sides. Obstacles are
numbered arena edges first, then the config's ``obstacles`` in order; a polygon is one
obstacle however many edges it has.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from asyncmsn.config.world_models import (
    DiscObstacle,
    PolygonObstacle,
    SegmentObstacle,
    WorldConfig,
)
from asyncmsn.geometry.delaunay import as_points
from asyncmsn.world import impact
from asyncmsn.world.shapes import (
    arena_polygon,
    check_simple_polygon,
    closest_on_segments,
    cross,
    inside_polygon,
)


@dataclass(frozen=True, eq=False)
class World:
    """Walls and discs, with the obstacle each belongs to.

    Attributes:
        seg_a: Wall starts, (m, 2), metres.
        seg_b: Wall ends, (m, 2), metres.
        seg_side: Free side of each directed wall: +1 left, -1 right, 0 both.
        seg_owner: Obstacle of each wall, (m,), non-decreasing.
        disc_centre: Disc centres, (d, 2), metres.
        disc_radius: Disc radii, (d,), metres.
        disc_owner: Obstacle of each disc, (d,).
        n_obstacles: Number of obstacles (arena edges count one each).
        arena: The arena's corners counter-clockwise, (k, 2), or ``None`` (open space).
        solids: Every polygon obstacle's corners counter-clockwise.
        gap: Distance in metres a robot is kept from a wall it touches (``contact_gap``).
        arena_edges: How many of the obstacle numbers are the arena's edges (they come
            first); ``world.obstacles.N`` is obstacle ``arena_edges + N``. Default 0.
        solid_owner: Obstacle number of each polygon in ``solids``. Default: 0, 1, ...
    """

    seg_a: NDArray[np.float64]
    seg_b: NDArray[np.float64]
    seg_side: NDArray[np.float64]
    seg_owner: NDArray[np.int64]
    disc_centre: NDArray[np.float64]
    disc_radius: NDArray[np.float64]
    disc_owner: NDArray[np.int64]
    n_obstacles: int
    arena: NDArray[np.float64] | None
    solids: tuple[NDArray[np.float64], ...]
    gap: float = 1e-6
    arena_edges: int = 0
    solid_owner: tuple[int, ...] | None = None

    @classmethod
    def from_config(cls, cfg: WorldConfig) -> World:
        """Build the walls of a validated ``world`` section."""
        starts, ends, sides, owners = [], [], [], []
        centres, radii, disc_owners, solids, solid_owners = [], [], [], [], []
        count = 0

        def add_ring(corners: NDArray[np.float64], side: float, one_owner: bool) -> int:
            nonlocal count
            for k in range(len(corners)):
                starts.append(corners[k])
                ends.append(corners[(k + 1) % len(corners)])
                sides.append(side)
                owners.append(count)
                if not one_owner:
                    count += 1
            return count + one_owner

        arena = None
        if cfg.arena is not None:
            arena = arena_polygon(cfg.arena)
            count = add_ring(arena, 1.0, one_owner=False)
        arena_edges = count
        for obstacle in cfg.obstacles:
            if isinstance(obstacle, PolygonObstacle):
                corners = check_simple_polygon(obstacle.vertices)
                solids.append(corners)
                solid_owners.append(count)
                count = add_ring(corners, -1.0, one_owner=True)
            elif isinstance(obstacle, SegmentObstacle):
                starts.append(np.array(obstacle.a, float))
                ends.append(np.array(obstacle.b, float))
                sides.append(0.0)
                owners.append(count)
                count += 1
            elif isinstance(obstacle, DiscObstacle):
                centres.append(obstacle.centre)
                radii.append(obstacle.radius)
                disc_owners.append(count)
                count += 1
        return cls(
            seg_a=np.array(starts, float).reshape(-1, 2),
            seg_b=np.array(ends, float).reshape(-1, 2),
            seg_side=np.array(sides, float),
            seg_owner=np.array(owners, np.int64),
            disc_centre=np.array(centres, float).reshape(-1, 2),
            disc_radius=np.array(radii, float),
            disc_owner=np.array(disc_owners, np.int64),
            n_obstacles=count,
            arena=arena,
            solids=tuple(solids),
            gap=cfg.contact_gap,
            arena_edges=arena_edges,
            solid_owner=tuple(solid_owners),
        )

    # --- sensing ---------------------------------------------------------------------------

    def closest_points(self, points: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Each obstacle's point closest to each of ``points``, and the distance to it.

        Args:
            points: Shape (n, 2), metres, in free space.

        Returns:
            ``(closest, distance)`` of shapes (n, n_obstacles, 2) and (n, n_obstacles).
        """
        pts = as_points(points)
        n = len(pts)
        closest = np.empty((n, self.n_obstacles, 2))
        distance = np.empty((n, self.n_obstacles))
        if len(self.seg_a):
            on_seg, d_seg = closest_on_segments(pts, self.seg_a, self.seg_b)
            owners, first = np.unique(self.seg_owner, return_index=True)
            for owner, lo, hi in zip(owners, first, [*first[1:], len(self.seg_owner)], strict=True):
                pick = lo + np.argmin(d_seg[:, lo:hi], axis=1)
                closest[:, owner] = on_seg[np.arange(n), pick]
                distance[:, owner] = d_seg[np.arange(n), pick]
        if len(self.disc_centre):
            offset = pts[:, None, :] - self.disc_centre[None, :, :]
            from_centre = np.sqrt(np.einsum("ndk,ndk->nd", offset, offset))
            # A robot at a disc's centre cannot be (it is solid); guard the division anyway.
            unit = offset / np.maximum(from_centre, 1e-300)[..., None]
            closest[:, self.disc_owner] = self.disc_centre + self.disc_radius[:, None] * unit
            distance[:, self.disc_owner] = np.abs(from_centre - self.disc_radius)
        return closest, distance

    def sense(self, points: ArrayLike, sensing_range: float) -> list[NDArray[np.float64]]:
        """For each point, the closest points of the obstacles within ``sensing_range`` (m).

        Returns:
            One array of shape (m_i, 2) per point, in obstacle order.
        """
        closest, distance = self.closest_points(points)
        seen = distance <= sensing_range
        return [closest[i, seen[i]] for i in range(len(closest))]

    # --- where robots may be ----------------------------------------------------------------

    def free(self, points: ArrayLike, margin: float = 0.0) -> NDArray[np.bool_]:
        """Which points are in free space, farther than ``margin`` (m) from every wall."""
        pts = as_points(points)
        ok = np.ones(len(pts), dtype=bool)
        if self.arena is not None:
            ok &= inside_polygon(self.arena, pts)
        for corners in self.solids:
            ok &= ~inside_polygon(corners, pts)
        ok &= ~self._in_discs(pts).any(axis=1)
        if self.n_obstacles:
            ok &= (self.closest_points(pts)[1] > margin).all(axis=1)
        return ok

    def _in_discs(self, pts: NDArray[np.float64]) -> NDArray[np.bool_]:
        offset = pts[:, None, :] - self.disc_centre[None, :, :]
        return np.einsum("ndk,ndk->nd", offset, offset) < self.disc_radius**2

    def blame(self, point: ArrayLike) -> str:
        """Why a point is not in free space, in words (for error messages)."""
        pts = as_points([point])
        if self.arena is not None and not inside_polygon(self.arena, pts)[0]:
            return "is outside the arena"
        owners = self.solid_owner or range(len(self.solids))
        for owner, corners in zip(owners, self.solids, strict=True):
            if inside_polygon(corners, pts)[0]:
                return f"is inside {self.obstacle_name(owner)} (a polygon)"
        inside = np.flatnonzero(self._in_discs(pts)[0])
        if len(inside):
            return f"is inside {self.obstacle_name(int(self.disc_owner[inside[0]]))} (a disc)"
        owner = int(np.argmin(self.closest_points(pts)[1][0]))
        return f"touches {self.obstacle_name(owner)}"

    def obstacle_name(self, owner: int) -> str:
        """An obstacle number as the config names it: ``world.obstacles.N`` or an arena edge.

        Args:
            owner: Obstacle number (arena edges first, as in ``seg_owner``).

        Returns:
            ``world.obstacles.N`` with N the index in the user's list, or ``arena edge K``
            (the edge from corner K to corner K + 1).
        """
        if owner < self.arena_edges:
            return f"arena edge {owner}"
        return f"world.obstacles.{owner - self.arena_edges}"

    # --- line of sight ----------------------------------------------------------------------

    def walls_crossed(self, a: ArrayLike, b: ArrayLike) -> NDArray[np.int64]:
        """How many walls the straight path from ``a`` to each point of ``b`` crosses.

        Every crossing of a wall counts once: a path through a polygon crosses two of its
        edges, one through a disc crosses its circle twice, and one that leaves a non-convex
        arena and comes back crosses two arena edges. A path crosses a wall when its ends lie
        strictly on opposite sides of the wall's line and the wall's ends on opposite sides
        of the path's line, the latter half-open (an end exactly on the path's line counts as
        being on its right), so a path through a corner of a polygon crosses the two edges
        that meet there once each or not at all, as the polygon's boundary does. Touching a
        disc is not crossing it.

        Args:
            a: Start of the paths in metres, shape (2,).
            b: Their ends in metres, shape (m, 2).

        Returns:
            Crossings per path, shape (m,).
        """
        a = np.asarray(a, dtype=float)
        b = as_points(b)
        path = b - a
        crossings = np.zeros(len(b), dtype=np.int64)
        if len(self.seg_a):
            wall = self.seg_b - self.seg_a
            start_side = cross(path[:, None, :], (self.seg_a - a)[None]) > 0.0
            end_side = cross(path[:, None, :], (self.seg_b - a)[None]) > 0.0
            side_a = cross(wall, a - self.seg_a)
            side_b = cross(wall[None], b[:, None, :] - self.seg_a[None])
            crossed = (start_side != end_side) & (side_a[None] * side_b < 0.0)
            crossings += crossed.sum(axis=1)
        if len(self.disc_radius):
            # |a - c + t path|² = r² for t in (0, 1): two roots when the path cuts the disc.
            offset = a - self.disc_centre
            quad = np.einsum("mk,mk->m", path, path)[:, None]
            half = path @ offset.T
            const = (np.einsum("dk,dk->d", offset, offset) - self.disc_radius**2)[None]
            disc = half**2 - quad * const
            with np.errstate(invalid="ignore", divide="ignore"):
                root = np.sqrt(np.where(disc > 0.0, disc, np.nan))
                for t in ((-half - root) / quad, (-half + root) / quad):
                    crossings += ((t > 0.0) & (t < 1.0)).sum(axis=1)
        return crossings

    # --- contact ----------------------------------------------------------------------------

    def first_impact(self, p: NDArray, v: NDArray, u: NDArray) -> tuple[float, int, int]:
        """First contact of the parabola ``p + v τ + u τ²/2``: ``(τ, kind, index)``.

        ``kind`` is ``impact.SEGMENT``, ``impact.DISC`` or ``impact.NO_WALL`` (τ = inf).
        """
        return impact.first_impact(
            p, v, u, self.seg_a, self.seg_b, self.seg_side, self.disc_centre, self.disc_radius
        )

    def push_out(self, p: NDArray, v: NDArray, kind: int, index: int) -> NDArray[np.float64]:
        """Where a robot reaching wall ``(kind, index)`` at ``p``, moving at ``v``, is put.

        That is ``gap`` back from the wall on the side it came from.
        """
        if kind == impact.DISC:
            offset = p - self.disc_centre[index]
            unit = offset / np.hypot(*offset)
            return self.disc_centre[index] + (self.disc_radius[index] + self.gap) * unit
        a, b = self.seg_a[index], self.seg_b[index]
        edge = (b - a) / np.hypot(*(b - a))
        normal = np.array([-edge[1], edge[0]])
        signed = float(normal @ (p - a))
        # It came from where its velocity points away from; a lone segment has two sides.
        approach = -float(normal @ v) or signed
        side = self.seg_side[index] or (1.0 if approach >= 0.0 else -1.0)
        return p + (side * self.gap - signed) * normal

    def contact_normals(self, p: NDArray) -> NDArray[np.float64]:
        """Unit normals, pointing into free space, of the walls ``p`` touches (within 2 gaps).

        Returns:
            Shape (k, 2); empty when the robot touches nothing.
        """
        return self._touching(p)[:, :2]

    def _touching(self, p: NDArray) -> NDArray[np.float64]:
        return impact.wall_normals(
            p,
            self.seg_a,
            self.seg_b,
            self.seg_side,
            self.disc_centre,
            self.disc_radius,
            2.0 * self.gap,
        )

    def settle(self, p: NDArray) -> NDArray[np.float64]:
        """``p`` moved out to ``gap`` from every wall it touches (a corner has two)."""
        p = np.array(p, float)
        for _ in range(3):
            touching = self._touching(p)
            short = touching[:, 2] < self.gap * (1.0 - 1e-9)
            if not short.any():
                break
            for nx, ny, d in touching[short]:
                p += (self.gap - d) * np.array([nx, ny])
        return p

    def obstacle_outline(self) -> list[tuple[str, NDArray[np.float64]]]:
        """Shapes for drawing, as ``(kind, array)`` pairs.

        ``("arena" | "polygon", corners)``, ``("segment", ends)`` and ``("disc", [cx, cy, r])``.
        """
        shapes: list[tuple[str, NDArray[np.float64]]] = []
        if self.arena is not None:
            shapes.append(("arena", self.arena))
        shapes += [("polygon", corners) for corners in self.solids]
        lone = self.seg_side == 0.0
        shapes += [
            ("segment", np.array([a, b]))
            for a, b in zip(self.seg_a[lone], self.seg_b[lone], strict=True)
        ]
        shapes += [
            ("disc", np.array([c[0], c[1], r]))
            for c, r in zip(self.disc_centre, self.disc_radius, strict=True)
        ]
        return shapes


def project_out(vector: NDArray[np.float64], normals: NDArray[np.float64]) -> NDArray[np.float64]:
    """``vector`` without its parts pointing into the walls of ``normals`` (a wall's reaction).

    A part along a normal that points into the wall (``vector · n < 0``) is removed; with
    several walls (a corner) this repeats, and a vector that still points into one of them
    afterwards (an acute corner) is zero: the robot is wedged.
    """
    out = vector.copy()
    for _ in range(3):
        pushing = False
        for n in normals:
            into = float(out @ n)
            if into < 0.0:
                out -= into * n
                pushing = True
        if not pushing:
            return out
    if (normals @ out < -1e-12 * (1.0 + np.hypot(*out))).any():
        out[:] = 0.0
    return out
