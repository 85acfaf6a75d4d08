"""Top Lyapunov exponent of the random event-driven linear fleet, by Monte Carlo.

With jittered beacons (``radio.jitter > 0``), random latency or loss the linearised fleet of
:mod:`asyncmsn.theory.network` is a linear system whose state jumps at random instants:
each robot beacons at its own renewal process (a phase uniform in ``[0, h)``, then intervals
``h (1 + jitter (U - 1/2))``, ``U`` uniform, as ``Robot.run``), each copy in range survives
with its delivery probability and arrives after its own delay (constant, uniform or
exponential, as ``radio.latency``), every arrival stores the packet if it is the newest of
its sender and re-evaluates the receiver, and the inner loop of ``neighbours`` / ``predict``
ticks at ``m / control_rate``. Its products of random maps have an almost-sure growth rate,
the top Lyapunov exponent (Furstenberg & Kesten 1960; Oseledets 1968)

    γ = lim_{T → ∞} (1/T) log |P ξ(T)|     (per beacon period h, ``P`` the rigid projection),

the same for almost every initial state and realisation. Each replication advances one
random initial state for ``burn_in + periods`` beacon periods, projects out the rigid fixed
points and renormalises at every multiple of ``h`` (:meth:`Engine.project`), and averages
``log`` of the growth over the last ``periods``. Replications use independent streams
spawned from one ``numpy.random.SeedSequence``; the estimate is their mean and its standard
error their standard deviation over ``sqrt(R)``. The per-period factor is ``exp(γ)``: below
1 the linearised fleet converges almost surely.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np

from asyncmsn.theory.network import Engine, LinearNetwork

__all__ = ["Delay", "Lyapunov", "lyapunov_exponent", "replicate"]


@dataclass(frozen=True)
class Delay:
    """Per-copy latency, seconds.

    ``constant`` (``value``), ``uniform`` (``low``, ``high``) or ``exponential`` (``mean``).
    """

    kind: str = "constant"
    value: float = 0.0
    low: float = 0.0
    high: float = 0.0
    mean: float = 0.0

    def draw(self, rng: np.random.Generator, size: int) -> np.ndarray:
        """``size`` delays, seconds."""
        if self.kind == "uniform":
            return rng.uniform(self.low, self.high, size)
        if self.kind == "exponential":
            return rng.exponential(self.mean, size)
        return np.full(size, self.value)

    @property
    def random(self) -> bool:
        """Whether the delay varies from copy to copy."""
        return (self.kind == "uniform" and self.high > self.low) or self.kind == "exponential"


@dataclass(frozen=True)
class Lyapunov:
    """A Monte Carlo estimate of the top Lyapunov exponent.

    Attributes:
        exponent: Mean over the replications, per beacon period (dimensionless).
        stderr: Its standard error (0 with one replication).
        replications: The per-replication estimates.
        periods: Periods averaged in each replication (after the burn-in).
    """

    exponent: float
    stderr: float
    replications: np.ndarray
    periods: int

    @property
    def factor(self) -> float:
        """``exp(exponent)``: the almost-sure contraction per period."""
        return math.exp(self.exponent)

    @property
    def factor_stderr(self) -> float:
        """Standard error of ``factor`` (delta method)."""
        return self.factor * self.stderr


def run_replication(
    network: LinearNetwork,
    hold: str,
    h: float,
    rng: np.random.Generator,
    periods: int,
    burn_in: int,
    jitter: float = 0.0,
    delay: Delay = Delay(),
    keep: np.ndarray | None = None,
    control_rate: float | None = None,
    oracle: bool = False,
) -> float:
    """One realisation's mean ``log`` growth per period over ``periods`` after ``burn_in``.

    Args:
        network: The linearised network.
        hold: ``zoh``, ``neighbours`` or ``predict``.
        h: Nominal beacon period, s.
        rng: This replication's stream.
        periods: Periods averaged.
        burn_in: Periods run first and not counted.
        jitter: ``radio.jitter`` (fraction of the period, < 1).
        delay: Per-copy latency.
        keep: Delivery probability of each copy (rows of ``network.hears``); default 1.
        control_rate: Inner-loop rate, Hz (``neighbours`` / ``predict``); ``None`` under
            ``zoh``.
        oracle: The ``dt`` oracle (true neighbour positions). Default false.

    Returns:
        The mean log growth per period (dimensionless).
    """
    n = network.n
    engine = Engine(network, hold, 1, oracle)
    engine.x[:] = rng.normal(size=engine.x.shape)
    engine.v[:] = rng.normal(size=engine.v.shape)
    if len(network.pairs):
        engine.hx[:] = engine.x[network.pairs[:, 1]]
    hears = network.hears
    audience = [hears[hears[:, 1] == j, 0] for j in range(n)]
    copy_index = [np.flatnonzero(hears[:, 1] == j) for j in range(n)]
    keep = np.ones(len(hears)) if keep is None else np.asarray(keep, float)
    # Events: (time, priority, counter, kind, data); arrivals are urgent, as in the channel.
    queue: list = []
    counter = 0
    for j in range(n):
        phase = rng.uniform(0.0, h) if jitter > 0 else 0.0
        queue.append((phase, 1, counter, "beacon", j))
        counter += 1
    if hold != "zoh" and control_rate:
        queue.append((1.0 / control_rate, 1, counter, "tick", 1))
        counter += 1
    queue.append((h, 2, counter, "measure", 1))
    counter += 1
    heapq.heapify(queue)
    in_flight: dict[int, tuple[int, np.ndarray, np.ndarray]] = {}
    total, counted = 0.0, 0
    while True:
        t, _, _, kind, data = heapq.heappop(queue)
        if kind == "arrival":
            key, receiver, stamp = data
            sender, x, v, left = in_flight[key]
            engine.arrive(receiver, sender, (x, v), stamp, t)
            if left == 1:
                del in_flight[key]
            else:
                in_flight[key] = (sender, x, v, left - 1)
        elif kind == "beacon":
            j = data
            x, v = engine.packet(j, t)
            kept = rng.random(len(audience[j])) < keep[copy_index[j]]
            receivers = audience[j][kept]
            if len(receivers):
                delays = delay.draw(rng, len(receivers))
                key = counter
                in_flight[key] = (j, x, v, len(receivers))
                for i, d in zip(receivers.tolist(), delays.tolist(), strict=True):
                    counter += 1
                    heapq.heappush(queue, (t + d, 0, counter, "arrival", (key, i, t)))
                counter += 1
            wait = h * (1.0 + jitter * (rng.random() - 0.5)) if jitter > 0 else h
            heapq.heappush(queue, (t + wait, 1, counter, "beacon", j))
            counter += 1
        elif kind == "tick":
            engine.evaluate_all(t)
            step = data + 1
            heapq.heappush(queue, (step / control_rate, 1, counter, "tick", step))
            counter += 1
        else:  # measure: one nominal period has passed
            engine.flow_all(t)
            packets = [(s, x, v) for s, x, v, _ in in_flight.values()]
            engine.project(packets)
            norm = float(engine.norms(packets)[0])
            if data > burn_in:
                total += math.log(norm)
                counted += 1
                if counted == periods:
                    return total / periods
            engine.scale(np.array([1.0 / norm]), packets)
            heapq.heappush(queue, ((data + 1) * h, 2, counter, "measure", data + 1))
            counter += 1


def replicate(
    network: LinearNetwork,
    hold: str,
    h: float,
    seed: int | np.random.SeedSequence = 0,
    replications: int = 8,
    periods: int = 200,
    burn_in: int = 20,
    **model,
) -> Lyapunov:
    """The top Lyapunov exponent over independent replications (module docstring).

    Args:
        network: The linearised network.
        hold: ``zoh``, ``neighbours`` or ``predict``.
        h: Nominal beacon period, s.
        seed: Root seed (an int or a ``SeedSequence``); replication ``r`` uses its ``r``-th
            spawned child. Default 0.
        replications: Independent replications R (>= 1). Default 8.
        periods: Periods averaged per replication. Default 200.
        burn_in: Periods discarded first. Default 20.
        **model: ``jitter``, ``delay``, ``keep``, ``control_rate``, ``oracle`` of
            :func:`run_replication`.

    Returns:
        The :class:`Lyapunov` estimate.
    """
    root = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    values = np.array(
        [
            run_replication(
                network, hold, h, np.random.default_rng(child), periods, burn_in, **model
            )
            for child in root.spawn(replications)
        ]
    )
    stderr = float(values.std(ddof=1) / math.sqrt(len(values))) if len(values) > 1 else 0.0
    return Lyapunov(float(values.mean()), stderr, values, periods)


lyapunov_exponent = replicate
