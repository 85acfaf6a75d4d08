"""Range queries for broadcasts: a k-d tree snapshot with a provable displacement margin.

Rebuilding a spatial index on every broadcast costs O(n log n); scanning every robot costs
O(n). Instead, a snapshot of all positions is taken at ``t_ref`` and every pair closer than
``range + 2·margin`` is stored once as a CSR candidate list. As long as no robot has moved
more than ``margin`` since the snapshot, every pair within ``range`` now is among the
candidates, so a broadcast only filters its own candidates by their exact current distance.

The displacement of every robot is bounded without looking at it: robot j, last changed at
``t_j`` with displacement ``d_j`` from its snapshot, speed ``s_j`` and held acceleration
``a_j``, is within ``d_j + s_j (t - t_j) + a_j (t - t_j)² / 2`` of its snapshot. Taking the
maxima D, S, A over the snapshot and all later changes gives the global bound
``D + S τ + A τ² / 2`` with ``τ = t - t_ref``. When it exceeds the margin, the snapshot is
retaken. Static robots never trigger a rebuild.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from asyncmsn import kernels
from asyncmsn.robot.state import Kinematics


class RangeIndex:
    """Who is within ``range`` of whom, kept exact under motion.

    Args:
        kinematics: The robots' state arrays (read, never written).
        radio_range: Communication range in metres.
        margin: Displacement slack in metres before the snapshot is retaken.
            Default: 10 % of the range.
    """

    def __init__(self, kinematics: Kinematics, radio_range: float, margin: float | None = None):
        self.kin = kinematics
        self.range = float(radio_range)
        self.range2 = self.range * self.range
        self.margin = 0.1 * self.range if margin is None else float(margin)
        n = len(kinematics)
        self.scratch_ids = np.zeros(n, dtype=np.int64)
        """Room for one query's receivers (the compiled broadcast writes them here too)."""
        self.scratch_pos = np.zeros((n, 2))
        self.scratch_work = np.zeros(n, dtype=np.int64)
        """More room of the same size, for whoever uses the query's results."""
        self.rebuilds = 0
        self._rebuild(float(kinematics.t.max()) if len(kinematics) else 0.0)
        if n:
            # The first compiled call of a process initialises numba (about 0.15 s): a part
            # of building the scenario, paid here rather than at its first broadcast.
            self.within_range(0, self.t_ref)

    def refresh(self, t: float) -> None:
        """Retake the snapshot at ``t`` (when ``kernels.query_range`` says it no longer holds)."""
        self._rebuild(t)

    def _rebuild(self, t: float) -> None:
        n = len(self.kin)
        self.t_ref = t
        self.snapshot = self.kin.positions_at(t)
        pairs = cKDTree(self.snapshot).query_pairs(
            self.range + 2.0 * self.margin, output_type="ndarray"
        )
        src = np.concatenate([pairs[:, 0], pairs[:, 1]]).astype(np.int64)
        dst = np.concatenate([pairs[:, 1], pairs[:, 0]]).astype(np.int64)
        # Rows by sender, each sorted by receiver: one sort of the key src * n + dst (exact
        # below 3e9 robots) is the lexsort by (src, dst), ten times faster at n = 100 000.
        key = np.sort(src * n + dst)
        self.indices = key % n if n else key
        self.indptr = np.searchsorted(key, np.arange(n + 1, dtype=np.int64) * n)
        speeds = np.hypot(*self.kin.velocities_at(t).T) if n else np.zeros(0)
        accels = np.hypot(*self.kin.u.T) if n else np.zeros(0)
        self.bounds = np.array([0.0, speeds.max(initial=0.0), accels.max(initial=0.0)])
        """Motion bounds since the snapshot: max displacement, speed and acceleration."""
        self.rebuilds += 1

    def note_change(self, i: int, t: float) -> None:
        """Account for robot ``i`` having just taken a new input at time ``t``.

        Must be called after ``kinematics.advance(i, t)`` and the new ``u`` is set.
        """
        kin = self.kin
        kernels.note_change(i, kin.p, kin.v, kin.u, self.snapshot, self.bounds)

    def within_range(self, i: int, t: float) -> tuple[np.ndarray, np.ndarray]:
        """The robots within ``range`` of robot ``i`` at time ``t`` (``i`` excluded).

        Args:
            i: Sender id.
            t: Time of the query in seconds (not earlier than the last call's).

        Returns:
            Sorted receiver ids (exact for true positions at ``t``) and their positions
            at ``t``, shape (m, 2).
        """
        kin, ids, pos = self.kin, self.scratch_ids, self.scratch_pos
        while True:
            m = kernels.query_range(
                i, t, self.t_ref, self.margin, self.bounds, self.indptr, self.indices,
                kin.p, kin.v, kin.u, kin.t, self.range2, ids, pos,
            )  # fmt: skip
            if m >= 0:
                return ids[:m].copy(), pos[:m].copy()
            self._rebuild(t)
