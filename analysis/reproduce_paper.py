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
# Runs every experiment of `configs/paper/` as one batch (one run per scenario file, Figs. 10
# to 14; Fig. 9 is a sweep file, a study of 20 random starts with `dt` and with `pdt`) and
# draws each in the paper's style: the initial and final deployments with the graph the
# robots used (mutual edges solid, one-sided dashed) and the Voronoi diagram (for Fig. 14
# also the deployment before each crash), the robots' trajectories, and energy and covered
# area over time with the faults marked; for Fig. 9 a start `dt` leaves stuck beside the
# lattice `pdt` reaches from it. Tables of measured outcomes and of the paper's claims
# (whether each holds) close it.
#
# The batch folder is `BATCH`; if it has no `summary.parquet` yet the batch is run into it
# (`asyncmsn.experiments.batch.run_batch`, resumable). `ASYNCMSN_NOTEBOOK_SMALL=1` scales
# every duration and fault time by `SCALE` (the test suite runs it so); figures and tables go
# to `OUT`. The work is `asyncmsn.experiments.reproduce.reproduce`, which the command
# `asyncmsn reproduce --out DIR` runs too.

# %% tags=["parameters"]
import os

SMALL = os.environ.get("ASYNCMSN_NOTEBOOK_SMALL") == "1"
BATCH = os.environ.get("ASYNCMSN_BATCH", "results/reproduce_paper")
OUT = os.environ.get("ASYNCMSN_NOTEBOOK_OUT", os.path.join(BATCH, "figures"))
CONFIGS = "configs/paper"  # relative to the repository root, or absolute
SCALE = 0.04 if SMALL else 1.0  # durations and fault times are multiplied by this
WORKERS = None if SMALL else 2  # None: one run after the other, in this process

# %%
from pathlib import Path

from asyncmsn.experiments.batch import load_batch
from asyncmsn.experiments.claims import judge
from asyncmsn.experiments.reproduce import COLUMNS, markdown, reproduce

# The repository: above this file, or (in a notebook kernel) the working folder or above it.
HERE = Path(__file__).resolve().parent if "__file__" in globals() else Path.cwd()
ROOT = next(p for p in (HERE, *HERE.parents) if (p / "configs").is_dir())
configs = Path(CONFIGS) if Path(CONFIGS).is_absolute() else ROOT / CONFIGS
out = Path(OUT)

# %% [markdown]
# ## The batch and the figures
#
# One batch point per scenario file and one per point of a sweep file: the swept key
# `experiment` is the file's name (the Fig. 9 study adds `neighbourhood.kind` and `seed`).
# Each experiment is drawn into `OUT/<experiment>.png`; the corridor's walls are drawn too.

# %%
outcomes = reproduce(configs, out, scale=SCALE, workers=WORKERS, batch_dir=BATCH, progress=False)
batch = load_batch(BATCH)
print(batch.summary[["experiment", "status", "verdict", "final_total_energy"]].to_string())
print("figures in", out, sorted(path.name for path in out.glob("*.png")))

# %% [markdown]
# ## Measured outcomes
#
# `final mean edge`: mean length of the edges the running robots use at the end (the
# springs' natural length is c = 40 m); `final energy`: total energy (eq. 6) at the end;
# `coverage`: the area covered by the 30 m sensing discs at the start and at the end (m²);
# `time to converge`: the start of the final rest (every robot slower than 0.05 m/s from
# then on; NaN if never);
# `centroid distance`: mean distance from a robot to its Voronoi cell's centroid, the cells
# bounded by the network's hull grown by c/2 (0 for a centroidal Voronoi configuration);
# `wall contacts`: touches of the corridor's walls. The paper's qualitative claims:
# dispersal (Fig. 11) enlarges the covered area, congregation (Figs. 10, 12) shrinks it, the
# corridor robots (Fig. 13) spread along it inside its walls, and after crashes (Fig. 14)
# the survivors reorganise.

# %%
print(markdown(outcomes.reindex(columns=list(COLUMNS)).rename(columns=COLUMNS)))

# %% [markdown]
# ## The paper's claims
#
# Each claim of Section IV reduced to measured numbers (`asyncmsn.experiments.claims`),
# and whether this reproduction shows it.

# %%
print(markdown(judge(outcomes)[["figure", "experiment", "holds", "numbers"]]))
