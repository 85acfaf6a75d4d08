# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # A stability map: beacon rate × jitter × loss, predicted and simulated
#
# For the hexagonal patch of `configs/stability/hex_patch.yaml` and one stressed random
# equilibrium (12 robots, `asyncmsn.theory.equilibrium.gabriel_equilibrium`, seed 2), each
# (jitter, loss) pair gets the critical rate of its model (`asyncmsn.theory`): the exact
# lifted map without jitter or loss, the top Lyapunov exponent by Monte Carlo otherwise (the
# almost-sure rate, which is what one run shows; with loss and no jitter the mean-square
# boundary of the second-moment recursion is drawn too). Every grid point is then simulated:
# the robots start displaced by 1 cm (seeded) and run 60 beacon periods; the per-period
# factor of their RMS speed, fitted over the second half, below 1 is "stable". (The factor
# of the shape error against the equilibrium, `shape_factor`, is kept too; it misjudges a
# run that starts with empty tables, loses copies, uses another graph for a moment and
# settles, converging, at another equilibrium.) The figure shows the simulated verdict as
# the marker's face and the predicted one as its edge; the table counts the points where
# they disagree outside a band of ±5 % around the predicted boundary.
#
# `python analysis/stability_map.py` (about 20 minutes on 2 busy cores) writes
# `docs/stability/stability_map.png` and `docs/stability/stability_map.csv`;
# `ASYNCMSN_NOTEBOOK_SMALL=1` runs a tiny grid.

# %%
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
SMALL = os.environ.get("ASYNCMSN_NOTEBOOK_SMALL") == "1"
OUT = os.environ.get("ASYNCMSN_NOTEBOOK_OUT", "docs/stability")
if SMALL:
    JITTERS, LOSSES, FACTORS, PERIODS, WORKERS = [0.0, 0.5], [0.0, 0.3], [0.8, 1.25], 30, None
else:
    JITTERS, LOSSES = [0.0, 0.3, 0.6], [0.0, 0.2, 0.4]
    FACTORS = [0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.25, 1.5]
    PERIODS, WORKERS = 60, 2
BAND = 0.05  # points within ±5 % of the predicted critical rate are not counted

# %%
import math
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from asyncmsn import theory
from asyncmsn.config import ScenarioConfig, load_config
from asyncmsn.simulation import run
from asyncmsn.theory import scenario
from asyncmsn.theory.equilibrium import gabriel_equilibrium, shape_distance
from asyncmsn.theory.lifted import SynchronousModel
from asyncmsn.theory.loss import mean_square_contraction
from asyncmsn.theory.montecarlo import replicate

HEX = load_config("configs/stability/hex_patch.yaml")
CTL = HEX.controller


def network_data(name: str) -> tuple[dict, np.ndarray]:
    """The scenario (a dict) and its equilibrium."""
    data = HEX.model_dump(mode="json")
    data["radio"]["neighbour_timeout"] = {"periods": 10}  # never expires between beacons
    data["logging"]["topology"] = False
    data["coverage"]["enabled"] = False
    data["verdict"]["stop_on_divergence"] = False
    if name == "hex":
        return data, theory.hex_patch(2, CTL.c)
    positions, edges, _ = gabriel_equilibrium(12, CTL.k, CTL.c, seed=2)
    longest = np.linalg.norm(positions[edges[:, 0]] - positions[edges[:, 1]], axis=1).max()
    data["robots"]["count"] = len(positions)
    data["robots"]["placement"]["positions"] = positions.tolist()
    data["radio"]["range"] = 1.3 * longest
    return data, positions


def config(data: dict, rate: float, jitter: float, loss: float) -> ScenarioConfig:
    radio = {**data["radio"], "rate": rate, "jitter": jitter, "loss": loss}
    return ScenarioConfig.model_validate({**data, "radio": radio})


def critical_periods(name: str, jitter: float, loss: float) -> dict:
    """The predicted critical periods (s) of one (jitter, loss) pair."""
    data, _ = network_data(name)
    lin = scenario.linearise(config(data, 1.0, jitter, loss))
    net, keep = lin.network, lin.keep
    kv = CTL.kv
    zoh = min(theory.zoh_critical_period(float(lam), kv) for lam in lin.modes[~lin.mechanisms])
    lifted = theory.critical_period(
        lambda h: SynchronousModel(net, "zoh", h).contraction(), zoh / 4, 4 * zoh
    )
    out = {"lifted": lifted, "mean_square": math.nan, "almost_sure": lifted}
    if jitter > 0 or loss > 0:
        seed = np.random.SeedSequence([2, int(100 * jitter), int(100 * loss)])

        def almost_sure(h):
            return replicate(net, "zoh", h, seed, 4, 120, 30, jitter=jitter, keep=keep).factor

        out["almost_sure"] = theory.critical_period(
            almost_sure, lifted / 2, 4 * lifted, points=8, rtol=1e-2
        )
    if loss > 0 and jitter == 0:
        out["mean_square"] = theory.critical_period(
            lambda h: mean_square_contraction(SynchronousModel(net, "zoh", h), keep, tol=1e-6),
            lifted / 3,
            3 * lifted,
            points=6,
            rtol=5e-3,
        )
    return out


def simulated_factor(name: str, rate: float, jitter: float, loss: float) -> tuple[float, float]:
    """Per-period factors of the RMS speed and of the shape error over the second half.

    The speed needs no reference: a run whose robots, starting with empty tables and losing
    copies, pick another graph for a moment and settle at another equilibrium converges all
    the same, while its shape error against the first equilibrium stops decaying. The speed
    is the verdict; the shape error is kept for comparison.
    """
    data, equilibrium = network_data(name)
    h = 1.0 / rate
    rng = np.random.default_rng([3, round(1000 * rate), round(100 * jitter), round(100 * loss)])
    start = equilibrium + rng.normal(scale=0.01, size=equilibrium.shape)
    data = {**data, "duration": PERIODS * h}
    data["robots"] = {**data["robots"], "placement": {"kind": "explicit",
                                                      "positions": start.tolist()}}  # fmt: skip
    data["logging"] = {**data["logging"], "interval": h}
    # Every run its own seed: loss and jitter draws independent across grid points.
    data["seed"] = int(rng.integers(2**31))
    result = run(config(data, rate, jitter, loss))
    states = result.tables["states"]
    n = len(equilibrium)
    samples = states[["x", "y"]].to_numpy().reshape(-1, n, 2)
    speed = np.sqrt((states[["vx", "vy"]].to_numpy().reshape(-1, 2 * n) ** 2).mean(axis=1))
    error = np.array([shape_distance(s, equilibrium) for s in samples])
    half = slice(len(error) // 2, None)
    index = np.arange(len(error))

    def factor(values):
        return math.exp(np.polyfit(index[half], np.log(np.maximum(values[half], 1e-300)), 1)[0])

    return factor(speed), factor(error)


class _Serial:
    """In place of a process pool when ``WORKERS`` is None."""

    map = staticmethod(map)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


# %% The predicted boundaries
pairs = [(name, j, p) for name in ("hex", "random") for j in JITTERS for p in LOSSES]
with ProcessPoolExecutor(WORKERS) if WORKERS else _Serial() as pool:
    columns = zip(*pairs, strict=True)
    bounds = dict(zip(pairs, pool.map(critical_periods, *columns), strict=True))

# %% The simulated grid
rows = []
for name, jitter, loss in pairs:
    reference = bounds[(name, 0.0, 0.0)]["lifted"]
    for factor in FACTORS:
        rows.append({"network": name, "jitter": jitter, "loss": loss,
                     "rate": factor / reference, "rate_factor": factor})  # fmt: skip
grid = pd.DataFrame(rows)
with ProcessPoolExecutor(WORKERS) if WORKERS else _Serial() as pool:
    factors = list(
        pool.map(simulated_factor, grid["network"], grid["rate"], grid["jitter"], grid["loss"])
    )
grid["simulated_factor"] = [speed for speed, _ in factors]
grid["shape_factor"] = [shape for _, shape in factors]
grid["critical_rate"] = [
    1.0 / bounds[(r.network, r.jitter, r.loss)]["almost_sure"] for r in grid.itertuples()
]
grid["predicted_stable"] = grid["rate"] > grid["critical_rate"]
grid["simulated_stable"] = grid["simulated_factor"] < 1.0
grid["in_band"] = (grid["rate"] / grid["critical_rate"] - 1.0).abs() <= BAND
grid["disagrees"] = (grid["predicted_stable"] != grid["simulated_stable"]) & ~grid["in_band"]
Path(OUT).mkdir(parents=True, exist_ok=True)
grid.to_csv(Path(OUT) / "stability_map.csv", index=False)
outside = grid[~grid["in_band"]]
print(f"{len(grid)} grid points, {len(outside)} outside the ±{BAND:.0%} band")
print(f"disagreeing outside the band: {int(outside['disagrees'].sum())} "
      f"({outside['disagrees'].mean():.1%})")  # fmt: skip
for (name, jitter, loss), b in bounds.items():
    ms = b["mean_square"]
    print(f"{name:6s} jitter {jitter:.1f} loss {loss:.1f}: critical rate "
          f"{1 / b['almost_sure']:.4g} Hz (almost sure)"
          + (f", {1 / ms:.4g} Hz (mean square)" if math.isfinite(ms) else ""))  # fmt: skip

# %% The figure
fig, axes = plt.subplots(2, len(JITTERS), figsize=(4.2 * len(JITTERS), 6.4), sharex=True,
                         squeeze=False)  # fmt: skip
for row, name in enumerate(("hex", "random")):
    reference = bounds[(name, 0.0, 0.0)]["lifted"]
    for col, jitter in enumerate(JITTERS):
        ax = axes[row, col]
        part = grid[(grid["network"] == name) & (grid["jitter"] == jitter)]
        for stable, colour in ((True, "tab:green"), (False, "tab:red")):
            sim = part[part["simulated_stable"] == stable]
            pred = part[part["predicted_stable"] == stable]
            ax.scatter(sim["rate_factor"], sim["loss"], s=70, c=colour, zorder=2,
                       label=f"simulated {'stable' if stable else 'unstable'}")  # fmt: skip
            ax.scatter(pred["rate_factor"], pred["loss"], s=150, facecolors="none",
                       edgecolors=colour, linewidths=1.5, zorder=1,
                       label=f"predicted {'stable' if stable else 'unstable'}")  # fmt: skip
        wrong = part[part["disagrees"]]
        ax.scatter(wrong["rate_factor"], wrong["loss"], marker="x", s=120, c="k", zorder=3,
                   label="disagree (outside ±5 %)")  # fmt: skip
        for loss in LOSSES:
            b = bounds[(name, jitter, loss)]
            ax.plot([reference / b["almost_sure"]] * 2, [loss - 0.07, loss + 0.07], "k-", lw=2)
            if math.isfinite(b["mean_square"]):
                ax.plot([reference / b["mean_square"]] * 2, [loss - 0.07, loss + 0.07], "k:",
                        lw=2)  # fmt: skip
        ax.set_xscale("log")
        ax.set_title(f"{'hex patch' if name == 'hex' else 'random equilibrium'}, "
                     f"jitter {jitter:g}")  # fmt: skip
        ax.set_yticks(LOSSES)
        if col == 0:
            ax.set_ylabel("loss per copy")
        if row == 1:
            ax.set_xlabel("beacon rate / synchronous lossless critical rate")
axes[0, 0].legend(fontsize=7, loc="upper left")
fig.suptitle("Stability map: marker = simulated, ring = predicted; bar = predicted boundary "
             "(solid: almost sure, dotted: mean square)", fontsize=9)  # fmt: skip
fig.tight_layout()
fig.savefig(Path(OUT) / "stability_map.png", dpi=120)
