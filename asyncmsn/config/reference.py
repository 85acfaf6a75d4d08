"""The configuration reference, rendered as Markdown from the pydantic models themselves.

Every key of a scenario file appears once, under the dotted path a user writes, with its
type, default, constraints and the field's attribute docstring (which states the unit). The
documentation site inserts this text into ``docs/configuration.md`` at build time
(``docs/hooks.py``), so the reference cannot drift from the code.
``python -m asyncmsn.config.reference`` prints it.
"""

from __future__ import annotations

import enum
import types
import typing
from collections.abc import Iterator
from dataclasses import dataclass, field

import annotated_types as at
from pydantic import BaseModel
from pydantic.fields import FieldInfo
from pydantic_core import PydanticUndefined

from asyncmsn.config.base import field_docs
from asyncmsn.config.models import ScenarioConfig

_BOUNDS = ((at.Gt, "gt", ">"), (at.Ge, "ge", "≥"), (at.Lt, "lt", "<"), (at.Le, "le", "≤"))


@dataclass(frozen=True)
class Section:
    """One model as it appears in a scenario file.

    Args:
        path: Dotted key of the model in a file, e.g. ``radio.loss`` (``""`` for the top
            level; ``N`` stands for a list index).
        model: The pydantic model found there.
        variant: ``kind`` value selecting this model among alternatives, else ``None``.
        also: Other paths where the same model is accepted (e.g. ``radio.loss.N``, the
            items of a list of loss models), documented once here.
    """

    path: str
    model: type[BaseModel]
    variant: str | None = None
    also: list[str] = field(default_factory=list)


def _strip(annotation):
    """The annotation without ``Annotated`` wrappers."""
    while typing.get_origin(annotation) is typing.Annotated:
        annotation = typing.get_args(annotation)[0]
    return annotation


def _alternatives(annotation) -> list:
    """The members of a union (the annotation itself when it is not one)."""
    annotation = _strip(annotation)
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        return [alt for arg in typing.get_args(annotation) for alt in _alternatives(arg)]
    return [annotation]


def _is_model(annotation) -> bool:
    return isinstance(annotation, type) and issubclass(annotation, BaseModel)


def _nested(annotation) -> Iterator[tuple[str, type[BaseModel]]]:
    """Models reachable from a field's annotation, with the path suffix they sit at."""
    for alt in _alternatives(annotation):
        origin = typing.get_origin(alt)
        if _is_model(alt):
            yield "", alt
        elif origin is list:
            for suffix, model in _nested(typing.get_args(alt)[0]):
                yield ".N" + suffix, model
        elif origin is dict:
            for suffix, model in _nested(typing.get_args(alt)[1]):
                yield ".KEY" + suffix, model


def _variant(model: type[BaseModel]) -> str | None:
    """The ``kind`` literal that selects ``model``, if it has one."""
    field = model.model_fields.get("kind")
    if field is None:
        return None
    values = typing.get_args(_strip(field.annotation))
    return str(values[0]) if values else None


def sections(root: type[BaseModel] = ScenarioConfig) -> list[Section]:
    """Every model reachable from ``root``, depth first, each once, at the first path it occurs.

    Args:
        root: Top-level model. Default ``ScenarioConfig``.

    Returns:
        One ``Section`` per (path, model) pair, the root first.
    """
    found: dict[type[BaseModel], Section] = {}

    def visit(path: str, model: type[BaseModel], several: bool) -> None:
        if model in found:
            if path != found[model].path:
                found[model].also.append(path)
            return
        found[model] = Section(path, model, _variant(model) if several else None)
        for name, info in model.model_fields.items():
            reachable = list(_nested(info.annotation))
            for suffix, sub in reachable:
                visit(f"{path}.{name}{suffix}".lstrip("."), sub, len(reachable) > 1)

    visit("", root, False)
    return list(found.values())


def type_name(annotation) -> str:
    """A short, YAML-minded name of a field's type (``float``, ``[float, float]``, ...).

    Args:
        annotation: A field's type annotation.

    Returns:
        The name, in Markdown-free text.
    """
    annotation = _strip(annotation)
    origin = typing.get_origin(annotation)
    if origin in (typing.Union, types.UnionType):
        return " | ".join(dict.fromkeys(type_name(a) for a in typing.get_args(annotation)))
    if origin is typing.Literal:
        return " | ".join(str(v) for v in typing.get_args(annotation))
    if origin is list:
        return f"list[{type_name(typing.get_args(annotation)[0])}]"
    if origin is dict:
        key, value = typing.get_args(annotation)
        return f"map[{type_name(key)}, {type_name(value)}]"
    if origin is tuple:
        args = typing.get_args(annotation)
        if len(args) == 2 and args[1] is Ellipsis:
            return f"list[{type_name(args[0])}]"
        return "[" + ", ".join(type_name(a) for a in args) + "]"
    if annotation is type(None):
        return "null"
    if _is_model(annotation):
        return f"{{kind: {_variant(annotation)}}}" if _variant(annotation) else "mapping"
    if isinstance(annotation, type) and issubclass(annotation, enum.Enum):
        return " | ".join(str(m.value) for m in annotation)
    return getattr(annotation, "__name__", str(annotation))


def _yaml(value) -> str:
    """A default as it would be written in YAML."""
    if isinstance(value, BaseModel):
        return "(see below)"
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, enum.Enum):
        return str(value.value)
    if isinstance(value, tuple | list):
        return "[" + ", ".join(_yaml(v) for v in value) + "]"
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def default_text(field: FieldInfo) -> str:
    """The field's default in YAML terms, or ``required``.

    Args:
        field: A pydantic field.

    Returns:
        The rendered default.
    """
    if field.default_factory is not None:
        return _yaml(field.default_factory())
    if field.default is PydanticUndefined:
        return "required"
    return _yaml(field.default)


def constraints_text(field: FieldInfo) -> str:
    """The field's numeric bounds and length limits, e.g. ``> 0, ≤ 1``.

    Args:
        field: A pydantic field.

    Returns:
        The constraints separated by commas, ``""`` if none.
    """
    parts = []
    for item in field.metadata:
        for kind, attr, sign in _BOUNDS:
            if isinstance(item, kind):
                parts.append(f"{sign} {_yaml(getattr(item, attr))}")
        if isinstance(item, at.MinLen):
            parts.append(f"at least {item.min_length} items")
        if isinstance(item, at.MaxLen):
            parts.append(f"at most {item.max_length} items")
        if getattr(item, "allow_inf_nan", None) is False:
            parts.append("finite")
    return ", ".join(parts)


def _cell(text: str) -> str:
    """Text made safe for one cell of a Markdown table."""
    return " ".join(text.split()).replace("|", "\\|")


def render(root: type[BaseModel] = ScenarioConfig) -> str:
    """The whole reference as Markdown: one heading and table per section.

    Args:
        root: Top-level model. Default ``ScenarioConfig``.

    Returns:
        Markdown text.
    """
    out = []
    for section in sections(root):
        title = f"`{section.path}`" if section.path else "Top level"
        if section.variant is not None:
            title += f" — `kind: {section.variant}`"
        doc = (section.model.__doc__ or "").strip().split("\n\n")[0]
        out += [f"### {title}", "", " ".join(doc.split()), ""]
        if section.also:
            out += ["Also accepted at " + ", ".join(f"`{p}`" for p in section.also) + ".", ""]
        out += ["| key | type | default | constraints | description |", "|---|---|---|---|---|"]
        docs = field_docs(section.model)
        for name, info in section.model.model_fields.items():
            key = f"{section.path}.{name}".lstrip(".")
            cells = [
                f"`{key}`",
                f"`{_cell(type_name(info.annotation))}`",
                f"`{_cell(default_text(info))}`",
                _cell(constraints_text(info)),
                _cell(docs.get(name, "")),
            ]
            out.append("| " + " | ".join(cells) + " |")
        out.append("")
    return "\n".join(out)


if __name__ == "__main__":
    print(render())
