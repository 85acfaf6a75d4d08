"""Smoke tests: every shipped example config validates and the analysis scripts run."""

import runpy
from pathlib import Path

import pytest

from asyncmsn.config import load_config

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("path", sorted((ROOT / "configs").glob("**/*.yaml")), ids=str)
def test_example_configs_validate(path):
    load_config(path)


def test_quickstart_notebook_runs(tmp_path, monkeypatch):
    source = (ROOT / "analysis" / "quickstart.py").read_text()
    source = source.replace("DURATION = 40.0", "DURATION = 6.0").replace(
        "OUT = None", f"OUT = {str(tmp_path / 'run')!r}"
    )
    script = tmp_path / "quickstart.py"
    script.write_text(source)
    runpy.run_path(str(script), run_name="__main__")
    assert (tmp_path / "run" / "summary.json").exists()
