"""Loss models: whether a copy in range reaches its receiver.

Two small interfaces, as in the ns-3 propagation module:

* ``delivery_probability(a, b)``: for a sender at ``a`` (shape (2,)) and receivers at ``b``
  (shape (m, 2)), the probability that each copy is received. Stateless models are defined by
  it alone; for a stateful model it is the long-run (stationary) probability.
* ``keep(src, receivers, a, b, t, rng)``: the channel's per-copy decision, a boolean mask of
  shape (m,). For a stateless model it is ``rng.random(m) < delivery_probability(a, b)``: one
  uniform draw per copy, the draws the channel has always made, so results do not change.
  Stateful models (Gilbert–Elliott) override it.

``CompositeLoss`` combines independent causes of loss: a copy survives only if every component
keeps it. Run ``python -m asyncmsn.radio.loss`` for the PRR-versus-distance table of the
default shadowing model.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
from scipy.special import ndtr, ndtri

from asyncmsn.radio.propagation import LogDistance


class LossModel(Protocol):
    """Interface of every loss model."""

    stateful: bool
    """True when ``keep`` depends on earlier copies (it then must see every copy in range)."""
    lossless: bool
    """True when no copy can be lost; the channel then never calls ``keep`` (no draws)."""

    def delivery_probability(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Probability in [0, 1] that each copy from ``a`` to a row of ``b`` is received."""
        ...

    def keep(
        self,
        src: int,
        receivers: np.ndarray,
        a: np.ndarray,
        b: np.ndarray,
        t: float,
        rng: np.random.Generator,
    ) -> np.ndarray:
        """Which of the copies from ``src`` at ``a`` to ``receivers`` at ``b`` survive."""
        ...


class StatelessLoss:
    """Base of the models whose copies are lost independently of each other."""

    stateful = False
    lossless = False
    """True when no copy can be lost: the channel then skips the model (and its draws)."""

    def delivery_probability(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Probability that each copy is received, shape (m,)."""
        raise NotImplementedError

    def keep(
        self,
        src: int,
        receivers: np.ndarray,
        a: np.ndarray,
        b: np.ndarray,
        t: float,
        rng: np.random.Generator,
    ) -> np.ndarray:
        """One uniform draw per copy against its delivery probability, shape (m,).

        Args:
            src: Sender id.
            receivers: Receiver ids, shape (m,).
            a: Sender position in metres, shape (2,).
            b: Receiver positions in metres, shape (m, 2).
            t: Send time in seconds (unused by stateless models).
            rng: The channel's loss stream; exactly m uniforms are drawn.

        Returns:
            True for the copies that are received.
        """
        return rng.random(len(b)) < self._threshold(a, b)

    def _threshold(self, a: np.ndarray, b: np.ndarray) -> np.ndarray | float:
        # What the uniforms are compared with; a scalar where all copies share it.
        return self.delivery_probability(a, b)


class NoLoss(StatelessLoss):
    """Every copy in range is received (the channel then draws nothing for loss)."""

    lossless = True

    def delivery_probability(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Ones, shape (m,)."""
        return np.ones(len(b))


class IndependentLoss(StatelessLoss):
    """Each copy is dropped independently with a fixed probability.

    Args:
        p: Drop probability per copy, dimensionless in [0, 1]. Default 0.
    """

    def __init__(self, p: float = 0.0):
        if not 0.0 <= p <= 1.0:
            raise ValueError(f"loss probability must be in [0, 1], got {p}")
        self.p = float(p)
        self.lossless = self.p == 0.0

    def delivery_probability(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """``1 - p`` for every receiver, shape (m,)."""
        return np.full(len(b), 1.0 - self.p)

    def _threshold(self, a: np.ndarray, b: np.ndarray) -> float:
        # The benchmark hot path: a scalar, not an array of equal probabilities.
        return 1.0 - self.p


class LogDistanceShadowing(StatelessLoss):
    """Log-distance path loss with log-normal shadowing and a receiver sensitivity.

    The received power of a copy over distance d is

        P(d) = P_t − PL(d0) − 10 η log10(d / d0) + X,   X ~ N(0, σ²)  (dBm),

    with d clipped below at d0, and the copy is received iff P(d) >= sensitivity, so its
    packet reception ratio is PRR(d) = Q((sensitivity − P̄(d)) / σ) with Q the standard normal
    tail and P̄ the mean power. Each copy draws its own X (no spatial correlation), realised as
    one uniform compared with PRR(d), which is the same event.

    The defaults (a 0 dBm IEEE 802.15.4 radio, 40 dB at 1 m as in free space at 2.4 GHz,
    η = 3, σ = 3 dB, sensitivity −100 dBm) put PRR = 0.5 at 100 m and the transitional region
    (PRR from 0.95 down to 0.05) between 68 m and 146 m, inside a 150 m range; PRR(150 m) is
    about 0.04, so the range cut-off hardly matters.

    Args:
        tx_power_dbm: Transmit power P_t in dBm. Default 0.
        reference_loss_db: Path loss PL(d0) at the reference distance in dB. Default 40.
        reference_distance: Reference distance d0 in metres, > 0. Default 1.
        exponent: Path-loss exponent η, dimensionless, > 0. Default 3.
        sigma_db: Shadowing standard deviation σ in dB, >= 0 (0: a sharp disc). Default 3.
        sensitivity_dbm: Receiver sensitivity in dBm. Default −100.
    """

    def __init__(
        self,
        tx_power_dbm: float = 0.0,
        reference_loss_db: float = 40.0,
        reference_distance: float = 1.0,
        exponent: float = 3.0,
        sigma_db: float = 3.0,
        sensitivity_dbm: float = -100.0,
    ):
        if reference_distance <= 0 or exponent <= 0 or sigma_db < 0:
            raise ValueError("need reference_distance > 0, exponent > 0 and sigma_db >= 0")
        self.tx_power_dbm = float(tx_power_dbm)
        self.reference_loss_db = float(reference_loss_db)
        self.reference_distance = float(reference_distance)
        self.exponent = float(exponent)
        self.sigma_db = float(sigma_db)
        self.sensitivity_dbm = float(sensitivity_dbm)
        self._mean = LogDistance(tx_power_dbm, reference_loss_db, reference_distance, exponent)

    def mean_rx_power_dbm(self, d: np.ndarray | float) -> np.ndarray:
        """Mean received power P̄(d) in dBm at distances ``d`` in metres (vectorised)."""
        return self._mean.rx_power_dbm(d)

    def prr(self, d: np.ndarray | float) -> np.ndarray:
        """Packet reception ratio at distances ``d`` in metres (vectorised), in [0, 1]."""
        margin = self.mean_rx_power_dbm(d) - self.sensitivity_dbm
        if self.sigma_db == 0:
            return (margin >= 0).astype(float)
        # Q((sens − P̄)/σ) = Φ((P̄ − sens)/σ).
        return ndtr(margin / self.sigma_db)

    def distance_at(self, prr: float) -> float:
        """Distance in metres at which the PRR equals ``prr`` (in (0, 1); needs σ > 0)."""
        margin = self.sigma_db * float(ndtri(prr))
        budget = self.tx_power_dbm - self.reference_loss_db - self.sensitivity_dbm - margin
        return self.reference_distance * 10.0 ** (budget / (10.0 * self.exponent))

    def delivery_probability(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """PRR at each receiver's distance from ``a``, shape (m,)."""
        return self.prr(np.hypot(b[:, 0] - a[0], b[:, 1] - a[1]))

    def keep_with_power(
        self, a: np.ndarray, b: np.ndarray, rng: np.random.Generator
    ) -> tuple[np.ndarray, np.ndarray]:
        """``keep``'s decision and each copy's received power in dBm from the same draw.

        The uniform u that ``keep`` compares with PRR(d) gives the shadowing term
        X = −σ Φ⁻¹(u) ~ N(0, σ²), and u < PRR(d) is exactly P̄(d) + X > sensitivity: the
        copies kept are ``keep``'s, bit for bit, and their powers are P̄(d) + X.

        Args:
            a: Sender position in metres, shape (2,).
            b: Receiver positions in metres, shape (m, 2).
            rng: The channel's loss stream; exactly m uniforms are drawn.

        Returns:
            The kept mask, shape (m,), and the powers in dBm, shape (m,).
        """
        d = np.hypot(b[:, 0] - a[0], b[:, 1] - a[1])
        u = rng.random(len(b))
        kept = u < self.prr(d)
        power = self.mean_rx_power_dbm(d)
        if self.sigma_db > 0:
            power = power - self.sigma_db * ndtri(u)
        return kept, power


class Walls(Protocol):
    """What ``WallShadowing`` needs of the world (``asyncmsn.world.World`` has it)."""

    def walls_crossed(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Walls the straight path from ``a`` (2,) to each row of ``b`` (m, 2) crosses."""
        ...


class WallShadowing(StatelessLoss):
    """Obstacles in the way: each wall a copy's straight path crosses passes it or stops it.

    ``delivery_probability = penetration ** walls``, where ``walls`` counts every wall of the
    world the straight line from sender to receiver crosses (``World.walls_crossed``: a
    polygon or a disc in the way is two, one for each side). A copy nothing stands in the way
    of is always received, as far as this model goes; compose it with the others
    (``radio.loss: [{kind: walls}, {kind: shadowing}]``) for the rest of the channel.

    Args:
        walls: The world the robots move in.
        penetration: Probability that a copy passes one wall, dimensionless in [0, 1].
            Default 0 (walls stop radio).
    """

    def __init__(self, walls: Walls, penetration: float = 0.0):
        if not 0.0 <= penetration <= 1.0:
            raise ValueError(f"penetration must be in [0, 1], got {penetration}")
        self.walls = walls
        self.penetration = float(penetration)
        self.lossless = self.penetration == 1.0

    def delivery_probability(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """``penetration`` to the power of the walls crossed, shape (m,)."""
        return self.penetration ** self.walls.walls_crossed(a, b).astype(float)


class GilbertElliott:
    """Burst loss: a two-state (good/bad) Markov chain per directed link ``src → dst``.

    Each link's chain advances once per copy offered on it (every copy in range, whatever the
    other loss causes do to it); the copy is then lost with the loss probability of the new
    state. A link first used starts in the stationary distribution, drawn from the stream.
    States are stored sparsely, per sender as sorted receiver ids and their states, so memory
    grows with the links in use, never as n².

    Stationary loss: e_g·r/(p+r) + e_b·p/(p+r); with e_b = 1 and e_g = 0 the bursts of
    consecutive losses are the bad sojourns, geometric with mean 1/r copies.

    Each broadcast draws 2m uniforms from the stream: m for the state steps, then m for the
    losses.

    Args:
        p: Probability per copy of going from good to bad, dimensionless in [0, 1].
            Default 0.05.
        r: Probability per copy of going from bad to good, dimensionless in (0, 1].
            Default 0.5.
        loss_good: Loss probability e_g in the good state, in [0, 1]. Default 0.
        loss_bad: Loss probability e_b in the bad state, in [0, 1]. Default 1.
    """

    stateful = True
    lossless = False

    def __init__(
        self, p: float = 0.05, r: float = 0.5, loss_good: float = 0.0, loss_bad: float = 1.0
    ):
        if not (0.0 <= p <= 1.0 and 0.0 < r <= 1.0):
            raise ValueError(f"need 0 <= p <= 1 and 0 < r <= 1, got p={p}, r={r}")
        if not (0.0 <= loss_good <= 1.0 and 0.0 <= loss_bad <= 1.0):
            raise ValueError("loss_good and loss_bad must be in [0, 1]")
        self.p, self.r = float(p), float(r)
        self.loss_good, self.loss_bad = float(loss_good), float(loss_bad)
        self.pi_bad = self.p / (self.p + self.r)
        """Stationary probability of the bad state."""
        self._links: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    @property
    def stationary_loss(self) -> float:
        """Long-run fraction of copies lost on a link."""
        return self.loss_good * (1.0 - self.pi_bad) + self.loss_bad * self.pi_bad

    @property
    def mean_bad_burst(self) -> float:
        """Mean length of a bad sojourn in copies (1/r)."""
        return 1.0 / self.r

    @property
    def links(self) -> int:
        """Number of links with a stored state."""
        return sum(len(dst) for dst, _ in self._links.values())

    def delivery_probability(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """The stationary delivery probability for every receiver, shape (m,)."""
        return np.full(len(b), 1.0 - self.stationary_loss)

    def keep(
        self,
        src: int,
        receivers: np.ndarray,
        a: np.ndarray,
        b: np.ndarray,
        t: float,
        rng: np.random.Generator,
    ) -> np.ndarray:
        """Advance the chains of links ``src → receivers`` one step and draw the losses.

        Args:
            src: Sender id.
            receivers: Sorted receiver ids, shape (m,).
            a: Sender position in metres (unused).
            b: Receiver positions in metres, shape (m, 2) (unused).
            t: Send time in seconds (unused: the chain counts copies, not seconds).
            rng: The channel's loss stream.

        Returns:
            True for the copies that are received.
        """
        m = len(receivers)
        if m == 0:
            return np.zeros(0, dtype=bool)
        step = rng.random(m)
        fresh = step < self.pi_bad
        stored = self._links.get(src)
        if stored is None:
            bad = fresh
            self._links[src] = (receivers.copy(), bad.copy())
        else:
            dst, state = stored
            pos = np.minimum(np.searchsorted(dst, receivers), len(dst) - 1)
            known = dst[pos] == receivers
            # Bad stays bad with probability 1 − r; good turns bad with probability p.
            moved = np.where(state[pos], step >= self.r, step < self.p)
            bad = np.where(known, moved, fresh)
            state[pos[known]] = bad[known]
            if not known.all():
                new = ~known
                dst = np.concatenate([dst, receivers[new]])
                state = np.concatenate([state, bad[new]])
                order = np.argsort(dst, kind="stable")
                self._links[src] = (dst[order], state[order])
        loss = np.where(bad, self.loss_bad, self.loss_good)
        return rng.random(m) >= loss


class CompositeLoss:
    """Independent causes of loss: a copy survives only if every component keeps it.

    The stateless components' probabilities multiply into one uniform draw per copy (the same
    law as a draw per component, with fewer draws); each stateful component then sees every
    copy in range, in the order given.

    Args:
        models: The loss models to combine.
    """

    def __init__(self, *models: LossModel):
        self.models = models
        self.stateless = [model for model in models if not model.stateful]
        self.stateful_models = [model for model in models if model.stateful]
        self.stateful = bool(self.stateful_models)
        self.lossless = all(model.lossless for model in models)

    def delivery_probability(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Product of the components' probabilities, shape (m,)."""
        prob = np.ones(len(b))
        for model in self.models:
            prob *= model.delivery_probability(a, b)
        return prob

    def keep(
        self,
        src: int,
        receivers: np.ndarray,
        a: np.ndarray,
        b: np.ndarray,
        t: float,
        rng: np.random.Generator,
    ) -> np.ndarray:
        """The copies every component keeps, shape (m,); arguments as ``StatelessLoss.keep``."""
        kept = np.ones(len(b), dtype=bool)
        if self.stateless:
            prob = np.ones(len(b))
            for model in self.stateless:
                prob *= model.delivery_probability(a, b)
            kept = rng.random(len(b)) < prob
        for model in self.stateful_models:
            kept &= model.keep(src, receivers, a, b, t, rng)
        return kept

    def find(self, kind: type) -> object | None:
        """The first component of type ``kind``, or ``None``."""
        return next((model for model in self.models if isinstance(model, kind)), None)


def prr_table(
    model: LogDistanceShadowing | None = None, distances: np.ndarray | None = None
) -> str:
    """A Markdown table of PRR versus distance.

    Args:
        model: The shadowing model. Default: ``LogDistanceShadowing()`` (the defaults).
        distances: Distances in metres. Default 0, 20, ..., 200.

    Returns:
        Rows ``| distance (m) | mean power (dBm) | PRR |``.
    """
    model = model or LogDistanceShadowing()
    d = np.arange(0.0, 201.0, 20.0) if distances is None else np.asarray(distances, dtype=float)
    rows = ["| distance (m) | mean power (dBm) | PRR |", "| ---: | ---: | ---: |"]
    for di, power, prr in zip(d, model.mean_rx_power_dbm(d), model.prr(d), strict=True):
        rows.append(f"| {di:g} | {power:.1f} | {prr:.3f} |")
    return "\n".join(rows)


if __name__ == "__main__":
    print(prr_table())
