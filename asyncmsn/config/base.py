"""What every config model builds on: the strict base model, the ``kind`` discriminator."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Discriminator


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


class Strict(BaseModel):
    """Base of every config section: unknown keys are rejected, docstrings describe fields."""

    model_config = ConfigDict(extra="forbid", use_attribute_docstrings=True, frozen=True)
