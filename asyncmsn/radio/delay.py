"""Delay models: how long a copy takes from sender to receiver.

A delay model draws, vectorised over receivers, ``delay(a, b, rng)`` in seconds for a sender at
``a`` (shape (2,)) and receivers at ``b`` (shape (m, 2)). Models compose by adding delays
(independent stages: propagation, airtime, queueing).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np


class DelayModel(Protocol):
    """Interface of every delay model."""

    constant: bool
    """True when every copy gets the same delay; lets the channel deliver a broadcast with
    a single event."""

    def delay(self, a: np.ndarray, b: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Delays in seconds, shape (m,)."""
        ...


class ConstantDelay:
    """The same delay for every copy.

    Args:
        value: Delay in seconds, >= 0. Default 0.
    """

    constant = True

    def __init__(self, value: float = 0.0):
        if value < 0:
            raise ValueError(f"delay must be >= 0, got {value}")
        self.value = float(value)

    def delay(self, a: np.ndarray, b: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """``value`` for every receiver; draws nothing from ``rng``."""
        return np.full(len(b), self.value)


class UniformDelay:
    """Delay uniform in ``[low, high]`` per copy.

    Args:
        low: Smallest delay in seconds, >= 0. Default 0.
        high: Largest delay in seconds, >= low. Default 0.01.
    """

    constant = False

    def __init__(self, low: float = 0.0, high: float = 0.01):
        if not 0.0 <= low <= high:
            raise ValueError(f"need 0 <= low <= high, got low={low}, high={high}")
        self.low, self.high = float(low), float(high)

    def delay(self, a: np.ndarray, b: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Independent uniform draws, shape (m,)."""
        return rng.uniform(self.low, self.high, size=len(b))


class ExponentialDelay:
    """Exponentially distributed delay per copy (memoryless queueing).

    Args:
        mean: Mean delay in seconds, > 0. Default 0.01.
    """

    constant = False

    def __init__(self, mean: float = 0.01):
        if mean <= 0:
            raise ValueError(f"mean delay must be > 0, got {mean}")
        self.mean = float(mean)

    def delay(self, a: np.ndarray, b: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Independent exponential draws, shape (m,)."""
        return rng.exponential(self.mean, size=len(b))


class CompositeDelay:
    """Delays of successive stages add up.

    Args:
        models: The delay models to add.
    """

    def __init__(self, *models: DelayModel):
        self.models = models
        self.constant = all(model.constant for model in models)

    def delay(self, a: np.ndarray, b: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Sum of the stages' delays, shape (m,)."""
        total = np.zeros(len(b))
        for model in self.models:
            total += model.delay(a, b, rng)
        return total
