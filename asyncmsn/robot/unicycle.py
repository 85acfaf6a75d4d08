"""Unicycle robots steered by their point ahead, which tracks the holonomic command exactly.

A kinematic unicycle has its axle midpoint ``a``, heading ``θ``, forward speed ``s`` and turn
rate ``ω``::

    ȧ = s e(θ),   θ̇ = ω,   e(θ) = (cos θ, sin θ),   e⊥(θ) = (−sin θ, cos θ).

Its point ahead ``q = a + b e(θ)`` (``b > 0``, ``robots.unicycle.offset``) moves with
``q̇ = s e(θ) + b ω e⊥(θ)``, an invertible map of ``(s, ω)`` at every heading (feedback
linearisation), so the inputs

    s = q̇_cmd · e(θ),   ω = q̇_cmd · e⊥(θ) / b                       (``wheel_inputs``)

realise any commanded velocity ``q̇_cmd`` exactly. The simulator therefore treats ``q`` as the
robot: it is the paper's double integrator (``q̈ = u`` held between updates, advanced in closed
form by ``Kinematics``), and radio, neighbours, control, placement and the ``x, y`` of the
tables are all the point ahead (think of the antenna and the position sensor mounted there).

What the unicycle adds is internal dynamics, the heading::

    θ̇ = q̇(t) · e⊥(θ) / b,   q̇(t) = v + u τ on each segment (closed form).

It has a closed form only while ``q̇`` is constant (``tan(ψ/2) = tan(ψ₀/2) exp(−|q̇| τ / b)``
for the angle ``ψ`` from the direction of motion to the heading: the heading turns into the
direction of motion, ``ψ = π``, driving backwards, is the unstable rest), so it is integrated
by classical RK4 over each segment when the segment ends (``advance``) — the one fixed step of
asyncmsn (``heading_step``, and short enough to turn at most ``MAX_SUBSTEP_TURN`` at the
fastest rate ``|q̇|/b`` of the segment, which keeps RK4 accurate and stable at any speed).
Heading errors stay in the heading and the axle ``a = q − b e(θ)``: they never reach ``q``.

Limits: ``|s| ≤ |q̇|`` and ``b |ω| ≤ |q̇|``, so capping the speed of the point ahead at
``min(v_max, b ω_max)`` keeps both wheel limits whatever the heading. The fleet's exact speed
limit (``kernels.limit_input``) does the capping, so motion stays closed form. The cap is
conservative: at heading ``θ`` the feasible ``q̇`` are the rectangle ``|q̇·e| ≤ v_max``,
``|q̇·e⊥| ≤ b ω_max``, and the cap is its inscribed disc; ``b ≥ v_max / ω_max`` loses none of
``v_max``.

The fused compiled kernels of the fleet advance ``p, v, t`` inline and would skip the heading,
so with unicycles the fleet runs its generic path (``compiled_advance``), which computes the
same numbers for ``q``.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from asyncmsn.jit import njit
from asyncmsn.robot.state import Kinematics
from asyncmsn.streams import Component, Streams

if TYPE_CHECKING:
    from asyncmsn.config.models import RobotsConfig

MAX_SUBSTEP_TURN = 0.02
"""Most a heading may turn in one RK4 substep at the segment's fastest rate, radians."""


def wheel_inputs(
    velocity: np.ndarray, heading: np.ndarray, offset: float
) -> tuple[np.ndarray, np.ndarray]:
    """The forward speeds and turn rates that move the points ahead at ``velocity``.

    Args:
        velocity: Commanded velocities of the points ahead, shape (m, 2), m/s.
        heading: Headings, shape (m,), radians.
        offset: Distance b from the axle to the point ahead, metres.

    Returns:
        ``(s, ω)``: forward speeds (m/s) and turn rates (rad/s), each shape (m,).
    """
    c, s = np.cos(heading), np.sin(heading)
    forward = velocity[:, 0] * c + velocity[:, 1] * s
    turn = (velocity[:, 1] * c - velocity[:, 0] * s) / offset
    return forward, turn


@njit(cache=True)
def _turn_rate(theta, wx, wy, b):  # pragma: no cover - compiled
    return (wy * math.cos(theta) - wx * math.sin(theta)) / b


@njit(cache=True)
def heading_after(theta, vx, vy, ux, uy, tau, b, step):  # pragma: no cover - compiled
    """Heading after ``tau`` seconds of the point ahead moving at ``q̇ = v + u τ``.

    Classical RK4 on ``θ̇ = q̇ · e⊥(θ) / b`` with ``n`` equal substeps, ``n`` the least that
    makes them no longer than ``step`` and turning at most ``MAX_SUBSTEP_TURN`` at the
    segment's fastest rate (``|v + u τ|`` is convex, so its largest value is at an end).

    Args:
        theta: Heading at the start, radians.
        vx: x velocity of the point ahead at the start, m/s.
        vy: y velocity at the start, m/s.
        ux: Held x acceleration, m/s².
        uy: Held y acceleration, m/s².
        tau: Length of the segment, seconds.
        b: Offset of the point ahead, metres.
        step: Longest substep, seconds.

    Returns:
        The heading at the end, wrapped into [-π, π).
    """
    if tau <= 0.0 or (vx == 0.0 and vy == 0.0 and ux == 0.0 and uy == 0.0):
        return theta
    fastest = max(math.hypot(vx, vy), math.hypot(vx + ux * tau, vy + uy * tau))
    n = max(1, math.ceil(tau / step), math.ceil(fastest * tau / (b * MAX_SUBSTEP_TURN)))
    h = tau / n
    for k in range(n):
        t0 = k * h
        tm = t0 + 0.5 * h
        t1 = (k + 1) * h
        k1 = _turn_rate(theta, vx + ux * t0, vy + uy * t0, b)
        k2 = _turn_rate(theta + 0.5 * h * k1, vx + ux * tm, vy + uy * tm, b)
        k3 = _turn_rate(theta + 0.5 * h * k2, vx + ux * tm, vy + uy * tm, b)
        k4 = _turn_rate(theta + h * k3, vx + ux * t1, vy + uy * t1, b)
        theta += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return theta - 2.0 * math.pi * math.floor((theta + math.pi) / (2.0 * math.pi))


@njit(cache=True)
def headings_after(theta, v, u, tau, b, step):  # pragma: no cover - compiled
    """``heading_after`` for every robot: headings (n,), v and u (n, 2), ``tau`` (n,) s."""
    out = np.empty_like(theta)
    for i in range(theta.shape[0]):
        out[i] = heading_after(theta[i], v[i, 0], v[i, 1], u[i, 0], u[i, 1], tau[i], b, step)
    return out


class UnicycleKinematics(Kinematics):
    """``Kinematics`` of the points ahead, plus every unicycle's heading at its stamp.

    Args:
        positions: Initial points ahead, shape (n, 2), metres.
        headings: Initial headings, radians: one number or one per robot.
        offset: Distance b from the axle to the point ahead, metres.
        heading_step: Longest RK4 substep of the heading, seconds. Default 0.01.
        t0: Time of the initial state in seconds. Default 0.

    Attributes:
        theta: Heading at the robot's stamp, (n,), radians in [-π, π).
    """

    compiled_advance = False

    def __init__(
        self,
        positions: np.ndarray,
        headings: float | np.ndarray,
        offset: float,
        heading_step: float = 0.01,
        t0: float = 0.0,
    ):
        super().__init__(positions, t0)
        theta = np.broadcast_to(np.asarray(headings, dtype=float), (len(self),))
        self.theta = theta - 2.0 * np.pi * np.floor((theta + np.pi) / (2.0 * np.pi))
        self.offset = float(offset)
        self.heading_step = float(heading_step)

    def headings_at(self, t: float) -> np.ndarray:
        """Every robot's heading at ``t`` (no state is changed), radians, shape (n,)."""
        return headings_after(
            self.theta, self.v, self.u, t - self.t, self.offset, self.heading_step
        )

    def axles_at(self, t: float) -> np.ndarray:
        """Every robot's axle midpoint ``q − b e(θ)`` at ``t``, metres, shape (n, 2)."""
        return self._axles(t, self.headings_at(t))

    def _axles(self, t: float, theta: np.ndarray) -> np.ndarray:
        return self.positions_at(t) - self.offset * np.column_stack([np.cos(theta), np.sin(theta)])

    def advance(self, i: int, t: float) -> None:
        """Move robot ``i``'s stamp to ``t``: the heading over the old segment, then q, q̇."""
        tau = t - self.t[i]
        if tau != 0.0:
            (vx, vy), (ux, uy) = self.v[i], self.u[i]
            self.theta[i] = heading_after(
                self.theta[i], vx, vy, ux, uy, tau, self.offset, self.heading_step
            )
        super().advance(i, t)

    def advance_all(self, t: float) -> None:
        """Move every robot's stamp to ``t`` (the same numbers as ``advance`` one by one)."""
        self.theta = self.headings_at(t)
        super().advance_all(t)

    def state_columns(self, t: float) -> dict[str, np.ndarray]:
        """``distance`` (m, of the point ahead), ``heading`` (rad), axle ``axle_x, axle_y`` (m)."""
        theta = self.headings_at(t)
        axle = self._axles(t, theta)
        columns = super().state_columns(t)
        return dict(columns, heading=theta, axle_x=axle[:, 0], axle_y=axle[:, 1])


def build_kinematics(robots: RobotsConfig, positions: np.ndarray, streams: Streams) -> Kinematics:
    """The kinematics ``robots.dynamics`` asks for, random headings from the heading stream."""
    if robots.dynamics == "holonomic":
        return Kinematics(positions)
    config = robots.unicycle
    headings = config.headings
    if headings == "random":
        rng = streams.generator(Component.HEADING)
        headings = rng.uniform(-np.pi, np.pi, len(positions))
    return UnicycleKinematics(positions, headings, config.offset, config.heading_step)


def point_speed_limit(robots: RobotsConfig) -> float:
    """Largest speed of the reference point the dynamics allows, m/s (``inf``: none).

    For unicycles ``min(max_forward_speed, offset · max_turn_rate)``, which keeps both wheel
    limits at every heading; holonomic robots have none of their own.
    """
    if robots.dynamics == "holonomic":
        return math.inf
    config = robots.unicycle
    forward = math.inf if config.max_forward_speed is None else config.max_forward_speed
    turn = math.inf if config.max_turn_rate is None else config.offset * config.max_turn_rate
    return min(forward, turn)
