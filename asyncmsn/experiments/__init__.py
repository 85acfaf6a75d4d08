"""Parameter sweeps: expand a base scenario over a grid, run the points, one row per run.

``sweep`` is the in-memory runner; ``sweepfile`` reads sweep YAML files and ``batch`` runs
them into resumable batch folders (``asyncmsn batch``).
"""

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
