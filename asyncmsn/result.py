"""What a run produces (``Result``), apart from the simulation that makes it.

Readers of results (``recording.writer``, ``plots``, ``testing``) depend on this module
alone, not on ``simulation``, so the dependencies run one way: ``simulation`` imports them.
``asyncmsn.simulation.Result`` is this class (re-exported there).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import pandas as pd

    from asyncmsn.config.models import ScenarioConfig

__all__ = ["Result"]


@dataclass
class Result:
    """What a run produces: its tables as DataFrames and a JSON-ready summary.

    Attributes:
        config: The validated scenario that ran.
        tables: ``states``, ``metrics``, ``topology`` and, when logged, ``packets``.
        summary: Counts, final energies and the verdict.
        final_positions: True positions at the end, (n, 2), metres.
        final_edges: The graph in use at the end, (m, 2).
        initial_positions: Positions at the start, (n, 2), metres (default empty).
    """

    config: ScenarioConfig
    tables: dict[str, pd.DataFrame]
    summary: dict
    final_positions: np.ndarray
    final_edges: np.ndarray
    initial_positions: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
