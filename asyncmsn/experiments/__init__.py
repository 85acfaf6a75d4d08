"""Parameter sweeps: expand a base scenario over a grid, run the points, one row per run."""

from asyncmsn.experiments.sweep import (
    NEAR_EQUILIBRIUM,
    expand,
    perturbed,
    replication_seed,
    run_point,
    run_sweep,
    swept_columns,
    theory_columns,
)

__all__ = [
    "NEAR_EQUILIBRIUM",
    "expand",
    "perturbed",
    "replication_seed",
    "run_point",
    "run_sweep",
    "swept_columns",
    "theory_columns",
]
