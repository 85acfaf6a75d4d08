"""What a scenario's configuration runs, as one linear model, and its verdict.

:func:`analyse` places the robots as the simulator does, builds the graph the configured
neighbourhood would (``linear.scenario_edges``), relaxes to the nearby equilibrium with that
graph held (:func:`~asyncmsn.theory.equilibrium.relax`), removes the rigid motions, and picks
the model that is exact for the configured semantics:

* ``lifted``: synchronous beacons, a constant latency, no loss: the exact one-period map of
  :mod:`~asyncmsn.theory.lifted` under the configured hold and inner loop;
* ``mean_square``: the same with independent per-copy loss: the second-moment recursion of
  :mod:`~asyncmsn.theory.loss` (plus the worst-case bound of one whole lost round);
* ``monte_carlo``: jittered beacons or random latency (with or without loss): the top
  Lyapunov exponent of :mod:`~asyncmsn.theory.montecarlo`, with its standard error.

Everything the configuration sets that the model leaves out is listed in
``Analysis.ignored`` with the reason, and conditions under which the prediction is not to be
trusted (a neighbour timeout shorter than the beacon period) in ``Analysis.warnings``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from asyncmsn.theory import equilibrium as eq
from asyncmsn.theory import linear
from asyncmsn.theory.lifted import SynchronousModel
from asyncmsn.theory.loss import mean_square_contraction
from asyncmsn.theory.montecarlo import Delay, replicate
from asyncmsn.theory.network import LinearNetwork

if TYPE_CHECKING:
    from asyncmsn.config.models import ScenarioConfig

__all__ = ["Analysis", "Linearisation", "analyse", "linearise"]

NEAR = 0.05
"""Relaxation moves beyond ``NEAR · c`` (dimensionless) mean the start is far from equilibrium."""

NEGATIVE_RTOL = 1e-9
"""Eigenvalues of the rigid-free stiffness below ``-NEGATIVE_RTOL · max|λ|`` are negative."""


@dataclass
class Analysis:
    """The prediction for one scenario (see the module docstring); JSON by :meth:`as_dict`."""

    model: dict[str, Any]
    rate: float
    critical_rate: float | None
    critical_period: float | None
    factor_per_period: float | None
    verdict: str
    reason: str
    ignored: list[dict[str, str]] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    equilibrium: dict[str, Any] = field(default_factory=dict)
    factor_stderr: float | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (non-finite numbers as ``null``)."""

        def clean(value):
            if isinstance(value, float) and not math.isfinite(value):
                return None
            if isinstance(value, dict):
                return {k: clean(v) for k, v in value.items()}
            if isinstance(value, list):
                return [clean(v) for v in value]
            if isinstance(value, np.generic):
                return clean(value.item())
            return value

        return clean(
            {
                "verdict": self.verdict,
                "reason": self.reason,
                "rate": self.rate,
                "period": 1.0 / self.rate,
                "critical_rate": self.critical_rate,
                "critical_period": self.critical_period,
                "factor_per_period": self.factor_per_period,
                "factor_stderr": self.factor_stderr,
                "model": self.model,
                "ignored": self.ignored,
                "warnings": self.warnings,
                "equilibrium": self.equilibrium,
                **self.extra,
            }
        )


def _in_range_pairs(positions: np.ndarray, radius: float) -> np.ndarray:
    from scipy.spatial import cKDTree

    pairs = cKDTree(positions).query_pairs(radius, output_type="ndarray")
    return np.asarray(pairs, np.int64).reshape(-1, 2)


def _delay(cfg: ScenarioConfig) -> Delay:
    latency = cfg.radio.latency
    if latency.kind == "uniform":
        return Delay("uniform", low=latency.low, high=latency.high)
    if latency.kind == "exponential":
        return Delay("exponential", mean=latency.mean)
    return Delay("constant", value=latency.value)


def _keep(
    cfg: ScenarioConfig, positions: np.ndarray, hears: np.ndarray, ignored: list
) -> np.ndarray:
    """Delivery probability of each in-range copy at the equilibrium."""
    from asyncmsn.config.radio_models import GilbertElliottLossConfig, WallLossConfig
    from asyncmsn.radio.build import loss_model

    setting = cfg.radio.loss
    members = setting if isinstance(setting, list) else [setting]
    usable = []
    for member in members:
        if isinstance(member, WallLossConfig):
            ignored.append(
                {"feature": "radio.loss walls", "reason": "loss through walls is not modelled"}
            )
            continue
        if isinstance(member, GilbertElliottLossConfig):
            ignored.append(
                {
                    "feature": "radio.loss gilbert_elliott",
                    "reason": "bursts are not modelled: its stationary loss is taken as "
                    "independent per copy",
                }
            )
        usable.append(member)
    keep = np.ones(len(hears))
    for member in usable:
        model = loss_model(member)
        if model.lossless:
            continue
        for q, (i, j) in enumerate(hears.tolist()):
            keep[q] *= float(model.delivery_probability(positions[j], positions[i][None, :])[0])
    return keep


def _features(cfg: ScenarioConfig, ignored: list, warnings: list) -> None:
    """Record what the configuration sets that no model here describes."""
    ctl, radio = cfg.controller, cfg.radio
    period = 1.0 / radio.rate

    def note(feature: str, reason: str) -> None:
        ignored.append({"feature": feature, "reason": reason})

    if ctl.update == "periodic":
        note(
            "controller.update periodic",
            "robots that update at their own beacon instants are not modelled; the on_receive "
            "model (every arrival updates its receiver) is reported",
        )
    if radio.mac.kind != "none":
        note("radio.mac", "collisions are not modelled (no copy is lost to contention)")
    if radio.trigger is not None:
        note("radio.trigger", "event-triggered beaconing is not modelled: every instant beacons")
    if ctl.max_accel is not None or ctl.max_speed is not None:
        note(
            "controller.max_accel / max_speed",
            "saturation is not in the linearisation: small motions about the equilibrium "
            "never reach the limits",
        )
    if cfg.faults:
        note("faults", "faults change the system; the model is of the fault-free network")
    clock = cfg.robots.clock
    if clock.offset_std or clock.drift_std or clock.offsets or clock.drifts:
        note("robots.clock", "clocks are taken as ideal (no offset or drift)")
    if cfg.robots.dynamics != "holonomic":
        note("robots.dynamics", "the model is the holonomic double integrator")
    if cfg.world is not None:
        note("world", "walls and obstacles (and their repulsion) are not modelled")
    if cfg.neighbourhood.kind in ("local_dt", "pdt_knn"):
        note(
            f"neighbourhood.kind {cfg.neighbourhood.kind}",
            "the graph is taken as the global one (Delaunay or Gabriel within range)",
        )
    if cfg.robust.enabled:
        note("robust", "receivers' plausibility checks are not modelled (all packets accepted)")
    timeout = radio.neighbour_timeout_seconds
    if timeout < period:
        warnings.append(
            f"radio.neighbour_timeout ({timeout:g} s) is shorter than the beacon period "
            f"({period:g} s): neighbours expire between beacons and switch their springs off, "
            "which no model here describes (it can fake convergence)"
        )
        note("radio.neighbour_timeout", "expiring neighbours are not modelled")


def _scan(
    contraction: Callable[[float], float],
    h_low: float,
    h_high: float,
    rtol: float,
    points: int = 10,
) -> float:
    return linear.critical_period(contraction, h_low, h_high, points=points, rtol=rtol)


@dataclass(frozen=True)
class Linearisation:
    """A scenario linearised about the equilibrium next to its start.

    Attributes:
        network: The linearised network (graph held, rigid motions and mechanisms as kernel).
        keep: Delivery probability of each in-range copy (rows of ``network.hears``).
        equilibrium: The figures reported under ``equilibrium`` in the JSON.
        modes: Eigenvalues of ``K`` without the rigid motions, ascending, 1/s².
        mechanisms: Which of ``modes`` are zero modes (mechanisms).
    """

    network: LinearNetwork
    keep: np.ndarray
    equilibrium: dict[str, Any]
    modes: np.ndarray
    mechanisms: np.ndarray


def linearise(
    cfg: ScenarioConfig, ignored: list | None = None, warnings: list | None = None
) -> Linearisation:
    """Relax the scenario's start to its equilibrium and linearise there (module docstring).

    Args:
        cfg: The scenario.
        ignored: Where to record features left out (default: discarded).
        warnings: Where to record warnings (default: discarded).

    Returns:
        The :class:`Linearisation`.
    """
    from asyncmsn.simulation import initial_positions
    from asyncmsn.streams import Streams

    ignored = [] if ignored is None else ignored
    warnings = [] if warnings is None else warnings
    k, c, kv = cfg.controller.k, cfg.controller.c, linear.damping(cfg)
    start = initial_positions(cfg, Streams(cfg.seed))
    edges = linear.scenario_edges(cfg, start)
    relaxed = eq.relax(start, edges, k, c)
    positions = relaxed.positions
    graph_kept = bool(
        np.array_equal(
            np.sort(linear.scenario_edges(cfg, positions), axis=0), np.sort(edges, axis=0)
        )
    )
    stiffness = linear.tangent_stiffness(positions, edges, k, c)
    rigid = eq.rigid_basis(positions)
    complement = np.linalg.qr(rigid, mode="complete")[0][:, rigid.shape[1] :]
    values, vectors = np.linalg.eigh(complement.T @ stiffness @ complement)
    scale = float(np.abs(values).max(initial=0.0))
    negative = int(np.count_nonzero(values < -NEGATIVE_RTOL * scale))
    mechanisms = np.abs(values) <= NEGATIVE_RTOL * scale
    kernel = np.hstack([rigid, complement @ vectors[:, mechanisms]])
    lambda_max = float(values[-1]) if values.size else 0.0
    equilibrium = {
        "robots": len(positions),
        "edges": len(edges),
        "energy": relaxed.energy,
        "moved": relaxed.moved,
        "max_force": relaxed.max_force,
        "start_max_force": relaxed.start_force,
        "converged": relaxed.converged,
        "graph_kept": graph_kept,
        "rigid_modes": int(rigid.shape[1]),
        "mechanisms": int(mechanisms.sum()),
        "negative_modes": negative,
        "lambda_max": lambda_max,
        "damping": kv,
    }
    if relaxed.moved > NEAR * c:
        warnings.append(
            f"the start is not near an equilibrium: relaxing with its graph held moved a robot "
            f"{relaxed.moved:.3g} m; the prediction is for that equilibrium, which need not be "
            "the one a run settles at"
        )
    if not graph_kept:
        warnings.append(
            "the graph the neighbourhood builds at the equilibrium differs from the start's: "
            "the model holds the start's graph"
        )
    if mechanisms.any():
        warnings.append(
            f"{int(mechanisms.sum())} zero mode(s) beyond the rigid motions (the graph is not "
            "rigid): those motions are marginal and are left out of the verdict"
        )

    hears = _in_range_pairs(positions, cfg.radio.range)
    network = LinearNetwork.build(stiffness, edges, kv, hears=hears, kernel=kernel)
    keep = _keep(cfg, positions, network.hears, ignored)
    return Linearisation(network, keep, equilibrium, values, mechanisms)


def analyse(
    cfg: ScenarioConfig,
    replications: int = 8,
    periods: int = 200,
    burn_in: int = 40,
    critical: bool = True,
) -> Analysis:
    """Predict the configured system (module docstring).

    Args:
        cfg: A validated scenario with ``controller.kind: spring``.
        replications: Monte Carlo replications (random models). Default 8.
        periods: Monte Carlo periods per replication. Default 200.
        burn_in: Monte Carlo periods discarded first. Default 40.
        critical: Also find the critical rate (a scan of the model over the period).
            Default true.

    Returns:
        The :class:`Analysis`.
    """
    ctl, radio = cfg.controller, cfg.radio
    kv = linear.damping(cfg)
    h = 1.0 / radio.rate
    ignored: list[dict[str, str]] = []
    warnings: list[str] = []
    _features(cfg, ignored, warnings)

    lin = linearise(cfg, ignored, warnings)
    network, keep, equilibrium = lin.network, lin.keep, lin.equilibrium
    values, mechanisms = lin.modes, lin.mechanisms
    negative = equilibrium["negative_modes"]
    delay = _delay(cfg)
    lossy = bool(np.any(keep < 1.0))
    hold = ctl.hold
    inner = None if hold == "zoh" else ctl.control_rate
    oracle = cfg.neighbourhood.kind == "dt"
    synchronous = radio.jitter == 0
    if not synchronous or delay.random:
        kind = "monte_carlo"
    elif lossy:
        kind = "mean_square"
    else:
        kind = "lifted"
    model = {
        "kind": kind,
        "hold": hold,
        "update": "on_receive",
        "inner_loop_rate": inner,
        "neighbour_positions": "true (dt oracle)" if oracle else (
            "dead-reckoned packets" if hold == "predict" else "held packets"
        ),
        "latency": {"kind": delay.kind, **{
            key: getattr(delay, key)
            for key in {"constant": ["value"], "uniform": ["low", "high"],
                        "exponential": ["mean"]}[delay.kind]
        }},
        "synchrony": "synchronous" if synchronous else f"jittered (jitter {radio.jitter:g})",
        "loss": (
            {"per_copy": "independent", "mean_delivery": float(keep.mean()),
             "min_delivery": float(keep.min(initial=1.0))}
            if lossy else "none"
        ),
    }  # fmt: skip
    tau = delay.value if delay.kind == "constant" else 0.0

    if kv <= 0 or negative:
        reason = (
            f"the equilibrium has {negative} negative stiffness mode(s) (a saddle of the "
            "potential): unstable in continuous time, at every rate"
            if negative
            else "no damping (kv = 0): no rate is stable"
        )
        return Analysis(model, radio.rate, None, None, None, "unstable", reason, ignored,
                        warnings, equilibrium)  # fmt: skip

    def deterministic(period: float, locked: bool = True) -> float:
        m = SynchronousModel(network, hold, period, tau, inner, oracle)
        return m.contraction(locked=locked)

    zoh_period = min(
        [linear.zoh_critical_period(float(lam), kv) for lam in values[~mechanisms]] or [2.0 / kv]
    )
    h_low, h_high = max(zoh_period / 8.0, tau / 3.0), 20.0 * zoh_period
    extra: dict[str, Any] = {}
    stderr = None
    if kind == "lifted":
        factor = deterministic(h, locked=False)
        critical_period = _scan(deterministic, h_low, h_high, 1e-6) if critical else None
        if inner is not None and SynchronousModel(network, hold, h, tau, inner).cycle is None:
            warnings.append(
                "the inner-loop ticks drift against the beacons without a short cycle: the "
                "tick phase of the first period is used for every period"
            )
    elif kind == "mean_square":

        def mean_square(period: float) -> float:
            return mean_square_contraction(
                SynchronousModel(network, hold, period, tau, inner, oracle), keep, tol=1e-6
            )

        factor = mean_square(h)
        lossless = _scan(deterministic, h_low, h_high, 1e-6)
        critical_period = None
        if critical:  # loss moves the boundary little: bracket it around the lossless one
            low, high = (lossless / 3, 3 * lossless) if 0 < lossless < math.inf else (h_low, h_high)
            critical_period = _scan(mean_square, low, high, 5e-3, points=6)
        # Worst case: every copy of one round in two lost, the hold stretched to 2h.
        extra["worst_case_one_lost_round_rate"] = 2.0 / lossless if lossless > 0 else None
        extra["lossless_critical_rate"] = 1.0 / lossless if lossless > 0 else None
    else:
        options = {"jitter": radio.jitter, "delay": delay, "keep": keep,
                   "control_rate": inner, "oracle": oracle}  # fmt: skip
        seed = np.random.SeedSequence([cfg.seed, 14])

        def lyapunov(period: float, reps: int = replications, length: int = periods):
            return replicate(network, hold, period, seed, reps, length, burn_in, **options)

        estimate = lyapunov(h)
        factor, stderr = estimate.factor, estimate.factor_stderr
        critical_period = None
        if critical:
            # Common random numbers (the same seed at every period) keep the scan monotone
            # enough to bisect; a coarse tolerance, the estimate being noisy.
            synchronous = _scan(deterministic, h_low, h_high, 1e-4)
            if not 0 < synchronous < math.inf:
                synchronous = zoh_period
            critical_period = _scan(
                lambda p: lyapunov(p, 2, min(periods, 60)).factor,
                synchronous / 3,
                4 * synchronous,
                2e-2,
                points=6,
            )
        extra["critical_rate_precision"] = (
            "Monte Carlo scan (2 replications of 60 periods, common random numbers), "
            "relative tolerance 2 %"
        )
        extra["lyapunov_exponent"] = estimate.exponent
        extra["lyapunov_stderr"] = estimate.stderr
        extra["replications"] = replications
        extra["periods"] = periods
    verdict = "stable" if factor < 1.0 else "unstable"
    if stderr is not None and abs(factor - 1.0) < 2.0 * stderr:
        warnings.append(
            f"the Monte Carlo factor {factor:.4f} ± {stderr:.4f} is within two standard "
            "errors of 1: the verdict is uncertain"
        )
    crit_rate = None
    if critical_period is not None and math.isinf(critical_period):
        warnings.append("stable at every period scanned: no critical rate found")
        critical_period = None
    elif critical_period == 0:
        warnings.append("unstable at every period scanned: no critical rate found")
        critical_period = None
    if critical_period is not None:
        crit_rate = 1.0 / critical_period
    side = "above" if verdict == "stable" else "at or below"
    reason = f"contraction {factor:.6g} per period at {radio.rate:g} Hz"
    if crit_rate is not None:
        reason += f", rate {side} the critical rate {crit_rate:.6g} Hz"
    return Analysis(model, radio.rate, crit_rate, critical_period, factor, verdict, reason,
                    ignored, warnings, equilibrium, stderr, extra)  # fmt: skip
