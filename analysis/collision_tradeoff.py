# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # The collision trade-off under the validated reception model
#
# A higher beacon rate sends fresher neighbour information, but more beacons overlap on the
# air. What reaches a neighbour per second is the rate times the fraction of copies that
# survive, so it has a best rate, past which collisions cost more than the extra beacons
# bring. That best rate depends on what an overlap does to a copy:
#
# * `reception: collision`, the old rule: every overlap loses both copies;
# * `reception: sinr`, the default, validated against ns-3.44 LR-WPAN (`docs/radio.md`): the
#   receiver locks onto the first frame that clears −5 dB SINR, later frames only interfere,
#   and the locked frame survives bit by bit with the O-QPSK DSSS error rate at its SINR.
#
# Both run the same beacons (32-byte frames at 250 kbit/s, jittered periodic, unslotted
# CSMA-CA with BE 3..5 and 4 backoffs, or pure ALOHA) in two layouts: the 20-node clique of
# the validation (a 10 m box, log-distance loss) and a 50-node field in a 300 m square, where
# links exist up to about 100 m and hidden terminals abound. The figure of merit is copies
# delivered per second per link (per ordered pair within 100 m), from whole runs with static
# robots. With `ASYNCMSN_NOTEBOOK_SMALL=1` the sweep is tiny (the test suite runs it so);
# with `ASYNCMSN_TRADEOFF_REUSE=1` an existing `OUT/sweep.csv` is read instead of rerun.

# %% tags=["parameters"]
import os

SMALL = os.environ.get("ASYNCMSN_NOTEBOOK_SMALL") == "1"
REUSE = os.environ.get("ASYNCMSN_TRADEOFF_REUSE") == "1"
OUT = os.environ.get("ASYNCMSN_NOTEBOOK_OUT", "results/collision_tradeoff")
if SMALL:
    RATES = [20.0, 80.0, 200.0]
    LAYOUTS = ["clique"]
    DURATION, SEEDS = 1.0, [1]
else:
    RATES = [10.0, 20.0, 40.0, 60.0, 80.0, 100.0, 130.0, 160.0, 200.0, 260.0, 330.0]
    LAYOUTS = ["clique", "field"]
    DURATION, SEEDS = 3.0, [1, 2]

# %%
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from asyncmsn.config.models import ScenarioConfig
from asyncmsn.simulation import Simulation

LINK_RANGE = 100.0  # metres: a lone 32-byte frame at −106.7 dBm, SNR about 0 dB
os.makedirs(OUT, exist_ok=True)


def layout(name, seed):
    rng = np.random.default_rng([7, seed])
    if name == "clique":
        return rng.uniform(0.0, 10.0, (20, 2))
    return rng.uniform(0.0, 300.0, (50, 2))


def run(name, mac, reception, rate, seed):
    positions = layout(name, seed)
    n = len(positions)
    d = np.hypot(*(positions[:, None, :] - positions[None, :, :]).transpose(2, 0, 1))
    links = int(((d > 0) & (d <= LINK_RANGE)).sum())
    # Under SINR every copy is on the air (the model decides which are heard); the old
    # rule needs the range to say which copies exist, and it is the link range.
    radio_range = 1000.0 if reception == "sinr" else LINK_RANGE
    cfg = ScenarioConfig.model_validate(
        dict(
            seed=seed,
            duration=DURATION,
            robots=dict(count=n, placement=dict(kind="explicit", positions=positions.tolist())),
            controller=dict(enabled=False),
            radio=dict(
                range=radio_range,
                rate=rate,
                jitter=0.5,
                latency=0.0,
                mac=dict(kind=mac, reception=reception),
            ),
            logging=dict(packets=True),
            coverage=dict(enabled=False),
        )
    )
    result = Simulation(cfg).run()
    log = result.tables["packets"]
    delivered = log[log["status"] == "delivered"]
    # Deliveries over links only (under SINR a far copy is occasionally heard too).
    dist = d[delivered["src"].to_numpy(), delivered["dst"].to_numpy()]
    on_links = int((dist <= LINK_RANGE).sum())
    return dict(
        layout=name,
        mac=mac,
        reception=reception,
        rate=rate,
        seed=seed,
        per_link_per_s=on_links / (links * DURATION),
        delivered_fraction=on_links / max(result.summary["mac"]["beacons"], 1) / (links / n),
    )


saved = os.path.join(OUT, "sweep.csv")
if REUSE and os.path.exists(saved):
    sweep = pd.read_csv(saved)
else:
    rows = [
        run(name, mac, reception, rate, seed)
        for name in LAYOUTS
        for mac in ("csma", "aloha")
        for reception in ("sinr", "collision")
        for rate in RATES
        for seed in SEEDS
    ]
    sweep = pd.DataFrame(rows)
    sweep.to_csv(saved, index=False)
mean = sweep.groupby(["layout", "mac", "reception", "rate"], as_index=False).mean(numeric_only=True)

# %% [markdown]
# ## Information per link against the beacon rate

# %%
fig, axes = plt.subplots(1, len(LAYOUTS), figsize=(5.5 * len(LAYOUTS), 4), squeeze=False)
colours = {"csma": "tab:blue", "aloha": "tab:orange"}
for ax, name in zip(axes[0], LAYOUTS, strict=True):
    here = mean[mean.layout == name]
    for (mac, reception), rows_ in here.groupby(["mac", "reception"]):
        style = "-" if reception == "sinr" else "--"
        label = f"{mac}, {'SINR (validated)' if reception == 'sinr' else 'collision (old rule)'}"
        ax.plot(
            rows_["rate"], rows_["per_link_per_s"], "o" + style, color=colours[mac], label=label
        )
        peak = rows_.loc[rows_["per_link_per_s"].idxmax()]
        ax.plot(peak["rate"], peak["per_link_per_s"], "*", ms=14, color=colours[mac], mec="k")
    top = 1.3 * here["per_link_per_s"].max()
    ax.plot([0, top], [0, top], color="grey", lw=0.8, label="every beacon delivered")
    ax.set(
        title=f"{name} (stars: best rate)",
        xlabel="beacon rate (Hz)",
        ylabel="copies delivered per link per second",
        ylim=(0, top),
    )
    ax.legend(fontsize=8)
fig.tight_layout()
fig.savefig(os.path.join(OUT, "tradeoff.png"), dpi=110)

# %% [markdown]
# ## How far the best beacon rate moves

# %%
best = mean.loc[mean.groupby(["layout", "mac", "reception"])["per_link_per_s"].idxmax()]
table = best.pivot_table(
    index=["layout", "mac"], columns="reception", values=["rate", "per_link_per_s"]
)
print(table.round(2).to_string())
for (name, mac), group in best.groupby(["layout", "mac"]):
    rates = dict(zip(group["reception"], group["rate"], strict=True))
    peaks = dict(zip(group["reception"], group["per_link_per_s"], strict=True))
    edge = (
        " (the sweep's largest rate: the optimum may lie beyond)"
        if rates["sinr"] == max(RATES)
        else ""
    )
    print(
        f"{name}, {mac}: best rate {rates['collision']:g} Hz under the old rule, "
        f"{rates['sinr']:g} Hz under SINR reception{edge}; "
        f"peak {peaks['collision']:.1f} -> {peaks['sinr']:.1f} copies per link per second"
    )
