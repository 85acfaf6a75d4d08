"""The paper's experiments as one batch, drawn in the paper's style (``asyncmsn reproduce``).

Every YAML file of a folder (``configs/paper``) is one experiment, named by the file. A
scenario file is one run; a sweep file (``base`` and ``sweep``, see
``asyncmsn.experiments.sweepfile``) is a *study* of many runs, e.g. Fig. 9 over 20 seeds
and two neighbourhood kinds. All runs form one batch whose swept keys are ``experiment``
and the studies' own keys; it runs into ``OUT/batch`` (resumable: a rerun skips finished
runs). Each experiment is drawn into ``OUT/<experiment>.png``: for a run, its deployments
with the graph in use and the Voronoi diagram (for runs with crashes also the deployment
just before each one), trajectories, energy and covered area over time, with the arena and
obstacles; for the Fig. 9 study, one start ``dt`` leaves stuck next to the lattice ``pdt``
reaches from the same start, and the final energy of every start. ``OUT/outcomes.csv``
holds the measured outcomes, ``OUT/outcomes.md`` those, the study's table and the paper's
claims with whether each holds (:mod:`asyncmsn.experiments.claims`).
"""

from __future__ import annotations

import json
import os
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

from asyncmsn.config import ScenarioConfig, load_config
from asyncmsn.experiments.batch import Batch, load_batch, run_batch
from asyncmsn.experiments.claims import ZERO_ENERGY, judge
from asyncmsn.experiments.sweepfile import Point, Sweep, load_sweep, run_id

COLUMNS = {
    "experiment": "experiment",
    "robots": "robots",
    "neighbourhood": "neighbours",
    "rate": "beacons (Hz)",
    "verdict": "verdict",
    "final_mean_edge": "final mean edge (m)",
    "final_energy": "final energy (m²/s²)",
    "initial_coverage": "initial coverage (m²)",
    "final_coverage": "final coverage (m²)",
    "time_to_converge": "time to converge (s)",
    "final_centroid_distance": "centroid distance (m)",
    "wall_contacts": "wall contacts",
}
"""Columns of the Markdown outcomes table and their headings."""


def scaled(cfg: ScenarioConfig, scale: float) -> ScenarioConfig:
    """The scenario with its duration and every fault time multiplied by ``scale``."""
    if scale == 1.0:
        return cfg
    data = cfg.model_dump()
    data["duration"] *= scale
    for fault in data["faults"]:
        if fault.get("at") is not None:
            fault["at"] *= scale
    return ScenarioConfig.model_validate(data)


def is_study(path: Path) -> bool:
    """Whether a YAML file is a sweep file (top-level ``base`` and ``sweep``)."""
    try:
        data = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError):
        return False  # load_config reports it
    return isinstance(data, dict) and "sweep" in data and "base" in data


def paper_sweep(configs: Path, scale: float = 1.0) -> Sweep:
    """The batch of every YAML file of ``configs``, each run scaled by ``scale``.

    A scenario file is one point; a sweep file adds every point of its sweep, with its own
    swept keys as columns (empty for the other experiments).

    Raises:
        asyncmsn.config.ConfigError: If a file is not a valid scenario or sweep file.
        FileNotFoundError: If the folder has no YAML file.
    """
    files = sorted(Path(configs).glob("*.yaml"))
    if not files:
        raise FileNotFoundError(f"{configs}: no *.yaml scenario files")
    points, keys = [], ["experiment"]
    for path in files:
        if is_study(path):
            study = load_sweep(path)
            keys += [key for key in study.keys if key not in keys]
            for point in study.points:
                cfg = scaled(point.config, scale)
                params = {"experiment": path.stem, **point.params}
                points.append(Point(run_id(cfg), cfg, params, point.replication))
        else:
            cfg = scaled(load_config(path), scale)
            points.append(Point(run_id(cfg), cfg, {"experiment": path.stem}, 0))
    settings = {"configs": [p.name for p in files], "scale": scale}
    return Sweep(Path(configs), settings, keys, 1, points)


def _run_config(batch: Batch, run: str) -> ScenarioConfig:
    manifest = json.loads((batch.path / "runs" / run / "manifest.json").read_text())
    return ScenarioConfig.model_validate(manifest["config"])


def _run_table(batch: Batch, name: str, run: str) -> pd.DataFrame | None:
    path = batch.path / "runs" / run / f"{name}.parquet"
    return pd.read_parquet(path) if path.is_file() else None


def _extent(frame: pd.DataFrame) -> float:
    """The larger side of the bounding box of the running robots of a sample, m."""
    running = frame.loc[frame["alive"].astype(bool), ["x", "y"]].to_numpy()
    return float(np.ptp(running, axis=0).max()) if len(running) > 1 else 0.0


def _recovery(cfg: ScenarioConfig, metrics: pd.DataFrame, faults: pd.DataFrame | None) -> dict:
    """Per loss: the coverage lost and regained, reconnection and settling (crash runs)."""
    from asyncmsn.recovery import recovery_table

    if faults is None or not (faults["event"] == "injected").any():
        return {}
    table = recovery_table(metrics, faults, None, cfg.faults)
    lost, parts = 0, []
    for row in table.itertuples():
        lost += len(row.robots)
        text = f"lost {lost} at {row.t:g} s: reconnected {'yes' if row.reconnected else 'no'}"
        if "coverage_lost" in table:
            text += (
                f", coverage lost {row.coverage_lost:.0f} m², "
                f"regained {row.coverage_regained:.0f} m²"
            )
        parts.append(text)
    return dict(
        recovery="; ".join(parts),
        all_reconnected=bool(table["reconnected"].all()),
        all_settled=bool(table["energy_settled"].all()),
        coverage_lost_each=table.get("coverage_lost", pd.Series(dtype=float)).tolist(),
        coverage_regained_each=table.get("coverage_regained", pd.Series(dtype=float)).tolist(),
    )


def _outcomes(cfg: ScenarioConfig, entry: pd.Series, tables: dict) -> dict:
    from asyncmsn import plots
    from asyncmsn.geometry.coverage import mean_centroid_distance, network_region

    states, metrics = tables["states"], tables["metrics"]
    graph = plots.UsedGraph.of_run(cfg, tables["topology"])
    times = states["t"].unique()
    first = states[states["t"] == graph.start(times)]
    last = states[states["t"] == times.max()]
    final = last.loc[last["alive"], ["x", "y"]].to_numpy()
    pad = cfg.controller.c / 2
    centroid = mean_centroid_distance(final, network_region(final, pad)) if len(final) else np.nan
    contacts = entry.get("wall_contacts")
    return dict(
        experiment=entry["experiment"],
        robots=cfg.robots.count,
        neighbourhood=cfg.neighbourhood.kind,
        rate=cfg.radio.rate,
        c=cfg.controller.c,
        lost=sum(len(f.robots or []) for f in cfg.faults if f.kind == "crash"),
        duration=cfg.duration,
        verdict=entry["verdict"],
        **plots.run_outcomes(states, metrics, graph=graph),
        final_centroid_distance=centroid,
        wall_contacts=int(contacts) if pd.notna(contacts) else 0,
        initial_extent=_extent(first),
        final_extent=_extent(last),
        **_recovery(cfg, metrics, tables["faults"]),
    )


def draw_run(cfg: ScenarioConfig, name: str, tables: dict):
    """The paper-style figure of one run (see :func:`asyncmsn.plots.paper_figure`).

    Args:
        cfg: The scenario that ran.
        name: The experiment's name (the figure's title starts with it).
        tables: The run's tables by name (``states``, ``metrics``, ``topology``,
            ``faults``; ``None`` for one not logged).
    """
    from asyncmsn import plots

    states = tables["states"]
    crashes: dict[float, list[int]] = {}
    for fault in cfg.faults:
        if fault.kind == "crash" and fault.at is not None:
            crashes.setdefault(fault.at, []).extend(fault.robots or [])
    snapshots = [float(states.loc[states["t"] < t, "t"].max()) for t in sorted(crashes)]
    down = [int(states.loc[states["t"] == t, "alive"].eq(False).sum()) for t in snapshots]
    labels = []
    for (_, robots), n in zip(sorted(crashes.items()), down, strict=True):
        who = f"robot{'s' if len(robots) > 1 else ''} {', '.join(map(str, sorted(robots)))}"
        labels.append(f"before losing {who} ({n} down)")
    title = (
        f"{name}: {cfg.robots.count} robots, {cfg.neighbourhood.kind}, "
        f"{cfg.radio.rate:g} Hz beacons"
    )
    fig = plots.paper_figure(
        states,
        tables["metrics"],
        title=title,
        snapshots=snapshots,
        labels=labels,
        world=cfg.world,
        graph=plots.UsedGraph.of_run(cfg, tables["topology"]),
        faults=tables["faults"],
    )
    _annotate_recovery(fig.axes[-1], cfg, tables)
    return fig


def _annotate_recovery(ax, cfg: ScenarioConfig, tables: dict) -> None:
    """Write the coverage each fault took and how much came back next to its mark."""
    from asyncmsn.recovery import recovery_table

    faults, metrics = tables["faults"], tables["metrics"]
    if faults is None or "coverage_area" not in metrics or not ax.has_data():
        return
    if not (faults["event"] == "injected").any():
        return
    for row in recovery_table(metrics, faults, None, cfg.faults).itertuples():
        ax.annotate(
            f"lost {row.coverage_lost:.0f} m²\nregained {row.coverage_regained:.0f} m²",
            (row.t, 0.02),
            xycoords=("data", "axes fraction"),
            xytext=(3, 0),
            textcoords="offset points",
            fontsize=6,
            color="tab:red",
        )


# --- studies (Fig. 9) ---------------------------------------------------------------------


def study_table(runs: pd.DataFrame) -> pd.DataFrame:
    """Per neighbourhood kind: starts, how many reach V ≈ 0, and where the others stop.

    Args:
        runs: One row per run with ``neighbourhood.kind``, ``seed``, ``verdict`` and
            ``final_potential_energy`` (m²/s²).

    Returns:
        Columns ``kind, starts, zero`` (final potential below
        :data:`~asyncmsn.experiments.claims.ZERO_ENERGY`), ``stuck`` (the other final
        energies to 4 significant digits, m²/s², with their counts), ``zero_seeds`` and
        ``verdicts`` (counts).
    """
    rows = []
    for kind, group in runs.groupby("neighbourhood.kind", sort=False):
        energy = group["final_potential_energy"].to_numpy(float)
        zero = energy < ZERO_ENERGY
        # To 4 significant digits: the same minimum reached from two starts is one entry.
        rounded = [float(f"{e:.4g}") for e in energy[~zero]]
        stuck = pd.Series(rounded, dtype=float).value_counts().sort_index()
        verdicts = group["verdict"].value_counts()
        rows.append(
            dict(
                kind=kind,
                starts=len(group),
                zero=int(zero.sum()),
                stuck=", ".join(f"{e:g} ({k})" for e, k in stuck.items()) or "none",
                zero_seeds=" ".join(str(s) for s in group.loc[zero, "seed"].astype(int)),
                verdicts=", ".join(f"{v} {k}" for k, v in verdicts.items()),
            )
        )
    return pd.DataFrame(rows)


def _pick_pair(runs: pd.DataFrame) -> tuple[pd.Series, pd.Series] | None:
    """A start ``dt`` leaves stuck and ``pdt`` takes to V ≈ 0 (the lowest such seed)."""
    for seed in sorted(runs["seed"].unique()):
        start = runs[runs["seed"] == seed]
        dt = start[start["neighbourhood.kind"] == "dt"]
        pdt = start[start["neighbourhood.kind"] == "pdt"]
        if not (len(dt) and len(pdt)):
            continue
        dt, pdt = dt.iloc[0], pdt.iloc[0]
        if (
            dt["final_potential_energy"] >= ZERO_ENERGY
            and pdt["final_potential_energy"] < ZERO_ENERGY
        ):
            return dt, pdt
    return None


def draw_study(batch: Batch, name: str, runs: pd.DataFrame):
    """The Fig. 9 study: one stuck ``dt`` start beside ``pdt``'s lattice, and every start.

    Top: the final deployment of one seed with ``dt`` (a frustrated minimum) and with
    ``pdt`` (energy 0) on one scale, with the graph in use and the paths from the common
    start. Bottom: the potential energy of both against time, and the final potential
    energy of every start for each kind.
    """
    import matplotlib.pyplot as plt

    from asyncmsn import plots

    fig = plt.figure(figsize=(11, 9.5), dpi=100)
    grid = fig.add_gridspec(2, 2, height_ratios=[1.25, 1])
    pair = _pick_pair(runs)
    energy = fig.add_subplot(grid[1, 0])
    if pair is not None:
        loaded = []
        for entry in pair:
            run = entry["id"]
            tables = {k: _run_table(batch, k, run) for k in ("states", "metrics", "topology")}
            loaded.append((entry, _run_config(batch, run), tables))
        every = np.concatenate([t["states"][["x", "y"]].to_numpy() for _, _, t in loaded])
        box = plots.extent(every, minimum=20.0)
        for column, (entry, cfg, tables) in enumerate(loaded):
            ax = fig.add_subplot(grid[0, column])
            states = tables["states"]
            graph = plots.UsedGraph.of_run(cfg, tables["topology"])
            plots.draw_trajectories(ax, states, title=None, box=box)
            plots.draw_snapshot(ax, states, float(states["t"].max()), graph=graph, box=box)
            v = float(entry["final_potential_energy"])
            what = "frustrated minimum" if v >= ZERO_ENERGY else "every edge at c"
            ax.set_title(
                f"{entry['neighbourhood.kind']}, seed {int(entry['seed'])}: {what}\n"
                f"V = {v:.3g} m²/s² at t = {states['t'].max():g} s",
                fontsize=9,
            )
            shown = plots.informative(tables["metrics"])
            energy.semilogy(
                shown["t"],
                shown["potential_energy"].clip(lower=plots.ENERGY_FLOOR),
                label=f"{entry['neighbourhood.kind']}, seed {int(entry['seed'])}",
            )
        plots.edge_legend(fig, "used", loc="upper center", bbox_to_anchor=(0.5, 0.965), ncol=4)
    energy.set(xlabel="t (s)", ylabel="potential energy (m²/s²)")
    energy.set_title(f"potential energy (0 drawn at {plots.ENERGY_FLOOR:g})", fontsize=9)
    if pair is not None:
        energy.legend(fontsize=7)
    else:
        energy.text(0.5, 0.5, "no start stuck with dt and at V ≈ 0 with pdt", ha="center",
                    transform=energy.transAxes)  # fmt: skip
    energy.grid(True, which="both", alpha=0.3)
    finals = fig.add_subplot(grid[1, 1])
    for offset, (kind, group) in zip(
        (-0.15, 0.15), runs.groupby("neighbourhood.kind"), strict=False
    ):
        values = group["final_potential_energy"].clip(lower=plots.ENERGY_FLOOR)
        zero = int((group["final_potential_energy"] < ZERO_ENERGY).sum())
        finals.semilogy(
            group["seed"] + offset, values, "o", label=f"{kind}: V ≈ 0 in {zero}/{len(group)}"
        )
    finals.set(xlabel="seed (random start)", ylabel="final potential energy (m²/s²)")
    finals.set_title("every start", fontsize=9)
    finals.set_xticks(sorted(runs["seed"].unique()))
    finals.tick_params(axis="x", labelsize=7)
    finals.legend(fontsize=7)
    finals.grid(True, which="both", alpha=0.3)
    robots = int(runs["robots"].iloc[0]) if "robots" in runs else 7
    fig.suptitle(f"{name}: {robots} robots, dt against pdt over {runs['seed'].nunique()} starts")
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 0.94))
    fig.subplots_adjust(hspace=0.3)
    return fig


def _study_outcomes(name: str, runs: pd.DataFrame, table: pd.DataFrame) -> dict:
    by_kind = table.set_index("kind")
    verdicts = runs["verdict"].value_counts()
    row = dict(
        experiment=name,
        robots=int(runs["robots"].iloc[0]),
        neighbourhood=", ".join(by_kind.index),
        rate=np.nan,
        lost=0,
        duration=float(runs["duration"].iloc[0]),
        verdict=", ".join(f"{v} {k}" for k, v in verdicts.items()),
        seeds=int(runs["seed"].nunique()),
    )
    for kind, entry in by_kind.iterrows():
        row[f"zero_{kind}"] = int(entry["zero"])
        row[f"stuck_{kind}"] = entry["stuck"]
    return row


def markdown(frame: pd.DataFrame) -> str:
    """A Markdown table of ``frame`` (numbers to 4 significant digits)."""

    def cell(value) -> str:
        if isinstance(value, float):
            return "" if np.isnan(value) else f"{value:.4g}"
        return str(value).replace("|", "/")

    lines = ["| " + " | ".join(frame.columns) + " |", "|" + "---|" * len(frame.columns)]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in frame.itertuples(False)]
    return "\n".join(lines)


def reproduce(
    configs: str | os.PathLike[str],
    out: str | os.PathLike[str],
    *,
    scale: float = 1.0,
    workers: int | None = None,
    batch_dir: str | os.PathLike[str] | None = None,
    progress: bool | None = None,
) -> pd.DataFrame:
    """Run (or resume) the experiments of ``configs`` and draw every figure into ``out``.

    Args:
        configs: Folder of scenario and sweep files, one experiment each (``configs/paper``).
        out: Where the figures and outcome tables go (created).
        scale: Factor on every duration and fault time (1: as in the files). Default 1.
        workers: Processes running experiments at once; ``None`` or 0 runs them one after
            the other in this process. Default None.
        batch_dir: The batch folder; default ``out/batch``. A folder that already holds
            this batch's runs is reused (finished runs are not rerun).
        progress: As for :func:`asyncmsn.experiments.batch.run_batch`.

    Returns:
        The outcomes, one row per experiment (also in ``outcomes.csv``; ``outcomes.md``
        adds the studies' tables and the claims).
    """
    import matplotlib.pyplot as plt

    sweep = paper_sweep(Path(configs), scale)  # every scenario checked before anything is written
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    batch_dir = Path(batch_dir) if batch_dir is not None else out / "batch"
    executor = ProcessPoolExecutor(workers) if workers else None
    try:
        run_batch(sweep, batch_dir, executor, progress=progress)
    finally:
        if executor is not None:
            executor.shutdown()
    batch = load_batch(batch_dir)
    done = batch.summary[batch.summary["status"] == "done"]
    rows, sections = [], []
    for name, runs in done.groupby("experiment", sort=True):
        if len(runs) > 1 or runs.get("neighbourhood.kind", pd.Series()).notna().any():
            table = study_table(runs)
            fig = draw_study(batch, name, runs)
            rows.append(_study_outcomes(name, runs, table))
            sections.append(
                f"## {name}: starts reaching V ≈ 0 (final potential energy below "
                f"{ZERO_ENERGY:g} m²/s²)\n\n{markdown(table)}\n"
            )
        else:
            entry = runs.iloc[0]
            cfg = _run_config(batch, entry["id"])
            names = ("states", "metrics", "topology", "faults")
            tables = {k: _run_table(batch, k, entry["id"]) for k in names}
            fig = draw_run(cfg, name, tables)
            rows.append(_outcomes(cfg, entry, tables))
        fig.savefig(out / f"{name}.png", dpi=90)
        plt.close(fig)
    outcomes = pd.DataFrame(rows)
    outcomes["coverage_ratio"] = outcomes["final_coverage"] / outcomes["initial_coverage"]
    outcomes.to_csv(out / "outcomes.csv", index=False)
    claims = judge(outcomes)
    text = [
        "## Measured outcomes\n",
        markdown(outcomes.reindex(columns=list(COLUMNS)).rename(columns=COLUMNS)) + "\n",
        *sections,
        "## The paper's claims\n",
        markdown(claims.drop(columns="experiment").assign(experiment=claims["experiment"])[
            ["figure", "experiment", "claim", "holds", "numbers"]
        ]) + "\n",
    ]  # fmt: skip
    (out / "outcomes.md").write_text("\n".join(text))
    return outcomes
