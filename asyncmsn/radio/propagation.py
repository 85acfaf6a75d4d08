"""Propagation models: the received power of a copy, for the SINR reception model.

One tiny interface, as in ns-3's propagation module: ``rx_power_dbm(d)`` maps distances in
metres (shape (m,)) to mean received powers in dBm (shape (m,)). Shadowing, when in use, is a
per-copy term taken from the shadowing loss model's own draw (``LogDistanceShadowing.
keep_with_power``), not part of these models, so that the loss model's draw and the power
the receiver sees are one and the same.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np


class Propagation(Protocol):
    """Interface of every propagation model."""

    def rx_power_dbm(self, d: np.ndarray) -> np.ndarray:
        """Mean received power in dBm at distances ``d`` in metres, shape (m,)."""
        ...


class LogDistance:
    """Log-distance path loss: P(d) = P_t − PL(d0) − 10 η log10(d / d0), in dBm.

    Receivers closer than d0 get P_t − PL(d0) (as ns-3's ``LogDistancePropagationLossModel``).
    The defaults are ns-3's: η = 3, PL(1 m) = 46.6777 dB (free space at 5.15 GHz), with a
    0 dBm transmitter; P(10 m) = −76.7 dBm, P(99 m) = −106.6 dBm.

    Args:
        tx_power_dbm: Transmit power P_t in dBm. Default 0.
        reference_loss_db: Path loss PL(d0) at the reference distance in dB. Default 46.6777.
        reference_distance: Reference distance d0 in metres, > 0. Default 1.
        exponent: Path-loss exponent η (dimensionless), > 0. Default 3.
    """

    def __init__(
        self,
        tx_power_dbm: float = 0.0,
        reference_loss_db: float = 46.6777,
        reference_distance: float = 1.0,
        exponent: float = 3.0,
    ):
        if reference_distance <= 0 or exponent <= 0:
            raise ValueError("need reference_distance > 0 and exponent > 0")
        self.tx_power_dbm = float(tx_power_dbm)
        self.reference_loss_db = float(reference_loss_db)
        self.reference_distance = float(reference_distance)
        self.exponent = float(exponent)

    def rx_power_dbm(self, d: np.ndarray) -> np.ndarray:
        """Received power in dBm at distances ``d`` in metres (vectorised)."""
        d0 = self.reference_distance
        ratio = np.maximum(np.asarray(d, dtype=float), d0) / d0
        return self.tx_power_dbm - self.reference_loss_db - 10.0 * self.exponent * np.log10(ratio)


class FixedRss:
    """Every copy is received at the same power (ns-3's ``FixedRssLossModel``).

    Args:
        rss_dbm: Received power in dBm. Default −80.
    """

    def __init__(self, rss_dbm: float = -80.0):
        self.rss_dbm = float(rss_dbm)

    def rx_power_dbm(self, d: np.ndarray) -> np.ndarray:
        """``rss_dbm`` for every distance, shape (m,)."""
        return np.full(np.shape(d), self.rss_dbm)
