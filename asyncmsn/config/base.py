"""What every config model builds on: the strict base model, the ``kind`` discriminator."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, Discriminator
from pydantic_core import PydanticCustomError, SchemaValidator


def kind_or(default: str):
    """Discriminator reading ``kind``, with ``default`` when the mapping leaves it out."""

    def kind(value) -> str:
        if isinstance(value, dict):
            return value.get("kind", default)
        return getattr(value, "kind", default)

    return Discriminator(kind)


class FieldError(ValueError):
    """A check of a whole model that blames one of its fields, so errors point at its line.

    Args:
        loc: Path of the blamed field relative to the model, e.g. ``("faults", 0, "robots")``.
        message: What is wrong.
    """

    def __init__(self, loc: tuple[str | int, ...], message: str):
        super().__init__(message)
        self.loc = tuple(loc)


def _number_only(kind: str):
    """A before-validator refusing booleans and strings where a ``kind`` is expected."""
    message = (
        "Input should be a valid integer" if kind == "int" else "Input should be a valid number"
    )

    def check(value: Any) -> Any:
        if isinstance(value, bool | str | bytes):
            raise PydanticCustomError(f"{kind}_type", message)
        return value

    return check


def _strict_numbers(schema: Any) -> None:
    """Make every ``int`` and ``float`` core schema below ``schema`` refuse bools and strings.

    ``rate: true`` would otherwise be 1 Hz and ``duration: "5"`` five seconds. Each number's
    schema is wrapped, in place, in a before-validator; the rest stays lax (a YAML list is a
    fine tuple), which pydantic's model-wide ``strict`` would not allow, and a number schema's
    own ``strict`` flag is overridden by the enclosing model's lax mode.
    """
    stack, seen = [schema], set()
    while stack:
        node = stack.pop()
        if isinstance(node, dict):
            if id(node) in seen:
                continue
            seen.add(id(node))
            kind = node.get("type")
            if kind in ("int", "float"):
                inner = dict(node)
                node.clear()
                node.update(
                    type="function-before",
                    function={"type": "no-info", "function": _number_only(kind)},
                    schema=inner,
                )
                seen.add(id(inner))
                continue
            stack.extend(node.values())
        elif isinstance(node, list | tuple):
            stack.extend(node)


class Strict(BaseModel):
    """Base of every config section: unknown keys are rejected, docstrings describe fields.

    Numbers are strict (see ``_strict_numbers``): a boolean or a string where a number is
    expected is an error, not a silent conversion; an int is a fine float.
    """

    model_config = ConfigDict(extra="forbid", use_attribute_docstrings=True, frozen=True)

    @classmethod
    def __pydantic_on_complete__(cls) -> None:
        # Called whenever pydantic completes the class's schema, a deferred rebuild included.
        super().__pydantic_on_complete__()
        _strict_numbers(cls.__pydantic_core_schema__)
        # pydantic-core reuses a complete model's own validator for its schema (and nested
        # models' validators, already rebuilt); mark it incomplete while building the new one.
        cls.__pydantic_complete__ = False
        try:
            cls.__pydantic_validator__ = SchemaValidator(cls.__pydantic_core_schema__)
        finally:
            cls.__pydantic_complete__ = True
