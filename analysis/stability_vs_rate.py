# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # Stability versus beacon rate
#
# The paper notes only that "if the communication interval is too long, the deployment
# algorithm may go unstable". With the control held between messages (`zoh`), the linearised
# spring network about an equilibrium is stable iff the beacon period is below
#
#     h* = min(2 / k_v, 2 k_v / λ_max)
#
# (`asyncmsn.theory`, λ_max the largest eigenvalue of the tangent stiffness K). This notebook
# sweeps beacon rate × latency × loss on the hexagonal patch of
# `configs/stability/hex_patch.yaml` (19 robots at their spring equilibrium, slightly
# perturbed) and on a random dispersal, and draws the measured verdicts and decay factors
# against rate with the theoretical boundary over them: the ZOH critical rate, the critical
# rate with a constant latency (the simulator's latency map: own state fresh, neighbours as
# sent), and the worst case of m whole lost rounds (the hold stretched to (m + 1) h, so the
# critical rate times m + 1). Optional cells add the hold policy and the MAC (collisions)
# when the config models offer them.
#
# Run it as a script or open it with jupytext. `ASYNCMSN_NOTEBOOK_SMALL=1` runs a tiny sweep
# (the test suite does); `ASYNCMSN_NOTEBOOK_OUT` is where the figures go. `BATCH` (or
# `ASYNCMSN_BATCH`) names a batch folder of `asyncmsn batch` over `radio.rate` (e.g.
# `asyncmsn batch configs/sweeps/rate_latency.yaml --out results/rate_latency`): its last
# section draws that batch's verdicts and decay rates against rate, with the critical rate
# of its settled deployment.

# %% tags=["parameters"]
import os

# The theory's eigenproblems are small: one BLAS thread is faster than several contending.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

SMALL = os.environ.get("ASYNCMSN_NOTEBOOK_SMALL") == "1"
OUT = os.environ.get("ASYNCMSN_NOTEBOOK_OUT", "results/stability_vs_rate")
BATCH = os.environ.get("ASYNCMSN_BATCH")  # a batch folder to read as well, or None
AMPLITUDE = 0.05  # metres: perturbation of the hex patch, ≪ c = 40 m
if SMALL:
    RATE_FACTORS = [0.8, 1.25]  # beacon rate / ZOH critical rate
    LATENCIES = [0.0, 0.1]  # seconds
    LOSSES = [0.0, 0.3]
    REPLICATIONS = 1
    PERIODS = 20  # beacon periods per hex run
    MIN_DURATION = 0.0  # seconds, at least, per hex run
    DISPERSAL_ROBOTS, DISPERSAL_RATES, DISPERSAL_DURATION = 8, [1.0, 4.0], 15.0
    WORKERS = None  # serial
else:
    RATE_FACTORS = [0.5, 0.7, 0.85, 0.95, 1.05, 1.2, 1.5, 2.0, 3.0, 4.0]
    LATENCIES = [0.0, 0.1, 0.3]
    LOSSES = [0.0, 0.2, 0.5]
    REPLICATIONS = 2
    PERIODS = 60
    MIN_DURATION = 60.0  # at high rates 60 periods are too short for the slowest mode
    DISPERSAL_ROBOTS, DISPERSAL_RATES, DISPERSAL_DURATION = 30, [0.25, 0.5, 1.0, 2.0, 5.0], 90.0
    WORKERS = 2

# %%
import json
import math
import typing
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import matplotlib.ticker
import numpy as np
import pandas as pd
import pyarrow.compute as pc

from asyncmsn import theory
from asyncmsn.config import ScenarioConfig, load_config
from asyncmsn.config.models import ControllerConfig, RadioConfig
from asyncmsn.experiments import expand, perturbed, run_sweep
from asyncmsn.theory.equilibrium import shape_distance
from asyncmsn.theory.scenario import analyse

# The repository: above this file, or (in a notebook kernel) the working folder or above it.
HERE = Path(__file__).resolve().parent if "__file__" in globals() else Path.cwd()
ROOT = next(p for p in (HERE, *HERE.parents) if (p / "configs").is_dir())
out = Path(OUT)
out.mkdir(parents=True, exist_ok=True)
executor = ProcessPoolExecutor(WORKERS) if WORKERS else None  # None: serial, in process

# %% [markdown]
# ## The theory of the hex patch

# %%
hex_base = load_config(ROOT / "configs" / "stability" / "hex_patch.yaml")
ctl = hex_base.controller
lattice = theory.hex_patch(2, ctl.c)
edges = theory.scenario_edges(hex_base, lattice)
stiffness = theory.tangent_stiffness(lattice, edges, ctl.k, ctl.c)
pred = theory.predict(lattice, edges, ctl.k, ctl.c, ctl.kv)
critical_rate = pred.critical_rate
print(
    f"lambda_max = {pred.lambda_max:.5g} 1/s^2, h* = {pred.critical_period:.5g} s, "
    f"critical rate = {critical_rate:.5g} Hz"
)


def latency_boundary(tau: float, lost_rounds: int = 0) -> float:
    """Critical beacon rate (Hz) of the lattice with latency tau and m lost rounds."""
    period = theory.latency_critical_period(stiffness, ctl.kv, tau, lost_rounds)
    return 1.0 / period if period > 0 else math.inf


boundary = {tau: latency_boundary(tau) for tau in LATENCIES}
print("critical rate by latency:", {tau: round(rate, 4) for tau, rate in boundary.items()})

# %% [markdown]
# ## Sweep: rate × latency × loss on the perturbed patch
#
# Each rate gets its own duration (a fixed number of beacon periods) and one sample per
# period, so the rates are separate base configs; latency and loss are the grid.


# %%
def hex_configs(rate: float, grid: dict) -> list[ScenarioConfig]:
    data = hex_base.model_dump()
    data["radio"]["rate"] = rate
    # In periods: a timeout fixed in seconds is shorter than the period at low rates, and
    # robots would then forget their neighbours between beacons (springs off, fake decay).
    data["radio"]["neighbour_timeout"] = {"periods": 10}
    data["logging"]["interval"] = 1.0 / rate
    data["duration"] = max(PERIODS / rate, MIN_DURATION)
    data["verdict"]["window"] = 0.5  # the decay rate over the second half: transients gone
    # Every robot beacons throughout, so rest is confirmed within a few periods; the default
    # rest window (twice timeout + period, for silent neighbours to expire) is 22 periods here,
    # longer than a short run.
    data["verdict"]["rest_window"] = 5.0 / rate
    # Replicate first, then perturb: each replication has its own seed, hence its own start.
    return [
        perturbed(cfg, AMPLITUDE)
        for cfg in expand(ScenarioConfig.model_validate(data), grid, REPLICATIONS)
    ]


def shape_decay(result, cfg: ScenarioConfig) -> dict:
    """Per-period factor of the shape error, fitted over the second half of the run.

    The shape error is the Kabsch distance to the lattice (rigid motions removed exactly);
    over the second half the slowest mode dominates, so the fit is its factor, not a mix of
    modes as the energy's decay over a fixed window would be.
    """
    n = len(lattice)
    samples = result.tables["states"][["x", "y"]].to_numpy().reshape(-1, n, 2)
    error = np.array([shape_distance(s, lattice) for s in samples])
    half = slice(len(error) // 2, None)
    slope = np.polyfit(np.arange(len(error))[half], np.log(np.maximum(error[half], 1e-300)), 1)[0]
    return {"measured_contraction": math.exp(slope)}


def model_columns(sweep: pd.DataFrame, configs: list[ScenarioConfig]) -> None:
    """The configured model's factor per period (``asyncmsn.theory.scenario``), per run."""
    cache: dict[str, tuple] = {}
    factors, kinds = [], []
    for cfg in configs:
        key = json.dumps(cfg.model_dump(mode="json", exclude={"seed", "robots"}), sort_keys=True)
        if key not in cache:
            out = analyse(cfg, replications=4, periods=100, critical=False)
            cache[key] = (out.factor_per_period, out.model["kind"])
        factors.append(cache[key][0])
        kinds.append(cache[key][1])
    sweep["model_factor"] = factors
    sweep["model_kind"] = kinds


rates = [factor * critical_rate for factor in RATE_FACTORS]
grid = {"radio.latency.value": LATENCIES, "radio.loss": LOSSES}
hex_runs = [cfg for rate in rates for cfg in hex_configs(rate, grid)]
hex_sweep = run_sweep(hex_runs, executor, measure=shape_decay)
model_columns(hex_sweep, hex_runs)
hex_sweep.to_csv(out / "hex_sweep.csv", index=False)
columns = [
    "radio.rate",
    "radio.latency.value",
    "radio.loss",
    "verdict",
    "measured_contraction",
    "theory_contraction",
    "model_kind",
    "model_factor",
    "theory_critical_rate",
]
print(hex_sweep[columns].to_string(max_rows=24))

# %% [markdown]
# Verdict map: one panel per latency, loss against rate, with the critical rate of the
# latency map (solid) and the worst-case loss boundaries (m lost rounds: dashed).

# %%
COLOURS = {"converged": "tab:green", "undecided": "tab:orange", "unstable": "tab:red"}


def rate_axis(ax) -> None:
    """A log beacon-rate axis with plain numbers for tick labels."""
    ax.set_xscale("log")
    ax.set_xlabel("beacon rate (Hz)")
    ax.xaxis.set_major_formatter(matplotlib.ticker.ScalarFormatter())
    ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())


def draw_boundaries(ax, tau: float) -> None:
    ax.axvline(boundary[tau], color="k", lw=1.5, label=f"theory, τ = {tau:g} s")
    for m, style in ((1, "--"), (2, ":")):
        ax.axvline((m + 1) * boundary[tau], color="k", lw=1, ls=style, label=f"{m} lost rounds")


fig, axes = plt.subplots(1, len(LATENCIES), figsize=(4.5 * len(LATENCIES), 4), squeeze=False)
for ax, tau in zip(axes[0], LATENCIES, strict=True):
    part = hex_sweep[hex_sweep["radio.latency.value"] == tau]
    for verdict, rows in part.groupby("verdict"):
        jitter = 0.01 * (rows["seed"].rank(method="dense") - 1)  # replications side by side
        ax.scatter(
            rows["radio.rate"],
            rows["radio.loss"] + jitter,
            c=COLOURS.get(verdict, "k"),
            label=verdict,
            s=30,
        )
    draw_boundaries(ax, tau)
    rate_axis(ax)
    ax.set(ylabel="loss probability", title=f"hex patch, latency {tau:g} s")
axes[0][0].legend(fontsize=7)
fig.tight_layout()
fig.savefig(out / "hex_verdicts.png", dpi=120)

# %% [markdown]
# Measured per-period contraction (from the energy's decay over the final window) against
# rate, with the theory's spectral radius of the same configuration and latency. Above 1 the
# patch moves away from its equilibrium (unstable runs stop once the energy has grown 100×,
# so far below the boundary the measured factor also carries the nonlinear saturation).

# %%
fig, axes = plt.subplots(
    1, len(LATENCIES), figsize=(4.5 * len(LATENCIES), 4), squeeze=False, sharey=True
)
for ax, tau in zip(axes[0], LATENCIES, strict=True):
    part = hex_sweep[hex_sweep["radio.latency.value"] == tau]
    for loss, rows in part.groupby("radio.loss"):
        ax.scatter(rows["radio.rate"], rows["measured_contraction"], s=18, label=f"loss {loss:g}")
    for loss, rows in part.groupby("radio.loss"):
        model = rows.groupby("radio.rate")["model_factor"].mean()
        label = "model (lifted)" if loss == 0 else f"model, loss {loss:g} (mean square)"
        ax.plot(model.index, model.to_numpy(), "k-" if loss == 0 else "k:", lw=1, label=label)
    ax.axhline(1.0, color="grey", lw=0.8)
    ax.axvline(boundary[tau], color="k", lw=1, ls="--")
    rate_axis(ax)
    ax.set(yscale="log", title=f"latency {tau:g} s")
axes[0][0].set_ylabel("contraction per beacon period")
axes[0][0].legend(fontsize=7)
fig.tight_layout()
fig.savefig(out / "hex_contraction.png", dpi=120)

# %% [markdown]
# How far the measured factor (shape error, second half) is from the model's: exact maps
# without loss, the mean-square (RMS) factor with loss, an upper bound of what a run shows.

# %%
exact = hex_sweep[hex_sweep["theory_exact"]]
error = (exact["measured_contraction"] / exact["theory_contraction"] - 1).abs()
print(f"exact cases: {len(exact)}, median |measured/theory - 1| = {error.median():.3g}")
for kind, rows in hex_sweep.groupby("model_kind"):
    gap = rows["measured_contraction"] - rows["model_factor"]
    print(f"{kind}: {len(rows)} runs, measured - model: median {gap.median():+.4f}, "
          f"largest {gap.abs().max():.4f} per period")  # fmt: skip

# %% [markdown]
# The critical rate against latency (latency map) and worst-case loss, as a curve.

# %%
taus = LATENCIES if SMALL else sorted({*LATENCIES, *np.linspace(0.0, 0.6, 7).round(3)})
curve = pd.DataFrame({"latency": taus, "critical_rate": [latency_boundary(t) for t in taus]})
fig, ax = plt.subplots(figsize=(5, 4))
for m, style in ((0, "-"), (1, "--"), (2, ":")):
    ax.plot(
        curve["latency"], (m + 1) * curve["critical_rate"], "k" + style, label=f"{m} lost rounds"
    )
ax.set(xlabel="latency τ (s)", ylabel="critical beacon rate (Hz)", title="hex patch: theory")
ax.legend()
fig.tight_layout()
fig.savefig(out / "critical_rate_vs_latency.png", dpi=120)
print(curve.to_string())

# %% [markdown]
# ## A random dispersal
#
# Started packed, far from any equilibrium, so the linearisation says nothing about the start;
# it does about the deployment the robots converge to. A run at a high rate gives that
# deployment, and its critical rate is drawn over the sweep.

# %%
dispersal = load_config(ROOT / "configs" / "dispersal.yaml")
dispersal = expand(
    dispersal,
    {
        "robots.count": [DISPERSAL_ROBOTS],
        "duration": [DISPERSAL_DURATION],
        "radio.rate": [max(DISPERSAL_RATES)],
        "logging.interval": [1.0],
    },
)[0]
from asyncmsn.simulation import run

reference = run(dispersal)
dctl = dispersal.controller  # the dispersal's own gains, not the hex patch's
settled = theory.predict(
    reference.final_positions, reference.final_edges, dctl.k, dctl.c, theory.damping(dispersal)
)
settled_stiffness = theory.equilibrium_stiffness(
    reference.final_positions, reference.final_edges, dctl.k
)
settled_rate = 1.0 / theory.latency_critical_period(settled_stiffness, theory.damping(dispersal))
print(
    f"settled deployment: max |d - c| = {settled.max_length_error:.3g} m, "
    f"critical rate = {settled_rate:.4g} Hz"
)
dispersal_sweep = run_sweep(
    expand(dispersal, {"radio.rate": DISPERSAL_RATES, "radio.loss": LOSSES[:2]}), executor
)
dispersal_sweep.to_csv(out / "dispersal_sweep.csv", index=False)

fig, ax = plt.subplots(figsize=(5.5, 4))
for loss, rows in dispersal_sweep.groupby("radio.loss"):
    ax.plot(rows["radio.rate"], rows["final_total_energy"], "o-", label=f"loss {loss:g}")
for verdict, rows in dispersal_sweep.groupby("verdict"):
    ax.scatter(
        rows["radio.rate"],
        rows["final_total_energy"],
        s=70,
        facecolors="none",
        edgecolors=COLOURS.get(verdict, "k"),
        label=verdict,
        zorder=3,
    )
ax.axvline(settled_rate, color="k", ls="--", label="theory (settled deployment)")
rate_axis(ax)
ax.set(yscale="log", ylabel="final energy (m²/s²)", title=f"dispersal, {DISPERSAL_ROBOTS} robots")
ax.legend(fontsize=7)
fig.tight_layout()
fig.savefig(out / "dispersal.png", dpi=120)

# %% [markdown]
# ## The neighbour timeout: seconds or beacon periods
#
# A table entry older than `radio.neighbour_timeout` is dropped. Fixed in seconds, the
# timeout is fewer periods the lower the rate: `dispersal.yaml`'s 1.5 s is 1.5 periods at
# 1 Hz, so one lost beacon makes a robot forget a neighbour until its next packet, and the
# Gabriel test hands the springs a long edge pulling at k (d - c) meanwhile. Given as
# `{periods: N}` the timeout scales with the rate and a neighbour survives the same number
# of lost beacons at every rate, which leaves the hold as the only effect of the rate. The
# dispersal with loss, both ways:

# %%
TIMEOUT_LOSS = 0.3
TIMEOUTS = {"1.5 s": 1.5, "7.5 periods": {"periods": 7.5}}  # equal at 5 Hz
timeout_sweep = run_sweep(
    expand(
        dispersal,
        {
            "radio.neighbour_timeout": list(TIMEOUTS.values()),
            "radio.rate": DISPERSAL_RATES,
            "radio.loss": [TIMEOUT_LOSS],
        },
    ),
    executor,
)
timeout_sweep.insert(1, "timeout", [label for label in TIMEOUTS for _ in DISPERSAL_RATES])
columns = ["timeout", "radio.rate", "verdict", "mean_distance_travelled", "topology_events"]
timeout_sweep[columns].to_csv(out / "timeout_sweep.csv", index=False)
print(timeout_sweep[columns].to_string(index=False))

fig, axes = plt.subplots(1, 2, figsize=(9, 3.8))
for label, rows in timeout_sweep.groupby("timeout", sort=False):
    axes[0].plot(rows["radio.rate"], rows["mean_distance_travelled"], "o-", label=label)
    axes[1].plot(rows["radio.rate"], rows["topology_events"], "o-", label=label)
axes[0].set(ylabel="distance travelled per robot (m)")
axes[1].set(ylabel="topological events", yscale="log")
for ax in axes:
    rate_axis(ax)
    ax.legend(fontsize=7, title="neighbour timeout", title_fontsize=7)
fig.suptitle(f"dispersal, {DISPERSAL_ROBOTS} robots, loss {TIMEOUT_LOSS:g}")
fig.tight_layout()
fig.savefig(out / "timeout.png", dpi=120)

# %% [markdown]
# ## Hold policy (if the models offer it)
#
# `neighbours` holds only the neighbours' positions (own state through the inner loop at
# `control_rate`), `predict` extrapolates them from the packet's velocity and age. The model
# of each is its exact lifted map (`asyncmsn.theory.lifted`, inner loop included). The
# timeout is in periods (`hex_configs`): at the low rates of the sweep a fixed 2 s would be
# shorter than the period, and the robots would forget their neighbours between beacons.

# %%
holds = typing.get_args(ControllerConfig.model_fields["hold"].annotation)
other_holds = [hold for hold in ("neighbours", "predict") if hold in holds]
if other_holds:
    hold_grid = {"controller.hold": ["zoh", *other_holds]}
    hold_runs = [cfg for rate in rates for cfg in hex_configs(rate, hold_grid)]
    hold_sweep = run_sweep(hold_runs, executor, measure=shape_decay)
    model_columns(hold_sweep, hold_runs)
    # Per second, so that rates compare: -2 rate log(factor) is the energy's decay rate.
    hold_sweep["decay_rate"] = (
        -2 * hold_sweep["radio.rate"] * np.log(hold_sweep["measured_contraction"])
    )
    hold_sweep["theory_decay_rate"] = (
        -2 * hold_sweep["radio.rate"] * np.log(hold_sweep["model_factor"])
    )
    hold_sweep.to_csv(out / "hold_sweep.csv", index=False)
    fig, ax = plt.subplots(figsize=(5.5, 4))
    for hold, rows in hold_sweep.groupby("controller.hold"):
        line = ax.plot(rows["radio.rate"], rows["decay_rate"], "o-", label=f"{hold} (measured)")
        theory_rows = rows.groupby("radio.rate")["theory_decay_rate"].mean().dropna()
        if len(theory_rows):
            ax.plot(
                theory_rows.index,
                theory_rows.to_numpy(),
                "--",
                color=line[0].get_color(),
                label=f"{hold} (theory)",
            )
    ax.axhline(0.0, color="grey", lw=0.8)
    ax.axvline(critical_rate, color="k", ls=":", label="critical rate (zoh)")
    rate_axis(ax)
    ax.set(ylabel="energy decay rate (1/s)", title="hex patch: hold policies")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "holds.png", dpi=120)
else:
    print("controller.hold offers only", holds)

# %% [markdown]
# ## The collision trade-off (if the models offer a MAC)
#
# A higher rate shortens the hold but loads the medium: past some rate, lost copies stretch
# the effective hold again, and the energy decays more slowly. How much depends on what an
# overlap does to a copy, so each rate runs under pure ALOHA with both reception rules:
# `reception: sinr`, the default, validated against ns-3.44 LR-WPAN (`docs/radio.md`: the
# receiver locks onto the first frame that clears its SINR threshold and the locked frame
# survives bit by bit at its SINR), and `reception: collision`, the old rule (every overlap
# at a receiver loses both copies), beside the run without a MAC. Beacons are jittered
# (synchronous beacons would all collide) and frames are long so that the medium saturates
# at the rates of the patch: 2048 bytes (65.5 ms on the air at 250 kbit/s) around the
# critical rate, and 256 bytes at 8 times those rates. The length matters to the validated
# model, which loses a frame bit by bit: with equal-power neighbours an overlap leaves an
# SINR near 0 dB, at which 2048 bits mostly survive and 16 384 mostly do not. The best rate
# of each model is the one whose energy decays fastest; the decay is flat near its peak, so
# the rate from which it falls below half the no-MAC run's (log-interpolated) is printed too,
# a steadier mark of where collisions take over.
#
# Jittered beacons with `on_receive` updates are their own system
# (`asyncmsn.theory.montecarlo`): each robot updates at every arrival, spread over the period,
# and the hex patch at jitter 0.5 stays stable down to about 0.53 of the synchronous critical
# rate (`analysis/stability_map.py`). That is a measurement on two networks, not a theorem,
# and the collisions are not in any model. `analysis/collision_tradeoff.py` measures the
# same trade-off as information delivered per link, in the validation's layouts.

# %%
mac_field = RadioConfig.model_fields.get("mac")
if mac_field is not None:
    factors = [1.25, 4.0] if SMALL else [0.8, 1.2, 1.6, 2.0, 3.0, 5.0, 8.0]
    # Frame bytes: rate multiplier (the small run, as the test suite has it, only the first).
    FRAMES = {2048: 1.0} if SMALL else {2048: 1.0, 256: 8.0}
    MODELS = {
        "no MAC": dict(color="k", marker="o", ls="-"),
        "ALOHA, SINR (validated)": dict(color="tab:blue", marker="o", ls="-"),
        "ALOHA, collision (old rule)": dict(color="tab:orange", marker="s", ls="--"),
    }

    def mac_label(kind: str, reception) -> str:
        if kind == "none":
            return "no MAC"
        return "ALOHA, SINR (validated)" if reception == "sinr" else "ALOHA, collision (old rule)"

    parts = []
    for frame, multiplier in FRAMES.items():
        aloha = {"kind": "aloha", "packet_bytes": frame}
        macs = ["none", {**aloha, "reception": "sinr"}, {**aloha, "reception": "collision"}]
        mac_grid = {"radio.jitter": [0.3], "radio.mac": macs}
        mac_rates = [critical_rate * f * multiplier for f in factors]
        part = run_sweep(
            [cfg for rate in mac_rates for cfg in hex_configs(rate, mac_grid)], executor
        )
        part["frame_bytes"] = frame
        parts.append(part)
    mac_sweep = pd.concat(parts, ignore_index=True)
    reception = mac_sweep.get("radio.mac.reception", pd.Series("", index=mac_sweep.index))
    pairs = zip(mac_sweep["radio.mac.kind"], reception, strict=True)
    mac_sweep["model"] = [mac_label(kind, rule) for kind, rule in pairs]
    sent = mac_sweep.filter(like="packets_").sum(axis=1) - mac_sweep["packets_out_of_range"]
    collided = mac_sweep.get("packets_collided", pd.Series(0, index=mac_sweep.index))
    mac_sweep["collided_fraction"] = collided / sent.where(sent > 0)
    mac_sweep.to_csv(out / "mac_sweep.csv", index=False)
    mean = mac_sweep.groupby(["frame_bytes", "model", "radio.rate"], as_index=False).mean(
        numeric_only=True
    )
    fig, axes = plt.subplots(len(FRAMES), 2, figsize=(10, 3.6 * len(FRAMES)), squeeze=False)
    best_rate = {}
    for (left, right), frame in zip(axes, FRAMES, strict=True):
        for model, rows in mean[mean["frame_bytes"] == frame].groupby("model"):
            left.plot(rows["radio.rate"], rows["collided_fraction"], label=model, **MODELS[model])
            right.plot(rows["radio.rate"], rows["decay_rate"], label=model, **MODELS[model])
            best = rows.loc[rows["decay_rate"].idxmax()]
            best_rate[frame, model] = best["radio.rate"]
            star = dict(marker="*", ms=14, mec="k", color=MODELS[model]["color"])
            right.plot(best["radio.rate"], best["decay_rate"], **star)
        right.axhline(0.0, color="grey", lw=0.8)
        right.axvline(critical_rate, color="k", ls="--", label="critical rate (no MAC)")
        for ax in (left, right):
            rate_axis(ax)
        left.set(ylabel="fraction of in-range copies collided", title=f"{frame}-byte frames")
        right.set(ylabel="energy decay rate (1/s)", title=f"{frame}-byte frames (stars: best)")
    axes[0][1].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "collisions.png", dpi=120)

    def half_decay_rate(frame: int, model: str) -> float:
        """Lowest rate (Hz, log-interpolated) at which the decay rate falls to half of the
        run without a MAC at that rate; NaN if it never does within the sweep."""
        here = mean[mean["frame_bytes"] == frame]
        ref = here[here["model"] == "no MAC"].set_index("radio.rate")["decay_rate"]
        ratio = here[here["model"] == model].set_index("radio.rate")["decay_rate"] / ref
        rates_, values = np.log(ratio.index.to_numpy()), ratio.to_numpy() - 0.5
        below = np.flatnonzero(values < 0)
        if not len(below) or below[0] == 0:
            return math.nan if not len(below) else math.exp(rates_[0])
        k = below[0]
        share = values[k - 1] / (values[k - 1] - values[k])
        return math.exp(rates_[k - 1] + share * (rates_[k] - rates_[k - 1]))

    for frame, multiplier in FRAMES.items():
        top = max(factors) * multiplier * critical_rate
        for model in MODELS:
            rate = best_rate[frame, model]
            edge = " (the sweep's largest: the best may lie beyond)" if rate == top else ""
            halved = half_decay_rate(frame, model)
            if model == "no MAC":
                half = ""
            elif math.isfinite(halved):
                half = f"; decay halved (against no MAC) from {halved:.3g} Hz"
            else:
                half = "; decay never halved (against no MAC) within the sweep"
            print(f"{frame} B, {model}: best rate {rate:.3g} Hz = {rate / critical_rate:.3g}x "
                  f"critical{edge}{half}")  # fmt: skip
        old = best_rate[frame, "ALOHA, collision (old rule)"]
        new = best_rate[frame, "ALOHA, SINR (validated)"]
        old_half = half_decay_rate(frame, "ALOHA, collision (old rule)")
        new_half = half_decay_rate(frame, "ALOHA, SINR (validated)")
        moved = new_half / old_half
        halves = f"by {moved:.3g}" if math.isfinite(moved) else "(not within the sweep)"
        print(f"{frame} B: the validated model moves the best rate by a factor {new / old:.3g} "
              f"and the rate where the decay halves {halves}")  # fmt: skip
else:
    print("radio.mac is not in the config models yet")

# %% [markdown]
# ## A batch folder (if `BATCH` names one)
#
# Verdicts and decay rates of a batch swept over `radio.rate` (one panel per value of the
# other swept keys, replications side by side), with the critical rate of the deployment the
# fastest clean run settled into (equilibrium stiffness of its final positions and graph).

# %%
if BATCH:
    from asyncmsn.experiments.batch import load_batch

    batch = load_batch(BATCH)
    keys = json.loads((batch.path / "manifest.json").read_text())["sweep"]["keys"]
    done = batch.summary[batch.summary["status"] == "done"].copy()
    others = [key for key in keys if key != "radio.rate"]
    done["setting"] = done[others].astype(str).agg(", ".join, axis=1) if others else "all"
    clean = done.sort_values(["radio.rate", *others], ascending=[False, *[True] * len(others)])
    fastest = clean.iloc[0]
    manifest = json.loads((batch.path / "runs" / fastest["id"] / "manifest.json").read_text())
    batch_cfg = ScenarioConfig.model_validate(manifest["config"])
    states = batch.table("states", filter=pc.field("run") == fastest["id"])
    final = states[states["t"] == states["t"].max()].sort_values("robot")
    final = final[final["alive"]][["x", "y"]].to_numpy()
    settled_edges = theory.scenario_edges(batch_cfg, final)
    bctl = batch_cfg.controller
    batch_rate = 1.0 / theory.latency_critical_period(
        theory.equilibrium_stiffness(final, settled_edges, bctl.k), bctl.kv
    )
    print(f"batch {batch.path}: {len(done)} runs; settled critical rate {batch_rate:.4g} Hz")
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.5))
    settings = sorted(done["setting"].unique())
    for row, setting in enumerate(settings):
        rows = done[done["setting"] == setting]
        for verdict, part in rows.groupby("verdict"):
            left.scatter(part["radio.rate"], [row] * len(part), c=COLOURS.get(verdict, "k"), s=30)
        right.plot(rows["radio.rate"], rows["decay_rate"], "o", label=setting)
    left.set_yticks(range(len(settings)), settings, fontsize=7)
    left.set_title("verdicts (green converged, orange undecided, red unstable)")
    right.axhline(0.0, color="grey", lw=0.8)
    right.set(ylabel="energy decay rate (1/s)", title=", ".join(others) or "decay rate")
    right.legend(fontsize=6)
    for ax in (left, right):
        ax.axvline(batch_rate, color="k", ls="--", label="theory (settled)")
        rate_axis(ax)
    fig.tight_layout()
    fig.savefig(out / "batch_vs_rate.png", dpi=120)

# %%
if executor is not None:
    executor.shutdown()
print("figures in", out, sorted(path.name for path in out.glob("*.png")))
