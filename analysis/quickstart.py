# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # Quickstart: one deployment under a lossy, asynchronous radio
#
# Runs a small dispersal scenario, then looks at the tables every run produces: the state
# samples, the network metrics (energy of eq. 6, connectivity, age of information) and the
# topological events. Open it as a notebook with jupytext, or run it as a script.

# %% tags=["parameters"]
ROBOTS = 20
RATE = 5.0  # beacons per second per robot
LOSS = 0.1
DURATION = 40.0
OUT = None  # a folder to write the results to, or None

# %%
from asyncmsn.config import ScenarioConfig
from asyncmsn.simulation import run

cfg = ScenarioConfig.model_validate(
    {
        "duration": DURATION,
        "robots": {"count": ROBOTS, "placement": {"kind": "uniform", "box": [0, 0, 50, 50]}},
        "radio": {
            "rate": RATE,
            "loss": LOSS,
            "jitter": 0.2,
            "latency": {"kind": "uniform", "low": 0.001, "high": 0.02},
        },
    }
)
result = run(cfg)
print(result.summary["verdict"], result.summary["final_total_energy"])

# %% [markdown]
# Energy against time: with continuous communication it can only decrease; with held control
# and a lossy radio it mostly does.

# %%
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from asyncmsn.plots import draw_deployment, draw_energy

metrics = result.tables["metrics"]
fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.5))
draw_energy(left, metrics)
draw_deployment(right, result.final_positions, edges=result.final_edges, title="final")
fig.tight_layout()

# %%
topology = result.tables["topology"]
print(topology.groupby("event", observed=True).size())
print(metrics[["t", "n_components", "mean_degree", "mean_age_of_information"]].tail())

# %%
if OUT:
    from pathlib import Path

    from asyncmsn.recording.writer import write_run

    write_run(result, Path(OUT))
