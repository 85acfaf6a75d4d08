"""Scenario configuration: pydantic models and the YAML loader with file:line errors."""

from asyncmsn.config.models import ScenarioConfig

__all__ = ["ScenarioConfig"]
