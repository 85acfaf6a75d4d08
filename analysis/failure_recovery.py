# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # Recovery after crashes against the number of robots lost
#
# The paper's Fig. 14 shows one network losing 1, 2 and 4 robots and reorganising. Here the
# question is quantitative: a network disperses from a dense start, and once it has settled
# (`CRASH_AT`) a random subset of `lost` robots crashes for good; replications draw other
# starts and other subsets. For every run the recovery figures of `asyncmsn.recovery` are
# read from its tables: the time until the survivors' graph is in one piece again, the time
# until the energy settles, and the covered area lost (before the crash minus the least
# after it; the network's own motion counts too, which is why the crash waits for the
# deployment to settle).
#
# The batch folder is `BATCH`. If it has no `summary.parquet`, the sweep below is written to
# `BATCH/sweep.yaml` and run into it (`run_batch`, resumable); any batch whose runs have one
# crash episode reads the same way (`asyncmsn batch SWEEP --out BATCH`). With
# `ASYNCMSN_NOTEBOOK_SMALL=1` the sweep is tiny (the test suite runs it so). Figures and the
# per-run table go to `OUT`.

# %% tags=["parameters"]
import os

SMALL = os.environ.get("ASYNCMSN_NOTEBOOK_SMALL") == "1"
BATCH = os.environ.get("ASYNCMSN_BATCH", "results/failure_recovery")
OUT = os.environ.get("ASYNCMSN_NOTEBOOK_OUT", os.path.join(BATCH, "figures"))
if SMALL:
    ROBOTS, LOST, REPLICATIONS = 10, [1, 3], 1
    CRASH_AT, DURATION = 4.0, 10.0  # seconds
    WORKERS = None  # serial, in this process
else:
    ROBOTS, LOST, REPLICATIONS = 20, [1, 2, 4, 6, 8], 4
    CRASH_AT, DURATION = 60.0, 120.0
    WORKERS = 2

# %%
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import pandas as pd
import pyarrow.compute as pc
import yaml

from asyncmsn import plots
from asyncmsn.experiments.batch import load_batch, run_batch
from asyncmsn.experiments.sweepfile import load_sweep
from asyncmsn.recovery import recovery_table

out = Path(OUT)
out.mkdir(parents=True, exist_ok=True)

# %% [markdown]
# ## The batch
#
# One base scenario (the dense start of the paper's Fig. 11 at a smaller size, partial
# Delaunay neighbours, a 5 Hz ideal radio, a 1.5 s neighbour timeout) and one swept key,
# the whole `faults` list: a crash of `lost / ROBOTS` of the robots (`fraction` draws the
# subset from the fault stream, so each replication loses other robots).

# %%
base = {
    "duration": DURATION,
    "robots": {"count": ROBOTS, "placement": {"kind": "uniform", "box": [0, 0, 40, 40]}},
    "controller": {"k": 0.25, "c": 40, "kv": 1.0},
    "neighbourhood": {"kind": "pdt"},
    "radio": {"range": 150, "rate": 5, "loss": 0, "latency": 0, "neighbour_timeout": 1.5},
    "logging": {"interval": 0.5, "packets": False},
    "coverage": {"region": [-200, -200, 240, 240]},
}
faults = [[{"kind": "crash", "fraction": n / ROBOTS, "at": CRASH_AT}] for n in LOST]
batch_dir = Path(BATCH)
if not (batch_dir / "summary.parquet").is_file():
    batch_dir.mkdir(parents=True, exist_ok=True)
    spec = {"base": base, "sweep": {"grid": {"faults": faults}, "replications": REPLICATIONS}}
    sweep_file = batch_dir / "sweep.yaml"
    sweep_file.write_text(yaml.safe_dump(spec, sort_keys=False))
    executor = ProcessPoolExecutor(WORKERS) if WORKERS else None
    print(run_batch(load_sweep(sweep_file), batch_dir, executor, progress=False))
    if executor is not None:
        executor.shutdown()
batch = load_batch(batch_dir)
done = batch.summary[batch.summary["status"] == "done"]
print(f"{len(done)} runs done of {len(batch.summary)}")

# %% [markdown]
# ## Recovery figures per run
#
# `recovery_table` of each run's `metrics` and `faults` tables gives one row per crash
# episode; the robots lost are the episode's crashed robots.

# %%
rows = []
for run in done["id"]:
    where = pc.field("run") == run
    metrics = batch.table("metrics", filter=where)
    episodes = recovery_table(metrics, batch.table("faults", filter=where))
    for episode in episodes.itertuples():
        rows.append(
            dict(
                run=run,
                lost=len(episode.robots),
                t=episode.t,
                time_to_reconnect=episode.time_to_reconnect,
                time_to_settle=episode.time_to_settle,
                coverage_before=episode.coverage_before,
                coverage_lost=episode.coverage_lost,
                coverage_regained=episode.coverage_regained,
                detections=episode.detections,
                max_detection_delay=episode.max_detection_delay,
            )
        )
recovery = pd.DataFrame(rows)
recovery["coverage_lost_percent"] = 100 * recovery["coverage_lost"] / recovery["coverage_before"]
recovery.to_csv(out / "recovery.csv", index=False)
print(recovery.drop(columns="run").round(3).to_string())

# %% [markdown]
# ## Recovery against the number of robots lost
#
# Means over the replications with ±1 s.d. (grey: single runs). A time is missing (NaN)
# when the run ended before the graph reconnected or the energy settled.

# %%
panels = [
    ("time_to_reconnect", "time to reconnect (s)"),
    ("time_to_settle", "time for the energy to settle (s)"),
    ("coverage_lost", "covered area lost (m²)"),
    ("coverage_lost_percent", "covered area lost (%)"),
]
fig, axes = plt.subplots(2, 2, figsize=(10, 7.5))
for ax, (column, label) in zip(axes.flat, panels, strict=True):
    plots.draw_against(ax, recovery, "lost", column)
    ax.set(xlabel="robots lost", ylabel=label)
fig.suptitle(f"{ROBOTS} robots, crash at {CRASH_AT:g} s, {REPLICATIONS} replication(s)")
fig.tight_layout()
fig.savefig(out / "recovery_vs_lost.png", dpi=110)

# %%
means = recovery.groupby("lost")[[c for c, _ in panels]].mean()
print(means.round(3).to_string())

# %% [markdown]
# ## The run that lost the most robots
#
# Its deployment before the crash and at the end, with the graph in use (mutual edges solid,
# one-sided dashed) and Voronoi, trajectories, energy and covered area over time, the crash
# marked.

# %%
worst = recovery.sort_values(["lost", "run"]).iloc[-1]
where = pc.field("run") == worst["run"]
states = batch.table("states", filter=where)
metrics = batch.table("metrics", filter=where)
topology = batch.table("topology", filter=where).drop(columns="run")
faults = batch.table("faults", filter=where).drop(columns="run")
before = float(states.loc[states["t"] < worst["t"], "t"].max())
fig = plots.paper_figure(
    states,
    metrics,
    title=f"{int(worst['lost'])} of {ROBOTS} robots lost at {worst['t']:g} s",
    snapshots=[before],
    labels=["before the crash"],
    graph=plots.UsedGraph.of_run(plots.run_config(batch.path / "runs" / worst["run"]), topology),
    faults=faults,
)
fig.savefig(out / "worst_run.png", dpi=90)
print("figures in", out, sorted(path.name for path in out.glob("*.png")))
