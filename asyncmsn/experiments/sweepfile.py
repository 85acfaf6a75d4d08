"""Sweep files: a base scenario and the settings to vary, expanded and validated up front.

A sweep file is YAML::

    base: ../two_robots.yaml      # relative to this file, or an inline scenario mapping
    sweep:
      grid:                       # cartesian product, one axis per key
        radio.rate: [1, 2, 4]
      zip:                        # groups of keys that vary together (equal lengths)
        - radio.latency.value: [0.0, 0.1]
          radio.loss: [0.0, 0.2]
      replications: 2             # seeds per point (asyncmsn.experiments.replication_seed)

The axes are taken in the order they appear in the file (the first varies slowest), the
replication fastest. Every point is validated before anything runs, and every problem is
reported like the scenario loader does, ``FILE:LINE: dotted.key: message``: a swept value the
models reject points at its line in the sweep file, a problem of the base at the base's line.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from asyncmsn.config.loader import (
    ConfigError,
    _dotted,
    _Error,
    _from_pydantic,
    _line_of,
    _parse,
    _read,
    _render,
    _Source,
    _suggest,
)
from asyncmsn.config.models import ScenarioConfig
from asyncmsn.experiments.sweep import _set_dotted, replication_seed

__all__ = ["Point", "Sweep", "load_sweep", "run_id"]

TOP_KEYS = ("base", "sweep", "description")
SWEEP_KEYS = ("grid", "zip", "replications")


def run_id(cfg: ScenarioConfig) -> str:
    """The content hash of a validated scenario (seed included): its results folder's name.

    The hash is over canonical JSON (sorted keys, no whitespace) of the validated model, so
    two spellings of the same scenario (``latency: 0`` and ``latency: {kind: constant}``)
    share an id, and any change to any setting gives another.

    Args:
        cfg: The scenario.

    Returns:
        16 hexadecimal digits of its SHA-256.
    """
    text = json.dumps(cfg.model_dump(mode="json"), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


@dataclass(frozen=True)
class Point:
    """One run of a sweep.

    Attributes:
        id: :func:`run_id` of ``config``.
        config: The validated scenario.
        params: The swept keys' values at this point, as written in the sweep file.
        replication: Replication index (0 keeps the point's own seed).
    """

    id: str
    config: ScenarioConfig
    params: dict[str, Any]
    replication: int


@dataclass(frozen=True)
class Sweep:
    """A sweep file, expanded.

    Attributes:
        path: The sweep file.
        data: The file as parsed (for the batch manifest).
        keys: The swept dotted keys, in axis order.
        replications: Runs per point.
        points: Every run, first axis slowest, replication fastest.
    """

    path: Path
    data: dict
    keys: list[str]
    replications: int
    points: list[Point] = field(repr=False)


@dataclass
class _Axis:
    """Keys that vary together and, for each key, its values and their lines."""

    keys: list[str]
    values: list[list[Any]]
    lines: list[list[int]]

    def __len__(self) -> int:
        return len(self.values[0])


class _Problems:
    """Collects the problems of one file as ``_Error`` records."""

    def __init__(self, label: str, lines: dict):
        self.label, self.lines, self.errors = label, lines, []

    def add(self, path: tuple, message: str) -> None:
        self.errors.append(_Error(self.label, _line_of(path, self.lines), _dotted(path), message))


def load_sweep(path: str | PathLike[str]) -> Sweep:
    """Read a sweep file, expand it and validate every point.

    Args:
        path: The sweep YAML.

    Returns:
        The expanded sweep.

    Raises:
        ConfigError: With every problem found, one ``FILE:LINE: key: message`` per line,
            before anything runs.
    """
    label = str(path)
    errors: list[_Error] = []
    text = _read(path, label, errors)
    parsed, lines = _parse(text, label, errors) if text is not None else (None, {})
    if parsed is None:
        raise ConfigError(_render(errors))
    problems = _Problems(label, lines)
    problems.errors = errors
    for key in parsed:
        if key not in TOP_KEYS:
            problems.add((key,), f"unknown key {key!r}" + _suggest(key, TOP_KEYS))

    base = _base(parsed, Path(path), problems)
    axes, replications = _axes(parsed.get("sweep"), problems)
    if base is None or problems.errors:
        raise ConfigError(_render(problems.errors))
    base_data, base_lines, base_source = base
    points = _expand(base_data, base_lines, base_source, axes, replications, problems)
    if problems.errors:
        raise ConfigError(_render(problems.errors))
    keys = [key for axis in axes for key in axis.keys]
    return Sweep(Path(path), parsed, keys, replications, points)


def _base(parsed: dict, path: Path, problems: _Problems) -> tuple[dict, dict, _Source] | None:
    """The base scenario's data, the lines of its keys and where it came from."""
    value = parsed.get("base")
    if isinstance(value, dict):
        lines = {key[1:]: line for key, line in problems.lines.items() if key[:1] == ("base",)}
        return value, lines, _Source(problems.label, 0, ())
    if not isinstance(value, str) or not value.strip():
        got = "missing" if value is None else f"got {type(value).__name__}"
        problems.add(("base",), f"needs a scenario file or an inline mapping ({got})")
        return None
    file = path.parent / value
    if not file.is_file():
        problems.add(("base",), f"no such scenario file {str(file)!r}")
        return None
    base_label = str(file)
    text = _read(file, base_label, problems.errors)
    data, lines = _parse(text, base_label, problems.errors) if text is not None else (None, {})
    if data is None:
        return None
    return data, lines, _Source(base_label, 0, ())


def _axes(block: Any, problems: _Problems) -> tuple[list[_Axis], int]:
    """The axes of a ``sweep:`` block in file order, and its replications."""
    if block is None:
        block = {}
    if not isinstance(block, dict):
        problems.add(("sweep",), "needs a mapping with grid, zip and replications")
        return [], 1
    axes: list[_Axis] = []
    replications = 1
    for name, value in block.items():
        if name == "grid":
            group = _group(value, ("sweep", "grid"), problems)
            axes += [_Axis([k], [v], [n]) for k, v, n in zip(*group, strict=True)]
        elif name == "zip":
            groups = value if isinstance(value, list) else [value]
            for index, item in enumerate(groups):
                where = ("sweep", "zip", index) if isinstance(value, list) else ("sweep", "zip")
                keys, values, lines = _group(item, where, problems)
                lengths = {len(v) for v in values}
                if len(lengths) > 1:
                    sizes = ", ".join(
                        f"{k} has {len(v)}" for k, v in zip(keys, values, strict=True)
                    )
                    problems.add(where, f"zipped lists need equal lengths: {sizes}")
                elif keys:
                    axes.append(_Axis(keys, values, lines))
        elif name == "replications":
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                problems.add(("sweep", name), f"needs an integer >= 1 (got {value!r})")
            else:
                replications = value
        else:
            problems.add(("sweep", name), f"unknown key {name!r}" + _suggest(name, SWEEP_KEYS))
    seen: dict[str, int] = {}
    for axis in axes:
        for key, lines in zip(axis.keys, axis.lines, strict=True):
            if key in seen:
                problems.errors.append(
                    _Error(
                        problems.label, lines[0], key, f"swept twice (first on line {seen[key]})"
                    )
                )
            seen.setdefault(key, lines[0])
    return axes, replications


def _group(value: Any, where: tuple, problems: _Problems) -> tuple[list, list, list]:
    """Keys, value lists and value lines of one ``key: [values]`` mapping."""
    keys: list[str] = []
    values: list[list[Any]] = []
    lines: list[list[int]] = []
    if not isinstance(value, dict):
        problems.add(where, "needs a mapping of dotted keys to lists of values")
        return keys, values, lines
    for key, items in value.items():
        path = (*where, key)
        if not isinstance(key, str) or not all(part.strip() for part in key.split(".")):
            problems.add(path, f"malformed key {key!r}")
        elif not isinstance(items, list) or not items:
            problems.add(path, "needs a non-empty list of values")
        else:
            keys.append(key)
            values.append(items)
            default = problems.lines.get(path, 1)
            lines.append([problems.lines.get((*path, i), default) for i in range(len(items))])
    return keys, values, lines


def _expand(
    base: dict,
    base_lines: dict,
    base_source: _Source,
    axes: list[_Axis],
    replications: int,
    problems: _Problems,
) -> list[Point]:
    """Every point validated; problems recorded in ``problems`` (each distinct one once)."""
    default_seed = ScenarioConfig.model_fields["seed"].default
    points: list[Point] = []
    for levels in itertools.product(*(range(len(axis)) for axis in axes)):
        data = copy.deepcopy(base)
        params: dict[str, Any] = {}
        sources = [base_source]
        for axis, level in zip(axes, levels, strict=True):
            for key, values, lines in zip(axis.keys, axis.values, axis.lines, strict=True):
                line = lines[level]
                try:
                    _set_dotted(data, key, values[level])
                except ValueError as exc:
                    message = str(exc).removeprefix(f"{key}: ")
                    problems.errors.append(_Error(problems.label, line, key, message, order=1))
                    continue
                params[key] = values[level]
                path = tuple(int(p) if p.isdigit() else p for p in key.split("."))
                sources.append(_Source(problems.label, line, path, order=1))
        seed = data.get("seed", default_seed)
        for replication in range(replications):
            seeded = dict(data)
            if replication and isinstance(seed, int) and not isinstance(seed, bool) and seed >= 0:
                seeded["seed"] = replication_seed(seed, replication)
            try:
                cfg = ScenarioConfig.model_validate(seeded)
            except ValidationError as exc:
                problems.errors.extend(
                    _from_pydantic(err, base_lines, sources) for err in exc.errors()
                )
                break  # the other replications differ only in the seed
            points.append(Point(run_id(cfg), cfg, params, replication))
    first: dict[str, Point] = {}
    for point in points:
        twin = first.setdefault(point.id, point)
        if twin is not point:
            problems.add(
                ("sweep",), f"two points are the same scenario: {twin.params} and {point.params}"
            )
    return points
