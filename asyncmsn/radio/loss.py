"""Loss models: the probability that a copy in range reaches its receiver.

A loss model answers one question, vectorised over receivers: ``delivery_probability(a, b)``
for a sender at ``a`` (shape (2,)) and receivers at ``b`` (shape (m, 2)). Models compose by
multiplying probabilities (independent causes of loss), as in the ns-3 propagation module.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np


class LossModel(Protocol):
    """Interface of every loss model."""

    def delivery_probability(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Probability in [0, 1] that each copy from ``a`` to a row of ``b`` is received."""
        ...


class NoLoss:
    """Every copy in range is received."""

    def delivery_probability(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Ones, shape (m,)."""
        return np.ones(len(b))


class IndependentLoss:
    """Each copy is dropped independently with a fixed probability.

    Args:
        p: Drop probability per copy, dimensionless in [0, 1]. Default 0.
    """

    def __init__(self, p: float = 0.0):
        if not 0.0 <= p <= 1.0:
            raise ValueError(f"loss probability must be in [0, 1], got {p}")
        self.p = float(p)

    def delivery_probability(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """``1 - p`` for every receiver, shape (m,)."""
        return np.full(len(b), 1.0 - self.p)


class CompositeLoss:
    """Independent loss causes: the delivery probabilities multiply.

    Args:
        models: The loss models to combine.
    """

    def __init__(self, *models: LossModel):
        self.models = models

    def delivery_probability(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Product of the components' probabilities, shape (m,)."""
        prob = np.ones(len(b))
        for model in self.models:
            prob *= model.delivery_probability(a, b)
        return prob
