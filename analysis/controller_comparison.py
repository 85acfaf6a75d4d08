# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # Controllers compared: springs, Lloyd and repulsion under asynchronous beacons
#
# The three laws of `controller.kind` (docs/controllers.md) on the same scenarios, the same
# radio and the same seeds, across beacon rate and packet loss:
#
# - **dispersal**: 30 robots start packed in a 60 m square in open space;
# - **corridor**: 20 robots start bunched at the left end of the 600 × 60 m corridor of the
#   paper's Fig. 13 (physical walls; springs get eq. 9 links, repulsion its own wall field,
#   Lloyd cells are bounded by the arena);
# - **node loss**: the dispersal, with 20 % of the robots crashing halfway through.
#
# For every run: covered area (the union of 30 m sensing discs) and CVT energy, both in one
# region common to all controllers (the 240 m box around the start in open space, the arena
# in the corridor); the verdict and the time to converge (start of the final rest, every robot
# below 0.05 m/s); the time until the covered area first reaches 95 % of its final value;
# the distance travelled (exact, from each robot's odometer: `mean_distance_travelled`); and
# the messages sent (`broadcasts`).
#
# Gains are tuned once and held fixed across the grid (see The controllers). The batch
# folder is `BATCH`: the whole grid is one batch (`run_batch`, resumable: a rerun skips the
# finished runs). `ASYNCMSN_NOTEBOOK_SMALL=1` shrinks it to a few robots and seconds (the
# test suite runs it so). Figures and tables go to `OUT`.

# %% tags=["parameters"]
import os

SMALL = os.environ.get("ASYNCMSN_NOTEBOOK_SMALL") == "1"
BATCH = os.environ.get("ASYNCMSN_BATCH", "results/controller_comparison")
OUT = os.environ.get("ASYNCMSN_NOTEBOOK_OUT", os.path.join(BATCH, "figures"))
SEED = 1
if SMALL:
    RATES = [1.0, 4.0]  # Hz
    LOSSES = [0.0, 0.3]
    REPLICATIONS = 1
    ROBOTS, CORRIDOR_ROBOTS = 8, 6
    DURATION, CORRIDOR_DURATION, LOSS_DURATION = 6.0, 6.0, 6.0  # seconds
    WORKERS = None  # serial, in this process
else:
    RATES = [0.75, 1.5, 5.0]
    LOSSES = [0.0, 0.3]
    REPLICATIONS = 1
    ROBOTS, CORRIDOR_ROBOTS = 30, 20
    DURATION, CORRIDOR_DURATION, LOSS_DURATION = 120.0, 150.0, 150.0
    WORKERS = 2

# %%
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pyarrow.compute as pc

from asyncmsn import plots
from asyncmsn.config.models import ScenarioConfig
from asyncmsn.experiments.batch import load_batch, run_batch
from asyncmsn.experiments.reproduce import markdown
from asyncmsn.experiments.sweep import replication_seed
from asyncmsn.experiments.sweepfile import Point, Sweep, run_id
from asyncmsn.geometry.coverage import mean_centroid_distance, network_region
from asyncmsn.simulation import run as simulate

out = Path(OUT)
out.mkdir(parents=True, exist_ok=True)

# %% [markdown]
# ## The controllers
#
# Every law is damped by the same `kv = 1 /s` (unit mass) and recomputed at every arrival
# under the `zoh` hold:
#
# - `spring`: the paper's eq. 4, `k = 0.25 /s²`, `c = 40 m`, over partial Delaunay (`pdt`)
#   neighbours, as in the paper.
# - `lloyd`: `u = -kp (p - C) - kv v` towards the centroid `C` of the robot's Voronoi cell
#   cut by the common region and its 75 m disc (`lloyd.radius = range / 2`), `kp = 0.25 /s²`:
#   with `kv = 1 /s` the pull is critically damped (`kv = 2 √kp`), like the springs'
#   slowest useful modes; it hears everyone in range (`all_in_range`), as its cell needs.
# - `repulsive`: `u = -gain Σ (p_j - p_i)/|p_i - p_j|³ - kv v` over everyone in range, and
#   the same field from the walls it senses. Its gain was scanned once at the reference point
#   (5 Hz, no loss) of the open-space dispersal over 100, 200, 400, 800 and 2000 m³/s²: the
#   final covered area was 48.4, 53.7, 48.9, 38.2 and 26.7 thousand m² (every gain peaks near
#   54 thousand, the larger ones earlier, and then overshoots: the field never stops pushing),
#   so `gain = 200 m³/s²`. The corridor would have wanted more (14.6 thousand m² at 200,
#   30.2 at 2000 but with a 101 m/s peak speed): a 1/r² field has no length scale to tune.
#
# The radio is the same for all: range 150 m, beacons jittered by ±10 % of the period
# (asynchronous), latency uniform in 1–20 ms, neighbour timeout 1.5 s, independent loss.

# %%
RADIO = {
    "range": 150.0,
    "jitter": 0.2,
    "latency": {"kind": "uniform", "low": 0.001, "high": 0.02},
    "neighbour_timeout": 1.5,
}
CONTROLLERS = {
    "spring": (dict(kind="spring", k=0.25, c=40.0, kv=1.0), "pdt"),
    "lloyd": (dict(kind="lloyd", lloyd={"kp": 0.25}, kv=1.0), "all_in_range"),
    "repulsive": (dict(kind="repulsive", repulsive={"gain": 200.0}, kv=1.0), "all_in_range"),
}
START = [0.0, 0.0, 60.0, 60.0] if not SMALL else [0.0, 0.0, 30.0, 30.0]  # m, dense start
REGION = [-90.0, -90.0, 150.0, 150.0]  # m: 240 m square around the start, for everyone
CRASH_FRACTION = 0.2 if not SMALL else 0.25
SCENARIOS = {
    "dispersal": dict(
        duration=DURATION,
        robots={"count": ROBOTS, "placement": {"kind": "uniform", "box": START}},
        coverage={"region": REGION},
    ),
    "corridor": dict(
        duration=CORRIDOR_DURATION,
        robots={"count": CORRIDOR_ROBOTS, "placement": {"kind": "uniform", "box": [5, 5, 100, 55]}},
        world={
            "arena": [0, 0, 600, 60],
            "sensing_range": 30,
            "sensing_rate": 5,
            "k_obstacle": 0.25,
            "c_obstacle": 20,
            "repulsive_only": True,
        },
    ),
    "node_loss": dict(
        duration=LOSS_DURATION,
        robots={"count": ROBOTS, "placement": {"kind": "uniform", "box": START}},
        coverage={"region": REGION},
        faults=[{"kind": "crash", "fraction": CRASH_FRACTION, "at": LOSS_DURATION / 2}],
    ),
}
KEYS = ["scenario", "controller", "rate", "loss"]


def scenario_config(scenario, controller, rate, loss, replication):
    """The validated scenario of one grid point."""
    law, neighbours = CONTROLLERS[controller]
    return ScenarioConfig.model_validate(
        dict(
            seed=replication_seed(SEED, replication),
            **SCENARIOS[scenario],
            controller=law,
            neighbourhood={"kind": neighbours},
            radio={**RADIO, "rate": rate, "loss": loss},
            logging={"interval": 0.5, "packets": False},
        )
    )


points = []
for scenario in SCENARIOS:
    for controller in CONTROLLERS:
        for rate in RATES:
            for loss in LOSSES:
                params = dict(scenario=scenario, controller=controller, rate=rate, loss=loss)
                for replication in range(REPLICATIONS):
                    cfg = scenario_config(scenario, controller, rate, loss, replication)
                    points.append(Point(run_id(cfg), cfg, params, replication))
settings = dict(rates=RATES, losses=LOSSES, replications=REPLICATIONS, small=SMALL)
sweep = Sweep(Path(BATCH), settings, KEYS, REPLICATIONS, points)
executor = ProcessPoolExecutor(WORKERS) if WORKERS else None
report = run_batch(sweep, BATCH, executor, progress=False)
if executor is not None:
    executor.shutdown()
print(report)
batch = load_batch(BATCH)
done = batch.summary[batch.summary["status"] == "done"]
print(f"{len(done)} runs done of {len(batch.summary)}")

# %% [markdown]
# ## One row per run
#
# From the batch summary, and from each run's tables: the time until the covered area first
# reaches 95 % of its final value, the largest speed at the end (the residual motion behind
# an `undecided`), the mean displacement of the robots from start to end (a lower bound of
# the distance they travelled: the ratio says how straight they went), and the mean
# distance of the robots to the centroids of their cells in the network's own region (its
# hull grown by 20 m, half the spring length, as in the paper's table: 0 for a centroidal
# configuration whatever its size).

# %%
CONFIGS = {point.id: point.config for point in points}


def run_figures(run, cfg):
    where = pc.field("run") == run
    metrics = batch.table("metrics", filter=where)
    states = batch.table("states", columns=["t", "robot", "x", "y", "alive"], filter=where)
    first = states[states["t"] == states["t"].min()].sort_values("robot")
    last = states[states["t"] == states["t"].max()].sort_values("robot")
    final = last.loc[last["alive"], ["x", "y"]].to_numpy()
    shift = last[["x", "y"]].to_numpy() - first[["x", "y"]].to_numpy()
    coverage = metrics["coverage_area"].to_numpy()
    reached = np.flatnonzero(coverage >= 0.95 * coverage[-1])
    return dict(
        coverage_time_95=float(metrics["t"].iloc[reached[0]]),
        final_max_speed=float(metrics["max_speed"].iloc[-1]),
        displacement=float(np.hypot(shift[:, 0], shift[:, 1]).mean()),
        centroid_distance=mean_centroid_distance(final, network_region(final, 20.0)),
    )


rows = []
for entry in done.to_dict("records"):  # in grid order
    cfg = CONFIGS[entry["id"]]
    rows.append(
        dict(
            **{key: entry[key] for key in KEYS},
            run=entry["id"],
            replication=entry["replication"],
            verdict=entry["verdict"],
            end_time=entry["end_time"],
            time_to_converge=entry.get("time_to_converge"),
            coverage=entry["final_coverage_area"],
            coverage_percent=100 * entry["final_coverage_area"] / entry["coverage_region_area"],
            cvt_energy=entry["final_cvt_energy"],
            distance=entry["mean_distance_travelled"],
            messages=entry["broadcasts"],
            topology_events=entry["topology_events"],
            robots=cfg.robots.count,
            duration=cfg.duration,
            wall_contacts=entry.get("wall_contacts"),
            max_speed=entry["max_speed"],
            **run_figures(entry["id"], cfg),
        )
    )
table = pd.DataFrame(rows)
table["time_to_converge"] = pd.to_numeric(table["time_to_converge"])
table.to_csv(out / "comparison.csv", index=False)

HEADINGS = {
    "scenario": "scenario",
    "controller": "controller",
    "rate": "beacons (Hz)",
    "loss": "loss",
    "verdict": "verdict",
    "time_to_converge": "time to converge (s)",
    "coverage_time_95": "95 % coverage at (s)",
    "coverage_percent": "coverage (% of region)",
    "cvt_energy": "CVT energy (m⁴)",
    "centroid_distance": "centroid distance (m)",
    "distance": "distance per robot (m)",
    "messages": "messages sent",
    "final_max_speed": "final max speed (m/s)",
}
if REPLICATIONS > 1:
    HEADINGS = {**dict(list(HEADINGS.items())[:4]), "replication": "replication", **HEADINGS}
shown = table[list(HEADINGS)]
(out / "comparison.md").write_text(markdown(shown.rename(columns=HEADINGS)) + "\n")
print(shown.round(3).to_string(index=False))

# %% [markdown]
# Two condensed views (docs/controllers.md shows them): every measure at the highest rate without
# loss, and the covered area and the distance per robot at every rate and loss (the first
# replication).

# %%
first = table[table["replication"] == 0]
reference = first[(first["rate"] == max(RATES)) & (first["loss"] == 0)]
columns = {key: HEADINGS[key] for key in HEADINGS if key not in ("rate", "loss")}
columns = {**columns, "displacement": "displacement (m)"}
(out / "comparison_reference.md").write_text(
    markdown(reference[list(columns)].rename(columns=columns)) + "\n"
)
pairs = zip(first["coverage_percent"], first["distance"], strict=True)
cells = first.assign(cell=[f"{c:.0f} % / {d:.0f} m" for c, d in pairs])
by_rate = cells.pivot_table(
    index=["scenario", "controller"], columns=["rate", "loss"], values="cell", aggfunc="first"
)
by_rate = by_rate.reindex(index=[(s, c) for s in SCENARIOS for c in CONTROLLERS])
by_rate.columns = [f"{r:g} Hz, loss {p:g}" for r, p in by_rate.columns]
(out / "comparison_by_rate.md").write_text(markdown(by_rate.reset_index()) + "\n")
print(markdown(by_rate.reset_index()))

# %% [markdown]
# ## Covered area against beacon rate
#
# One panel per scenario, one colour per controller; solid lines without loss, dashed with
# it. Filled markers: converged; open: undecided (still moving at the end); crosses:
# unstable.

# %%
COLOURS = {"spring": "C0", "lloyd": "C2", "repulsive": "C3"}
MARKERS = {"converged": "o", "undecided": "o", "unstable": "X"}


def draw_by_rate(ax, frame, column):
    for (controller, loss), rows in frame.groupby(["controller", "loss"], sort=False):
        mean = rows.groupby("rate")[column].mean()
        style = "-" if loss == 0 else "--"
        ax.plot(mean.index, mean.to_numpy(), style, color=COLOURS[controller], alpha=0.8)
        for row in rows.itertuples():
            filled = row.verdict != "undecided"
            ax.plot(
                row.rate,
                getattr(row, column),
                MARKERS[row.verdict],
                color=COLOURS[controller],
                markerfacecolor=COLOURS[controller] if filled else "white",
                markersize=7,
            )
    ax.set_xscale("log")
    ax.set_xticks(RATES, [f"{r:g}" for r in RATES])
    ax.minorticks_off()
    ax.set_xlabel("beacon rate (Hz)")
    ax.grid(True, alpha=0.3)


def legend(ax):
    handles = [plt.Line2D([], [], color=c, label=name) for name, c in COLOURS.items()]
    handles += [
        plt.Line2D([], [], color="0.3", ls=ls, label=f"loss {loss:g}")
        for ls, loss in zip(["-", "--"], LOSSES, strict=False)
    ]
    ax.legend(handles=handles, fontsize=8)


def save_by_rate(column, label, name):
    """One panel per scenario of ``column`` against rate, saved as ``OUT/<name>.png``."""
    fig, axes = plt.subplots(1, len(SCENARIOS), figsize=(4.2 * len(SCENARIOS), 3.8), sharey=True)
    for ax, (scenario, frame) in zip(axes, table.groupby("scenario", sort=False), strict=True):
        draw_by_rate(ax, frame, column)
        ax.set_title(scenario)
    axes[0].set_ylabel(label)
    legend(axes[0])
    fig.tight_layout()
    fig.savefig(out / f"{name}.png", dpi=90)


save_by_rate("coverage_percent", "covered area (% of the common region)", "coverage_vs_rate")

# %% [markdown]
# ## Distance travelled against beacon rate, and against the area covered
#
# Mean distance per robot (m). Where a law swings instead of settling, the distance grows
# while the covered area does not. At low rates with loss the 1.5 s neighbour timeout is
# only about one beacon period, so a single lost beacon makes a robot forget a neighbour
# (the `topology_events` column of the CSV): the springs then get long Gabriel edges and
# Lloyd cells jump, while a far neighbour's 1/r² push hardly matters to the repulsion.

# %%
save_by_rate("distance", "distance travelled per robot (m)", "distance_vs_rate")

SHAPES = {"dispersal": "o", "corridor": "s", "node_loss": "^"}
fig, ax = plt.subplots(figsize=(6, 4.5))
for row in table.itertuples():
    ax.plot(
        row.distance,
        row.coverage_percent,
        SHAPES[row.scenario],
        color=COLOURS[row.controller],
        markerfacecolor=COLOURS[row.controller] if row.loss == 0 else "white",
        alpha=0.85,
    )
handles = [plt.Line2D([], [], color=c, marker="o", ls="", label=n) for n, c in COLOURS.items()]
handles += [plt.Line2D([], [], color="0.3", marker=m, ls="", label=n) for n, m in SHAPES.items()]
ax.legend(handles=handles, fontsize=8, title="open marker: with loss", title_fontsize=8)
ax.set(xlabel="distance travelled per robot (m)", ylabel="covered area (% of the region)")
ax.set_xscale("log")
ax.grid(True, alpha=0.3)
fig.tight_layout()
fig.savefig(out / "distance_vs_coverage.png", dpi=90)

# %% [markdown]
# ## Verdicts
#
# Rows: scenario and controller; columns: rate and loss. Green: converged (with the time to
# converge); grey: undecided (with the largest speed at the end, m/s); red: unstable.

# %%
VERDICT_COLOURS = {"converged": "#7fc97f", "undecided": "#d9d9d9", "unstable": "#f0027f"}
grid = first.pivot_table(
    index=["scenario", "controller"], columns=["rate", "loss"], values="verdict", aggfunc="first"
)
grid = grid.reindex(
    index=[(s, c) for s in SCENARIOS for c in CONTROLLERS], columns=grid.columns.sort_values()
)
fig, ax = plt.subplots(figsize=(1.1 * grid.shape[1] + 2.5, 0.42 * grid.shape[0] + 1.2))
for i, key in enumerate(grid.index):
    for j, column in enumerate(grid.columns):
        verdict = grid.iloc[i, j]
        ax.add_patch(plt.Rectangle((j, i), 1, 1, color=VERDICT_COLOURS.get(verdict, "white")))
        row = first[
            (first["scenario"] == key[0])
            & (first["controller"] == key[1])
            & (first["rate"] == column[0])
            & (first["loss"] == column[1])
        ].iloc[0]
        text = (
            f"{row.time_to_converge:.0f} s"
            if verdict == "converged"
            else f"{row.final_max_speed:.2g}"
        )
        ax.text(j + 0.5, i + 0.5, text, ha="center", va="center", fontsize=7)
ax.set_xlim(0, grid.shape[1])
ax.set_ylim(grid.shape[0], 0)
ax.set_xticks(np.arange(grid.shape[1]) + 0.5, [f"{r:g} Hz\nloss {p:g}" for r, p in grid.columns])
ax.set_yticks(np.arange(grid.shape[0]) + 0.5, [f"{s}: {c}" for s, c in grid.index])
ax.tick_params(labelsize=8)
ax.set_title(
    "green: converged (time to converge); grey: undecided (final max speed, m/s); red: unstable",
    fontsize=8,
)
fig.tight_layout()
fig.savefig(out / "verdicts.png", dpi=90)

# %% [markdown]
# ## Final deployments at the highest rate, without loss
#
# With the Delaunay triangulation and the Voronoi diagram; dotted: the common region of the
# open-space scenarios; crosses: crashed robots.

# %%
reference = done[(done["rate"] == max(RATES)) & (done["loss"] == 0) & (done["replication"] == 0)]
runs = {(row.scenario, row.controller): row.id for row in reference.itertuples()}


def draw_final(ax, scenario, controller):
    run = runs[(scenario, controller)]
    states = batch.table("states", filter=pc.field("run") == run)
    title = f"{scenario}: {controller}"
    plots.draw_snapshot(ax, states, float(states["t"].max()), title=title, world=CONFIGS[run].world)
    if scenario != "corridor":
        (x0, y0), (x1, y1) = REGION[:2], REGION[2:]
        ax.add_patch(plt.Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, ls=":", color="0.4"))
        ax.set(xlim=(x0 - 10, x1 + 10), ylim=(y0 - 10, y1 + 10))


fig = plt.figure(figsize=(12, 14))
spec = fig.add_gridspec(5, 3, height_ratios=[3.6, 3.6, 1.3, 1.3, 1.3])
for j, controller in enumerate(CONTROLLERS):
    for i, scenario in enumerate(["dispersal", "node_loss"]):
        draw_final(fig.add_subplot(spec[i, j]), scenario, controller)
    draw_final(fig.add_subplot(spec[2 + j, :]), "corridor", controller)
fig.tight_layout()
fig.savefig(out / "final_deployments.png", dpi=80)
print("figures in", out, sorted(path.name for path in out.glob("*.png")))

# %% [markdown]
# ## The timeout, not the hold: springs with a timeout in beacon periods
#
# At the lowest rate the fixed 1.5 s timeout is close to one period, so with loss every
# lost beacon makes a robot forget a neighbour. The springs' dispersal with loss, rerun
# with `neighbour_timeout: {periods: 7.5}` (1.5 s at 5 Hz, as before), every other setting
# of the grid point kept: what is left of the extra travel is the hold's.

# %%
timeout_rows = []
for rate in RATES:
    data = scenario_config("dispersal", "spring", rate, max(LOSSES), 0).model_dump()
    data["radio"]["neighbour_timeout"] = {"periods": 7.5}
    fixed = done[(done["scenario"] == "dispersal") & (done["controller"] == "spring")]
    fixed = fixed[(fixed["rate"] == rate) & (fixed["loss"] == max(LOSSES))].iloc[0]
    summary = simulate(ScenarioConfig.model_validate(data)).summary
    for label, entry in (("1.5 s", fixed), ("7.5 periods", summary)):
        timeout_rows.append(
            dict(
                rate=rate,
                timeout=label,
                verdict=entry["verdict"],
                distance=entry["mean_distance_travelled"],
                topology_events=entry["topology_events"],
                coverage_percent=100 * entry["final_coverage_area"] / entry["coverage_region_area"],
            )
        )
timeout_table = pd.DataFrame(timeout_rows)
timeout_table.to_csv(out / "timeout.csv", index=False)
print(timeout_table.to_string(index=False))
