# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # Does the stability conclusion survive a full PHY/MAC? Beacon rate under four radios
#
# The paper's 50-robot dispersal (`configs/dispersal.yaml`: packed in a 60 m square, springs
# of 40 m, `on_receive`, `zoh`) swept over the beacon rate under four radios:
#
# * `native ideal`: the dispersal's own radio (a 150 m disc, no loss, no latency);
# * `native csma`: asyncmsn's IEEE 802.15.4 CSMA-CA with SINR reception and ns-3's
#   log-distance path loss (the model `validation/ns3` checks against ns-3);
# * `ns-3 csma`: every frame through ns-3.44's LR-WPAN PHY and MAC (`radio.backend: ns3`);
# * `ns-3 wifi`: every frame through ns-3's 802.11g ad hoc stack (`device: wifi_adhoc`, 6 Mbit/s
#   broadcasts, DCF).
#
# Beacons are jittered (0.5) in all three: synchronous beacons collide on any shared medium.
# Per run: the verdict, the settling time (the verdict's `at_rest_since`, converged runs) and
# the final total energy. Needs the ns3 extra (`pip install -e '.[ns3]'`); runs serially in
# one process (ns-3 loads once). `ASYNCMSN_NOTEBOOK_SMALL=1` runs a tiny sweep;
# `ASYNCMSN_NOTEBOOK_OUT` is where the table and figure go; `ASYNCMSN_STUDY_RADIOS` (comma
# separated names) runs some radios only; `ASYNCMSN_STUDY_FROM` (comma-separated CSVs of
# earlier runs) draws those instead of running.

# %% tags=["parameters"]
import os

SMALL = os.environ.get("ASYNCMSN_NOTEBOOK_SMALL") == "1"
OUT = os.environ.get("ASYNCMSN_NOTEBOOK_OUT", "results/backend_rate_study")
if SMALL:
    ROBOTS, RATES, DURATION, SEEDS = 8, [1.0, 4.0], 10.0, [0]
else:
    ROBOTS, RATES, DURATION, SEEDS = 50, [0.25, 0.5, 1.0, 2.0, 5.0, 10.0], 90.0, [0]

# %%
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import pandas as pd

from asyncmsn.config import load_config
from asyncmsn.experiments import expand
from asyncmsn.simulation import Simulation

ROOT = Path.cwd().parent if Path.cwd().name == "analysis" else Path.cwd()
out = Path(OUT)
out.mkdir(parents=True, exist_ok=True)

RADIOS = {
    "native ideal": {},
    "native csma": {
        "radio.mac": {
            "kind": "csma",
            "reception": "sinr",
            "propagation": True,
            "path_loss": {"kind": "log_distance"},
        }
    },
    "ns-3 csma": {"radio.backend": "ns3", "radio.ns3": {"mac": "csma"}},
    "ns-3 wifi": {"radio.backend": "ns3", "radio.ns3": {"mac": "csma", "device": "wifi_adhoc"}},
}
if os.environ.get("ASYNCMSN_STUDY_RADIOS"):
    RADIOS = {name: RADIOS[name] for name in os.environ["ASYNCMSN_STUDY_RADIOS"].split(",")}
FROM = os.environ.get("ASYNCMSN_STUDY_FROM")

base = load_config(ROOT / "configs" / "dispersal.yaml")
rows = []
for radio, settings in {} if FROM else RADIOS.items():
    for rate in RATES:
        for seed in SEEDS:
            grid = {
                "robots.count": [ROBOTS],
                "duration": [DURATION],
                "radio.rate": [rate],
                "radio.jitter": [0.5],
                "seed": [seed],
                "logging.interval": [1.0],
                "coverage.enabled": [False],
            }
            grid.update({key: [value] for key, value in settings.items()})
            cfg = expand(base, grid)[0]
            start = time.perf_counter()
            summary = Simulation(cfg).run().summary
            rows.append(
                dict(
                    radio=radio,
                    rate=rate,
                    seed=seed,
                    verdict=summary["verdict"],
                    settling_time=summary["at_rest_since"],
                    final_energy=summary["final_total_energy"],
                    delivered=summary["packets"]["delivered"],
                    collided=summary["packets"]["collided"],
                    wall_s=round(time.perf_counter() - start, 1),
                )
            )
            print(rows[-1], flush=True)
table = pd.concat([pd.read_csv(path) for path in FROM.split(",")]) if FROM else pd.DataFrame(rows)
table = table.reset_index(drop=True)
table.to_csv(out / "backend_rate_study.csv", index=False)
print(table.to_string(index=False))

# %% [markdown]
# Settling time, final energy and verdict against rate, one line per radio.

# %%
VERDICTS = ["unstable", "undecided", "converged"]
fig, axes = plt.subplots(1, 3, figsize=(12, 3.8))
for radio, group in table.groupby("radio", sort=False):
    mean = group.groupby("rate")["final_energy"].mean()
    settled = group[group["verdict"] == "converged"].groupby("rate")["settling_time"].mean()
    axes[0].plot(settled.index, settled.to_numpy(), "o-", label=radio)
    axes[1].plot(mean.index, mean.to_numpy(), "o-", label=radio)
    codes = group["verdict"].map({v: k for k, v in enumerate(VERDICTS)})
    axes[2].plot(group["rate"], codes, "o-", label=radio)
axes[0].set(ylabel="settling time (s)", title="settling (converged runs)")
axes[1].set(ylabel="final total energy (m²/s²)", yscale="log", title="final energy")
axes[2].set(yticks=range(len(VERDICTS)), yticklabels=VERDICTS, title="verdict")
for ax in axes:
    ax.set(xscale="log", xlabel="beacon rate (Hz)")
    ax.legend(fontsize=7)
fig.suptitle(f"dispersal, {ROBOTS} robots, {DURATION:g} s, jitter 0.5")
fig.tight_layout()
fig.savefig(out / "backend_rate_study.png", dpi=120)

# %% [markdown]
# The critical beacon rate of the deployment the robots settle to (`asyncmsn.theory`:
# `on_receive` + `zoh`, no latency), from a native ideal run at the sweep's highest rate, and
# each radio's best rate (lowest final energy).

# %%
from asyncmsn import theory

grid = {"robots.count": [ROBOTS], "duration": [DURATION], "radio.rate": [max(RATES)]}
grid.update({"radio.jitter": [0.5], "seed": [SEEDS[0]], "coverage.enabled": [False]})
reference_cfg = expand(base, grid)[0]
reference = Simulation(reference_cfg).run()
stiffness = theory.equilibrium_stiffness(
    reference.final_positions, reference.final_edges, reference_cfg.controller.k
)
critical_rate = 1.0 / theory.latency_critical_period(stiffness, theory.damping(reference_cfg))
print(f"critical rate of the settled deployment: {critical_rate:.3g} Hz")
best = table.loc[table.groupby("radio", sort=False)["final_energy"].idxmin(), ["radio", "rate"]]
print(best.rename(columns={"rate": "best rate (Hz), lowest final energy"}).to_string(index=False))
for ax in axes:
    ax.axvline(critical_rate, color="k", ls=":", lw=0.8, label="critical rate (theory)")
axes[1].legend(fontsize=7)
fig.savefig(out / "backend_rate_study.png", dpi=120)
