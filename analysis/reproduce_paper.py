# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # Reproducing the paper's simulations (Section IV)
#
# Runs every experiment of `configs/paper/` as one batch (one run per file: Figs. 9, 10, 11,
# 12 and 14; Fig. 13, the corridor, needs obstacles and walls, which the simulator does not
# have yet) and draws each in the paper's style: the initial and final deployments with the
# Delaunay triangulation and the Voronoi diagram (for Fig. 14 also the deployment before each
# crash), the robots' trajectories, and energy and covered area over time. A table of measured
# outcomes closes it: final mean edge length, energy, covered area and time to converge.
#
# The batch folder is `BATCH`; if it has no `summary.parquet` yet the batch is run into it
# (`asyncmsn.experiments.batch.run_batch`, resumable). `ASYNCMSN_NOTEBOOK_SMALL=1` scales
# every duration and fault time by `SCALE` (the test suite runs it so); figures and tables go
# to `OUT`.

# %% tags=["parameters"]
import os

SMALL = os.environ.get("ASYNCMSN_NOTEBOOK_SMALL") == "1"
BATCH = os.environ.get("ASYNCMSN_BATCH", "results/reproduce_paper")
OUT = os.environ.get("ASYNCMSN_NOTEBOOK_OUT", os.path.join(BATCH, "figures"))
CONFIGS = "configs/paper"  # relative to the repository root, or absolute
SCALE = 0.04 if SMALL else 1.0  # durations and fault times are multiplied by this
WORKERS = None if SMALL else 2  # None: one run after the other, in this process

# %%
import json
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import pandas as pd
import pyarrow.compute as pc

from asyncmsn import plots
from asyncmsn.config import ScenarioConfig, load_config
from asyncmsn.experiments.batch import load_batch, run_batch
from asyncmsn.experiments.sweepfile import Point, Sweep, run_id

# The repository: above this file, or (in a notebook kernel) the working folder or above it.
HERE = Path(__file__).resolve().parent if "__file__" in globals() else Path.cwd()
ROOT = next(p for p in (HERE, *HERE.parents) if (p / "configs").is_dir())
configs = Path(CONFIGS) if Path(CONFIGS).is_absolute() else ROOT / CONFIGS
out = Path(OUT)
out.mkdir(parents=True, exist_ok=True)

# %% [markdown]
# ## The batch: one point per paper config
#
# A sweep built in code rather than from a sweep file: its one swept key, `experiment`, is the
# config's file name, so the batch summary has one row per figure.


# %%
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


files = sorted(configs.glob("*.yaml"))
points = []
for path in files:
    cfg = scaled(load_config(path), SCALE)
    points.append(Point(run_id(cfg), cfg, {"experiment": path.stem}, 0))
sweep = Sweep(
    configs, {"configs": [p.name for p in files], "scale": SCALE}, ["experiment"], 1, points
)
if not (Path(BATCH) / "summary.parquet").is_file():
    executor = ProcessPoolExecutor(WORKERS) if WORKERS else None
    report = run_batch(sweep, BATCH, executor, progress=False)
    if executor is not None:
        executor.shutdown()
    print(report)
batch = load_batch(BATCH)
print(batch.summary[["experiment", "status", "verdict", "final_total_energy"]].to_string())

# %% [markdown]
# ## Figures, one per experiment


# %%
def run_config(run: str) -> dict:
    """The scenario a finished run of the batch was made from (its manifest)."""
    return json.loads((batch.path / "runs" / run / "manifest.json").read_text())["config"]


def run_table(name: str, run: str) -> pd.DataFrame:
    return batch.table(name, filter=pc.field("run") == run).drop(columns="run")


rows = []
for _, entry in batch.summary[batch.summary["status"] == "done"].iterrows():
    run, name = entry["id"], entry["experiment"]
    cfg = run_config(run)
    states, metrics = run_table("states", run), run_table("metrics", run)
    # Fig. 14: the deployment just before each crash, then the final one (lost 1, 2, 4).
    crashes = sorted({fault["at"] for fault in cfg["faults"] if fault.get("at") is not None})
    snapshots = [float(states.loc[states["t"] < t, "t"].max()) for t in crashes]
    lost = [states.loc[states["t"] == t, "alive"].eq(False).sum() for t in snapshots]
    title = (
        f"{name}: {cfg['robots']['count']} robots, {cfg['neighbourhood']['kind']}, "
        f"{cfg['radio']['rate']:g} Hz beacons"
    )
    fig = plots.paper_figure(
        states,
        metrics,
        title=title,
        snapshots=snapshots,
        labels=[f"before crash {i + 1} (lost {n})" for i, n in enumerate(lost)],
    )
    fig.savefig(out / f"{name}.png", dpi=90)
    plt.close(fig)
    rows.append(
        dict(
            experiment=name,
            robots=cfg["robots"]["count"],
            neighbourhood=cfg["neighbourhood"]["kind"],
            rate=cfg["radio"]["rate"],
            lost=sum(len(f.get("robots") or []) for f in cfg["faults"] if f["kind"] == "crash"),
            duration=cfg["duration"],
            verdict=entry["verdict"],
            **plots.run_outcomes(states, metrics),
            final_mean_centroid_distance=entry.get("final_mean_centroid_distance"),
        )
    )

# %% [markdown]
# ## Measured outcomes
#
# `final_mean_edge`: mean length of the running robots' Delaunay edges (the springs' natural
# length is c = 40 m); `final_energy`: total energy (eq. 6) at the end; `*_coverage`: the area
# covered by the 30 m sensing discs at the start and at the end (m²); `time_to_converge`: the
# start of the final rest (every robot slower than 0.05 m/s from then on; NaN if never);
# `final_mean_centroid_distance`: mean distance from a robot to its Voronoi cell's centroid.
# The paper's qualitative claims: dispersal (Fig. 11) enlarges the covered area, congregation
# (Figs. 10, 12) shrinks it, and after crashes (Fig. 14) the survivors reorganise.

# %%
outcomes = pd.DataFrame(rows)
outcomes["coverage_ratio"] = outcomes["final_coverage"] / outcomes["initial_coverage"]
outcomes.to_csv(out / "outcomes.csv", index=False)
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
}


def markdown(frame: pd.DataFrame) -> str:
    """A Markdown table of ``frame`` (numbers to 4 significant digits)."""

    def cell(value) -> str:
        return f"{value:.4g}" if isinstance(value, float) else str(value)

    lines = ["| " + " | ".join(frame.columns) + " |", "|" + "---|" * len(frame.columns)]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in frame.itertuples(False)]
    return "\n".join(lines)


table = markdown(outcomes[list(COLUMNS)].rename(columns=COLUMNS))
(out / "outcomes.md").write_text(table + "\n")
print(table)

# %%
print("figures in", out, sorted(path.name for path in out.glob("*.png")))
