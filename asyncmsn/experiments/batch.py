"""Batches: every point of a sweep run once, on any executor, resumable, streamed to disk.

A batch folder holds::

    runs/<id>/          one finished run (tables, manifest.json, summary.json), <id> = run_id
    runs/.tmp-*/        a run being written; renamed to runs/<id> when complete
    failed/<id>.json    a run that raised: id, parameters, error, traceback
    summary.parquet     one row per point: id, swept keys, status, the run's summary metrics;
                        rewritten (atomically) as runs end, so it is true at any moment
    errors.parquet      the failed runs
    manifest.json       the sweep, versions and the timings of every session

A run is finished iff ``runs/<id>/summary.json`` exists: the worker writes the whole folder
under a temporary name and renames it, so a run killed at any moment leaves either nothing or
a temporary folder, which the next session removes. A restarted batch skips finished runs and
runs that failed (``retry_failed`` reruns only those). Workers write their own results, so the
parent holds one small summary row per run and never a run's tables; with a cluster the batch
folder must be on storage every worker sees.
"""

from __future__ import annotations

import json
import math
import os
import platform
import shutil
import sys
import time
import traceback
import uuid
from collections.abc import Iterator
from concurrent.futures import FIRST_COMPLETED, BrokenExecutor, Executor, Future, wait
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

import pandas as pd

import asyncmsn
from asyncmsn.config.models import ScenarioConfig
from asyncmsn.experiments.sweep import _flatten
from asyncmsn.experiments.sweepfile import Point, Sweep
from asyncmsn.recording.writer import TEMP_PREFIX, git_commit, write_json, write_parquet

__all__ = ["Batch", "BatchReport", "execute_run", "load_batch", "run_batch"]

RUNS, FAILED = "runs", "failed"
ERROR_COLUMNS = ("id", "parameters", "error", "traceback", "seconds")
HEADLINE = (
    "verdict",
    "verdict_reason",
    "decay_rate",
    "final_total_energy",
    "final_potential_energy",
    "final_kinetic_energy",
    "final_coverage_area",
)
"""Summary entries that lead each row of ``summary.parquet``, after the point's own columns."""
LOG_INTERVAL = 10.0
"""Seconds between progress lines when stderr is not a terminal."""
TABLES_INTERVAL = 1.0
"""Least seconds between two rewrites of ``summary.parquet`` while runs end (one small
file each time). A run that ended in the last second or so may still read ``pending``; with
runs in this process (no executor), one that ended less than a second before the run in
progress began may too."""


# --- one run, in a worker -----------------------------------------------------------------


def simulate(cfg: ScenarioConfig):
    """Run one scenario (a seam: tests replace it to make chosen runs raise)."""
    from asyncmsn.simulation import run

    return run(cfg)


def _param_text(params: dict[str, Any]) -> str:
    return json.dumps(params, sort_keys=True, default=str)


def execute_run(
    cfg: ScenarioConfig, run_id: str, params: dict[str, Any], out: str
) -> tuple[str, bool]:
    """Run one point and publish its folder, or record why it failed; never raises.

    Module level, so that process pools and Dask can ship it to workers.

    Args:
        cfg: The scenario.
        run_id: Its id (the folder name).
        params: Its swept values, for the failure record.
        out: The batch folder.

    Returns:
        ``(run_id, ok)``.
    """
    from asyncmsn.recording.writer import write_run

    root = Path(out)
    final = root / RUNS / run_id
    failure = root / FAILED / f"{run_id}.json"
    if (final / "summary.json").is_file():
        failure.unlink(missing_ok=True)
        return run_id, True
    temporary = root / RUNS / f"{TEMP_PREFIX}{run_id}-{os.getpid()}-{uuid.uuid4().hex[:8]}"
    start = time.perf_counter()
    try:
        write_run(simulate(cfg), temporary, picture=False)
        _publish(temporary, final)
    except Exception as exc:
        shutil.rmtree(temporary, ignore_errors=True)
        record = dict(
            id=run_id,
            parameters=_param_text(params),
            error=f"{type(exc).__name__}: {exc}",
            traceback=traceback.format_exc(),
            seconds=time.perf_counter() - start,
        )
        write_json(record, failure)
        return run_id, False
    failure.unlink(missing_ok=True)
    return run_id, True


def _publish(temporary: Path, final: Path) -> None:
    """Rename a complete run folder to its final name (a directory rename is atomic)."""
    if final.exists() and not (final / "summary.json").is_file():
        shutil.rmtree(final)  # left by a writer that died before summary.json: not a result
    try:
        os.rename(temporary, final)
    except OSError:
        # Another batch on the same folder published this run first: same config, same run.
        if not (final / "summary.json").is_file():
            raise
        shutil.rmtree(temporary, ignore_errors=True)


# --- the batch ----------------------------------------------------------------------------


@dataclass
class BatchReport:
    """What one session of a batch did.

    Attributes:
        total: Points in the sweep.
        skipped: Finished before this session (not rerun).
        done: Run to completion by this session.
        failed: Raised in this session.
        failed_total: Failed runs in the folder now (this session's and earlier ones').
        not_run: Left undone (executor broken or interrupted).
        seconds: Wall time of the session.
    """

    total: int
    skipped: int = 0
    done: int = 0
    failed: int = 0
    failed_total: int = 0
    not_run: int = 0
    seconds: float = 0.0
    problem: str | None = None

    @property
    def ok(self) -> bool:
        """Whether every point of the sweep has finished."""
        return self.failed_total == 0 and self.not_run == 0


class _Progress:
    """A tqdm bar on a terminal, else a plain line every ``LOG_INTERVAL`` seconds."""

    def __init__(self, total: int, stream=None, bar: bool | None = None):
        self.stream = stream or sys.stderr
        self.total, self.done, self.failed = total, 0, 0
        self.start = self.last = time.monotonic()
        if bar is None:
            bar = bool(getattr(self.stream, "isatty", lambda: False)())
        self.bar = None
        if bar:
            from tqdm import tqdm

            self.bar = tqdm(total=total, file=self.stream, unit="run", dynamic_ncols=True)
            self._postfix()

    def _postfix(self) -> None:
        remaining = self.total - self.done - self.failed
        self.bar.set_postfix(done=self.done, failed=self.failed, remaining=remaining)

    def update(self, ok: bool) -> None:
        self.done += ok
        self.failed += not ok
        if self.bar is not None:
            self._postfix()
            self.bar.update(1)
        else:
            self.tick()

    def line(self) -> str:
        finished = self.done + self.failed
        elapsed = time.monotonic() - self.start
        remaining = self.total - finished
        eta = f"{elapsed / finished * remaining:.0f} s" if finished else "?"
        return (
            f"batch: {self.done} done, {self.failed} failed, {remaining} remaining "
            f"of {self.total}; {elapsed:.0f} s elapsed, ETA {eta}"
        )

    def tick(self, force: bool = False) -> None:
        if self.bar is not None:
            return
        now = time.monotonic()
        if force or now - self.last >= LOG_INTERVAL:
            self.last = now
            print(self.line(), file=self.stream, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
        else:
            self.tick(force=True)


def _clean(root: Path) -> None:
    """Remove what writers killed part-way left behind: temporary folders and files."""
    for folder in (root, root / RUNS, root / FAILED):
        for path in folder.glob(f"{TEMP_PREFIX}*"):
            if path.is_dir():
                shutil.rmtree(path, ignore_errors=True)
            else:
                path.unlink(missing_ok=True)


def _finished(root: Path, point: Point) -> bool:
    return (root / RUNS / point.id / "summary.json").is_file()


def _failed(root: Path, point: Point) -> bool:
    return (root / FAILED / f"{point.id}.json").is_file()


def _outcomes(
    todo: list[Point], root: Path, executor: Executor | None, window: int, heartbeat: float
) -> Iterator[tuple[Point | None, bool]]:
    """Run ``todo`` and yield each point as it ends; at most ``window`` are in flight.

    With an executor, ``(None, False)`` comes every ``heartbeat`` seconds in which no run
    ended, for the caller's progress lines and its throttled table writes.
    """
    if executor is None:
        for point in todo:
            yield point, execute_run(point.config, point.id, point.params, str(root))[1]
        return
    queue = iter(todo)
    running: dict[Future, Point] = {}

    def submit() -> None:
        for point in queue:
            running[
                executor.submit(execute_run, point.config, point.id, point.params, str(root))
            ] = point
            if len(running) >= window:
                return

    submit()
    try:
        while running:
            ended, _ = wait(running, timeout=heartbeat, return_when=FIRST_COMPLETED)
            if not ended:
                yield None, False
            for future in ended:
                point = running.pop(future)
                try:
                    ok = future.result()[1]
                except BrokenExecutor:
                    raise
                except Exception as exc:  # the worker itself died (e.g. Dask's KilledWorker)
                    _record_failure(root, point, exc)
                    ok = False
                yield point, ok
            submit()
    finally:
        for future in running:
            future.cancel()


def _record_failure(root: Path, point: Point, exc: BaseException) -> None:
    record = dict(
        id=point.id,
        parameters=_param_text(point.params),
        error=f"{type(exc).__name__}: {exc}",
        traceback="".join(traceback.format_exception(exc)),
        seconds=None,
    )
    write_json(record, root / FAILED / f"{point.id}.json")


def run_batch(
    sweep: Sweep,
    out: str | os.PathLike[str],
    executor: Executor | None = None,
    *,
    retry_failed: bool = False,
    progress: bool | None = None,
    stream=None,
    window: int | None = None,
) -> BatchReport:
    """Run every point of ``sweep`` not yet finished into the batch folder ``out``.

    Args:
        sweep: From :func:`asyncmsn.experiments.sweepfile.load_sweep`.
        out: The batch folder; created if missing, resumed if present.
        executor: Any ``concurrent.futures.Executor`` (a process pool, Dask's
            ``Client.get_executor()``); ``None`` runs the points one after the other here.
            The results are the same either way.
        retry_failed: Rerun only the runs that failed before (and nothing else).
        progress: A tqdm bar (``True``), plain lines (``False``), or a bar iff ``stream`` is a
            terminal (``None``).
        stream: Where progress goes (default stderr).
        window: Most runs submitted at once (default 256, or four per local CPU if more):
            enough to keep a cluster's workers busy, few enough that the queue stays small.

    Returns:
        What this session did; ``summary.parquet``, ``errors.parquet`` and ``manifest.json``
        are written before returning, also when interrupted.
    """
    root = Path(out)
    start, started_at = time.perf_counter(), time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    (root / RUNS).mkdir(parents=True, exist_ok=True)
    (root / FAILED).mkdir(exist_ok=True)
    _clean(root)
    finished = {point.id for point in sweep.points if _finished(root, point)}
    failed = {point.id for point in sweep.points if _failed(root, point)} - finished
    if retry_failed:
        todo = [point for point in sweep.points if point.id in failed]
    else:
        todo = [point for point in sweep.points if point.id not in finished | failed]
    report = BatchReport(total=len(sweep.points), skipped=len(finished))
    window = window or max(256, 4 * (os.cpu_count() or 1))
    bar = _Progress(len(todo), stream, progress)
    # Written now and as runs end, so that a batch killed at any moment (SIGKILL included)
    # leaves a summary whose rows are true: done rows are finished runs.
    tables = _Tables(sweep, root)
    tables.write()
    try:
        for point, ok in _outcomes(todo, root, executor, window, heartbeat=TABLES_INTERVAL):
            if point is None:
                bar.tick()
                # Rows held back by the throttle are written once it allows, runs ending or not.
                tables.write(every=TABLES_INTERVAL)
                continue
            report.done += ok
            report.failed += not ok
            bar.update(ok)
            tables.ended(point)
            tables.write(every=TABLES_INTERVAL)
    except BrokenExecutor as exc:
        report.problem = f"the executor broke ({type(exc).__name__}: {exc}); run again to resume"
    finally:
        bar.close()
        report.seconds = time.perf_counter() - start
        report.not_run = sum(
            1 for point in sweep.points if not _finished(root, point) and not _failed(root, point)
        )
        report.failed_total = tables.write()
        _write_manifest(sweep, root, report, executor, started_at, retry_failed)
    return report


# --- the batch's tables -------------------------------------------------------------------


def _scalar(value: Any) -> bool:
    return value is None or isinstance(value, bool | int | float | str)


def _swept_columns(sweep: Sweep) -> dict[str, list[Any]]:
    """Each swept key's values, one per point, as table cells.

    A key whose values are all scalars keeps them; one that takes a section for any point
    (``radio.neighbour_timeout: [1.5, {periods: 3}]``) is JSON text throughout, so that its
    column has one type.
    """
    columns = {}
    for key in sweep.keys:
        values = [point.params.get(key) for point in sweep.points]
        if not all(_scalar(value) for value in values):
            values = [json.dumps(value, sort_keys=True) for value in values]
        columns[key] = values
    return columns


class _Tables:
    """``summary.parquet`` and ``errors.parquet``, kept as rows and rewritten as runs end.

    Each row is read from its run's ``summary.json`` (or failure record) once, when the run
    ends or when the batch starts, so the parent never holds a run's tables and a rewrite
    costs one small Parquet file, not a pass over every run folder.
    """

    def __init__(self, sweep: Sweep, root: Path):
        self.sweep, self.root = sweep, root
        self.swept = _swept_columns(sweep)
        self.numbers = {point.id: number for number, point in enumerate(sweep.points)}
        self.rows = [self._row(number, point) for number, point in enumerate(sweep.points)]
        self.last = -math.inf
        self.unwritten = True

    def _row(self, number: int, point: Point) -> tuple[dict[str, Any], dict | None]:
        row: dict[str, Any] = {"id": point.id}
        row.update({key: values[number] for key, values in self.swept.items()})
        row.update(replication=point.replication, seed=point.config.seed)
        summary = self.root / RUNS / point.id / "summary.json"
        failure = self.root / FAILED / f"{point.id}.json"
        error = None
        if summary.is_file():
            row["status"] = "done"
            flat = _flatten(json.loads(summary.read_text()))
            # Headline metrics first, the rest as summary.json has them (sorted by key).
            order = [k for k in HEADLINE if k in flat] + [k for k in flat if k not in HEADLINE]
            row.update({key: flat[key] for key in order if key not in row})
        elif failure.is_file():
            row["status"] = "failed"
            error = json.loads(failure.read_text())
        else:
            row["status"] = "pending"
        return row, error

    def ended(self, point: Point) -> None:
        """Read the row of a point that has just finished or failed."""
        number = self.numbers[point.id]
        self.rows[number] = self._row(number, point)
        self.unwritten = True

    def write(self, every: float = 0.0) -> int:
        """Rewrite both tables atomically.

        Args:
            every: If positive, write only rows not yet written, and only if the tables were
                last written at least ``every`` s ago.

        Returns:
            How many points have failed.
        """
        errors = [error for _, error in self.rows if error is not None]
        now = time.monotonic()
        if every > 0 and (not self.unwritten or now - self.last < every):
            return len(errors)
        self.last, self.unwritten = now, False
        write_parquet(pd.DataFrame([row for row, _ in self.rows]), self.root / "summary.parquet")
        frame = pd.DataFrame(errors, columns=list(ERROR_COLUMNS)).astype(
            {"id": str, "parameters": str, "error": str, "traceback": str, "seconds": float}
        )
        write_parquet(frame, self.root / "errors.parquet")
        return len(errors)


def write_tables(sweep: Sweep, root: Path) -> int:
    """Write ``summary.parquet`` and ``errors.parquet`` from the run folders.

    Rows are read from each finished run's ``summary.json``, one at a time, so the parent
    never holds a run's tables.

    Returns:
        How many points have failed.
    """
    return _Tables(sweep, root).write()


def _versions() -> dict[str, str | None]:
    versions = {}
    for name in ("numpy", "scipy", "simpy", "pandas", "pyarrow", "pydantic", "dask"):
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return versions


def _write_manifest(
    sweep: Sweep,
    root: Path,
    report: BatchReport,
    executor: Executor | None,
    started_at: str,
    retry_failed: bool,
) -> None:
    """Write ``manifest.json``: the sweep, versions, and one timing entry per session."""
    path = root / "manifest.json"
    sessions = []
    if path.is_file():
        try:
            sessions = json.loads(path.read_text()).get("sessions", [])
        except (OSError, ValueError):
            sessions = []
    session = dict(
        started=started_at,
        seconds=report.seconds,
        executor=type(executor).__name__ if executor is not None else "serial",
        workers=getattr(executor, "_max_workers", None) if executor is not None else 1,
        retry_failed=retry_failed,
        **{
            k: getattr(report, k)
            for k in ("skipped", "done", "failed", "failed_total", "not_run", "problem")
        },
    )
    write_json(
        dict(
            sweep=dict(path=str(sweep.path), file=sweep.data, keys=sweep.keys),
            runs=len(sweep.points),
            replications=sweep.replications,
            asyncmsn=asyncmsn.__version__,
            git_commit=git_commit(),
            python=platform.python_version(),
            versions=_versions(),
            sessions=[*sessions, session],
        ),
        path,
    )


# --- reading a batch ----------------------------------------------------------------------


@dataclass
class Batch:
    """A batch folder opened for analysis.

    Attributes:
        path: The folder.
        summary: One row per point (``summary.parquet``).
        errors: The failed runs (``errors.parquet``).
    """

    path: Path
    summary: pd.DataFrame
    errors: pd.DataFrame
    _schemas: dict = field(default_factory=dict, repr=False)

    @property
    def runs(self) -> list[str]:
        """Ids of the finished runs, in sweep order."""
        done = self.summary[self.summary["status"] == "done"]
        return [i for i in done["id"] if (self.path / RUNS / i / "summary.json").is_file()]

    def dataset(self, name: str):
        """A lazy ``pyarrow.dataset`` over ``runs/*/<name>.parquet`` with a ``run`` column.

        Only finished runs are included; temporary folders are never read.

        Args:
            name: ``states``, ``metrics``, ``topology``, ``faults`` or ``packets``.

        Returns:
            The dataset (nothing is read until it is scanned).
        """
        import pyarrow as pa
        import pyarrow.dataset as ds
        import pyarrow.parquet as pq

        files = [self.path / RUNS / i / f"{name}.parquet" for i in self.runs]
        files = [str(f) for f in files if f.is_file()]
        if not files:
            raise FileNotFoundError(f"{self.path}: no finished run has a {name} table")
        run = pa.schema([("run", pa.string())])
        if name not in self._schemas:
            # Tables of different runs may differ where one has only nulls: unify once.
            schemas = [pq.read_schema(f) for f in files]
            unified = pa.unify_schemas(schemas, promote_options="permissive")
            self._schemas[name] = pa.unify_schemas([unified, run])
        return ds.dataset(
            files,
            schema=self._schemas[name],
            format="parquet",
            partitioning=ds.DirectoryPartitioning(run),
            partition_base_dir=str(self.path / RUNS),
        )

    def table(self, name: str, columns: list[str] | None = None, filter=None) -> pd.DataFrame:
        """One table of every finished run, as a DataFrame with a ``run`` column (the id).

        Args:
            name: As for :meth:`dataset`.
            columns: Columns to read (default all).
            filter: A ``pyarrow.dataset`` expression, e.g. ``pc.field("run") == some_id``.

        Returns:
            The rows of every run, ``run`` first.
        """
        frame = self.dataset(name).to_table(columns=columns, filter=filter).to_pandas()
        if "run" in frame:
            frame.insert(0, "run", frame.pop("run"))
        return frame


def load_batch(path: str | os.PathLike[str]) -> Batch:
    """Open a batch folder written by :func:`run_batch` (``asyncmsn batch``).

    Args:
        path: The batch folder.

    Returns:
        The summary and errors as DataFrames, and lazy access to every run's tables
        (:meth:`Batch.table`, :meth:`Batch.dataset`).

    Raises:
        FileNotFoundError: If the folder has no ``summary.parquet`` (the batch never ended
            a session: run it again).
    """
    root = Path(path)
    summary = root / "summary.parquet"
    if not summary.is_file():
        raise FileNotFoundError(f"{root}: no summary.parquet; run the batch (again) to write it")
    errors = root / "errors.parquet"
    return Batch(
        root,
        pd.read_parquet(summary),
        pd.read_parquet(errors) if errors.is_file() else pd.DataFrame(columns=ERROR_COLUMNS),
    )
