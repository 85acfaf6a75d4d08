"""What a sweeping formation is measured by: the area it swept and how well it kept its shape.

With a ``controller.reference`` every sample adds two columns to ``metrics.parquet``,
computed from the true positions of the running robots:

``swept_area`` (m²)
    Area of the union, over every sample so far, of the running robots' sensing discs of
    radius ``coverage.sensing_radius``, each disc also swept along the straight segment from
    the robot's previous sample to this one (its capsule; exact when the robot moved straight
    in between, and never less than the discs at the samples alone). Rasterised with cells
    of ``coverage.swept_cell`` (``asyncmsn.geometry.sweep``, error bound there).
``formation_error`` (m)
    How far the formation is from the shape it had when the sweep began (at the first
    sample at or after the reference's ``start``; NaN before it), up to translation and
    rotation: with ``q_i = p_i(t) - p̄(t)`` and ``q⁰_i = p_i(t₀) - p̄(t₀)`` over the n running
    robots (both centroids over the same robots),

        e(t)² = min_R (1/n) Σ_i |R q_i - q⁰_i|²
              = (Σ_i |q_i|² + Σ_i |q⁰_i|² - 2 √(A² + B²)) / n,

    ``A = Σ_i q_i · q⁰_i``, ``B = Σ_i q_i × q⁰_i``, the best rotation being by
    ``atan2(B, A)`` (2-D Kabsch; reflections are not allowed). 0 for a rigid motion.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from asyncmsn.geometry.sweep import SweptRaster

SWEEP_COLUMNS = ("swept_area", "formation_error")
"""The columns a reference adds to ``metrics.parquet``, in m² and m."""


def formation_error(positions: np.ndarray, initial: np.ndarray, alive: np.ndarray) -> float:
    """RMS deviation in metres from the initial shape after the best rigid motion.

    Args:
        positions: Positions now, (n, 2), metres.
        initial: Positions at t = 0, (n, 2), metres.
        alive: The running robots, (n,); only they count.

    Returns:
        ``e(t)`` of the module docstring; NaN for no running robot or non-finite positions.
    """
    q, q0 = positions[alive], initial[alive]
    if len(q) == 0 or not np.isfinite(q).all():
        return math.nan
    q = q - q.mean(axis=0)
    q0 = q0 - q0.mean(axis=0)
    angle = math.atan2(
        float(np.sum(q[:, 0] * q0[:, 1] - q[:, 1] * q0[:, 0])), float(np.sum(q * q0))
    )
    cos, sin = math.cos(angle), math.sin(angle)
    # Rotated and differenced, not the closed form above: that subtracts sums of |q|² and
    # would lose every digit of a small error to cancellation.
    dx = cos * q[:, 0] - sin * q[:, 1] - q0[:, 0]
    dy = sin * q[:, 0] + cos * q[:, 1] - q0[:, 1]
    return math.sqrt(float(np.mean(dx * dx + dy * dy)))


class SweepObserver:
    """The swept-area raster and the formation's reference shape of one run.

    Args:
        count: Number of robots.
        sensing_radius: Radius of each robot's sensing disc, metres.
        cell: Raster cell size, metres.
        start: Time in seconds from which the shape is held to (the reference's start);
            the first sample at or after it fixes the shape. Default 0.
    """

    def __init__(self, count: int, sensing_radius: float, cell: float, start: float = 0.0):
        self.raster = SweptRaster(cell, sensing_radius)
        self.start = float(start)
        self.shape: np.ndarray | None = None
        """Positions (n, 2) at the sample that fixed the reference shape, metres."""
        self._last = np.zeros((count, 2))
        self._last_running = np.zeros(count, dtype=bool)

    def observe(self, t: float, positions: np.ndarray, alive: np.ndarray) -> dict[str, float]:
        """Paint this sample's capsules and return its ``swept_area`` and ``formation_error``.

        Args:
            t: Sample time, seconds.
            positions: True positions now, (n, 2), metres.
            alive: The running robots, (n,).
        """
        if self.shape is None and t >= self.start:
            self.shape = np.array(positions, dtype=float)
        running = alive & np.isfinite(positions).all(axis=1)
        # A robot that was running at the previous sample swept its disc from there; one that
        # has just come back (a reboot) starts from a disc.
        starts = np.where((running & self._last_running)[:, None], self._last, positions)
        self.raster.paint(starts[running], positions[running])
        self._last = np.array(positions, dtype=float)
        self._last_running = running
        error = math.nan if self.shape is None else formation_error(positions, self.shape, alive)
        return dict(swept_area=self.raster.area, formation_error=error)

    @staticmethod
    def summary(metrics: pd.DataFrame) -> dict:
        """Final swept area (m²), final and largest formation error (m) of a metrics table.

        The largest error is over the samples since the shape was fixed; errors are ``None``
        when there is none (the run ended before the reference started).
        """
        errors = metrics["formation_error"]
        final, largest = float(errors.iloc[-1]), float(errors.max())
        return dict(
            final_swept_area=float(metrics["swept_area"].iloc[-1]),
            final_formation_error=final if math.isfinite(final) else None,
            max_formation_error=largest if math.isfinite(largest) else None,
        )
