"""Scenario configuration: pydantic models and the YAML loader with file:line errors."""

from asyncmsn.config.loader import ConfigError, dump_config, load_config, validate_data
from asyncmsn.config.models import ScenarioConfig

__all__ = ["ConfigError", "ScenarioConfig", "dump_config", "load_config", "validate_data"]
