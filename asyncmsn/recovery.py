"""Recovery metrics: how a finished run got over each injected fault.

Everything here reads the tables of a finished run (``metrics``, ``faults`` and, when logged,
``packets``); nothing runs the simulation again. A *fault episode* is one injection instant of
one fault kind: the rows of ``faults.parquet`` with ``event == "injected"`` that share ``t``
and ``kind`` (a crash of robots [2, 5] at 30 s is one episode). Each episode is judged over its
*window*, from the injection to the next injection at a later time, or to the end of the run,
so that a later fault is not blamed on an earlier one. Its *active interval* is the time the
fault itself lasts: to its first ``ended`` row in ``faults.parquet`` if it has one, else
``[t, t + duration)`` for a fault with a ``duration`` in the scenario, else to the end of the
run (a crash, a clock skew).

The rules, per episode (``before`` is the last sample strictly before the injection):

* **Reconnection.** ``reconnected_at`` is the earliest sample time ``>= t`` from which every
  sample of the window has the running robots' graph in one piece (``n_components == 1``);
  ``time_to_reconnect`` is that minus ``t``. A graph that never came apart reconnects at its
  first sample (usually 0 s). ``reconnected`` is false when the window's last sample is split
  (or nobody is running), and ``disconnected`` says whether any sample of the window was split.
* **Energy settling.** ``energy_settled_at`` is the earliest sample time ``s >= t`` such that
  no later sample of the window has a total energy above ``E(s) (1 + rtol) + atol``: from
  ``s`` on the energy never rises again, the disturbance is spent and the decay (or rest) has
  resumed. It counts as ``energy_settled`` only if it then holds for at least ``hold``
  seconds before the window ends (a rise at the very end cannot be told from a settling).
  A fault during the first deployment, while the energy still grows from 0 as the robots
  first hear each other, settles only once that growth is over.
* **Coverage** (when the metrics carry ``coverage_area``): ``coverage_before``,
  ``coverage_min`` over the window, ``coverage_after`` at its last sample, ``coverage_lost =
  before - min`` and ``coverage_regained = after - min`` (m²). The network's own motion
  counts too: a fault that changes nothing still shows what the deployment did meanwhile.
* **Packets lost to the fault** (when packets are logged): copies whose fate the fault
  decided, during its active interval: ``receiver_down`` copies to the fault's robots (a
  crashed, rebooting or deaf receiver), plus copies of any status the channel only gives
  under a fault (every status but ``delivered``, ``lost``, ``out_of_range``,
  ``receiver_down``, ``in_flight`` and ``collided``: ``blocked`` across a partition, inside
  a blackout, by a loss burst). A muted robot's silence leaves no rows, so it loses nothing
  here; ``None`` when packets were not logged.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

BASE_STATUSES = frozenset(
    {"delivered", "lost", "out_of_range", "receiver_down", "in_flight", "collided"}
)
"""Copy statuses the channel gives without any fault; the others are the faults' own."""

RTOL, ATOL, HOLD = 1e-2, 1e-6, 2.0
"""Default energy-settling tolerances: relative, absolute (m²/s²) and hold time (s)."""


@dataclass(frozen=True)
class Episode:
    """One injection instant of one fault kind.

    Attributes:
        kind: The fault kind, e.g. ``crash``.
        t: Injection time, s.
        robots: The robots it hit, sorted (empty for faults on links).
        active_until: End of the fault's active interval, s (the run's end if it lasts).
        window_end: End of the window it is judged over, s.
    """

    kind: str
    t: float
    robots: tuple[int, ...]
    active_until: float
    window_end: float


def fault_duration(kind: str, t: float, robots: Sequence[int], config_faults: Sequence) -> float:
    """The ``duration`` of the scenario fault behind an injection, ``inf`` if it lasts.

    The entry is the first of kind ``kind`` whose ``at`` (when set) is ``t`` and whose
    ``robots`` (when set) include one of ``robots``; random targets and times match on kind.
    """
    for entry in config_faults:
        if getattr(entry, "kind", None) != kind:
            continue
        at = getattr(entry, "at", None)
        named = getattr(entry, "robots", None)
        if at is not None and not math.isclose(at, t, rel_tol=0, abs_tol=1e-9):
            continue
        if named is not None and robots and not set(named) & set(robots):
            continue
        duration = getattr(entry, "duration", None)
        return math.inf if duration is None else float(duration)
    return math.inf


def ended_after(faults: pd.DataFrame, kind: str, t: float, robots: Sequence[int]) -> float | None:
    """Seconds from ``t`` to the first ``ended`` row of the fault, ``None`` if there is none.

    The row must be of kind ``kind``, later than ``t``, and name one of ``robots`` (or no
    robot, ``-1``, for faults on links).
    """
    named = list(robots) if robots else [-1]
    ended = faults[
        (faults["event"] == "ended")
        & (faults["kind"] == kind)
        & (faults["t"] > t)
        & faults["robot"].isin(named)
    ]
    return float(ended["t"].min()) - t if len(ended) else None


def episodes(faults: pd.DataFrame, end: float, config_faults: Sequence = ()) -> list[Episode]:
    """The fault episodes of a ``faults`` table, in time order.

    Args:
        faults: The run's ``faults`` table.
        end: End time of the run, s.
        config_faults: The scenario's ``faults`` entries, for the durations.
    """
    injected = faults[faults["event"] == "injected"]
    if len(injected) == 0:
        return []
    groups = injected.groupby(["t", "kind"], sort=True, observed=True)["robot"]
    keys = [(float(t), str(kind), robots) for (t, kind), robots in groups]
    keys.sort(key=lambda key: key[0])
    times = np.array([key[0] for key in keys])
    result = []
    for t, kind, robots in keys:
        hit = tuple(sorted(int(r) for r in robots if r >= 0))
        later = times[times > t]
        duration = ended_after(faults, kind, t, hit)
        if duration is None:
            duration = fault_duration(kind, t, hit, config_faults)
        result.append(
            Episode(
                kind=kind,
                t=t,
                robots=hit,
                active_until=min(end, t + duration),
                window_end=float(later[0]) if len(later) else end,
            )
        )
    return result


def samples_between(metrics: pd.DataFrame, t0: float, t1: float) -> pd.DataFrame:
    """The samples of a window: ``t0 <= t < t1``, and ``t = t1`` too when that ends the run."""
    t = metrics["t"]
    last = len(metrics) > 0 and t1 >= t.iloc[-1]
    return metrics[(t >= t0) & ((t <= t1) if last else (t < t1))]


def _before(metrics: pd.DataFrame, t0: float, column: str) -> float | None:
    earlier = metrics[metrics["t"] < t0]
    return float(earlier[column].iloc[-1]) if len(earlier) else None


def _first_of_suffix(holds: np.ndarray) -> int | None:
    """Index from which ``holds`` is true to the end, ``None`` if its last entry is false."""
    if len(holds) == 0 or not holds[-1]:
        return None
    broken = np.flatnonzero(~holds)
    return int(broken[-1] + 1) if len(broken) else 0


def reconnection(window: pd.DataFrame, t0: float) -> dict:
    """Reconnection figures of one window of samples (see the module's rules)."""
    components = window["n_components"].to_numpy()
    times = window["t"].to_numpy()
    start = _first_of_suffix(components == 1)
    at = None if start is None else float(times[start])
    return dict(
        disconnected=bool(np.any(components != 1)),
        max_components=int(components.max()) if len(components) else None,
        reconnected=at is not None,
        reconnected_at=at,
        time_to_reconnect=None if at is None else at - t0,
    )


def energy_settling(
    window: pd.DataFrame, t0: float, rtol: float = RTOL, atol: float = ATOL, hold: float = HOLD
) -> dict:
    """Energy-settling figures of one window of samples (see the module's rules)."""
    energy = window["total_energy"].to_numpy(dtype=float)
    times = window["t"].to_numpy()
    if len(energy) == 0:
        return dict(
            energy_peak=None, energy_settled=False, energy_settled_at=None, time_to_settle=None
        )
    # The largest energy strictly after each sample; -inf after the last one.
    later = np.append(np.maximum.accumulate(energy[::-1])[::-1][1:], -np.inf)
    start = _first_of_suffix(later <= energy * (1 + rtol) + atol)
    settled = start is not None and times[-1] - times[start] >= hold
    at = float(times[start]) if settled else None
    return dict(
        energy_peak=float(np.nanmax(energy)) if np.isfinite(energy).any() else None,
        energy_settled=bool(settled),
        energy_settled_at=at,
        time_to_settle=None if at is None else at - t0,
    )


def coverage_change(window: pd.DataFrame, before: float | None) -> dict:
    """Coverage lost and regained over one window (m²); empty without ``coverage_area``."""
    if "coverage_area" not in window or len(window) == 0:
        return {}
    area = window["coverage_area"].to_numpy(dtype=float)
    low, after = float(area.min()), float(area[-1])
    return dict(
        coverage_before=before,
        coverage_min=low,
        coverage_after=after,
        coverage_lost=None if before is None else max(0.0, before - low),
        coverage_regained=after - low,
    )


def packets_lost(packets: pd.DataFrame, episode: Episode) -> int:
    """Copies lost to one episode during its active interval (see the module's rules).

    A copy counts by the time its fate was decided: its arrival when it has one
    (``receiver_down``), else its send time (a ``blocked`` copy never arrives).

    Args:
        packets: The run's ``packets`` table.
        episode: The fault episode.
    """
    status = packets["status"].astype(str).to_numpy()
    recv = packets["t_recv"].to_numpy(dtype=float)
    when = np.where(np.isfinite(recv), recv, packets["t_send"].to_numpy(dtype=float))
    during = (when >= episode.t) & (when <= episode.active_until)
    down = (status == "receiver_down") & np.isin(packets["dst"].to_numpy(), episode.robots)
    own = ~np.isin(status, list(BASE_STATUSES))
    return int(np.sum(during & (down | own)))


def detections(faults: pd.DataFrame, episode: Episode) -> dict:
    """How many detections of the episode's robots there were, and the largest delay (s)."""
    rows = faults[
        (faults["event"] == "detected")
        & (faults["kind"] == episode.kind)
        & faults["robot"].isin(episode.robots)
        & np.isclose(faults["t"] - faults["delay"], episode.t)
    ]
    delays = rows["delay"].to_numpy(dtype=float)
    largest = float(delays.max()) if len(rows) else None
    return dict(detections=len(rows), max_detection_delay=largest)


def recovery_table(
    metrics: pd.DataFrame,
    faults: pd.DataFrame,
    packets: pd.DataFrame | None = None,
    config_faults: Sequence = (),
    *,
    rtol: float = RTOL,
    atol: float = ATOL,
    hold: float = HOLD,
) -> pd.DataFrame:
    """One row of recovery figures per fault episode (the module's rules).

    Args:
        metrics: The run's ``metrics`` table (``t``, ``n_components``, ``total_energy``,
            optionally ``coverage_area``).
        faults: The run's ``faults`` table.
        packets: The run's ``packets`` table, or ``None`` when not logged.
        config_faults: The scenario's ``faults`` entries, for the durations.
        rtol: Relative energy rise tolerated after settling (dimensionless).
        atol: Absolute energy rise tolerated after settling, m²/s².
        hold: Seconds the settled state must last before the window ends.

    Returns:
        Columns ``kind, t, robots, active_until, window_end``, the reconnection, energy,
        coverage (when available), ``packets_lost`` and detection figures.
    """
    end = float(metrics["t"].iloc[-1]) if len(metrics) else 0.0
    found = episodes(faults, end, config_faults)
    rows = []
    for episode in found:
        window = samples_between(metrics, episode.t, episode.window_end)
        covered = None
        if "coverage_area" in metrics:
            covered = _before(metrics, episode.t, "coverage_area")
        rows.append(
            dict(
                kind=episode.kind,
                t=episode.t,
                robots=list(episode.robots),
                active_until=episode.active_until,
                window_end=episode.window_end,
                **reconnection(window, episode.t),
                energy_before=_before(metrics, episode.t, "total_energy"),
                **energy_settling(window, episode.t, rtol, atol, hold),
                **coverage_change(window, covered),
                packets_lost=None if packets is None else packets_lost(packets, episode),
                **detections(faults, episode),
            )
        )
    return pd.DataFrame(rows)


def recovery_summary(
    metrics: pd.DataFrame,
    faults: pd.DataFrame,
    packets: pd.DataFrame | Callable[[], pd.DataFrame | None] | None = None,
    config_faults: Sequence = (),
) -> dict:
    """The run summary's ``recovery`` section, JSON-ready; empty when nothing was injected.

    Args:
        metrics: The run's ``metrics`` table.
        faults: The run's ``faults`` table.
        packets: The ``packets`` table, or a callable building it (only called when there
            are faults), or ``None``.
        config_faults: The scenario's ``faults`` entries.

    Returns:
        ``{"recovery": {...}}`` with ``episodes``, ``reconnected`` (every episode),
        ``max_time_to_reconnect`` (s), ``energy_settled``, ``max_time_to_settle`` (s),
        ``max_coverage_lost`` and ``min_coverage_regained`` (m², with coverage),
        ``packets_lost`` (with packets); times are ``None`` when some episode never got there.
    """
    if not (faults["event"] == "injected").any() or len(metrics) == 0:
        return {}
    table = packets() if callable(packets) else packets
    rows = recovery_table(metrics, faults, table, config_faults)

    def worst(column: str, ok: str) -> float | None:
        return float(rows[column].max()) if rows[ok].all() else None

    section = dict(
        episodes=len(rows),
        reconnected=bool(rows["reconnected"].all()),
        max_time_to_reconnect=worst("time_to_reconnect", "reconnected"),
        energy_settled=bool(rows["energy_settled"].all()),
        max_time_to_settle=worst("time_to_settle", "energy_settled"),
    )
    if "coverage_lost" in rows:
        lost = rows["coverage_lost"].dropna()
        section["max_coverage_lost"] = float(lost.max()) if len(lost) else None
        section["min_coverage_regained"] = float(rows["coverage_regained"].min())
    if table is not None:
        section["packets_lost"] = int(rows["packets_lost"].sum())
    return {"recovery": section}


def result_recovery(result, **tolerances) -> pd.DataFrame:
    """``recovery_table`` of a ``simulation.Result`` (its tables and scenario faults)."""
    tables = result.tables
    return recovery_table(
        tables["metrics"],
        tables["faults"],
        tables.get("packets"),
        result.config.faults,
        **tolerances,
    )
