"""The linearised fleet as the simulator runs it: held packets, lazy flows, event by event.

About an equilibrium with its graph held, robot ``i``'s spring law is linear in its own
displacement ``x_i`` and in the positions ``y_ij`` it holds for its neighbours:

    u_i = -D_i x_i - k_v v_i - Σ_j O_ij y_ij,

with ``D_i`` and ``O_ij`` the 2 × 2 diagonal and off-diagonal blocks of the tangent stiffness
``K`` (``K = D + O``; the own and the held positions enter ``F_i`` separately, so this is the
exact first-order expansion of ``u_i``, stress terms included). Between two events a robot's
``u`` is constant and its motion is the double integrator's closed form
``x + s v + s²/2 u, v + s u``, as in the simulator. :class:`Engine` holds that state for a
batch of ``B`` initial conditions at once (arrays ``(n, 2, B)``), so the same code gives a
trajectory (``B = 1``) or a lifted map (the batch is the identity) and applies the
simulator's event semantics (``asyncmsn.robot``):

* a beacon of ``j`` at ``t`` is the packet ``(x_j(t), v_j(t))`` stamped ``t``;
* the arrival of a copy at ``i`` stores it unless ``i`` already holds a newer packet of the
  sender (``TableStore.deliver``), and then *always* re-evaluates ``u_i`` from ``i``'s own
  state at that instant and its held positions (``on_receive``); a packet from a robot in
  range that is not a neighbour therefore re-samples ``i``'s own state too;
* under the ``predict`` hold the held position is dead-reckoned, ``y_ij(t) = x_j + (t - t_s)
  v_j`` with ``t_s`` the packet's stamp (``Fleet._positions``);
* under ``neighbours`` and ``predict`` the inner loop re-evaluates every ``u_i`` at each tick
  (``ControlLoop``); under ``zoh`` only arrivals do.

Rigid motions. For ``z`` in the kernel of ``K`` the state ``x = z``, ``v = u = 0``, every held
position ``y_ij = z_j`` (and every packet in flight carrying ``z_j``) is a fixed point of every
event, whatever the schedule, latency or loss. :meth:`Engine.project` removes that component
with the oblique projection ``ξ - ζ(Zᵀ x)`` (``Z`` an orthonormal kernel basis): it is a
projection whose kernel is exactly the fixed points, so with ``P`` it,
``P Φ₂ Φ₁ = P Φ₂ P Φ₁`` for any two event maps, and the growth of ``P ξ`` is that of the
quotient dynamics, the marginal rigid motions removed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Engine", "LinearNetwork"]

HOLDS = ("zoh", "neighbours", "predict")


@dataclass(frozen=True)
class LinearNetwork:
    """Who holds whom and the blocks of ``K``, about one equilibrium.

    Attributes:
        n: Number of robots.
        kv: Velocity damping k_v, 1/s.
        own: ``D_i`` blocks, shape (n, 2, 2), 1/s².
        pairs: Directed neighbour pairs ``(receiver i, sender j)``, shape (P, 2): both
            directions of every spring.
        coupling: ``O_ij`` blocks of the pairs, shape (P, 2, 2), 1/s².
        hears: Directed in-range pairs ``(receiver, sender)``, shape (Q, 2): every copy a
            beacon sends (neighbours and others within range).
        kernel: Orthonormal basis (2n, r) of the kernel of ``K`` (rigid motions and any
            mechanism), metres.
    """

    n: int
    kv: float
    own: np.ndarray
    pairs: np.ndarray
    coupling: np.ndarray
    hears: np.ndarray
    kernel: np.ndarray

    @classmethod
    def build(
        cls,
        stiffness: np.ndarray,
        edges: np.ndarray,
        kv: float,
        hears: np.ndarray | None = None,
        kernel: np.ndarray | None = None,
    ) -> LinearNetwork:
        """From ``K`` (2n, 2n), the undirected spring edges and the in-range pairs.

        Args:
            stiffness: Tangent stiffness, 1/s².
            edges: Undirected spring edges (m, 2).
            kv: Velocity damping, 1/s.
            hears: Undirected in-range pairs (a superset of ``edges``); default ``edges``.
            kernel: Kernel basis (2n, r); default the eigenvectors of ``K`` with
                ``|λ| <= 1e-9 max|λ|``.

        Returns:
            The network.
        """
        stiffness = np.asarray(stiffness, float)
        n = len(stiffness) // 2
        edges = np.asarray(edges, np.int64).reshape(-1, 2)
        blocks = stiffness.reshape(n, 2, n, 2)
        own = np.stack([blocks[i, :, i, :] for i in range(n)]) if n else np.zeros((0, 2, 2))
        pairs = np.vstack([edges, edges[:, ::-1]]) if len(edges) else np.zeros((0, 2), np.int64)
        order = np.lexsort((pairs[:, 1], pairs[:, 0]))
        pairs = pairs[order]
        coupling = (
            np.stack([blocks[i, :, j, :] for i, j in pairs]) if len(pairs) else np.zeros((0, 2, 2))
        )
        undirected = edges if hears is None else np.asarray(hears, np.int64).reshape(-1, 2)
        directed = np.vstack([undirected, undirected[:, ::-1]])
        directed = np.unique(directed, axis=0) if len(directed) else directed
        if kernel is None:
            values, vectors = np.linalg.eigh(stiffness)
            tol = 1e-9 * float(np.abs(values).max(initial=0.0))
            kernel = vectors[:, np.abs(values) <= tol]
        return cls(n, float(kv), own, pairs, coupling, directed, np.asarray(kernel, float))

    @property
    def stiffness(self) -> np.ndarray:
        """``K`` reassembled from the blocks, (2n, 2n), 1/s²."""
        out = np.zeros((self.n, 2, self.n, 2))
        for i in range(self.n):
            out[i, :, i, :] = self.own[i]
        for (i, j), block in zip(self.pairs.tolist(), self.coupling, strict=True):
            out[i, :, j, :] = block
        return out.reshape(2 * self.n, 2 * self.n)


class Engine:
    """The linearised fleet's state for a batch of B initial conditions, advanced lazily.

    Each robot's ``(x, v)`` is kept at the time of its last event (``clock``) with its ``u``
    constant since; held packets are ``(hx, hv)`` with their stamps ``hs`` (one stamp per pair,
    shared by the batch: the schedule is the same for every column).

    Args:
        network: The :class:`LinearNetwork`.
        hold: ``zoh``, ``neighbours`` or ``predict``.
        batch: Number of columns B.
        oracle: The ``dt`` neighbourhood: every evaluation reads the neighbours' *true*
            positions at that instant instead of held packets. Default false.
    """

    def __init__(self, network: LinearNetwork, hold: str, batch: int, oracle: bool = False):
        if hold not in HOLDS:
            raise ValueError(f"hold must be one of {HOLDS}")
        self.net = network
        self.hold = hold
        self.predict = hold == "predict"
        self.oracle = oracle
        n, pairs = network.n, len(network.pairs)
        self.x = np.zeros((n, 2, batch))
        self.v = np.zeros((n, 2, batch))
        self.u = np.zeros((n, 2, batch))
        self.hx = np.zeros((pairs, 2, batch))
        self.hv = np.zeros((pairs, 2, batch))
        self.hs = np.zeros(pairs)
        self.clock = np.zeros(n)
        # Pair index by (receiver, sender), and each receiver's pairs.
        self.pair_of = {(int(i), int(j)): p for p, (i, j) in enumerate(network.pairs.tolist())}
        receivers = network.pairs[:, 0] if pairs else np.zeros(0, np.int64)
        self.pairs_of = [np.flatnonzero(receivers == i) for i in range(n)]
        # Pairs are sorted by receiver: each receiver's pulls are one contiguous segment.
        self._hearing, self._starts = np.unique(receivers, return_index=True)

    # --- motion -------------------------------------------------------------------------

    def flow(self, i: int, t: float) -> None:
        """Advance robot ``i`` to time ``t`` (s) under its held input."""
        s = t - self.clock[i]
        if s != 0.0:
            self.x[i] += s * self.v[i] + (0.5 * s * s) * self.u[i]
            self.v[i] += s * self.u[i]
            self.clock[i] = t

    def flow_all(self, t: float) -> None:
        """Advance every robot to ``t`` (s)."""
        s = (t - self.clock)[:, None, None]
        self.x += s * self.v + 0.5 * s * s * self.u
        self.v += s * self.u
        self.clock[:] = t

    # --- control ------------------------------------------------------------------------

    def _held(self, rows: np.ndarray, t: float) -> np.ndarray:
        if self.oracle:
            senders = self.net.pairs[rows, 1]
            s = (t - self.clock[senders])[:, None, None]
            return self.x[senders] + s * self.v[senders] + 0.5 * s * s * self.u[senders]
        if not self.predict:
            return self.hx[rows]
        return self.hx[rows] + (t - self.hs[rows])[:, None, None] * self.hv[rows]

    def evaluate(self, i: int, t: float) -> None:
        """Recompute ``u_i`` at ``t`` from ``i``'s own state then and its held positions."""
        self.flow(i, t)
        rows = self.pairs_of[i]
        net = self.net
        u = -(net.own[i] @ self.x[i]) - net.kv * self.v[i]
        if len(rows):
            u -= np.einsum("pab,pbk->ak", net.coupling[rows], self._held(rows, t))
        self.u[i] = u

    def evaluate_all(self, t: float) -> None:
        """The inner loop's tick: every ``u_i`` recomputed at ``t``."""
        self.flow_all(t)
        net = self.net
        u = -np.einsum("iab,ibk->iak", net.own, self.x) - net.kv * self.v
        if len(net.pairs):
            pulls = np.einsum(
                "pab,pbk->pak", net.coupling, self._held(np.arange(len(net.pairs)), t)
            )
            u[self._hearing] -= np.add.reduceat(pulls, self._starts, axis=0)
        self.u[:] = u

    # --- radio --------------------------------------------------------------------------

    def packet(self, j: int, t: float) -> tuple[np.ndarray, np.ndarray]:
        """What robot ``j`` beacons at ``t``: copies of its ``(x_j, v_j)`` (m, m/s; (2, B))."""
        self.flow(j, t)
        return self.x[j].copy(), self.v[j].copy()

    def arrive(self, i: int, j: int, packet: tuple[np.ndarray, np.ndarray], stamp: float, t: float):
        """A copy of ``j``'s packet stamped ``stamp`` reaches ``i`` at ``t``: store, re-evaluate.

        Args:
            i: Receiver.
            j: Sender.
            packet: ``(x_j, v_j)`` at the stamp, (2, B) each.
            stamp: Send time, s.
            t: Arrival time, s.
        """
        p = self.pair_of.get((i, j))
        if p is not None and stamp >= self.hs[p]:
            self.hx[p], self.hv[p] = packet
            self.hs[p] = stamp
        self.evaluate(i, t)

    def store(self, p: int, packet: tuple[np.ndarray, np.ndarray], stamp: float) -> None:
        """Put a packet into pair ``p``'s slot without re-evaluating (the lifted maps' step)."""
        self.hx[p], self.hv[p] = packet
        self.hs[p] = stamp

    # --- rigid motions and size ---------------------------------------------------------

    def rigid_coefficients(self) -> np.ndarray:
        """``Zᵀ x`` (r, B): the kernel component of the displacement (robots at one time)."""
        return self.net.kernel.T @ self.x.reshape(2 * self.net.n, -1)

    def rigid(self, alpha: np.ndarray) -> np.ndarray:
        """The displacement ``Z α`` as (n, 2, B)."""
        return (self.net.kernel @ alpha).reshape(self.net.n, 2, -1)

    def project(self, packets: list[tuple[int, np.ndarray, np.ndarray]] = ()) -> None:
        """Remove the kernel component (see the module docstring); robots must share one time.

        Args:
            packets: Packets in flight ``(sender, x, v)``, changed in place.
        """
        z = self.rigid(self.rigid_coefficients())
        self.x -= z
        if len(self.net.pairs):
            self.hx -= z[self.net.pairs[:, 1]]
        for sender, x, _ in packets:
            x -= z[sender]

    def norms(self, packets: list[tuple[int, np.ndarray, np.ndarray]] = ()) -> np.ndarray:
        """Euclidean norm of each column over the whole state, packets in flight included."""
        total = sum(np.sum(a * a, axis=(0, 1)) for a in (self.x, self.v, self.u, self.hx, self.hv))
        for _, x, v in packets:
            total = total + np.sum(x * x, axis=0) + np.sum(v * v, axis=0)
        return np.sqrt(total)

    def scale(self, factors: np.ndarray, packets: list[tuple[int, np.ndarray, np.ndarray]] = ()):
        """Multiply each column of the state (and of the packets in flight) by ``factors``."""
        for a in (self.x, self.v, self.u, self.hx, self.hv):
            a *= factors
        for _, x, v in packets:
            x *= factors
            v *= factors
