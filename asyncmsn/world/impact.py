"""When a robot moving under a held input first reaches a wall (compiled, numba).

Between events a robot follows ``p(τ) = p + v τ + u τ² / 2``. Its signed distance to the
line of a segment is then a quadratic in τ and its squared distance to a disc's centre a
quartic, so the first contact is the smallest admissible positive root: for a segment the
crossing point must lie on the segment, and a wall with a free side counts only crossings
towards its solid side (a robot is never behind it); for a disc, the robot must be entering.
"""

from __future__ import annotations

import math

import numpy as np

from asyncmsn.jit import njit

NO_WALL = 0
SEGMENT = 1
DISC = 2


@njit(cache=True)
def _quadratic_roots(a, b, c):  # pragma: no cover - compiled
    """Real roots of ``a τ² + b τ + c`` in increasing order, NaN for a missing one."""
    if a == 0.0:
        if b == 0.0:
            return math.nan, math.nan
        return -c / b, math.nan
    disc = b * b - 4.0 * a * c
    if disc < 0.0:
        return math.nan, math.nan
    # The root formula without cancellation.
    q = -0.5 * (b + math.copysign(math.sqrt(disc), b))
    if q == 0.0:
        return 0.0, 0.0
    r1, r2 = q / a, c / q
    return min(r1, r2), max(r1, r2)


@njit(cache=True)
def segment_impact(px, py, vx, vy, ux, uy, seg_a, seg_b, seg_side):  # pragma: no cover
    """First time and segment a robot's parabola meets, ``(inf, -1)`` if none.

    Args:
        px: Position x, metres.
        py: Position y, metres.
        vx: Velocity x, m/s.
        vy: Velocity y, m/s.
        ux: Held input x, m/s².
        uy: Held input y, m/s².
        seg_a: Segment starts, shape (m, 2), metres.
        seg_b: Segment ends, shape (m, 2), metres.
        seg_side: Free side of each directed segment: +1 left, -1 right, 0 both.
    """
    best, which = math.inf, -1
    for j in range(seg_a.shape[0]):
        ax, ay = seg_a[j, 0], seg_a[j, 1]
        ex, ey = seg_b[j, 0] - ax, seg_b[j, 1] - ay
        length = math.sqrt(ex * ex + ey * ey)
        ex /= length
        ey /= length
        nx, ny = -ey, ex
        g0 = nx * (px - ax) + ny * (py - ay)
        gv = nx * vx + ny * vy
        gu = nx * ux + ny * uy
        side = seg_side[j]
        for tau in _quadratic_roots(0.5 * gu, gv, g0):
            if not (tau > 0.0 and tau < best):
                continue
            # A wall with a free side stops only crossings towards its solid side; a lone
            # segment stops crossings either way.
            if side != 0.0 and side * (gv + gu * tau) >= 0.0:
                continue
            x = px + tau * (vx + 0.5 * tau * ux)
            y = py + tau * (vy + 0.5 * tau * uy)
            along = ex * (x - ax) + ey * (y - ay)
            # Reaching an end exactly counts (rounding must not let a robot slip past it).
            slack = 1e-9 * (1.0 + length)
            if -slack <= along <= length + slack:
                best, which = tau, j
    return best, which


@njit(cache=True)
def disc_impact(px, py, vx, vy, ux, uy, centres, radii):  # pragma: no cover - compiled
    """First time and disc a robot's parabola enters, ``(inf, -1)`` if none."""
    best, which = math.inf, -1
    coeffs = np.empty(5)
    for j in range(centres.shape[0]):
        dx, dy = px - centres[j, 0], py - centres[j, 1]
        r = radii[j]
        # |d + v τ + u τ²/2|² - r², highest power first.
        coeffs[0] = 0.25 * (ux * ux + uy * uy)
        coeffs[1] = vx * ux + vy * uy
        coeffs[2] = vx * vx + vy * vy + dx * ux + dy * uy
        coeffs[3] = 2.0 * (dx * vx + dy * vy)
        coeffs[4] = dx * dx + dy * dy - r * r
        # Leading terms negligible against the largest are dropped: they would matter only
        # over times far beyond any run, and they ruin the conditioning of the roots.
        scale = 0.0
        for k in range(5):
            scale = max(scale, abs(coeffs[k]))
        start = 0
        while start < 4 and abs(coeffs[start]) <= 1e-13 * scale:
            start += 1
        if start == 4:
            continue
        roots = np.roots(coeffs[start:].astype(np.complex128))
        for root in roots:
            tau = root.real
            if not (tau > 0.0 and tau < best) or abs(root.imag) > 1e-7 * (1.0 + abs(tau)):
                continue
            tau = _polish(coeffs, start, tau)
            slope = 0.0
            for k in range(start, 4):
                slope = slope * tau + (4 - k) * coeffs[k]
            if tau > 0.0 and tau < best and slope < 0.0:
                best, which = tau, j
    return best, which


@njit(cache=True)
def _polish(coeffs, start, tau):  # pragma: no cover - compiled
    """A few Newton steps on the polynomial ``coeffs[start:]`` from ``tau``."""
    for _ in range(3):
        value, slope = 0.0, 0.0
        for k in range(start, 5):
            slope = slope * tau + value
            value = value * tau + coeffs[k]
        if slope == 0.0:
            break
        tau -= value / slope
    return tau


@njit(cache=True)
def first_impact(p, v, u, seg_a, seg_b, seg_side, centres, radii):  # pragma: no cover
    """First contact of a robot with any wall: ``(τ s, kind, index)``.

    ``kind`` is ``SEGMENT``, ``DISC`` or ``NO_WALL`` (then ``τ`` is ``inf``).
    """
    tau_s, seg = segment_impact(p[0], p[1], v[0], v[1], u[0], u[1], seg_a, seg_b, seg_side)
    tau_d, disc = disc_impact(p[0], p[1], v[0], v[1], u[0], u[1], centres, radii)
    if seg < 0 and disc < 0:
        return math.inf, NO_WALL, -1
    if disc < 0 or (seg >= 0 and tau_s <= tau_d):
        return tau_s, SEGMENT, seg
    return tau_d, DISC, disc


@njit(cache=True)
def wall_normals(p, seg_a, seg_b, seg_side, centres, radii, within):  # pragma: no cover
    """The walls within ``within`` m of ``p``: unit normals into free space and distances.

    Returns:
        Shape (k, 3): ``(nx, ny, d)`` per wall, ``d`` the signed distance of ``p`` from the
        wall along that normal (negative if rounding has put it a hair inside). A wall with
        a free side has that side's normal wherever ``p`` is; a lone segment's normal points
        to ``p``'s side, and near an end from the end to ``p``.
    """
    out = np.empty((seg_a.shape[0] + centres.shape[0], 3))
    k = 0
    px, py = p[0], p[1]
    for j in range(seg_a.shape[0]):
        ax, ay = seg_a[j, 0], seg_a[j, 1]
        ex, ey = seg_b[j, 0] - ax, seg_b[j, 1] - ay
        length = math.sqrt(ex * ex + ey * ey)
        along = ((px - ax) * ex + (py - ay) * ey) / (length * length)
        nx, ny = -ey / length, ex / length
        signed = nx * (px - ax) + ny * (py - ay)
        side = seg_side[j]
        if side != 0.0 and -within <= along * length <= length + within:
            # The line's own normal, exactly: the offset from a closest point would carry
            # the rounding of a gap-sized difference, and could point the wrong way.
            if abs(signed) <= within:
                out[k, 0], out[k, 1], out[k, 2] = side * nx, side * ny, side * signed
                k += 1
            continue
        if 0.0 < along < 1.0:
            if 0.0 < abs(signed) <= within:
                sign = 1.0 if signed > 0.0 else -1.0
                out[k, 0], out[k, 1], out[k, 2] = sign * nx, sign * ny, abs(signed)
                k += 1
            continue
        along = min(max(along, 0.0), 1.0)
        dx, dy = px - (ax + along * ex), py - (ay + along * ey)
        dist = math.sqrt(dx * dx + dy * dy)
        if dist <= within and dist > 0.0:
            out[k, 0], out[k, 1], out[k, 2] = dx / dist, dy / dist, dist
            k += 1
    for j in range(centres.shape[0]):
        dx, dy = px - centres[j, 0], py - centres[j, 1]
        dist = math.sqrt(dx * dx + dy * dy)
        if dist - radii[j] <= within and dist > 0.0:
            out[k, 0], out[k, 1], out[k, 2] = dx / dist, dy / dist, dist - radii[j]
            k += 1
    return out[:k]
