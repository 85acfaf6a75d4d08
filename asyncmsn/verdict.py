"""The stability verdict: a watch on the dynamics and the rule that judges it.

The verdict is judged on the run's dynamics, not on the logging grid. The simulation feeds a
:class:`Watch` with exact observations of the state (potential and kinetic energy, the
fastest robot, how many robots move) at its own instants: every ``verdict.watch_interval``
(default the beacon period), at the end of the warm-up, and at every logged sample. The
:class:`VerdictRule` then turns what the watch saw into ``converged``, ``unstable`` or
``undecided`` (see ``docs/verdict.md``).

Divergence is measured on the perturbation, never on the total energy alone: the kinetic
energy plus the potential's excess over the best level known so far,

    E_p(t) = K(t) + P(t) - P_min(t),    P_min(t) = min over watched s in [t_w, t] of P(s),

against the energy the run had to spend above that level once its robots had heard their
neighbours (the warm-up ``t_w``), plus what the graph's changes brought since:

    E_ref(t) = max over watched s in [0, t_w] of (K + P)(s) + G(t) - P_min(t),

``G(t)`` the sum over watched instants after ``t_w`` of the positive changes of ``P`` that
the graph's changes alone make at that instant's positions (a new edge brings its stored
energy with it). A passive run (``dV/dt <= 0`` on each graph) keeps ``E_p <= E_ref`` for
ever, whatever it settles into (a lower minimum, a frustrated one, off a saddle); one that
draws energy from its sampled-data control grows ``E_p`` past any multiple of ``E_ref``,
even around a stressed equilibrium whose stored potential dwarfs the perturbation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

WATCH_COLUMNS = ("t", "potential_energy", "kinetic_energy", "max_speed", "n_moving", "n_running")
"""The columns of :meth:`Watch.table`: s, m²/s², m²/s², m/s and two counts of robots."""


class Watch:
    """What the verdict is judged on, observed exactly at instants of the simulator's choice.

    Args:
        warmup: Seconds the robots need to hear their neighbours (neighbour timeout plus a
            beacon period); the reference energy is the largest total energy up to it, and
            the best-known potential level is taken from it on.
        divergence_factor: Growth of the perturbation energy over its reference that means
            divergence (dimensionless).
        energy_floor: Perturbation energy in m²/s² below which nothing counts as divergence.

    Attributes:
        divergence: ``(t, reason)`` of the first divergent observation, else ``None``.
    """

    def __init__(self, warmup: float, divergence_factor: float, energy_floor: float):
        self.warmup = warmup
        self.divergence_factor = divergence_factor
        self.energy_floor = energy_floor
        self.reference = -math.inf
        """Largest finite total energy observed up to the warm-up, m²/s²."""
        self.settled = math.inf
        """Lowest potential energy observed from the warm-up on, m²/s²."""
        self.added = 0.0
        """Potential energy the graph's changes brought after the warm-up, m²/s²."""
        self.divergence: tuple[float, str] | None = None
        self._rows: list[tuple[float, float, float, float, int, int]] = []
        self._perturbation: list[float] = []

    def observe(
        self,
        t: float,
        potential: float,
        kinetic: float,
        max_speed: float,
        n_moving: int,
        n_running: int,
        added: float = 0.0,
    ) -> str | None:
        """Record the state at ``t``; why it shows divergence, or ``None``.

        Args:
            t: Time of the observation, s (not earlier than the previous one).
            potential: Potential energy of the graph in use, m²/s².
            kinetic: Kinetic energy of the running robots, m²/s².
            max_speed: Speed of the fastest running robot, m/s.
            n_moving: Running robots at or above the rest speed.
            n_running: Running robots.
            added: Change of ``potential`` that the graph's changes since the previous
                observation alone make (at the positions now), m²/s². Default 0.

        Returns:
            The reason for the first divergent observation (``None`` for every later one).
        """
        if self._rows and self._rows[-1][0] == t:
            return None  # the same instant seen twice (a sample and a probe)
        self._rows.append((t, potential, kinetic, max_speed, n_moving, n_running))
        energy = potential + kinetic
        reason = None
        if not math.isfinite(energy):
            self._perturbation.append(math.nan)
            reason = "non-finite energy"
        else:
            if t <= self.warmup:
                self.reference = max(self.reference, energy)
            if t > self.warmup and math.isfinite(added):
                self.added += max(added, 0.0)
            if t >= self.warmup:
                self.settled = min(self.settled, potential)
                excess = energy - self.settled
                available = self.reference + self.added - self.settled
                self._perturbation.append(excess)
                if excess > max(self.divergence_factor * available, self.energy_floor):
                    reason = (
                        f"perturbation energy {excess:.3g} exceeded {self.divergence_factor:g}x "
                        f"the {available:.3g} available after warm-up"
                    )
            else:
                self._perturbation.append(math.nan)
        if reason is None or self.divergence is not None:
            return None
        self.divergence = (t, reason)
        return reason

    def table(self) -> pd.DataFrame:
        """Every observation, in time order, with ``perturbation_energy`` (NaN in warm-up)."""
        table = pd.DataFrame(self._rows, columns=list(WATCH_COLUMNS))
        table["perturbation_energy"] = np.array(self._perturbation, dtype=float)
        return table


@dataclass(frozen=True)
class Verdict:
    """What the rule says of a run.

    Attributes:
        verdict: ``converged``, ``unstable`` or ``undecided``.
        reason: Why, in words.
        decay_rate: ``-d log(K + P)/dt`` of the total energy over the final ``window`` of
            the run, 1/s (positive: decaying).
        at_rest_since: Time in s from which every running robot has been continuously slower
            than the rest speed to the end, ``None`` if one still moves at the end.
    """

    verdict: str
    reason: str
    decay_rate: float
    at_rest_since: float | None = field(default=None)


@dataclass(frozen=True)
class VerdictRule:
    """The rule that turns a :class:`Watch` into ``converged``, ``unstable`` or ``undecided``.

    Applied in this order:

    1. ``unstable`` if any observation is not finite, or the perturbation energy ever
       exceeds ``divergence_factor`` times the energy available after warm-up (and
       ``energy_floor``); see the module docstring. The simulation applies the same test
       to every observation as it is made and, with ``stop_on_divergence``, ends the run
       there.
    2. ``converged`` if every running robot has been slower than ``speed_tol`` without a
       break for at least ``rest_window`` seconds at the end of the run (``at_rest_since``),
       and the perturbation energy did not grow by more than a relative ``growth_tol`` over
       that window. A frustrated local minimum (energy > 0 but at rest) is converged: the
       verdict is about settling, however late in the run it happened.
    3. ``undecided`` otherwise, saying how many robots still move and how fast (run longer).

    Attributes:
        window: Fraction of the run, at its end, over which the decay rate is fitted.
            Default 0.2.
        rest_window: Seconds the robots must have been at rest at the end; ``None`` (the
            default) for twice the warm-up, so that every robot has heard its neighbours at
            rest and acted on it.
        speed_tol: Speed in m/s below which a robot counts as at rest. Default 0.05.
        growth_tol: Relative perturbation-energy growth tolerated over the rest window.
            Default 1e-3.
        divergence_factor: Perturbation-energy growth factor that means divergence.
            Default 100.
        energy_floor: Perturbation energy in m²/s² below which nothing counts as
            divergence. Default 1e-9.
        stop_on_divergence: Whether a simulation ends at the first divergent observation.
            Default true.
        watch_interval: Seconds between the watch's own observations; ``None`` (the
            default) for the beacon period.
    """

    window: float = 0.2
    rest_window: float | None = None
    speed_tol: float = 0.05
    growth_tol: float = 1e-3
    divergence_factor: float = 100.0
    energy_floor: float = 1e-9
    stop_on_divergence: bool = True
    watch_interval: float | None = None

    @classmethod
    def from_config(cls, cfg) -> VerdictRule:
        """The rule a scenario's ``verdict`` section describes (a ``VerdictConfig``)."""
        return cls(**cfg.model_dump())

    def watch(self, warmup: float) -> Watch:
        """A fresh watch applying this rule's divergence test with the given warm-up (s)."""
        return Watch(warmup, self.divergence_factor, self.energy_floor)

    def judge(self, watch: Watch, end_time: float) -> Verdict:
        """Judge what ``watch`` saw of a run that ended at ``end_time`` (s)."""
        table = watch.table()
        if not len(table):
            return Verdict("undecided", "no observations", math.nan)
        times = table["t"].to_numpy()
        perturbation = table["perturbation_energy"].to_numpy()
        tail = times >= end_time * (1.0 - self.window)
        total = (table["potential_energy"] + table["kinetic_energy"]).to_numpy()
        decay = decay_rate(times[tail], total[tail])
        speeds = table["max_speed"].to_numpy()
        moving = np.flatnonzero(speeds >= self.speed_tol)
        rest_start = 0 if not len(moving) else moving[-1] + 1
        since = float(times[rest_start]) if rest_start < len(times) else None
        if watch.divergence is not None:
            t, reason = watch.divergence
            return Verdict("unstable", f"{reason} at t = {t:g} s", decay, since)
        if since is None:
            last = table.iloc[-1]
            return Verdict(
                "undecided",
                f"still moving at the end: {int(last['n_moving'])} of {int(last['n_running'])} "
                f"running robots at or above {self.speed_tol:g} m/s, the fastest at "
                f"{last['max_speed']:.3g} m/s",
                decay,
            )
        window = self.rest_window if self.rest_window is not None else 2.0 * watch.warmup
        if end_time - since < window:
            return Verdict(
                "undecided",
                f"at rest only since t = {since:g} s, less than the {window:g} s rest window "
                "before the end",
                decay,
                since,
            )
        rest = perturbation[times >= end_time - window]
        rest = rest[np.isfinite(rest)]
        if len(rest) and rest[-1] > rest[0] * (1 + self.growth_tol) + watch.energy_floor:
            return Verdict(
                "undecided",
                f"at rest, but the perturbation energy grew from {rest[0]:.3g} to "
                f"{rest[-1]:.3g} over the final {window:g} s",
                decay,
                since,
            )
        return Verdict(
            "converged",
            f"at rest (< {self.speed_tol:g} m/s) since t = {since:g} s",
            decay,
            since,
        )


def split_caution(metrics: pd.DataFrame) -> str:
    """A caution for a verdict's reason when the graph in use ends split.

    Robots that lose their neighbours (timeouts under heavy loss or collisions, failures)
    also come to rest, with no spring left to balance: "converged" must not read as "the
    formation holds" then. Empty when the final sample's ``n_components`` (mutual graph of
    the running robots) is 1.
    """
    components = metrics["n_components"].to_numpy()
    if not len(components) or components[-1] <= 1:
        return ""
    return (
        f"; caution: the graph in use ends split into {int(components[-1])} components "
        f"(at best {int(components.min())} during the run)"
    )


def decay_rate(times: np.ndarray, energy: np.ndarray) -> float:
    """``-d log(E)/dt`` in 1/s by least squares; NaN when fewer than 2 positive samples."""
    positive = np.isfinite(energy) & (energy > 0)
    if positive.sum() < 2 or np.ptp(times[positive]) == 0:
        return math.nan
    slope = np.polyfit(times[positive], np.log(energy[positive]), 1)[0]
    return float(-slope)
