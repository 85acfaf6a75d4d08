"""A minimal sweep runner: a grid of dotted keys over a base scenario, one flat row per run.

``expand`` turns a base :class:`ScenarioConfig` and a grid ``{"radio.rate": [...], ...}`` into
validated configs (the cartesian product, first key slowest, replications innermost);
``run_sweep`` runs them, serially or on any ``concurrent.futures.Executor``, and returns a
DataFrame with the swept values as columns, the run summaries flattened and the linear
theory's prediction for each config. A run depends only on its config, so the rows do not
depend on the executor (tested with a process pool).
"""

from __future__ import annotations

import copy
import functools
import itertools
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import Executor
from typing import Any

import numpy as np
import pandas as pd
from pydantic import ValidationError

from asyncmsn import theory
from asyncmsn.config.models import ConstantLatency, ExplicitPlacement, ScenarioConfig
from asyncmsn.streams import Component, Streams

NEAR_EQUILIBRIUM = 0.05
"""Largest ``max |d - c| / c`` of the initial graph for which the theory columns are filled:
the linearisation describes small motions about an equilibrium (dimensionless)."""

THEORY_KEYS = ("theory_lambda_max", "theory_critical_rate", "theory_contraction", "theory_exact")


def replication_seed(seed: int, replication: int) -> int:
    """The root seed of replication ``replication`` of a scenario whose seed is ``seed``.

    Replication 0 keeps ``seed`` (a one-replication sweep reruns exactly the base scenario);
    replication ``r >= 1`` takes a 63-bit number drawn from ``SeedSequence([seed, r])``. Seeds
    depend on the replication only, not on the grid point: every point of a replication sees
    the same random streams (common random numbers, which sharpen comparisons across points).

    Args:
        seed: The scenario's root seed (>= 0).
        replication: Replication index (>= 0).

    Returns:
        A seed >= 0 for ``ScenarioConfig.seed``.

    Raises:
        ValueError: If either argument is negative.
    """
    if seed < 0 or replication < 0:
        raise ValueError("seed and replication must be >= 0")
    if replication == 0:
        return int(seed)
    state = np.random.SeedSequence([int(seed), int(replication)]).generate_state(1, np.uint64)
    return int(state[0] >> np.uint64(1))


def _set_dotted(data: dict, key: str, value: Any) -> None:
    """Set ``data[a][b][c] = value`` for ``key = "a.b.c"``, creating missing sections."""
    *path, leaf = key.split(".")
    node = data
    for part in path:
        child = node.setdefault(part, {})
        if not isinstance(child, dict):
            raise ValueError(f"{key}: {part!r} is not a section")
        node = child
    node[leaf] = copy.deepcopy(value)


def expand(
    base: ScenarioConfig, grid: Mapping[str, Sequence[Any]], replications: int = 1
) -> list[ScenarioConfig]:
    """Every point of ``grid`` applied to ``base``, ``replications`` times, validated.

    Args:
        base: The scenario every point starts from.
        grid: Dotted keys of the scenario (``"radio.rate"``, ``"radio.latency.value"``,
            ``"seed"``, ...) to the values they take; each value list must be non-empty. A
            value replaces the whole entry, so a section can be swept as a mapping.
        replications: Runs per point (>= 1), seeded by :func:`replication_seed` from the
            point's seed (``base.seed`` unless the grid sets ``seed``).

    Returns:
        ``prod(len(values)) × replications`` configs, the first grid key varying slowest and
        the replication fastest.

    Raises:
        ValueError: On an empty value list, ``replications < 1``, or a point the models
            reject (the message names the point and every problem).
    """
    if replications < 1:
        raise ValueError("replications must be >= 1")
    keys = list(grid)
    for key in keys:
        values = grid[key]
        if isinstance(values, str | bytes) or len(values) == 0:
            raise ValueError(f"{key}: needs a non-empty list of values")
    data = base.model_dump()
    configs = []
    for values in itertools.product(*(grid[key] for key in keys)):
        point = copy.deepcopy(data)
        for key, value in zip(keys, values, strict=True):
            _set_dotted(point, key, value)
        for replication in range(replications):
            seeded = {**point, "seed": replication_seed(point["seed"], replication)}
            try:
                configs.append(ScenarioConfig.model_validate(seeded))
            except ValidationError as exc:
                where = ", ".join(f"{k}={v!r}" for k, v in zip(keys, values, strict=True))
                raise ValueError(f"grid point {where}: {exc}") from exc
    return configs


def perturbed(cfg: ScenarioConfig, amplitude: float) -> ScenarioConfig:
    """``cfg`` with its explicit positions displaced by independent N(0, amplitude²) draws.

    The draws come from the placement stream of ``cfg.seed`` at index 1 (the simulator's
    random placement draws from index 0), so replications of a sweep are perturbed
    differently and each config is reproducible.

    Args:
        cfg: A scenario with ``robots.placement.kind: explicit``.
        amplitude: Standard deviation per coordinate, metres.

    Returns:
        The displaced scenario.

    Raises:
        ValueError: If the placement is not explicit or ``amplitude < 0``.
    """
    placement = cfg.robots.placement
    if not isinstance(placement, ExplicitPlacement):
        raise ValueError("perturbed needs explicit positions")
    if amplitude < 0:
        raise ValueError("amplitude must be >= 0")
    positions = np.array(placement.positions, dtype=float).reshape(-1, 2)
    rng = Streams(cfg.seed).generator(Component.PLACEMENT, 1)
    moved = positions + rng.normal(scale=amplitude, size=positions.shape)
    data = cfg.model_dump()
    data["robots"]["placement"]["positions"] = moved.tolist()
    return ScenarioConfig.model_validate(data)


# --- one run -----------------------------------------------------------------------------


def _flatten(summary: Mapping[str, Any]) -> dict[str, Any]:
    """Scalars as they are, mappings as ``key_subkey`` columns; anything else is left out."""
    row: dict[str, Any] = {}
    for key, value in summary.items():
        if isinstance(value, Mapping):
            for sub, inner in _flatten(value).items():
                row[f"{key}_{sub}"] = inner
        elif value is None or isinstance(value, bool | int | float | str):
            row[key] = value
        elif isinstance(value, np.generic):
            row[key] = value.item()
    return row


@functools.lru_cache(maxsize=256)
def _critical_period(stiffness_bytes: bytes, size: int, kv: float, tau: float, hold: str) -> float:
    """Critical beacon period of a (cached) stiffness matrix under a hold and latency."""
    stiffness = np.frombuffer(stiffness_bytes).reshape(size, size)
    if hold == "zoh":
        return theory.latency_critical_period(stiffness, kv, tau)
    zoh = theory.latency_critical_period(stiffness, kv)
    return theory.critical_period(
        lambda h: theory.neighbours_hold_spectral_radius(stiffness, kv, h), zoh / 20, 20 * zoh
    )


def _is_default(cfg: ScenarioConfig, section: str, name: str) -> bool:
    """Whether ``cfg.section.name`` is absent from the models or at its default."""
    model = getattr(cfg, section)
    field = type(model).model_fields.get(name)
    return field is None or getattr(model, name) == field.get_default(call_default_factory=True)


def theory_columns(cfg: ScenarioConfig) -> dict[str, Any]:
    """What the linear theory predicts for a scenario, or NaNs where it says nothing.

    The scenario is linearised about the equilibrium its initial configuration is near: the
    graph of :func:`asyncmsn.theory.scenario_edges` with every spring at rest
    (:func:`asyncmsn.theory.equilibrium_stiffness`). The columns are filled only when that is
    meaningful: the spring controller runs, the hold is ``zoh`` (with a constant latency) or
    ``neighbours`` (without latency), and every initial edge is within
    ``NEAR_EQUILIBRIUM · c`` of its natural length (a dispersal from a packed start is not).

    Args:
        cfg: The scenario.

    Returns:
        ``theory_lambda_max`` (1/s²), ``theory_critical_rate`` (Hz, below it the theory
        predicts instability), ``theory_contraction`` (per beacon period at ``radio.rate``)
        and ``theory_exact`` (whether the scenario is exactly the modelled system: ``zoh``,
        synchronous beacons, no loss, default MAC, clocks and beaconing, no faults,
        ``on_receive`` updates; else an approximation).
    """
    row: dict[str, Any] = {
        "theory_lambda_max": math.nan,
        "theory_critical_rate": math.nan,
        "theory_contraction": math.nan,
        "theory_exact": False,
    }
    ctl, radio = cfg.controller, cfg.radio
    hold = getattr(ctl, "hold", "zoh")
    latency = radio.latency
    if not ctl.enabled or ctl.kind != "spring" or not isinstance(latency, ConstantLatency):
        return row
    tau = float(latency.value)
    if hold not in ("zoh", "neighbours") or (hold == "neighbours" and tau > 0):
        return row
    from asyncmsn.simulation import initial_positions

    positions = initial_positions(cfg, Streams(cfg.seed))
    edges = theory.scenario_edges(cfg, positions)
    if len(edges) == 0:
        return row
    lengths = np.hypot(*(positions[edges[:, 0]] - positions[edges[:, 1]]).T)
    if np.abs(lengths - ctl.c).max() > NEAR_EQUILIBRIUM * ctl.c:
        return row
    stiffness = theory.equilibrium_stiffness(positions, edges, ctl.k)
    h = 1.0 / radio.rate
    if hold == "zoh":
        contraction = theory.latency_hold_contraction(stiffness, ctl.kv, h, tau)
    else:
        contraction = theory.neighbours_hold_spectral_radius(stiffness, ctl.kv, h)
    period = _critical_period(stiffness.tobytes(), len(stiffness), ctl.kv, tau, hold)
    exact = (
        hold == "zoh"  # the simulator's neighbours hold steps its own state at control_rate
        and radio.jitter == 0
        and isinstance(radio.loss, int | float)
        and radio.loss == 0
        and ctl.update == "on_receive"
        and _is_default(cfg, "radio", "mac")
        and _is_default(cfg, "radio", "trigger")
        and _is_default(cfg, "robots", "clock")
        and not getattr(cfg, "faults", None)
    )
    row.update(
        theory_lambda_max=float(np.linalg.eigvalsh(stiffness)[-1]),
        theory_critical_rate=1.0 / period if period > 0 else math.inf,
        theory_contraction=contraction,
        theory_exact=bool(exact),
    )
    return row


def run_point(
    cfg: ScenarioConfig, measure: Callable[[Any, ScenarioConfig], dict] | None = None
) -> dict[str, Any]:
    """Run one scenario and return its flat row (summary and theory, no swept columns).

    Module level, so that process pools can pickle it.

    Args:
        cfg: The scenario.
        measure: Extra columns from the run: ``measure(result, cfg)`` returns a dict of them
            (a module-level function, for process pools). Default none.

    Returns:
        The summary flattened (mappings become ``key_subkey`` columns, e.g.
        ``packets_delivered``) followed by :func:`theory_columns` and ``measure``'s columns.
    """
    from asyncmsn.simulation import run

    result = run(cfg)
    extra = measure(result, cfg) if measure is not None else {}
    return {**_flatten(result.summary), **theory_columns(cfg), **extra}


# --- the sweep ---------------------------------------------------------------------------


def _leaves(data: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Dotted scalar leaves of a nested mapping (lists, e.g. positions, are left out)."""
    out: dict[str, Any] = {}
    for key, value in data.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(_leaves(value, f"{name}."))
        elif value is None or isinstance(value, bool | int | float | str):
            out[name] = value
    return out


def swept_columns(configs: Sequence[ScenarioConfig]) -> pd.DataFrame:
    """The scalar settings that differ between ``configs``, one row per config.

    Args:
        configs: The scenarios of a sweep.

    Returns:
        Columns named by dotted key, in the models' field order, ``seed`` always included.
    """
    leaves = [_leaves(cfg.model_dump()) for cfg in configs]
    names: list[str] = []
    for row in leaves:
        names += [name for name in row if name not in names]
    varying = [
        name for name in names if name == "seed" or len({repr(row.get(name)) for row in leaves}) > 1
    ]
    return pd.DataFrame([{name: row.get(name) for name in varying} for row in leaves])


def run_sweep(
    configs: Iterable[ScenarioConfig],
    executor: Executor | None = None,
    measure: Callable[[Any, ScenarioConfig], dict] | None = None,
) -> pd.DataFrame:
    """Run every scenario and return one flat row per run, in the order given.

    Args:
        configs: The scenarios, e.g. from :func:`expand`.
        executor: Where the runs go (``executor.map``); ``None`` runs them one after the
            other in this process. Results are the same either way.
        measure: Extra columns per run, as :func:`run_point` takes it. Default none.

    Returns:
        ``run`` (the index in ``configs``), the swept settings (:func:`swept_columns`), then
        the columns of :func:`run_point`: ``verdict``, ``decay_rate``, the final energies,
        ``packets_<status>``, ``topology_events``, ``control_updates``, ... and the
        ``theory_*`` columns.
    """
    configs = list(configs)
    point = functools.partial(run_point, measure=measure)
    rows = (
        [point(cfg) for cfg in configs] if executor is None else list(executor.map(point, configs))
    )
    swept = swept_columns(configs)
    results = pd.DataFrame(rows)
    clash = [name for name in results if name in swept]
    frame = pd.concat([swept, results.drop(columns=clash)], axis=1)
    frame.insert(0, "run", np.arange(len(configs)))
    return frame
