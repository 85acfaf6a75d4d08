"""Random streams: one root ``SeedSequence``, one independent stream per component.

Every stream is keyed by ``(component, index)`` through ``SeedSequence.spawn_key``, so robot 7's
stream is the same whether the scenario has 10 robots or 10,000, and adding a component never
shifts the numbers another component draws. Nothing in the package touches global random state.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np


class Component(IntEnum):
    """Stable keys of the random streams; never renumber (results would change)."""

    PLACEMENT = 0
    ROBOT = 1
    CHANNEL_LOSS = 2
    CHANNEL_DELAY = 3
    FAULTS = 4
    CLOCK = 5
    CHANNEL_MAC = 6
    HEADING = 7
    RECEPTION = 8
    NS3 = 9


class Streams:
    """Factory of independent generators derived from one root seed.

    Args:
        seed: Root entropy of the ``numpy.random.SeedSequence``.
    """

    def __init__(self, seed: int):
        self.seed = int(seed)

    def generator(self, component: Component, index: int = 0) -> np.random.Generator:
        """A fresh PCG64 generator for ``component`` (and robot ``index`` where per robot).

        Args:
            component: Which part of the model draws from the stream.
            index: Robot id for per-robot streams, 0 otherwise.

        Returns:
            A generator whose sequence depends only on the root seed, component and index.
        """
        sequence = np.random.SeedSequence(self.seed, spawn_key=(int(component), int(index)))
        return np.random.Generator(np.random.PCG64(sequence))
