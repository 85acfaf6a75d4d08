"""pytest plugin for failure-injection tests, registered as ``asyncmsn`` (entry point pytest11).

Installing asyncmsn makes these available to any pytest suite, no ``conftest.py`` needed:

* ``msn_scenario``: ``asyncmsn.testing.msn_scenario``, the scenario builder.
* ``msn_run``: a function running a scenario and returning its ``Result``; call it with a
  ``ScenarioConfig`` or with ``msn_scenario``'s arguments. Nothing is cached: every call runs.
  The runs belong to the test: when it fails, its report gets a section ``asyncmsn runs``
  with each run's faults, verdict and recovery figures.
* ``--msn-out DIR``: also write every run's results folder to ``DIR/<test>/<n>`` (tables,
  summary, picture), to look at a failing test's runs afterwards.

The simulator is imported only when a fixture is used, so loading the plugin costs nothing.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pytest

if TYPE_CHECKING:
    from asyncmsn.config.models import ScenarioConfig
    from asyncmsn.result import Result

RUNS = pytest.StashKey[list]()
"""The ``(result, folder)`` pairs of the runs of one test, kept on its item."""


def pytest_addoption(parser: pytest.Parser) -> None:
    """Add ``--msn-out``."""
    group = parser.getgroup("asyncmsn", "asyncmsn failure-injection runs")
    group.addoption(
        "--msn-out",
        metavar="DIR",
        default=None,
        help="write the results folder of every msn_run run to DIR/<test>/<n>",
    )


@pytest.fixture
def msn_scenario() -> Callable[..., ScenarioConfig]:
    """The scenario builder ``asyncmsn.testing.msn_scenario``."""
    from asyncmsn.testing import msn_scenario as build

    return build


@pytest.fixture
def msn_run(request: pytest.FixtureRequest) -> Callable[..., Result]:
    """Run a scenario: ``msn_run(cfg)`` or ``msn_run(robots=20, faults=[...], ...)``."""
    from asyncmsn.testing import msn_scenario as build
    from asyncmsn.testing import run

    runs = request.node.stash.setdefault(RUNS, [])
    out = request.config.getoption("msn_out")

    def run_one(cfg: ScenarioConfig | None = None, /, **scenario: Any) -> Result:
        if cfg is not None and scenario:
            raise TypeError("msn_run takes a ScenarioConfig or msn_scenario's arguments, not both")
        result = run(cfg if cfg is not None else build(**scenario))
        folder = None
        if out:
            from asyncmsn.recording.writer import write_run

            name = re.sub(r"[^\w.-]+", "_", request.node.nodeid).strip("_")
            folder = Path(out) / name / str(len(runs) + 1)
            write_run(result, folder)
        runs.append((result, folder))
        return result

    return run_one


def describe_run(number: int, result: Result, folder: Path | None) -> str:
    """One paragraph on a run for a failure report: scenario, faults, verdict, recovery."""
    from asyncmsn.testing import describe, episodes

    cfg, summary = result.config, result.summary
    found = episodes(result.tables["faults"], summary["end_time"], cfg.faults)
    faults = "; ".join(describe(e) for e in found) or "none injected"
    lines = [
        f"run {number}: {summary['robots']} robots, seed {cfg.seed}, "
        f"{summary['end_time']:g} of {cfg.duration:g} s; faults: {faults}",
        f"  verdict: {summary['verdict']} ({summary['verdict_reason']}); "
        f"final n_components {summary['final_n_components']}",
    ]
    if "recovery" in summary:
        items = summary["recovery"].items()
        figures = ", ".join(
            f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in items
        )
        lines.append(f"  recovery: {figures}")
    if folder is not None:
        lines.append(f"  results folder: {folder}")
    return "\n".join(lines)


@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo):
    """Attach the runs of a failed test to its report."""
    report = yield
    runs = item.stash.get(RUNS, None)
    if runs and report.failed and call.when == "call":
        text = "\n".join(describe_run(i + 1, *run) for i, run in enumerate(runs))
        report.sections.append(("asyncmsn runs", text))
    return report
