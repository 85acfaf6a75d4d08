"""Bit errors of the IEEE 802.15.4 2.4 GHz O-QPSK DSSS PHY as a function of SINR.

The bit error rate is the standard's approximation (IEEE 802.15.4-2006, annex E), the one
ns-3's ``LrWpanErrorModel`` uses:

    BER(γ) = (8/15)·(1/16)·Σ_{k=2..16} (−1)^k C(16, k) exp(20·γ·(1/k − 1)),

γ the linear signal-to-interference-plus-noise ratio. A chunk of ``bits`` bits at constant γ
survives with probability (1 − BER(γ))^bits; a frame's success probability is the product
over its chunks of constant interference. BER(0) = 1/2; BER is 1.6e-4 at 0 dB, so a 256-bit
frame at 0 dB (one equal-power interferer throughout) survives with probability 0.96, and
0.014 at −3 dB (two).
"""

from __future__ import annotations

import math

import numpy as np

_K = np.arange(2, 17)
_COEFFICIENTS = np.array([(-1.0) ** k * math.comb(16, k) for k in range(2, 17)])
_EXPONENTS = 20.0 * (1.0 / _K - 1.0)


def oqpsk_ber(sinr: np.ndarray | float) -> np.ndarray:
    """Bit error rate of the O-QPSK DSSS PHY at linear SINR ``sinr`` (>= 0), in [0, 1/2].

    Vectorised over ``sinr``; clipped to [0, 1/2] against the alternating sum's rounding.
    """
    g = np.asarray(sinr, dtype=float)
    ber = (8.0 / 15.0 / 16.0) * (np.exp(np.multiply.outer(g, _EXPONENTS)) @ _COEFFICIENTS)
    return np.clip(ber, 0.0, 0.5)


def chunk_success(sinr: np.ndarray | float, bits: np.ndarray | float) -> np.ndarray:
    """Probability (1 − BER(sinr))^bits that a chunk of ``bits`` bits at ``sinr`` survives."""
    return np.exp(np.asarray(bits, dtype=float) * np.log1p(-oqpsk_ber(sinr)))
