"""Exact one-period maps of synchronous beacons under every hold, latency and inner loop.

With ``jitter = 0`` every robot beacons at ``t_k = k h`` (``h = 1 / radio.rate``) and, with a
constant latency ``τ = q h + r`` (``q = floor(τ / h)``, ``0 <= r < h``), the copies of round
``k`` all arrive at ``t_k + τ``. Between two beacon instants the fleet
(:mod:`asyncmsn.theory.network`) goes through a fixed sequence of events, each linear in the
state:

1. at offset 0 every robot sends ``(x_j, v_j)``;
2. at offset ``r`` the copies of the round sent ``q`` periods earlier arrive; each stores the
   packet and re-evaluates the receiver (``on_receive``);
3. under ``neighbours`` and ``predict``, at every inner-loop tick (global instants
   ``m / control_rate``, ``ControlLoop``) every ``u_i`` is re-evaluated from the own state
   then and the held positions (dead-reckoned under ``predict``).

Between events the closed form of the double integrator applies. Composing the events gives
the lifted map ``Φ`` over one period of the state at ``t_k⁻`` (just before the sends):
``(x, v, u, y, w, packets in flight)``, with ``y`` the held positions as the receivers would
evaluate them at ``t_k`` (dead-reckoned to ``t_k`` under ``predict``, which makes the map the
same every period whatever the packets' ages), ``w`` their held velocities (``predict``
only) and the ``q`` rounds still in flight (positions, and velocities under ``predict``).
It is built by running :class:`~asyncmsn.theory.network.Engine` on the identity batch: the
map is exact, not a discretisation, and covers in one construction

* ``zoh`` with any constant latency (at ``τ = 0`` the ZOH map ``x' = x + h v + h²/2 u``,
  ``u = -K x - k_v v``; for ``τ > 0`` the map of :func:`~asyncmsn.theory.linear.latency_hold_map`);
* ``neighbours`` with the inner loop a ZOH at ``control_rate``, which tends to the
  continuous-inner-loop map of :func:`~asyncmsn.theory.linear.neighbours_hold_map` as the rate
  grows (first order in ``1 / control_rate``);
* ``predict``: neighbours dead-reckoned from their packets' position, velocity and age.

When ``h · control_rate`` is not an integer the ticks drift against the beacons and the
period map changes from period to period; the product over a whole cycle is exact when the
ratio is a fraction with a small denominator (:func:`tick_offsets`).

The contraction per period is the spectral radius of ``P Φ`` with ``P`` the oblique
projection that removes the rigid fixed points (:meth:`Engine.project`): the eigenvalues of
``PΦ`` are those of the quotient map plus zeros. (See e.g. Chen & Francis, *Optimal
Sampled-Data Control Systems*, 1995, ch. 3, for lifting; Åström & Wittenmark, *Computer-
Controlled Systems*, 3rd ed., §2.3, for the ZOH of a double integrator with delay.)
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np

from asyncmsn.theory.network import Engine, LinearNetwork

__all__ = ["Layout", "SynchronousModel", "radius", "tick_offsets"]


def radius(matrix: np.ndarray) -> float:
    """Spectral radius (dimensionless) of a square matrix, 0 for an empty one."""
    return float(np.max(np.abs(np.linalg.eigvals(matrix)))) if matrix.size else 0.0


def tick_offsets(h: float, control_rate: float | None, period: int = 0) -> np.ndarray:
    """Inner-loop tick instants within beacon period ``period``, as offsets in ``[0, h)``.

    Ticks are at the global instants ``m / control_rate`` (``ControlLoop``), beacons at
    ``k h``; in period ``k`` the offsets are ``m / f - k h`` for the ``m`` that fall in
    ``[k h, (k + 1) h)``. A tick that coincides with a beacon instant (offset 0) commutes with
    the sends and arrivals there (every evaluation at one instant uses the same state, the
    last one sees every stored packet).

    Args:
        h: Beacon period, s.
        control_rate: Inner-loop rate f, Hz; ``None`` for no inner loop (``zoh``).
        period: The beacon period's index k (>= 0).

    Returns:
        Offsets in seconds, ascending.
    """
    if control_rate is None:
        return np.zeros(0)
    start = period * h
    first = math.ceil(start * control_rate - 1e-9)
    last = math.ceil((start + h) * control_rate - 1e-9)
    return np.arange(first, last) / control_rate - start


def cycle_length(h: float, control_rate: float | None, limit: int = 64) -> int | None:
    """Beacon periods after which the tick pattern repeats, or ``None`` beyond ``limit``.

    Args:
        h: Beacon period, s.
        control_rate: Inner-loop rate, Hz, or ``None``.
        limit: Largest cycle looked for (periods). Default 64.

    Returns:
        The denominator of ``h · control_rate`` as a fraction (1 without an inner loop), or
        ``None`` when it is not a fraction with denominator up to ``limit``.
    """
    if control_rate is None:
        return 1
    ratio = h * control_rate
    fraction = Fraction(ratio).limit_denominator(limit)
    if abs(float(fraction) - ratio) > 1e-9 * max(ratio, 1.0):
        return None
    return fraction.denominator


class Layout:
    """Index ranges of the flat lifted state (see the module docstring).

    Args:
        network: The network.
        predict: Whether held velocities ``w`` and the packets' velocities are state.
        rounds: Packet rounds in flight held in the state.
    """

    def __init__(self, network: LinearNetwork, predict: bool, rounds: int):
        n2, p2 = 2 * network.n, 2 * len(network.pairs)
        names = [("x", n2), ("v", n2), ("u", n2), ("y", p2)]
        if predict:
            names.append(("w", p2))
        for m in range(rounds):
            names.append((f"bx{m}", n2))
            if predict:
                names.append((f"bv{m}", n2))
        self.slices: dict[str, slice] = {}
        start = 0
        for name, size in names:
            self.slices[name] = slice(start, start + size)
            start += size
        self.size = start
        self.rounds = rounds
        self.predict = predict
        self.network = network

    def load(
        self, state: np.ndarray, hold: str, t: float, oracle: bool = False
    ) -> tuple[Engine, list]:
        """An engine at time ``t`` holding the flat states (columns of ``state``).

        Returns:
            The engine and the rounds in flight ``[(x, v), ...]`` (each (n, 2, B)).
        """
        net, s = self.network, self.slices
        batch = state.shape[1]
        engine = Engine(net, hold, batch, oracle)
        engine.clock[:] = t
        engine.x[:] = state[s["x"]].reshape(net.n, 2, batch)
        engine.v[:] = state[s["v"]].reshape(net.n, 2, batch)
        engine.u[:] = state[s["u"]].reshape(net.n, 2, batch)
        engine.hx[:] = state[s["y"]].reshape(-1, 2, batch)
        if self.predict:
            engine.hv[:] = state[s["w"]].reshape(-1, 2, batch)
        engine.hs[:] = t  # y is the held position as evaluated at t
        rounds = []
        for m in range(self.rounds):
            x = state[s[f"bx{m}"]].reshape(net.n, 2, batch).copy()
            v = (
                state[s[f"bv{m}"]].reshape(net.n, 2, batch).copy()
                if self.predict
                else np.zeros_like(x)
            )
            rounds.append((x, v))
        return engine, rounds

    def dump(self, engine: Engine, rounds: list, t: float) -> np.ndarray:
        """The flat state of ``engine`` at time ``t`` with the given rounds in flight."""
        engine.flow_all(t)
        s = self.slices
        batch = engine.x.shape[2]
        out = np.zeros((self.size, batch))
        out[s["x"]] = engine.x.reshape(-1, batch)
        out[s["v"]] = engine.v.reshape(-1, batch)
        out[s["u"]] = engine.u.reshape(-1, batch)
        rows = np.arange(len(engine.net.pairs))
        out[s["y"]] = engine._held(rows, t).reshape(-1, batch)
        if self.predict:
            out[s["w"]] = engine.hv.reshape(-1, batch)
        for m, (x, v) in enumerate(rounds):
            out[s[f"bx{m}"]] = x.reshape(-1, batch)
            if self.predict:
                out[s[f"bv{m}"]] = v.reshape(-1, batch)
        return out

    def fixed_points(self) -> np.ndarray:
        """The rigid fixed points (size, r): ``x = z``, ``y_ij = z_j``, packets ``z``."""
        net, s = self.network, self.slices
        kernel = net.kernel.reshape(net.n, 2, -1)
        out = np.zeros((self.size, kernel.shape[2]))
        out[s["x"]] = net.kernel
        if len(net.pairs):
            out[s["y"]] = kernel[net.pairs[:, 1]].reshape(-1, kernel.shape[2])
        for m in range(self.rounds):
            out[s[f"bx{m}"]] = net.kernel
        return out

    def projection(self) -> np.ndarray:
        """The oblique projection ``I - ζ Zᵀ S_x`` that removes the rigid fixed points."""
        selector = np.zeros((self.network.kernel.shape[1], self.size))
        selector[:, self.slices["x"]] = self.network.kernel.T
        return np.eye(self.size) - self.fixed_points() @ selector


class SynchronousModel:
    """Synchronous beacons of period h, constant latency τ, a hold and an inner loop.

    Args:
        network: The linearised network.
        hold: ``zoh``, ``neighbours`` or ``predict``.
        h: Beacon period, s (> 0).
        tau: Constant latency, s (>= 0). Default 0.
        control_rate: Inner-loop rate of ``neighbours`` / ``predict``, Hz. Default 50;
            ignored under ``zoh``.
        oracle: The ``dt`` oracle: evaluations read true neighbour positions. Default false.
    """

    def __init__(
        self,
        network: LinearNetwork,
        hold: str,
        h: float,
        tau: float = 0.0,
        control_rate: float | None = 50.0,
        oracle: bool = False,
    ):
        if h <= 0 or tau < 0:
            raise ValueError("need h > 0 and tau >= 0")
        self.net = network
        self.hold = hold
        self.oracle = oracle
        self.h = float(h)
        self.tau = float(tau)
        self.control_rate = None if hold == "zoh" else control_rate
        q = math.floor(tau / h)
        r = tau - q * h
        if r >= h * (1 - 1e-12):  # rounding of tau / h
            q, r = q + 1, 0.0
        self.q, self.r = q, max(r, 0.0)
        predict = hold == "predict"
        self.layout = Layout(network, predict, q)
        self.mid = Layout(network, predict, q + 1)
        self.cycle = cycle_length(self.h, self.control_rate)

    # --- the three pieces of a period ----------------------------------------------------

    def before(self, period: int = 0) -> np.ndarray:
        """Map (mid.size, size) from ``t_k⁻`` to the arrival instant ``t_k + r``, before it."""
        engine, rounds = self.layout.load(np.eye(self.layout.size), self.hold, 0.0, self.oracle)
        sent = (engine.x.copy(), engine.v.copy())  # every robot at t_k, before any event
        for offset in tick_offsets(self.h, self.control_rate, period):
            if offset <= self.r:
                engine.evaluate_all(float(offset))
        return self.mid.dump(engine, [sent, *rounds], self.r)

    def arrival(self, delivered: np.ndarray | None = None) -> np.ndarray:
        """Map (mid.size, mid.size) of the arrivals at ``t_k + r`` of round ``t_k - q h``.

        Args:
            delivered: Which in-range copies (rows of ``network.hears``) arrive; default all.
        """
        engine, rounds = self.mid.load(np.eye(self.mid.size), self.hold, self.r, self.oracle)
        x, v = rounds[self.q]
        stamp = self.r - self.tau
        hears = self.net.hears
        mask = np.ones(len(hears), bool) if delivered is None else np.asarray(delivered, bool)
        pair_of = engine.pair_of
        for (i, j), ok in zip(hears.tolist(), mask.tolist(), strict=True):
            if ok:
                # The round arriving is always the newest: store it, then re-evaluate.
                p = pair_of.get((i, j))
                if p is not None:
                    engine.store(p, (x[j], v[j]), stamp)
                engine.evaluate(i, self.r)
        return self.mid.dump(engine, rounds, self.r)

    def after(self, period: int = 0) -> np.ndarray:
        """Map (size, mid.size) from the arrival instant to ``t_{k+1}⁻``."""
        engine, rounds = self.mid.load(np.eye(self.mid.size), self.hold, self.r, self.oracle)
        for offset in tick_offsets(self.h, self.control_rate, period):
            if offset > self.r:
                engine.evaluate_all(float(offset))
        # Round q has arrived; rounds 0 .. q-1 become 1 .. q of the next boundary.
        return self.layout.dump(engine, rounds[: self.q], self.h)

    def period_map(self, period: int = 0, delivered: np.ndarray | None = None) -> np.ndarray:
        """The lifted map ``Φ`` of beacon period ``period`` (size × size)."""
        return self.after(period) @ self.arrival(delivered) @ self.before(period)

    def cycle_map(self) -> tuple[np.ndarray, int]:
        """``Φ`` over one whole tick cycle and its length in periods (phase-locked if none)."""
        periods = self.cycle or 1
        total = np.eye(self.layout.size)
        for k in range(periods):
            total = self.period_map(k) @ total
        return total, periods

    def contraction(self, locked: bool = False) -> float:
        """Per-period spectral radius with the rigid fixed points removed (dimensionless).

        Over a tick cycle of c periods, the c-th root of the cycle map's radius. When the
        ticks never repeat within 64 periods the phase of period 0 is used for every period.

        Args:
            locked: Use the tick phase of period 0 for every period (ticks locked to the
                beacons; exact when ``h · control_rate`` is an integer). Default false.
        """
        if locked:
            return radius(self.layout.projection() @ self.period_map(0))
        total, periods = self.cycle_map()
        return radius(self.layout.projection() @ total) ** (1.0 / periods)
