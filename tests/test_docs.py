"""The documentation: README's size and links, the site's pages, the generated reference."""

import re
import typing
from pathlib import Path

import pytest
import yaml
from pydantic import BaseModel

from asyncmsn.config import reference
from asyncmsn.config.models import ScenarioConfig
from asyncmsn.config.radio_models import ShadowingLossConfig
from asyncmsn.config.world_models import DiscObstacle

ROOT = Path(__file__).resolve().parents[1]
LINK = re.compile(r"\]\(([^)\s]+)\)")


def _all_models(model: type[BaseModel], seen: set) -> set:
    """Every model reachable from ``model``, found independently of ``reference.sections``."""
    if model in seen:
        return seen
    seen.add(model)
    for field in model.model_fields.values():
        stack = [field.annotation]
        while stack:
            item = stack.pop()
            if isinstance(item, type) and issubclass(item, BaseModel):
                _all_models(item, seen)
            stack.extend(a for a in typing.get_args(item) if a is not Ellipsis)
    return seen


def test_every_field_of_every_model_is_in_the_reference():
    text = reference.render()
    models = _all_models(ScenarioConfig, set())
    assert ShadowingLossConfig in models and DiscObstacle in models
    documented = {s.model for s in reference.sections()}
    assert documented == models
    for section in reference.sections():
        for name in section.model.model_fields:
            key = f"{section.path}.{name}".lstrip(".")
            assert f"| `{key}` |" in text, key


def test_reference_rows_carry_default_constraints_and_docstring():
    rows = {line.split(" | ")[0]: line for line in reference.render().splitlines()}
    duration = rows["| `duration`"]
    assert "`60`" in duration and "> 0" in duration and "Simulated time in seconds" in duration
    loss_p = rows["| `radio.loss.p`"]
    assert "≥ 0, ≤ 1" in loss_p
    assert "`required`" in rows["| `robots.placement.positions`"]


def test_configuration_page_is_generated_not_hand_kept():
    page = (ROOT / "docs" / "configuration.md").read_text()
    assert "<!-- config-reference -->" in page
    # Hand-kept tables of keys drift from the models: the page has none.
    assert not any(line.startswith("|") for line in page.splitlines())


def test_readme_is_short_and_its_links_resolve():
    readme = ROOT / "README.md"
    assert readme.stat().st_size <= 15_000
    text = readme.read_text()
    assert "asyncmsn batch" in text
    links = LINK.findall(text)
    assert links
    for link in links:
        if link.startswith(("http://", "https://")):
            continue
        assert (ROOT / link.split("#")[0]).exists(), link


def test_every_nav_page_exists_and_every_page_is_in_the_nav():
    class Loader(yaml.SafeLoader):
        pass

    # mkdocs.yml may use !!python/name tags (material's emoji); the nav needs none.
    Loader.add_multi_constructor("tag:yaml.org,2002:python/", lambda *a: None)
    cfg = yaml.load((ROOT / "mkdocs.yml").read_text(), Loader=Loader)

    def pages(nav):
        for item in nav:
            for value in item.values() if isinstance(item, dict) else [item]:
                yield from pages(value) if isinstance(value, list) else [value]

    listed = set(pages(cfg["nav"]))
    on_disk = {p.name for p in (ROOT / "docs").glob("*.md")}
    assert listed == on_disk


@pytest.mark.parametrize("page", sorted(p.name for p in (ROOT / "docs").glob("*.md")))
def test_images_in_pages_exist(page):
    text = (ROOT / "docs" / page).read_text()
    for link in LINK.findall(text):
        if link.endswith((".png", ".gif", ".svg")):
            assert (ROOT / "docs" / link).exists(), link


def _demo_block(text: str) -> list[str]:
    lines = text.split("    default scenario: done\n", 1)[1].split("\n\n", 1)[0].splitlines()
    return ["default scenario: done", *(line.removeprefix("    ") for line in lines)]


def test_readme_and_getting_started_show_the_same_demo_output():
    readme = _demo_block((ROOT / "README.md").read_text())
    page = _demo_block((ROOT / "docs" / "getting-started.md").read_text())
    assert readme == page and readme[-1].startswith("results in ")


@pytest.mark.slow
def test_the_demo_prints_what_readme_says(tmp_path, monkeypatch, capsys):
    # What `make demo` runs (about 20 s): README must show its output as it is.
    from asyncmsn import cli

    monkeypatch.chdir(tmp_path)
    assert cli.main(["run", "--out", "results/demo"]) == 0
    printed = capsys.readouterr().out.splitlines()
    assert printed == _demo_block((ROOT / "README.md").read_text())
