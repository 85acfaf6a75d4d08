"""Writing a results folder: every file atomically, ``summary.json`` last.

Each file is written under a temporary name in the same folder and renamed into place, so a
reader never sees a half-written table under a final name. ``summary.json`` marks a finished
run: it is removed first when a folder is reused and written only after everything else.
"""

from __future__ import annotations

import json
import math
import os
import platform
import subprocess
from collections.abc import Callable, Iterable
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING

import pandas as pd

import asyncmsn

if TYPE_CHECKING:
    from asyncmsn.result import Result

TEMP_PREFIX = ".tmp-"


def unfinished(run_dir: Path, files: Iterable[str]) -> str | None:
    """Why ``run_dir`` is not a finished run folder with ``files`` in it, or ``None`` if it is.

    Args:
        run_dir: The folder to read.
        files: The files the reader needs besides ``summary.json``, e.g. ``states.parquet``.

    Returns:
        A one-line reason naming the folder, or ``None``.
    """
    if not run_dir.is_dir():
        return f"{run_dir}: no such run folder"
    for name in files:
        if not (run_dir / name).is_file():
            return f"{run_dir}: not a run folder (no {name})"
    # summary.json is written last (write_run): without it the tables may be partial.
    if not (run_dir / "summary.json").is_file():
        return f"{run_dir}: an unfinished run (no summary.json)"
    return None


def atomic_write(path: Path, write: Callable[[Path], None]) -> None:
    """Call ``write(temporary_path)`` then rename the result to ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_name(f"{TEMP_PREFIX}{os.getpid()}-{path.name}")
    try:
        write(temporary)
        os.replace(temporary, path)
    finally:
        temporary.unlink(missing_ok=True)


def write_parquet(frame: pd.DataFrame, path: Path) -> None:
    """Write a DataFrame as Parquet atomically (no index column)."""
    atomic_write(path, lambda tmp: frame.to_parquet(tmp, index=False))


def _json_ready(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {key: _json_ready(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [_json_ready(item) for item in value]
    return value


def write_json(data: dict, path: Path) -> None:
    """Write a dict as indented JSON atomically (NaN and inf become null)."""
    text = json.dumps(_json_ready(data), indent=2, sort_keys=True) + "\n"
    atomic_write(path, lambda tmp: tmp.write_text(text))


def git_commit() -> str | None:
    """The commit of the source tree the package runs from, if it is a git checkout."""
    here = Path(asyncmsn.__file__).resolve().parent
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True, timeout=5
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() or None if out.returncode == 0 else None


def manifest(result: Result) -> dict:
    """What produced a run: config, seed, versions, commit."""
    versions = {}
    for name in ("numpy", "scipy", "simpy", "pandas", "pyarrow", "networkx", "pydantic"):
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return dict(
        asyncmsn=asyncmsn.__version__,
        git_commit=git_commit(),
        python=platform.python_version(),
        versions=versions,
        seed=result.config.seed,
        config=result.config.model_dump(mode="json"),
    )


def write_run(
    result: Result, out_dir: Path, picture: bool | Callable[[Result, Path], None] = True
) -> None:
    """Write ``result`` into ``out_dir``: Parquet tables, manifest, picture, then summary.

    Args:
        result: A finished run.
        out_dir: The results folder; created if missing, reused if present.
        picture: Also draw ``final_deployment.png``: ``True`` draws it in this process
            (matplotlib, Agg), a callable ``draw(result, path)`` draws it so (as
            :class:`asyncmsn.picture.PictureProcess` does), ``False`` leaves it out.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "summary.json").unlink(missing_ok=True)
    write_json(manifest(result), out_dir / "manifest.json")
    for name, frame in result.tables.items():
        write_parquet(frame, out_dir / f"{name}.parquet")
    if "packets" not in result.tables:
        (out_dir / "packets.parquet").unlink(missing_ok=True)
    if picture is True:
        from asyncmsn.plots import save_final_deployment

        picture = save_final_deployment
    if picture:
        atomic_write(out_dir / "final_deployment.png", lambda tmp: picture(result, tmp))
    write_json(result.summary, out_dir / "summary.json")
