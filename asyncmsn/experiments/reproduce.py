"""The paper's experiments as one batch, drawn in the paper's style (``asyncmsn reproduce``).

Every YAML file of a folder (``configs/paper``) is one point of a batch whose one swept key,
``experiment``, is the file's name. The batch runs into ``OUT/batch`` (resumable: a rerun
skips finished runs) and each run is drawn into ``OUT/<experiment>.png``: the initial and
final deployments with the Delaunay triangulation and the Voronoi diagram (for runs with
crashes also the deployment just before each one), trajectories, energy and covered area
over time, with the arena and obstacles where there are any. ``OUT/outcomes.csv`` and
``OUT/outcomes.md`` hold the measured outcomes.
"""

from __future__ import annotations

import json
import os
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import pandas as pd

from asyncmsn.config import ScenarioConfig, load_config
from asyncmsn.experiments.batch import Batch, load_batch, run_batch
from asyncmsn.experiments.sweepfile import Point, Sweep, run_id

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


def paper_sweep(configs: Path, scale: float = 1.0) -> Sweep:
    """One batch point per YAML file of ``configs``, each scaled by ``scale``.

    Raises:
        asyncmsn.config.ConfigError: If a file is not a valid scenario.
        FileNotFoundError: If the folder has no YAML file.
    """
    files = sorted(Path(configs).glob("*.yaml"))
    if not files:
        raise FileNotFoundError(f"{configs}: no *.yaml scenario files")
    points = []
    for path in files:
        cfg = scaled(load_config(path), scale)
        points.append(Point(run_id(cfg), cfg, {"experiment": path.stem}, 0))
    settings = {"configs": [p.name for p in files], "scale": scale}
    return Sweep(Path(configs), settings, ["experiment"], 1, points)


def _run_config(batch: Batch, run: str) -> ScenarioConfig:
    manifest = json.loads((batch.path / "runs" / run / "manifest.json").read_text())
    return ScenarioConfig.model_validate(manifest["config"])


def _run_table(batch: Batch, name: str, run: str) -> pd.DataFrame:
    import pyarrow.compute as pc

    return batch.table(name, filter=pc.field("run") == run).drop(columns="run")


def _outcomes(cfg: ScenarioConfig, entry: pd.Series, states, metrics) -> dict:
    import numpy as np

    from asyncmsn import plots
    from asyncmsn.geometry.coverage import mean_centroid_distance, network_region

    last = states[states["t"] == states["t"].max()]
    final = last.loc[last["alive"], ["x", "y"]].to_numpy()
    pad = cfg.controller.c / 2
    centroid = mean_centroid_distance(final, network_region(final, pad)) if len(final) else np.nan
    contacts = entry.get("wall_contacts")
    return dict(
        experiment=entry["experiment"],
        robots=cfg.robots.count,
        neighbourhood=cfg.neighbourhood.kind,
        rate=cfg.radio.rate,
        lost=sum(len(f.robots or []) for f in cfg.faults if f.kind == "crash"),
        duration=cfg.duration,
        verdict=entry["verdict"],
        **plots.run_outcomes(states, metrics),
        final_centroid_distance=centroid,
        wall_contacts=int(contacts) if pd.notna(contacts) else 0,
    )


def draw_run(cfg: ScenarioConfig, name: str, states: pd.DataFrame, metrics: pd.DataFrame):
    """The paper-style figure of one run (see :func:`asyncmsn.plots.paper_figure`)."""
    from asyncmsn import plots

    crashes = sorted({f.at for f in cfg.faults if f.kind == "crash" and f.at is not None})
    snapshots = [float(states.loc[states["t"] < t, "t"].max()) for t in crashes]
    lost = [int(states.loc[states["t"] == t, "alive"].eq(False).sum()) for t in snapshots]
    title = (
        f"{name}: {cfg.robots.count} robots, {cfg.neighbourhood.kind}, "
        f"{cfg.radio.rate:g} Hz beacons"
    )
    return plots.paper_figure(
        states,
        metrics,
        title=title,
        snapshots=snapshots,
        labels=[f"before crash {i + 1} (lost {n})" for i, n in enumerate(lost)],
        world=cfg.world,
    )


def markdown(frame: pd.DataFrame) -> str:
    """A Markdown table of ``frame`` (numbers to 4 significant digits)."""

    def cell(value) -> str:
        return f"{value:.4g}" if isinstance(value, float) else str(value)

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
        configs: Folder of scenario files, one experiment each (``configs/paper``).
        out: Where the figures and outcome tables go (created).
        scale: Factor on every duration and fault time (1: as in the files). Default 1.
        workers: Processes running experiments at once; ``None`` or 0 runs them one after
            the other in this process. Default None.
        batch_dir: The batch folder; default ``out/batch``. A folder that already holds
            this batch's runs is reused (finished runs are not rerun).
        progress: As for :func:`asyncmsn.experiments.batch.run_batch`.

    Returns:
        The outcomes, one row per experiment (also in ``outcomes.csv`` and ``outcomes.md``).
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
    rows = []
    for _, entry in batch.summary[batch.summary["status"] == "done"].iterrows():
        run, name = entry["id"], entry["experiment"]
        cfg = _run_config(batch, run)
        states, metrics = _run_table(batch, "states", run), _run_table(batch, "metrics", run)
        fig = draw_run(cfg, name, states, metrics)
        fig.savefig(out / f"{name}.png", dpi=90)
        plt.close(fig)
        rows.append(_outcomes(cfg, entry, states, metrics))
    outcomes = pd.DataFrame(rows)
    outcomes["coverage_ratio"] = outcomes["final_coverage"] / outcomes["initial_coverage"]
    outcomes.to_csv(out / "outcomes.csv", index=False)
    table = markdown(outcomes[list(COLUMNS)].rename(columns=COLUMNS))
    (out / "outcomes.md").write_text(table + "\n")
    return outcomes
