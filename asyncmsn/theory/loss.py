"""Mean-square stability under independent per-copy loss: a Markov jump linear system.

With synchronous beacons and a constant latency (:mod:`asyncmsn.theory.lifted`) the copies
of a round all arrive at one instant ``t_k + r``. Copy ``q = (i ← j)`` survives with
probability ``κ_q`` (``radio.loss``'s ``delivery_probability`` at the equilibrium, so
independent and distance-dependent loss alike), independently of every other copy and of the
past. The period map is ``Φ(σ) = B J(σ) A`` with ``A`` the events before the arrivals, ``B``
those after, and ``J(σ)`` the arrivals of the surviving copies. Let ``b_p`` say that the copy
of neighbour pair ``p`` (receiver i) survived and ``a_i`` that *some* copy reached ``i``
(neighbour or not: every arrival re-evaluates the receiver). A surviving copy stores its
packet, and ``u_i`` is re-evaluated iff ``a_i``; since ``a_i b_p = b_p`` and the evaluation
is affine in the held positions,

    J(σ) = I + Σ_i a_i G_i + Σ_p b_p H_p,
    G_i = E_i - I,    H_p = E_i S_p - E_i,

with ``E_i`` the evaluation of ``u_i`` and ``S_p`` the store into pair ``p`` (tested against
the event-by-event arrivals for random loss patterns). ``Φ(σ_k)`` are i.i.d., so the second
moment ``M_k = E[ξ_k ξ_kᵀ]`` obeys the linear recursion (Costa, Fragoso & Marques, *Discrete-
Time Markov Jump Linear Systems*, 2005, §3.2, for i.i.d. modes)

    M_{k+1} = B ( J̄ N J̄ᵀ + Σ_i Σ_{s,t ∈ T_i} Cov(β_s, β_t) C_s N C_tᵀ ) Bᵀ,   N = A M_k Aᵀ,

with ``J̄ = E[J]``, ``T_i = {a_i} ∪ {b_p : p into i}``, ``C`` the matching ``G`` or ``H``, and
indicators of different receivers independent. With ``π_i = Π_q (1 - κ_q)`` over the copies
in range of ``i``: ``Var a_i = π_i (1 - π_i)``, ``Cov(a_i, b_p) = π_i κ_p``,
``Var b_p = κ_p (1 - κ_p)``, and distinct ``b`` are uncorrelated. The system is mean-square
stable iff the spectral radius ``ρ`` of that operator is below 1; ``sqrt(ρ)`` is the
per-period contraction of the RMS state. The rigid fixed points are removed by the oblique
projection ``P`` of :class:`~asyncmsn.theory.lifted.Layout` (``P Φ(σ) (I - P) = 0`` for
every ``σ``), so the operator used is ``M ↦ P L(M) Pᵀ``.

Mean-square stability implies almost-sure stability, not conversely: near the boundary a
run can converge although the second moment grows. The almost-sure rate is estimated by
:mod:`asyncmsn.theory.montecarlo`.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import scipy.linalg
import scipy.sparse.linalg

from asyncmsn.theory.lifted import SynchronousModel

__all__ = ["arrival_terms", "mean_square_contraction", "second_moment_operator"]


def arrival_terms(model: SynchronousModel) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """``G_i`` per robot and ``H_p`` per neighbour pair, on the mid-period state.

    Args:
        model: The synchronous model.

    Returns:
        ``(G, H)``: lists of (mid.size, mid.size) arrays.
    """
    mid = model.mid
    eye = np.eye(mid.size)
    stamp = model.r - model.tau

    def run(i: int, pair: int | None) -> np.ndarray:
        engine, rounds = mid.load(eye, model.hold, model.r, model.oracle)
        if pair is not None:
            sender = int(model.net.pairs[pair, 1])
            x, v = rounds[model.q]
            engine.store(pair, (x[sender], v[sender]), stamp)
        engine.evaluate(i, model.r)
        return mid.dump(engine, rounds, model.r)

    evaluated = [run(i, None) for i in range(model.net.n)]
    g = [e - eye for e in evaluated]
    h = [run(int(i), p) - evaluated[int(i)] for p, (i, _) in enumerate(model.net.pairs.tolist())]
    return g, h


def _rows(matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    rows = np.flatnonzero(np.any(matrix != 0, axis=1))
    return rows, matrix[rows]


def second_moment_operator(
    model: SynchronousModel, keep: np.ndarray, project: bool = True
) -> Callable[[np.ndarray], np.ndarray]:
    """The map ``M_k ↦ M_{k+1} = E[Φ M_k Φᵀ]`` of the module docstring.

    Args:
        model: Synchronous beacons, hold, latency, inner loop (phase of period 0 when the
            ticks drift against the beacons).
        keep: Delivery probability ``κ_q`` of each in-range copy, rows of
            ``model.net.hears`` (dimensionless).
        project: Apply the rigid projection ``P`` after each period. Default true.

    Returns:
        A function of a (size, size) second moment (``model.layout``) returning the next.
    """
    keep = np.asarray(keep, float)
    net = model.net
    before, after = model.before(), model.after()
    if project:
        after = model.layout.projection() @ after
    g, h = arrival_terms(model)
    hears = net.hears
    copy_of = {(int(i), int(j)): q for q, (i, j) in enumerate(hears.tolist())}
    kappa_pair = np.array([keep[copy_of[(int(i), int(j))]] for i, j in net.pairs.tolist()])
    silent = np.ones(net.n)
    for (i, _), k in zip(hears.tolist(), keep.tolist(), strict=True):
        silent[i] *= 1.0 - k
    mean = np.eye(model.mid.size)
    for i in range(net.n):
        mean += (1.0 - silent[i]) * g[i]
    for p in range(len(net.pairs)):
        mean += kappa_pair[p] * h[p]
    # Every receiver's terms stacked: rows V (C_s restricted to its nonzero rows), where they
    # go (``place``), and the covariance of the indicators behind each pair of rows.
    values, place, weights = [], [], []
    for i in range(net.n):
        pairs = np.flatnonzero(net.pairs[:, 0] == i)
        terms = [_rows(g[i])] + [_rows(h[p]) for p in pairs]
        cov = np.diag([silent[i] * (1 - silent[i])] + [k * (1 - k) for k in kappa_pair[pairs]])
        cov[0, 1:] = cov[1:, 0] = silent[i] * kappa_pair[pairs]
        if not np.any(cov):
            continue
        owner = np.concatenate([np.full(len(rows), s) for s, (rows, _) in enumerate(terms)])
        weights.append(cov[np.ix_(owner, owner)])
        values.extend(v for _, v in terms)
        place.extend(rows for rows, _ in terms)
    stacked = np.vstack(values) if values else np.zeros((0, model.mid.size))
    rows = np.concatenate(place) if place else np.zeros(0, np.int64)
    selector = np.zeros((model.mid.size, len(rows)))
    selector[rows, np.arange(len(rows))] = 1.0
    weight = scipy.linalg.block_diag(*weights) if weights else np.zeros((0, 0))

    def apply(second: np.ndarray) -> np.ndarray:
        inner = before @ second @ before.T
        out = mean @ inner @ mean.T
        if len(rows):
            out += selector @ (weight * (stacked @ inner @ stacked.T)) @ selector.T
        return after @ out @ after.T

    return apply


def mean_square_contraction(model: SynchronousModel, keep: np.ndarray, tol: float = 1e-9) -> float:
    """RMS contraction per period, ``sqrt(ρ)``, under i.i.d. per-copy loss (module docstring).

    Args:
        model: Synchronous beacons, hold, latency, inner loop (phase of period 0 when the
            ticks drift against the beacons).
        keep: Delivery probability ``κ_q`` of each in-range copy, rows of
            ``model.net.hears`` (dimensionless).
        tol: ARPACK's relative tolerance. Default 1e-9.

    Returns:
        ``sqrt`` of the spectral radius of the projected second-moment operator
        (dimensionless, per period).
    """
    step = second_moment_operator(model, keep)
    size = model.layout.size

    def apply(flat: np.ndarray) -> np.ndarray:
        return step(flat.reshape(size, size)).ravel()

    operator = scipy.sparse.linalg.LinearOperator((size * size, size * size), matvec=apply)
    start = np.eye(size).ravel()
    value = scipy.sparse.linalg.eigs(operator, k=1, which="LM", v0=start, tol=tol)[0]
    return float(np.sqrt(np.abs(value[0])))
