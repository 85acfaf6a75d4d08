"""Robot kinematic state as a struct of arrays, advanced in closed form between events.

Every robot ``i`` carries the state ``(p_i, v_i)`` it had at its own time stamp ``t_i`` and the
input ``u_i`` it holds from then on. Under the double integrator of the paper (eq. 1) with a
constant input, the motion is exact:

    p(t) = p_i + v_i (t - t_i) + u_i (t - t_i)² / 2,    v(t) = v_i + u_i (t - t_i).

No fixed time step exists anywhere: a robot's arrays are rewritten only when its input
changes, and anyone may evaluate any robot's position at any time without touching it.
Each rewrite ends a segment of the path, whose exact length goes to the robot's odometer
(``asyncmsn.robot.odometry``).
"""

from __future__ import annotations

import numpy as np

from asyncmsn.robot import odometry


class Kinematics:
    """Positions, velocities, held inputs and time stamps of all robots.

    Args:
        positions: Initial positions, shape (n, 2), metres.
        t0: Time of the initial state in seconds. Default 0.

    Attributes:
        p: Position at the robot's stamp, (n, 2), metres.
        v: Velocity at the robot's stamp, (n, 2), m/s.
        u: Held input (acceleration), (n, 2), m/s².
        t: Stamp of each row, (n,), seconds.
        alive: Whether the robot is running (crashed robots are frozen in place).
        odometer: Path length of each robot up to its stamp, (n,), metres.
    """

    compiled_advance = True
    """Whether the fused compiled kernels may advance these rows inline (they rewrite ``p``,
    ``v`` and ``t`` only). A subclass with more state per row sets it False, and the fleet
    then runs its generic path, which moves rows through ``advance`` alone. The kernels'
    inline advance (``kernels.advance``) adds each segment to the odometer as ``advance``
    does."""

    def __init__(self, positions: np.ndarray, t0: float = 0.0):
        self.p = np.array(positions, dtype=float).reshape(-1, 2)
        n = len(self.p)
        self.v = np.zeros((n, 2))
        self.u = np.zeros((n, 2))
        self.t = np.full(n, float(t0))
        self.alive = np.ones(n, dtype=bool)
        self.odometer = np.zeros(n)

    def __len__(self) -> int:
        return len(self.p)

    def positions_at(self, t: float, idx: np.ndarray | slice = slice(None)) -> np.ndarray:
        """Positions of robots ``idx`` at time ``t`` (no state is changed).

        Args:
            t: Evaluation time in seconds, not earlier than the robots' stamps.
            idx: Robot ids (array) or a slice. Default: all robots.

        Returns:
            Array of shape (m, 2) in metres.
        """
        tau = (t - self.t[idx])[:, None]
        return self.p[idx] + tau * (self.v[idx] + 0.5 * tau * self.u[idx])

    def velocities_at(self, t: float, idx: np.ndarray | slice = slice(None)) -> np.ndarray:
        """Velocities of robots ``idx`` at time ``t`` in m/s, shape (m, 2)."""
        tau = (t - self.t[idx])[:, None]
        return self.v[idx] + tau * self.u[idx]

    def position_of(self, i: int, t: float) -> tuple[float, float]:
        """Position of one robot at ``t`` as plain floats (cheaper than array indexing)."""
        tau = t - self.t[i]
        px, py = self.p[i]
        vx, vy = self.v[i]
        ux, uy = self.u[i]
        return (px + tau * (vx + 0.5 * tau * ux), py + tau * (vy + 0.5 * tau * uy))

    def distances_at(self, t: float) -> np.ndarray:
        """Every robot's distance travelled from the start to ``t``, metres, shape (n,).

        Exact: its odometer plus the length of its open segment (no state is changed).
        """
        return odometry.distances_at(t, self.v, self.u, self.t, self.odometer, np.empty(len(self)))

    def advance(self, i: int, t: float) -> None:
        """Move robot ``i``'s stamp to ``t``, integrating its held input exactly."""
        tau = t - self.t[i]
        if tau != 0.0:
            odometry.add_segment(i, tau, self.v, self.u, self.odometer)
            u = self.u[i]
            self.p[i] += tau * (self.v[i] + 0.5 * tau * u)
            self.v[i] += tau * u
            self.t[i] = t

    def advance_rows(self, robots: np.ndarray, t: float) -> None:
        """Move the stamps of ``robots`` (int64 ids) to ``t``; the same numbers as ``advance``.

        Compiled: the fused kernels' own inline advance (``kernels.advance``), for moving
        many rows at once from Python.
        """
        odometry.advance_rows(robots, t, self.p, self.v, self.u, self.t, self.odometer)

    def advance_all(self, t: float) -> None:
        """Move every robot's stamp to ``t`` (used for sampling and at the end of a run)."""
        self.odometer = self.distances_at(t)
        tau = (t - self.t)[:, None]
        self.p += tau * (self.v + 0.5 * tau * self.u)
        self.v += tau * self.u
        self.t[:] = t

    def state_columns(self, t: float) -> dict[str, np.ndarray]:
        """Extra per-robot columns of the states table at ``t``: ``distance`` travelled, m."""
        return dict(distance=self.distances_at(t))

    def stop(self, i: int, t: float) -> None:
        """Freeze robot ``i`` where it is at ``t``: zero velocity and input from then on."""
        self.advance(i, t)
        self.v[i] = 0.0
        self.u[i] = 0.0
