"""Compiled inner loops of a robot update (numba), one small kernel per concept.

Each kernel mirrors a reference in plain numpy elsewhere in the package (named in its
docstring) with the same floating-point operations in the same order; the tests check that
they agree. They are compiled on first use and cached on disk.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from asyncmsn.geometry import GABRIEL_RTOL

_GOLDEN_ANGLE = math.pi * (3.0 - math.sqrt(5.0))
COINCIDENT = 1e-9
"""Distance in metres below which two robots count as coincident."""


@njit(cache=True)
def usable_rows(data, t, timeout, ox, oy, range2):  # pragma: no cover - compiled
    """Fresh table rows, and fresh rows within range of ``(ox, oy)``.

    Args:
        data: Table rows ``(t_send, x, y, vx, vy)``, shape (m, 5).
        t: Now, seconds.
        timeout: Largest usable age, seconds.
        ox: Robot's own x, metres.
        oy: Robot's own y, metres.
        range2: Squared range, m².

    Returns:
        ``(fresh, usable)`` boolean arrays of length m.
    """
    m = data.shape[0]
    fresh = np.empty(m, dtype=np.bool_)
    usable = np.empty(m, dtype=np.bool_)
    for r in range(m):
        fresh[r] = t - data[r, 0] <= timeout
        dx = data[r, 1] - ox
        dy = data[r, 2] - oy
        usable[r] = fresh[r] and dx * dx + dy * dy <= range2
    return fresh, usable


@njit(cache=True)
def gabriel_keep(cx, cy, pos):  # pragma: no cover - compiled
    """Local Gabriel test; the compiled twin of ``geometry.gabriel_mask``.

    Entry j is True iff no other row k has ``(P_k - c)·(P_k - P_j) < -RTOL |P_j - c|²``.
    """
    m = pos.shape[0]
    keep = np.ones(m, dtype=np.bool_)
    for j in range(m):
        ajx = pos[j, 0] - cx
        ajy = pos[j, 1] - cy
        limit = -GABRIEL_RTOL * (ajx * ajx + ajy * ajy)
        for k in range(m):
            if k == j:
                continue
            akx = pos[k, 0] - cx
            aky = pos[k, 1] - cy
            depth = akx * (pos[k, 0] - pos[j, 0]) + aky * (pos[k, 1] - pos[j, 1])
            if depth < limit:
                keep[j] = False
                break
    return keep


@njit(cache=True)
def spring_force(own_id, ox, oy, ids, pos, k, c):  # pragma: no cover - compiled
    """``F_i`` of eq. 5, ``Σ_j k (d - c) ê_ij``; compiled twin of ``SpringLaw`` (numpy).

    Coincident pairs use the id-derived direction of ``control.spring.tie_break_directions``.
    """
    fx = 0.0
    fy = 0.0
    for r in range(ids.shape[0]):
        dx = ox - pos[r, 0]
        dy = oy - pos[r, 1]
        d = math.sqrt(dx * dx + dy * dy)
        if d < COINCIDENT:
            other = ids[r]
            low = min(own_id, other)
            high = max(own_id, other)
            angle = _GOLDEN_ANGLE * (low * 7919 + high)
            sign = 1.0 if own_id < other else -1.0
            ex = sign * math.cos(angle)
            ey = sign * math.sin(angle)
        else:
            ex = dx / d
            ey = dy / d
        w = k * (d - c)
        fx += w * ex
        fy += w * ey
    return fx, fy
