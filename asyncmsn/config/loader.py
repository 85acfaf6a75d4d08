"""Load a scenario from YAML, apply ``--set``/``--seed`` overrides and validate it.

Every problem is reported as one line ``FILE:LINE: dotted.key: message`` so that editors and
terminals can jump to it, and all problems of a file are reported together. Line numbers come
from the composed YAML node tree; pydantic error locations are mapped back onto it.
"""

from __future__ import annotations

import difflib
import json
import re
import types
import typing
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from importlib import resources
from os import PathLike
from typing import Any, Literal, Union

import yaml
from pydantic import BaseModel, Discriminator, Tag, ValidationError

from asyncmsn.config.models import ScenarioConfig

__all__ = [
    "DEFAULT_LABEL",
    "MAX_ALIAS_EXPANSION",
    "ConfigError",
    "dump_config",
    "load_config",
    "parse_value",
    "top_level_keys",
]

DEFAULT_LABEL = "<default>"
"""What ``FILE`` is in messages about the embedded default scenario."""

_Path = tuple[str | int, ...]


class ConfigError(Exception):
    """A scenario could not be loaded; ``lines`` holds one ``FILE:LINE: key: message`` each."""

    def __init__(self, lines: Sequence[str]):
        self.lines: list[str] = list(lines)
        super().__init__("\n".join(self.lines))

    def __str__(self) -> str:
        return "\n".join(self.lines)

    def __reduce__(self):
        # The default reduce would call ``ConfigError(joined_text)`` and split it into chars.
        return (type(self), (self.lines,))


def load_config(
    path: str | PathLike[str] | None = None,
    overrides: Iterable[str] = (),
    seed: int | None = None,
) -> ScenarioConfig:
    """Read, override and validate a scenario.

    Args:
        path: YAML file to read; ``None`` reads the embedded default scenario.
        overrides: ``dotted.key=value`` strings (``--set``), applied in order on top of the
            file; each value is parsed as a YAML scalar or flow value.
        seed: If given (``--seed``), replaces ``seed`` after the overrides.

    Returns:
        The validated scenario.

    Raises:
        ConfigError: With every problem found, one ``FILE:LINE: key: message`` per line.
    """
    label = DEFAULT_LABEL if path is None else str(path)
    errors: list[_Error] = []

    parsed: dict | None = None
    lines: dict[_Path, int] = {}
    text = _read(path, label, errors)
    if text is not None:
        empty = f"{_EMPTY}; run without CONFIG for the embedded default scenario"
        parsed, lines = _parse(text, label, errors, empty)
    # Overrides are still checked when the file is unusable, so all mistakes show at once.
    data = parsed if parsed is not None else {}

    if isinstance(overrides, str):
        overrides = [overrides]  # a lone string would otherwise be applied character by character
    sources = [_Source(label, 0, ())]
    for position, override in enumerate(overrides, start=1):
        sources.append(_apply_override(data, override, position, errors))
    if seed is not None:
        data["seed"] = seed
        sources.append(_Source("--seed", 1, ("seed",), order=len(sources)))

    # Duplicate keys and malformed overrides leave usable data, so validation still runs and
    # reports the rest; an unreadable or unparsable file does not.
    cfg = None
    if parsed is not None:
        try:
            cfg = ScenarioConfig.model_validate(data)
        except ValidationError as exc:
            errors.extend(_from_pydantic(err, lines, sources) for err in exc.errors())
    if errors or cfg is None:
        raise ConfigError(_render(errors))
    return cfg


def top_level_keys(path: str | PathLike[str]) -> set[str]:
    """The keys at the top of a YAML file (empty if unreadable), e.g. to tell sweeps apart.

    Args:
        path: The file.

    Returns:
        Its top-level keys; an empty set if it cannot be read or parsed as a mapping.
    """
    text = _read(path, str(path), [])
    parsed = _parse(text, str(path), [])[0] if text is not None else None
    return {str(key) for key in parsed} if parsed else set()


def dump_config(cfg: ScenarioConfig) -> dict[str, Any]:
    """Return the scenario as plain JSON-compatible data, e.g. for a run manifest."""
    return cfg.model_dump(mode="json")


# --- error records ------------------------------------------------------------------------


@dataclass(frozen=True)
class _Error:
    file: str
    line: int
    key: str
    message: str
    order: int = 0
    """Sort rank of ``file``: the scenario file first, then overrides in the order given."""

    def render(self) -> str:
        return f"{self.file}:{self.line}: {self.key}: {self.message}"


@dataclass(frozen=True)
class _Source:
    """Where part of the data came from: the file (order 0) or one override."""

    file: str
    line: int
    path: _Path
    order: int = 0


def _render(errors: list[_Error]) -> list[str]:
    # Pydantic reports in model-field order; users read files top to bottom.
    ordered = sorted(errors, key=lambda e: (e.order, e.line))
    return list(dict.fromkeys(e.render() for e in ordered))


def _dotted(path: _Path) -> str:
    return ".".join(str(p) for p in path) if path else "<root>"


# --- reading and parsing ------------------------------------------------------------------


def _read(path: str | PathLike[str] | None, label: str, errors: list[_Error]) -> str | None:
    try:
        if path is None:
            return (resources.files("asyncmsn") / "scenarios" / "default.yaml").read_text("utf-8")
        with open(path, encoding="utf-8") as fh:
            return fh.read()
    except (OSError, UnicodeDecodeError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        errors.append(_Error(label, 1, "<file>", f"cannot read: {reason}"))
        return None


MAX_ALIAS_EXPANSION = 100_000
"""Most nodes that aliases (``*name``) may add to a file once expanded.

A few hundred bytes of nested aliases ("billion laughs") expand to billions of nodes; real
scenarios reuse a block a handful of times. Nodes written out in the file do not count."""

_EMPTY = "the file is empty (no settings)"


class _Loader(yaml.SafeLoader):
    """PyYAML's safe loader reading floats as YAML 1.2 does.

    YAML 1.1 (PyYAML) reads ``1e-3`` and ``2E6`` as strings, since its float needs a dot; with
    numbers checked strictly a user's ``rate: 1e3`` would then be refused as text.
    """


_Loader.yaml_implicit_resolvers = {
    key: [(tag, regexp) for tag, regexp in resolvers if tag != "tag:yaml.org,2002:float"]
    for key, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
        |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
        |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
        |[-+]?[0-9][0-9_]*(?::[0-5]?[0-9])+\.[0-9_]*
        |[-+]?\.(?:inf|Inf|INF)
        |\.(?:nan|NaN|NAN))$""",
        re.X,
    ),
    list("-+0123456789."),
)


def parse_value(text: str) -> Any:
    """Parse one ``--set`` value as the scenario files are parsed (YAML, 1.2 floats).

    Args:
        text: The text after ``=``.

    Returns:
        The value.

    Raises:
        yaml.YAMLError: If it is not YAML.
    """
    return yaml.load(text, Loader=_Loader)  # a SafeLoader subclass: safe


def _alias_expansion(root: yaml.Node) -> int:
    """How many nodes aliases add once the document is expanded (each node counted per use).

    Computed on the composed node graph, where an alias is the same node object again, with
    one pass per distinct node: a billion laughs costs microseconds, not memory.
    """
    expanded: dict[int, int] = {}
    distinct = 0

    def size(node: yaml.Node, active: set[int]) -> int:
        nonlocal distinct
        key = id(node)
        if key in expanded:
            return expanded[key]
        if key in active:  # a recursive alias; _index reports nothing for it either
            return 0
        active.add(key)
        distinct += 1
        total = 1
        if isinstance(node, yaml.MappingNode):
            total += sum(size(k, active) + size(v, active) for k, v in node.value)
        elif isinstance(node, yaml.SequenceNode):
            total += sum(size(item, active) for item in node.value)
        active.discard(key)
        expanded[key] = total
        return total

    return size(root, set()) - distinct


def _parse(
    text: str, label: str, errors: list[_Error], empty: str = _EMPTY
) -> tuple[dict | None, dict[_Path, int]]:
    """Return the file's data and the line of every key path in it.

    The data is ``None`` (with a problem recorded in ``errors``) for a file that is empty,
    is not YAML, expands its aliases beyond ``MAX_ALIAS_EXPANSION`` nodes, or whose top level
    is not a mapping. ``empty`` is the message for an empty file.
    """
    loader = _Loader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            errors.append(_Error(label, 1, "<root>", empty))
            return None, {}
        added = _alias_expansion(node)
        if added > MAX_ALIAS_EXPANSION:
            message = (
                f"aliases expand the file by {added:,} nodes, more than the "
                f"{MAX_ALIAS_EXPANSION:,} allowed; write the repeated settings out"
            )
            errors.append(_Error(label, 1, "<yaml>", message))
            return None, {}
        data = loader.construct_document(node)
    except RecursionError:
        errors.append(_Error(label, 1, "<yaml>", "nested too deeply"))
        return None, {}
    except yaml.MarkedYAMLError as exc:
        errors.append(_Error(label, _yaml_line(exc), "<yaml>", _yaml_message(exc)))
        return None, {}
    except yaml.YAMLError as exc:
        line = 1
        if isinstance(exc, yaml.reader.ReaderError):
            line = text.count("\n", 0, exc.position) + 1
        errors.append(_Error(label, line, "<yaml>", str(exc).replace("\n", " ")))
        return None, {}
    finally:
        loader.dispose()

    if data is None:  # ``---`` or ``~`` alone: no settings either
        errors.append(_Error(label, 1, "<root>", empty))
        return None, {}
    if not isinstance(data, dict):
        kind = type(data).__name__
        errors.append(_Error(label, 1, "<root>", f"top level must be a mapping, got {kind}"))
        return None, {}
    lines: dict[_Path, int] = {(): 1}
    _index(node, (), lines, label, errors, set())
    return data, lines


def _yaml_line(exc: yaml.MarkedYAMLError) -> int:
    mark = exc.problem_mark or exc.context_mark
    return mark.line + 1 if mark is not None else 1


def _yaml_message(exc: yaml.MarkedYAMLError) -> str:
    message = exc.problem or exc.context or "invalid YAML"
    if exc.problem and exc.context:
        where = f" on line {exc.context_mark.line + 1}" if exc.context_mark else ""
        message = f"{message} ({exc.context}{where})"
    return message


_MERGE_TAG = "tag:yaml.org,2002:merge"


def _index(
    node: yaml.Node,
    path: _Path,
    lines: dict[_Path, int],
    label: str,
    errors: list[_Error],
    active: set[int],
) -> None:
    """Record the 1-based line of each key (or sequence item) below ``node`` in ``lines``."""
    # An anchor may refer to a node that contains it; stop instead of recursing forever.
    if id(node) in active:
        return
    active.add(id(node))
    if isinstance(node, yaml.MappingNode):
        merges = []
        seen: dict[str, int] = {}
        for key_node, value_node in node.value:
            if key_node.tag == _MERGE_TAG:
                merges.append(value_node)
                continue
            if not isinstance(key_node, yaml.ScalarNode):
                continue
            key, line = key_node.value, key_node.start_mark.line + 1
            if key in seen:
                message = f"duplicate key (first on line {seen[key]})"
                errors.append(_Error(label, line, _dotted((*path, key)), message))
            seen[key] = line
            lines[(*path, key)] = line
            _index(value_node, (*path, key), lines, label, errors, active)
        # Keys written in the mapping win over merged ones, whatever their order.
        for merged in merges:
            for source in merged.value if isinstance(merged, yaml.SequenceNode) else [merged]:
                if isinstance(source, yaml.MappingNode):
                    found: dict[_Path, int] = {}
                    _index(source, path, found, label, [], active)
                    for sub, line in found.items():
                        lines.setdefault(sub, line)
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            lines[(*path, i)] = item.start_mark.line + 1
            _index(item, (*path, i), lines, label, errors, active)
    active.discard(id(node))


# --- overrides ----------------------------------------------------------------------------


def _apply_override(data: dict, override: str, position: int, errors: list[_Error]) -> _Source:
    """Apply one ``dotted.key=value`` to ``data`` in place; record a problem in ``errors``."""
    key_text, sep, value_text = override.partition("=")
    key_text = key_text.strip()
    keys = key_text.split(".")
    path: _Path = tuple(int(k) if k.isdigit() else k for k in keys)
    source = _Source("--set", position, path, order=position)

    def fail(message: str, key: str = key_text or "<set>") -> _Source:
        errors.append(_Error("--set", position, key, message, order=position))
        return source

    if not sep:
        return fail(f"expected KEY=VALUE, got {override!r}")
    if not all(k.strip() for k in keys):
        return fail(f"malformed key {key_text!r}")
    try:
        value = parse_value(value_text)
    except yaml.YAMLError as exc:
        problem = getattr(exc, "problem", None) or str(exc).replace("\n", " ")
        return fail(f"cannot parse value {value_text!r}: {problem}")

    node: Any = data
    for depth, key in enumerate(path[:-1]):
        if isinstance(node, dict):
            if node.get(key) is None and isinstance(path[depth + 1], int):
                # A list the file leaves out has no items to set a key of.
                inside = _dotted(path[: depth + 1])
                return fail(
                    f"{inside} is an empty list; no item {path[depth + 1]} (set the whole list, "
                    f"e.g. --set '{inside}=[...]')"
                )
            # An empty section (``radio:`` with nothing under it) loads as None.
            if node.get(key) is None:
                node[key] = {}
            node = node[key]
        elif isinstance(key, int) and key < len(node):
            node = node[key]
        else:
            return fail(f"{_dotted(path[:depth])} is a list of {len(node)}; no item {key!r}")
        if not isinstance(node, dict | list):
            inside = _dotted(path[: depth + 1])
            return fail(f"cannot set a key inside {inside}: it is {_describe(node)}")
    last = path[-1]
    if isinstance(node, dict):
        node[last] = value
    elif isinstance(last, int) and last < len(node):
        node[last] = value
    else:
        return fail(f"no item {last!r} in a list of {len(node)}")
    return source


def _describe(value: Any) -> str:
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, int | float):
        return "a number"
    if isinstance(value, str):
        return "a string"
    return f"a {type(value).__name__}"


# --- pydantic errors ----------------------------------------------------------------------


def _from_pydantic(err: Any, lines: dict[_Path, int], sources: list[_Source]) -> _Error:
    """Turn one pydantic error into a located ``_Error``."""
    walk = _walk(err["loc"])
    path = walk.path
    blamed = getattr(err.get("ctx", {}).get("error"), "loc", None)
    if blamed:  # a model-level check naming the field at fault (models.FieldError)
        path = (*path, *blamed)
    kind = err["type"]
    message = err["msg"].removeprefix("Value error, ")

    if kind == "extra_forbidden":
        message = f"unknown key {path[-1]!r}" + _suggest(path[-1], _fields(walk.parent))
    elif kind in ("union_tag_invalid", "union_tag_not_found"):
        tags = list(_tags(walk.annotation))
        expected = ", ".join(repr(t) for t in tags)
        if kind == "union_tag_invalid":
            tag = err["ctx"]["tag"]
            path = (*path, "kind")
            message = f"unknown kind {tag!r}; expected one of {expected}" + _suggest(tag, tags)
        else:
            message = f"missing 'kind'; expected one of {expected}"
    elif kind == "literal_error":
        message += _got(err.get("input")) + _suggest(err.get("input"), _literals(walk.annotation))
    elif kind != "missing":
        message += _got(err.get("input"))

    source = _source_of(path, lines, sources)
    if source.order:
        return _Error(source.file, source.line, _dotted(path), message, source.order)
    return _Error(source.file, _line_of(path, lines), _dotted(path), message)


def _got(value: Any) -> str:
    """Describe a short offending input; containers and long values would drown the message."""
    if isinstance(value, dict):
        return ""
    text = json.dumps(value, default=str)
    return f" (got {text})" if len(text) <= 40 else ""


def _suggest(word: Any, candidates: Iterable[str]) -> str:
    if not isinstance(word, str):
        return ""
    close = difflib.get_close_matches(word, list(candidates), n=1, cutoff=0.6)
    return f"; did you mean {close[0]!r}?" if close else ""


def _deepest(path: _Path, lines: dict[_Path, int]) -> int:
    """Length of the longest prefix of ``path`` that the file contains."""
    return next(d for d in range(len(path), -1, -1) if d == 0 or path[:d] in lines)


def _line_of(path: _Path, lines: dict[_Path, int]) -> int:
    return lines.get(path[: _deepest(path, lines)], 1)


def _common(a: _Path, b: _Path) -> int:
    n = 0
    for x, y in zip(a, b, strict=False):
        if x != y:
            break
        n += 1
    return n


def _source_of(path: _Path, lines: dict[_Path, int], sources: list[_Source]) -> _Source:
    """Pick which input an error at ``path`` is about.

    The last override whose key encloses ``path`` replaced everything below it, so it wins
    outright. Otherwise the source sharing the deepest part of ``path`` wins (the file counts
    the deepest prefix it contains); overrides win ties since they were applied last.
    """
    for source in reversed(sources[1:]):
        if path[: len(source.path)] == source.path:
            return source
    best, depth = sources[0], _deepest(path, lines)
    for source in sources[1:]:
        shared = _common(path, source.path)
        if shared and shared >= depth:
            best, depth = source, shared
    return best


# --- walking the models along an error location -------------------------------------------


@dataclass
class _Walk:
    path: _Path
    """The location with pydantic's discriminator tags removed."""
    annotation: Any
    """The type expected at ``path`` (``None`` if unknown)."""
    parent: Any
    """The type expected at ``path[:-1]``."""


def _walk(loc: Sequence[str | int]) -> _Walk:
    """Follow ``loc`` through the model annotations, dropping discriminator tags.

    Pydantic inserts the chosen member's tag into ``loc`` for discriminated unions (e.g.
    ``robots.placement.uniform.box``); a tag is recognised as such only where the annotation is
    a union whose members declare that ``kind``, so a real field that happens to share a tag's
    name is never dropped.
    """
    path: list[str | int] = []
    annotation: Any = ScenarioConfig
    parent: Any = None
    for item in loc:
        tags = _tags(annotation)
        if isinstance(item, str) and item in tags and (len(tags) > 1 or _tagged(annotation)):
            annotation = tags[item]
            continue
        parent = annotation
        annotation = _step(annotation, item)
        path.append(item)
    return _Walk(tuple(path), annotation, parent)


def _step(annotation: Any, item: str | int) -> Any:
    if isinstance(item, str):
        for model in _models(annotation):
            field = model.model_fields.get(item)
            if field is not None:
                return field.annotation
        return None
    origin, args = typing.get_origin(annotation), typing.get_args(annotation)
    if origin is list and args:
        return args[0]
    if origin is tuple and args:
        return args[0] if args[-1] is Ellipsis else args[item] if item < len(args) else None
    return None


def _tagged(annotation: Any) -> bool:
    """Whether ``annotation`` is a discriminated union (pydantic puts the tag in ``loc``)."""
    while typing.get_origin(annotation) is typing.Annotated:
        if any(isinstance(meta, Discriminator) for meta in annotation.__metadata__):
            return True
        annotation = typing.get_args(annotation)[0]
    return False


def _unwrap(annotation: Any) -> Any:
    while typing.get_origin(annotation) is typing.Annotated:
        annotation = typing.get_args(annotation)[0]
    return annotation


def _members(annotation: Any) -> tuple[Any, ...]:
    annotation = _unwrap(annotation)
    if typing.get_origin(annotation) in (Union, types.UnionType):
        return tuple(_unwrap(member) for member in typing.get_args(annotation))
    return (annotation,)


def _models(annotation: Any) -> list[type[BaseModel]]:
    return [m for m in _members(annotation) if isinstance(m, type) and issubclass(m, BaseModel)]


def _tags(annotation: Any) -> dict[str, Any]:
    """Map each tag of a union to its member: the member's ``Tag``, else its model's ``kind``."""
    annotation = _unwrap(annotation)
    members = typing.get_args(annotation)
    if typing.get_origin(annotation) not in (Union, types.UnionType):
        members = (annotation,)
    tags = {}
    for member in members:
        tag, member = _tag_of(member), _unwrap(member)
        if tag is None and isinstance(member, type) and issubclass(member, BaseModel):
            field = member.model_fields.get("kind")
            if field is not None and isinstance(field.default, str):
                tag = field.default
        if tag is not None:
            tags[tag] = member
    return tags


def _tag_of(annotation: Any) -> str | None:
    while typing.get_origin(annotation) is typing.Annotated:
        for meta in annotation.__metadata__:
            if isinstance(meta, Tag):
                return meta.tag
        annotation = typing.get_args(annotation)[0]
    return None


def _fields(annotation: Any) -> list[str]:
    return [name for model in _models(annotation) for name in model.model_fields]


def _literals(annotation: Any) -> list[str]:
    return [
        value
        for member in _members(annotation)
        if typing.get_origin(member) is Literal
        for value in typing.get_args(member)
        if isinstance(value, str)
    ]
