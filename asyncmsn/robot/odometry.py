"""Distance travelled: the exact arc length of each robot's piecewise-parabolic path.

Between two changes of its input a robot moves on the parabola ``p(τ) = p + v τ + u τ²/2``,
so the length of a segment of duration ``T`` is ``∫_0^T |v + u τ| dτ``. With ``û = u/|u|``,
the velocity splits into a part along ``û`` that grows linearly, ``w(τ) = v·û + |u| τ``, and a
constant part across it, ``n = v × û``; the speed is ``σ = √(w² + n²)`` and

    L = ∫ σ dτ = [w σ + n² asinh(w / |n|)]_{w0}^{w1} / (2 |u|),   w1 = w0 + |u| T.

Written so, the difference cancels catastrophically when ``|u| T ≪ |v|`` (the common case of
a robot coasting under a small correction), so ``arc_length`` evaluates the algebraically
equal form

    w1 σ1 − w0 σ0 = |u| T ((σ0 + σ1) + (w0 + w1)² / (σ0 + σ1)) / 2
    asinh(w1/|n|) − asinh(w0/|n|) = asinh(|u| T (w0 + w1) / (w1 σ0 + w0 σ1))   (w0 w1 > 0)

in which every term has one sign; across a reversal of the along-track speed (``w0 < 0 < w1``)
the two ``asinh`` terms add and are taken as they are. ``u = 0`` is a straight line at
constant speed and ``n = 0`` a straight line with a turn-back (``(w0² + w1²) / (2 |u|)``).

The odometer is kept wherever a segment ends: in ``Kinematics.advance`` and ``advance_all``,
and in ``kernels.advance``, the advance inlined in the fleet's fused compiled kernels (and
behind ``Kinematics.advance_rows``); each adds its segment's length, so the fleet need not
move a row before a compiled call. ``arc_length`` is therefore defined in ``asyncmsn.kernels``
and imported here. The jumps of ``contact_gap`` (1 µm) that put a robot back on its side of a
wall are placements, not motion, and are not counted.
"""

from __future__ import annotations

import sys

from asyncmsn import kernel_cache, kernels
from asyncmsn.jit import njit
from asyncmsn.kernels import advance, arc_length


@njit(cache=True)
def add_segment(i, tau, v, u, odometer):  # pragma: no cover - compiled
    """Add the length of robot ``i``'s current segment up to ``tau`` s to ``odometer[i]``."""
    odometer[i] += arc_length(v[i, 0], v[i, 1], u[i, 0], u[i, 1], tau)


@njit(cache=True)
def advance_rows(robots, t, p, v, u, stamp, odometer):  # pragma: no cover - compiled
    """Advance ``robots`` to ``t`` by ``kernels.advance``, which adds their segments.

    ``kernels.advance`` is the twin of ``Kinematics.advance`` (the same floating-point
    operations), so a row advanced here is bit for bit the row either would give.
    """
    for q in range(robots.shape[0]):
        advance(robots[q], t, p, v, u, stamp, odometer)


@njit(cache=True)
def distances_at(t, v, u, stamp, odometer, out):  # pragma: no cover - compiled
    """Every robot's distance travelled by ``t`` (its odometer and its open segment), in m."""
    for i in range(stamp.shape[0]):
        out[i] = odometer[i] + arc_length(v[i, 0], v[i, 1], u[i, 0], u[i, 1], t - stamp[i])
    return out


# Its kernels call those of asyncmsn.kernels: numba's cache must follow that file too.
kernel_cache.follow(sys.modules[__name__], kernels)
