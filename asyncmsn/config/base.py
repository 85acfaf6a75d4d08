"""What every config model builds on: the strict base model, the ``kind`` discriminator."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, Discriminator, TypeAdapter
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

    Validators are built on first use (``defer_build``): a run validates one
    ``ScenarioConfig``, whose validator holds its sections', so building each section's own
    at import would be wasted start-up. Field descriptions come from the attribute docstrings
    on demand (``field_docs``) rather than pydantic's ``use_attribute_docstrings``, which
    parses every class's source at import for text only the documentation reads.
    """

    model_config = ConfigDict(extra="forbid", frozen=True, defer_build=True)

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


class StrictAdapter:
    """``TypeAdapter(annotation).validate_python`` with numbers as strict as the models'.

    Built on first use, as the models are (``defer_build``): the models it holds are then
    generated inline, without their own ``__pydantic_on_complete__``, so its whole schema is
    made strict here.

    Args:
        annotation: The type to validate, e.g. an ``Annotated`` union of models.
    """

    def __init__(self, annotation: Any):
        self.annotation = annotation
        self._validator: SchemaValidator | None = None

    def validate_python(self, value: Any) -> Any:
        """Validate ``value`` (raises ``pydantic.ValidationError``)."""
        if self._validator is None:
            schema = TypeAdapter(self.annotation).core_schema
            _strict_numbers(schema)
            self._validator = SchemaValidator(schema)
        return self._validator.validate_python(value)


def field_docs(model: type[BaseModel]) -> dict[str, str]:
    """Each field's attribute docstring (the string literal under it), inherited ones included.

    The text pydantic's ``use_attribute_docstrings`` would make the field's ``description``:
    the unit and default of every config key, for the configuration reference.

    Args:
        model: A config model.

    Returns:
        Field name to cleaned docstring, for the fields that have one.
    """
    # pydantic's own extraction, the one use_attribute_docstrings runs (by source, not frames).
    from pydantic._internal._docs_extraction import extract_docstrings_from_cls

    docs: dict[str, str] = {}
    for klass in reversed(model.__mro__):
        if issubclass(klass, BaseModel) and klass is not BaseModel:
            docs.update(extract_docstrings_from_cls(klass, use_inspect=True))
    return {name: docs[name] for name in model.model_fields if name in docs}
