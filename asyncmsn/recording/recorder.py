"""Data collection: rows are appended as arrays during the run, tables built once at the end.

The recorder is passed to whoever produces data; nothing here is global. Each table is a
flat, typed record set that becomes a DataFrame in one call.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from asyncmsn.radio.packetlog import STATUS_NAMES, PacketLog
from asyncmsn.recording.columns import ON, ColumnLog
from asyncmsn.recording.topology import (
    EVENT,
    EVENTS,
    NEIGHBOUR,
    ROBOT,
    T,
    record_change,
    record_changes,
)

FAULT_EVENTS = ["injected", "ended", "detected", "rejected"]


class Recorder:
    """Collects the state samples, metrics, topological events and (opt-in) packets.

    Args:
        log_topology: Keep one row per neighbour gained or lost. Default true.
        log_packets: Keep one row per copy of every broadcast. Default false.
    """

    def __init__(self, log_topology: bool = True, log_packets: bool = False):
        self.packets = PacketLog() if log_packets else None
        self._states: list[dict[str, np.ndarray]] = []
        self._metrics: list[dict[str, float]] = []
        self._topology = ColumnLog(4)
        # Whether the rows are kept lives in the log itself, where compiled writers read it.
        self._topology.meta[ON] = int(log_topology)
        self._faults: list[tuple[float, str, int, int, str, float, float]] = []
        self.topology_events = 0

    @property
    def log_topology(self) -> bool:
        """Whether one row per neighbour gained or lost is kept (events are counted anyway)."""
        return bool(self._topology.meta[ON])

    @property
    def topology_log(self) -> ColumnLog:
        """The topology log (``recording.topology`` rows; ``meta[ON]`` 0 when not kept).

        Compiled writers (``robot.mobile``) write rows into it with
        ``recording.topology.record_change`` and add the events they make to
        ``topology_events`` themselves.
        """
        return self._topology

    def sample_states(
        self,
        t: float,
        positions: np.ndarray,
        velocities: np.ndarray,
        inputs: np.ndarray,
        degree: np.ndarray,
        alive: np.ndarray,
        extra: dict[str, np.ndarray] | None = None,
    ) -> None:
        """Append the state of every robot at time ``t`` (arrays of length n).

        ``extra`` columns (``Kinematics.state_columns``, e.g. unicycle headings) follow the
        standard ones; every sample of a run must give the same names.
        """
        self._states.append(
            dict(
                t=np.full(len(positions), t),
                robot=np.arange(len(positions), dtype=np.int64),
                x=positions[:, 0].copy(),
                y=positions[:, 1].copy(),
                vx=velocities[:, 0].copy(),
                vy=velocities[:, 1].copy(),
                ux=inputs[:, 0].copy(),
                uy=inputs[:, 1].copy(),
                degree=np.asarray(degree, dtype=np.int64),
                alive=np.asarray(alive, dtype=bool).copy(),
                **{name: np.array(values, dtype=float) for name, values in (extra or {}).items()},
            )
        )

    def add_metrics(self, row: dict[str, float]) -> None:
        """Append one row of network-level metrics."""
        self._metrics.append(row)

    def topology_change(self, t: float, robot: int, old: np.ndarray, new: np.ndarray) -> None:
        """Record the neighbours ``robot`` gained and lost when its set went ``old → new``.

        Both arrays are sorted int64 ids without repeats.
        """
        log = self._topology
        rows = record_change(log.values, log.meta, t, robot, old, new)
        if rows < 0:
            log.reserve(len(old) + len(new))
            rows = record_change(log.values, log.meta, t, robot, old, new)
        self.topology_events += rows

    def topology_changes(
        self, times: list[float], robots: list[int], sizes: np.ndarray, sets: np.ndarray
    ) -> None:
        """``topology_change`` for many changes in order, in one compiled call.

        Change q: robot ``robots[q]`` at ``times[q]``, seconds, its set going from
        ``sets[0, q, :sizes[0, q]]`` to ``sets[1, q, :sizes[1, q]]`` (sorted int64 ids).
        Records exactly what ``topology_change`` would, change by change.
        """
        count = len(robots)
        if count == 0:
            return
        log = self._topology
        times = np.asarray(times, dtype=float)
        robots = np.asarray(robots, dtype=np.int64)
        rows = record_changes(log.values, log.meta, times, robots, sizes, sets, count)
        if rows < 0:
            log.reserve(int(sizes[:, :count].sum()))
            rows = record_changes(log.values, log.meta, times, robots, sizes, sets, count)
        self.topology_events += rows

    def fault(
        self,
        t: float,
        kind: str,
        robot: int,
        detector: int,
        event: str,
        delay: float,
        age: float = math.nan,
    ) -> None:
        """Record a fault's injection or end (``detector`` -1), detection, or a rejection."""
        self._faults.append((t, kind, robot, detector, event, delay, age))

    # --- tables ---------------------------------------------------------------------------

    def faults_table(self) -> pd.DataFrame:
        """``t, kind, robot, detector, event, delay, age``: see ``asyncmsn.faults``."""
        rows = self._faults
        frame = pd.DataFrame(
            dict(
                t=np.array([r[0] for r in rows], dtype=float),
                kind=pd.Series([r[1] for r in rows], dtype="string"),
                robot=np.array([r[2] for r in rows], dtype=np.int64),
                detector=np.array([r[3] for r in rows], dtype=np.int64),
            )
        )
        frame["event"] = pd.Categorical([r[4] for r in rows], categories=FAULT_EVENTS)
        frame["delay"] = np.array([r[5] for r in rows], dtype=float)
        frame["age"] = np.array([r[6] for r in rows], dtype=float)
        return frame

    def states_table(self) -> pd.DataFrame:
        """``t, robot, x, y, vx, vy, ux, uy, degree, alive``, extras, a row per robot per sample."""
        columns = ["t", "robot", "x", "y", "vx", "vy", "ux", "uy", "degree", "alive"]
        if not self._states:
            return pd.DataFrame({name: [] for name in columns})
        columns = list(self._states[0])
        return pd.DataFrame(
            {name: np.concatenate([chunk[name] for chunk in self._states]) for name in columns}
        )

    def metrics_table(self) -> pd.DataFrame:
        """One row per sample of network-level metrics."""
        return pd.DataFrame.from_records(self._metrics)

    def topology_table(self) -> pd.DataFrame:
        """``t, robot, neighbour, event`` with event ``gained`` or ``lost``."""
        rows = self._topology.rows()
        frame = pd.DataFrame(
            dict(
                t=rows[T].copy(),
                robot=rows[ROBOT].astype(np.int64),
                neighbour=rows[NEIGHBOUR].astype(np.int64),
            )
        )
        codes = rows[EVENT].astype(np.int8)
        frame["event"] = pd.Categorical.from_codes(codes, categories=EVENTS)
        return frame

    def packets_table(self) -> pd.DataFrame | None:
        """``t_send, t_recv, src, dst, status`` per copy, or ``None`` when not logged.

        Rows are ordered by ``(t_send, src, dst)``, ties in the order they were logged.
        """
        if self.packets is None:
            return None
        columns = dict(self.packets.table_columns())
        codes = columns.pop("status")
        frame = pd.DataFrame(columns, copy=False)
        frame["status"] = pd.Categorical.from_codes(codes, categories=STATUS_NAMES)
        return frame
