"""Helpers for failure-injection tests: build a scenario with faults, run it, assert on it.

A test reads like its question ("if 10 % of robots crash, does the network reconnect within
30 s?")::

    from asyncmsn.testing import assert_reconnects, crash, msn_scenario, pick_robots, run

    def test_ten_percent_crash():
        cfg = msn_scenario(robots=20, faults=[crash(robots=pick_robots(20, 0.1), at=20)])
        assert_reconnects(run(cfg), within=30)

Faults are plain dicts of the ``faults:`` list of a scenario file: ``fault(kind, **fields)``
builds any kind the config knows (``fault("mute", robots=[1], at=5, duration=3)``), and
``crash``, ``mute``, ... are the same with the kind filled in. Every ``assert_*`` raises an
``AssertionError`` whose message says what was expected, what happened, and where to look
(times, robot ids, tables). The pytest plugin (``asyncmsn.pytest_plugin``) adds the
``msn_run`` and ``msn_scenario`` fixtures.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

import networkx as nx
import numpy as np
import pandas as pd
from scipy.spatial import cKDTree

from asyncmsn.config.loader import validate_data
from asyncmsn.config.models import ScenarioConfig
from asyncmsn.experiments.sweep import _set_dotted
from asyncmsn.recovery import (
    ATOL,
    HOLD,
    RTOL,
    Episode,
    episodes,
    reconnection,
    result_recovery,
    samples_between,
)
from asyncmsn.result import Result
from asyncmsn.simulation import run

__all__ = [
    "FAULT_KINDS",
    "assert_converges",
    "assert_detected",
    "assert_no_collisions",
    "assert_reconnects",
    "assert_settles",
    "blackout",
    "byzantine",
    "clock_skew",
    "crash",
    "deaf",
    "detections",
    "fault",
    "freeze",
    "latency_spike",
    "loss_burst",
    "msn_scenario",
    "mute",
    "partition",
    "pick_robots",
    "reboot",
    "run",
]

# --- building scenarios -------------------------------------------------------------------


def fault(kind: str, **fields: Any) -> dict:
    """One entry of a scenario's ``faults`` list, e.g. ``fault("deaf", robots=[2], at=5)``.

    Any kind the config models know works; the fields are checked when the scenario is
    validated (``msn_scenario``). A single robot id may be given as an int.
    """
    if isinstance(fields.get("robots"), int):
        fields["robots"] = [fields["robots"]]
    return {"kind": kind, **fields}


def _constructor(kind: str) -> Callable[..., dict]:
    def build(**fields: Any) -> dict:
        return fault(kind, **fields)

    build.__name__ = build.__qualname__ = kind
    build.__doc__ = f"A ``{kind}`` fault: ``fault({kind!r}, **fields)``."
    return build


FAULT_KINDS = (
    "crash",
    "freeze",
    "mute",
    "deaf",
    "reboot",
    "byzantine",
    "clock_skew",
    "partition",
    "blackout",
    "loss_burst",
    "latency_spike",
)
"""The kinds with a named constructor here (the config decides which it accepts)."""

crash = _constructor("crash")
freeze = _constructor("freeze")
mute = _constructor("mute")
deaf = _constructor("deaf")
reboot = _constructor("reboot")
byzantine = _constructor("byzantine")
clock_skew = _constructor("clock_skew")
partition = _constructor("partition")
blackout = _constructor("blackout")
loss_burst = _constructor("loss_burst")
latency_spike = _constructor("latency_spike")


def pick_robots(
    count: int, fraction: float, seed: int = 0, exclude: Iterable[int] = ()
) -> list[int]:
    """A reproducible random ``fraction`` of ``count`` robot ids (at least one), sorted.

    Args:
        count: Number of robots in the scenario.
        fraction: Share to pick, in (0, 1]; rounded to the nearest count.
        seed: Seed of the draw (its own generator: the scenario's streams are untouched).
        exclude: Ids never picked.
    """
    if not 0 < fraction <= 1:
        raise ValueError(f"fraction must be in (0, 1], got {fraction}")
    pool = np.setdiff1d(np.arange(count), list(exclude))
    size = min(len(pool), max(1, round(fraction * count)))
    chosen = np.random.default_rng(seed).choice(pool, size=size, replace=False)
    return sorted(int(i) for i in chosen)


SPACING = 18.0
"""Side of the default placement box per square root of the robot count, metres: the
robots start about half the natural length apart and spread out."""


def default_sections(count: int) -> dict:
    """The sections ``msn_scenario`` starts from for ``count`` robots.

    Small and fast but not idealised: uniform placement in a box of side ``SPACING·√count``,
    5 Hz jittered beacons, 5 % loss, 0–20 ms latency, 80 m range, a 1 s neighbour timeout,
    every copy logged (so recovery metrics can count lost packets).
    """
    side = SPACING * math.sqrt(count)
    return dict(
        robots=dict(count=count, placement=dict(kind="uniform", box=[0.0, 0.0, side, side])),
        radio=dict(
            rate=5.0,
            jitter=0.3,
            loss=0.05,
            range=80.0,
            latency=dict(kind="uniform", low=0.0, high=0.02),
            neighbour_timeout=1.0,
        ),
        logging=dict(packets=True),
    )


def _merge(base: dict, override: Mapping) -> dict:
    """``base`` with ``override`` merged in, mappings recursively (``base`` is not changed).

    A mapping that names another ``kind`` than the one it meets replaces it whole (a
    different variant has different fields).
    """
    merged = copy.deepcopy(base)
    for key, value in override.items():
        old = merged.get(key)
        mergeable = isinstance(value, Mapping) and isinstance(old, dict)
        if mergeable and value.get("kind", old.get("kind")) == old.get("kind"):
            merged[key] = _merge(merged[key], value)
        else:
            merged[key] = copy.deepcopy(value)
    return merged


def msn_scenario(
    robots: int | Mapping = 20,
    faults: Sequence[Mapping] = (),
    *,
    seed: int = 0,
    duration: float = 60.0,
    **overrides: Any,
) -> ScenarioConfig:
    """A validated scenario with a fault schedule, from ``default_sections`` and overrides.

    Args:
        robots: The robot count, or a ``robots`` section (merged into the default).
        faults: Entries of the ``faults`` list (``fault``, ``crash``, ... or plain dicts).
        seed: Root seed.
        duration: Simulated seconds.
        **overrides: Sections merged into the defaults (``radio={"rate": 2}`` keeps the rest
            of the default radio), or dotted keys replacing one entry
            (``**{"radio.latency": 0.1}``).

    Returns:
        The validated ``ScenarioConfig``.

    Raises:
        asyncmsn.config.ConfigError: On invalid settings, one line per problem as the CLI
            gives them, ``msn_scenario: dotted.key: message`` (with a did-you-mean for a
            misspelt key or kind).
    """
    __tracebackhide__ = True
    section = dict(robots) if isinstance(robots, Mapping) else {"count": int(robots)}
    data = _merge(default_sections(int(section.get("count", 50))), {"robots": section})
    data.update(seed=seed, duration=duration, faults=[dict(f) for f in faults])
    for key, value in overrides.items():
        if "." in key:
            _set_dotted(data, key, value)
        else:
            data = _merge(data, {key: value})
    return validate_data(data, "msn_scenario")


# --- describing what happened -------------------------------------------------------------


def _fmt(t: float) -> str:
    return f"{t:.3g} s" if abs(t) < 100 else f"{t:.1f} s"


def describe(episode: Episode) -> str:
    """``crash of robots [3, 7] at t = 20 s``, ``partition at t = 5 s``."""
    robots = list(episode.robots)
    who = f" of robots {_robots_text(robots)}" if len(robots) > 1 else ""
    if len(robots) == 1:
        who = f" of robot {robots[0]}"
    return f"{episode.kind}{who} at t = {_fmt(episode.t)}"


def _end(result: Result) -> float:
    metrics = result.tables["metrics"]
    return float(metrics["t"].iloc[-1]) if len(metrics) else 0.0


def _episodes(result: Result) -> list[Episode]:
    return episodes(result.tables["faults"], _end(result), result.config.faults)


def _last_states(result: Result) -> pd.DataFrame:
    states = result.tables["states"]
    return states[states["t"] == states["t"].max()] if len(states) else states


def components_at_end(result: Result) -> list[list[int]]:
    """The running robots' components at the end, by the graph in use, largest first."""
    last = _last_states(result)
    alive = last.loc[last["alive"].astype(bool), "robot"].astype(int).tolist()
    graph = nx.Graph()
    graph.add_nodes_from(alive)
    graph.add_edges_from(e for e in result.final_edges.tolist() if set(e) <= set(alive))
    parts = [sorted(part) for part in nx.connected_components(graph)]
    return sorted(parts, key=lambda part: (-len(part), part))


def _robots_text(ids: Sequence[int], most: int = 12) -> str:
    shown = ", ".join(str(i) for i in ids[:most])
    return f"[{shown}{', …' if len(ids) > most else ''}]"


def _fail(expected: str, happened: str, look: str) -> None:
    __tracebackhide__ = True
    raise AssertionError(f"expected {expected};\nbut {happened}.\nLook at: {look}.")


# --- assertions ---------------------------------------------------------------------------


def assert_reconnects(result: Result, within: float, *, after: float | None = None) -> None:
    """Assert the running robots' graph is connected again, for good, within ``within`` s.

    Checked for every fault episode of the run (``asyncmsn.recovery``: from the injection to
    the next one, connected from some sample to the window's end), or, with ``after``, from
    that time to the end of the run (also for runs without faults).

    Args:
        result: A finished run.
        within: Largest time to reconnect allowed, s.
        after: Judge from this time instead of from each injection, s.

    Raises:
        AssertionError: Naming the fault, how long it took or how split the graph stayed,
            and the components at the end.
    """
    __tracebackhide__ = True
    metrics = result.tables["metrics"]
    end = _end(result)
    if after is not None:
        cases = [(f"t = {_fmt(after)}", after, end)]
    else:
        cases = [(f"the {describe(e)}", e.t, e.window_end) for e in _episodes(result)]
        if not cases:
            _fail(
                f"fault injections to reconnect from within {_fmt(within)}",
                "faults.parquet has no injection",
                "result.tables['faults'] and the scenario's faults list (or pass after=)",
            )
    for what, t0, t1 in cases:
        window = samples_between(metrics, t0, t1)
        got = reconnection(window, t0)
        if got["reconnected"] and got["time_to_reconnect"] <= within:
            continue
        expected = f"the running robots' graph connected again within {_fmt(within)} of {what}"
        split = window[window["n_components"] != 1]
        look = (
            f"metrics n_components from t = {_fmt(t0)} (first split sample "
            f"t = {_fmt(float(split['t'].iloc[0]))}) and topology 'lost' events around it"
            if len(split)
            else "metrics n_components"
        )
        if got["reconnected"]:
            happened = (
                f"it took {_fmt(got['time_to_reconnect'])} (split into up to "
                f"{got['max_components']} components, in one piece from "
                f"t = {_fmt(got['reconnected_at'])})"
            )
        elif len(window) == 0:
            happened = "it never was: no sample in the window"
        else:
            last = window.iloc[-1]
            happened = (
                f"it never was: {int(last['n_components'])} components among "
                f"{int(last['n_alive'])} running robots at t = {_fmt(float(last['t']))}"
            )
            parts = components_at_end(result) if t1 >= end else []
            if len(parts) > 1:
                happened += "; at the end: " + " | ".join(_robots_text(p) for p in parts)
        _fail(expected, happened, look)


def assert_converges(
    result: Result,
    within: float | None = None,
    *,
    speed_tol: float | None = None,
    after: float | None = None,
) -> None:
    """Assert the run settles: by the verdict, or at rest ``within`` s after the last fault.

    Without ``within`` the run's verdict (``asyncmsn.verdict.VerdictRule``) must be
    ``converged``. With it, every running robot must be slower than ``speed_tol`` in every
    sample from ``within`` s after the reference time to the end, and the run must not have
    diverged. The reference is ``after`` if given, else the latest of the fault injections
    and the ends of the faults that end before the run does (0 without faults).

    Args:
        result: A finished run.
        within: Seconds after the reference by which the robots must be at rest.
        speed_tol: Speed in m/s that counts as at rest. Default: the scenario's
            ``verdict.speed_tol``.
        after: Reference time, s.

    Raises:
        AssertionError: With the verdict and its reason, or the first sample and robot still
            moving, its speed and the last time the fleet moved faster than the tolerance.
    """
    __tracebackhide__ = True
    summary = result.summary
    tol = result.config.verdict.speed_tol if speed_tol is None else speed_tol
    fastest = _fastest_at_end(result)
    if summary.get("verdict") == "unstable" or summary.get("stopped_early"):
        _fail(
            "a run that settles",
            f"it is unstable ({summary.get('verdict_reason')})",
            "metrics total_energy, and summary.json",
        )
    if within is None:
        if summary.get("verdict") == "converged":
            return
        _fail(
            "the verdict 'converged' (at rest over the rest window at the end)",
            f"it is '{summary.get('verdict')}' ({summary.get('verdict_reason')}); at the end "
            f"{fastest}, decay rate {summary.get('decay_rate', math.nan):.3g} 1/s",
            "metrics max_speed and total_energy towards the end of the run (or run longer); "
            "the rule is in docs/verdict.md",
        )
    found = _episodes(result)
    if after is not None or not found:
        ref = 0.0 if after is None else after
        reason = f"{_fmt(within)} after t = {_fmt(ref)}"
    else:
        # A fault that ends (a mute, a partition) is recovered from after its end.
        end = _end(result)
        last = max(found, key=lambda e: e.active_until if e.active_until < end else e.t)
        ref = last.active_until if last.active_until < end else last.t
        ended = f"the end (t = {_fmt(ref)}) of " if ref > last.t else ""
        reason = f"{_fmt(within)} after {ended}the {describe(last)}"
    metrics = result.tables["metrics"]
    since = metrics[metrics["t"] >= ref + within]
    expected = f"every running robot slower than {tol:g} m/s from {reason} to the end"
    if len(since) == 0:
        _fail(expected, f"the run ended at t = {_fmt(_end(result))}", "the scenario's duration")
    moving = since[since["max_speed"] > tol]
    if len(moving) == 0:
        return
    first = float(moving["t"].iloc[0])
    robot, speed = _fastest_in(result, first)
    _fail(
        expected,
        f"at t = {_fmt(first)} robot {robot} moved at {speed:.3g} m/s; the fleet was faster "
        f"than the tolerance until t = {_fmt(float(moving['t'].iloc[-1]))} (at the end {fastest})",
        f"states of robot {robot} from t = {_fmt(ref)}, metrics max_speed",
    )


def _fastest_in(result: Result, t: float) -> tuple[int, float]:
    states = result.tables["states"]
    now = states[(states["t"] == t) & states["alive"].astype(bool)]
    if len(now) == 0:
        return -1, math.nan
    speed = np.hypot(now["vx"].to_numpy(), now["vy"].to_numpy())
    i = int(np.argmax(speed))
    return int(now["robot"].iloc[i]), float(speed[i])


def _fastest_at_end(result: Result) -> str:
    robot, speed = _fastest_in(result, _end(result))
    return "no robot running" if robot < 0 else f"robot {robot} is fastest at {speed:.3g} m/s"


def assert_settles(
    result: Result, within: float, *, rtol: float = RTOL, atol: float = ATOL, hold: float = HOLD
) -> None:
    """Assert the total energy settles again within ``within`` s of every fault.

    Settling is the rule of ``asyncmsn.recovery``: from some sample on, the energy never
    rises above its value there (by more than ``rtol`` and ``atol``) up to the next fault or
    the end, and that lasts at least ``hold`` s.

    Args:
        result: A finished run.
        within: Largest time to settle allowed, s.
        rtol: Relative energy rise tolerated (dimensionless).
        atol: Absolute energy rise tolerated, m²/s².
        hold: Seconds the settled state must last.

    Raises:
        AssertionError: Naming the fault, how long settling took or the last rise.
    """
    __tracebackhide__ = True
    table = result_recovery(result, rtol=rtol, atol=atol, hold=hold)
    if len(table) == 0:
        _fail(
            f"fault injections to settle from within {_fmt(within)}",
            "faults.parquet has no injection",
            "result.tables['faults'] and the scenario's faults list",
        )
    metrics = result.tables["metrics"]
    for found, row in zip(_episodes(result), table.itertuples(), strict=True):
        if row.energy_settled and row.time_to_settle <= within:
            continue
        window = samples_between(metrics, found.t, found.window_end)
        rise = "(no sample before the next fault)"
        if len(window):
            peak = window.loc[window["total_energy"].idxmax()]
            before = "" if row.energy_before is None else f" from {row.energy_before:.4g}"
            at = _fmt(float(peak["t"]))
            rise = f"(peak {peak['total_energy']:.4g}{before} m²/s² at t = {at})"
        happened = (
            f"it took {_fmt(row.time_to_settle)} {rise}"
            if row.energy_settled
            else f"it never did before t = {_fmt(found.window_end)} {rise}"
        )
        _fail(
            f"the total energy settled (never rising again by more than {rtol:g} relative) "
            f"within {_fmt(within)} of the {describe(found)}",
            happened,
            f"metrics total_energy from t = {_fmt(found.t)}, and topology events where it rises",
        )


def assert_no_collisions(
    result: Result, min_distance: float = 1.0, *, include_stopped: bool = False
) -> None:
    """Assert no two robots are closer than ``min_distance`` in any sample of ``states``.

    Collisions are not modelled: robots are points that pass through each other. This is a
    minimum-separation check on the sampled positions only (robots may come closer between
    samples; sample more often with ``logging.interval`` to tighten it).

    Args:
        result: A finished run.
        min_distance: Smallest separation allowed, metres.
        include_stopped: Also check running robots against stopped ones (a crashed robot
            stays where it stopped, an obstacle). Default: running robots only.

    Raises:
        AssertionError: With the number of samples that break it, the first and the closest
            pair (robot ids, distance, time).
    """
    __tracebackhide__ = True
    states = result.tables["states"]
    worst: tuple[float, float, int, int] | None = None
    first: tuple[float, float, int, int] | None = None
    bad_samples = 0
    for t, sample in states.groupby("t", sort=True):
        alive = sample["alive"].to_numpy(dtype=bool)
        ids = sample["robot"].to_numpy()
        xy = sample[["x", "y"]].to_numpy()
        pairs = cKDTree(xy).query_pairs(min_distance, output_type="ndarray")
        if len(pairs) == 0:
            continue
        a, b = alive[pairs[:, 0]], alive[pairs[:, 1]]
        pairs = pairs[(a | b) if include_stopped else (a & b)]
        d = np.hypot(*(xy[pairs[:, 0]] - xy[pairs[:, 1]]).T)
        # query_pairs keeps distances up to and including the radius; exactly min_distance is fine
        pairs, d = pairs[d < min_distance], d[d < min_distance]
        if len(pairs) == 0:
            continue
        bad_samples += 1
        k = int(np.argmin(d))
        case = (float(d[k]), float(t), int(ids[pairs[k, 0]]), int(ids[pairs[k, 1]]))
        first = first or case
        worst = case if worst is None or case[0] < worst[0] else worst
    if worst is None:
        return
    which = "robots (stopped ones included)" if include_stopped else "running robots"
    _fail(
        f"no two {which} closer than {min_distance:g} m in any sample (collisions are not "
        "modelled: this is a minimum-separation check)",
        f"{bad_samples} sample{'s' if bad_samples > 1 else ''} break it; the closest: robots "
        f"{worst[2]} and {worst[3]} at {worst[0]:.3g} m at t = {_fmt(worst[1])} (first: "
        f"robots {first[2]} and {first[3]}, {first[0]:.3g} m at t = {_fmt(first[1])})",
        f"states of robots {worst[2]} and {worst[3]} around t = {_fmt(worst[1])}",
    )


def detections(result: Result) -> pd.DataFrame:
    """The ``detected`` rows of ``faults.parquet``, with when each detector last heard.

    Returns:
        ``t, kind, robot, detector, delay`` (s since the injection), ``since_heard`` (age of
        the forgotten packet, s: what the neighbour timeout bounds) and ``last_heard``
        (``t - since_heard``). The age is the ``age`` column of the faults table when it has
        one (on the detector's clock), else the send time of the last copy of ``robot``
        delivered to ``detector`` (needs the packets table; NaN without it).
    """
    faults = result.tables["faults"]
    rows = faults[faults["event"] == "detected"].reset_index(drop=True)
    packets = result.tables.get("packets")
    if "age" in rows:
        rows["since_heard"] = rows["age"].astype(float)
    elif packets is not None:
        got = packets[packets["status"] == "delivered"]
        heard = []
        for t, robot, detector in zip(rows["t"], rows["robot"], rows["detector"], strict=True):
            copies = got[(got["src"] == robot) & (got["dst"] == detector) & (got["t_recv"] <= t)]
            heard.append(t - float(copies["t_send"].max()) if len(copies) else math.nan)
        rows["since_heard"] = heard
    else:
        rows["since_heard"] = math.nan
    rows["last_heard"] = rows["t"] - rows["since_heard"]
    return rows[["t", "kind", "robot", "detector", "delay", "since_heard", "last_heard"]]


def assert_detected(
    result: Result,
    robot: int,
    within: float,
    *,
    by: int | Iterable[int] | str | None = None,
    not_before: float | None = None,
    since: str = "injection",
) -> None:
    """Assert a faulty robot's silence was noticed through the neighbour timeout in time.

    Uses the ``detected`` rows of ``faults.parquet`` (``detections``). Without ``by``, some
    robot must have detected ``robot`` within ``within`` s; with ``by`` (an id or several),
    each of them must have; with ``by="all"``, every robot that detected it must have done so
    in time (and there must be one). Delays count from the injection, or with
    ``since="last_heard"`` from the last packet of ``robot`` each detector got: that is the
    delay the neighbour timeout bounds (a robot far away may have last heard the faulty one
    long before the fault, or a lost packet may leave a gap).

    Args:
        result: A finished run.
        robot: The faulty robot's id.
        within: Largest detection delay allowed, s.
        by: The detectors that must have noticed it, or ``"all"`` (every detection in
            time). Default: anyone.
        not_before: Smallest detection delay allowed, s (e.g. a bound from the timeout).
        since: ``"injection"`` or ``"last_heard"``: what the delays count from.

    Raises:
        AssertionError: With the injection, who detected it when, and who did not.
    """
    __tracebackhide__ = True
    faults = result.tables["faults"]
    injected = faults[(faults["event"] == "injected") & (faults["robot"] == robot)]
    if len(injected) == 0:
        hit = sorted(set(faults.loc[faults["event"] == "injected", "robot"].astype(int)))
        _fail(
            f"robot {robot} detected within {_fmt(within)} of its fault",
            f"robot {robot} has no fault injection (injected: {_robots_text(hit)})",
            "result.tables['faults'] and the scenario's faults list",
        )
    kind, t0 = str(injected["kind"].iloc[0]), float(injected["t"].iloc[0])
    if since not in ("injection", "last_heard"):
        raise ValueError(f"since must be 'injection' or 'last_heard', got {since!r}")
    columns = result.tables["faults"].columns
    if since == "last_heard" and "age" not in columns and "packets" not in result.tables:
        raise ValueError("since='last_heard' needs the faults' age column or the packets table")
    rows = detections(result)
    rows = rows[rows["robot"] == robot]
    column = "delay" if since == "injection" else "since_heard"
    seen = dict(zip(rows["detector"].astype(int), rows[column].astype(float), strict=True))
    listed = "; ".join(f"robot {d} after {_fmt(v)}" for d, v in sorted(seen.items(), key=_by_v))
    found = f"detections: {listed or 'none'}"
    lower = "" if not_before is None else f"no sooner than {_fmt(not_before)} and "
    origin = "" if since == "injection" else " of the last packet it sent them"
    what = f"robot {robot} ({kind} at t = {_fmt(t0)}) detected {lower}within {_fmt(within)}{origin}"

    def in_time(delay: float) -> bool:
        return delay <= within and (not_before is None or delay >= not_before)

    look = f"faults.parquet rows of robot {robot}, topology rows with neighbour == {robot}"
    if by is None:
        if any(in_time(v) for v in seen.values()):
            return
        _fail(f"{what} by some robot", f"none was ({found})", look)
    if isinstance(by, str):
        if by != "all":
            raise ValueError(f"by must be a robot id, ids or 'all', got {by!r}")
        if not seen:
            _fail(f"{what} by every robot that noticed it", f"none did ({found})", look)
        by = sorted(seen)
    wanted = [by] if isinstance(by, int | np.integer) else list(by)
    missing = [d for d in wanted if d not in seen]
    late = [d for d in wanted if d in seen and not in_time(seen[d])]
    if not missing and not late:
        return
    problems = []
    if missing:
        who = f"robots {_robots_text(missing)}" if len(missing) > 1 else f"robot {missing[0]}"
        problems.append(f"{who} never detected it (heard it before the fault?)")
    if late:
        problems.append(", ".join(f"robot {d} after {_fmt(seen[d])}" for d in late))
    _fail(f"{what} by {_robots_text(wanted)}", "; ".join(problems) + f" ({found})", look)


def _by_v(item: tuple[int, float]) -> float:
    return item[1]
