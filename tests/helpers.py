"""Small builders shared by the tests."""

from asyncmsn.config.models import ScenarioConfig


def scenario(**sections) -> ScenarioConfig:
    """A validated scenario from nested dicts, e.g. ``scenario(radio={"rate": 10})``."""
    return ScenarioConfig.model_validate(sections)


def explicit(positions, **sections) -> ScenarioConfig:
    """A scenario with robots at ``positions``."""
    robots = dict(sections.pop("robots", {}))
    robots.update(count=len(positions), placement={"kind": "explicit", "positions": positions})
    return scenario(robots=robots, **sections)
