"""Progress of a long run: simulated time and ETA, on a terminal or as plain lines."""

import io

import pytest

from asyncmsn import progress
from asyncmsn.config import load_config
from asyncmsn.progress import RunProgress
from asyncmsn.simulation import run


def test_the_simulation_reports_its_simulated_time_at_every_sample():
    cfg = load_config(None, ["robots.count=4", "duration=2", "logging.interval=0.5"])
    seen = []
    run(cfg, progress=seen.append)
    assert seen == [0.0, 0.5, 1.0, 1.5]  # the final sample at 2 s is taken after the engine


def test_progress_changes_nothing_in_the_results():
    cfg = load_config(None, ["robots.count=4", "duration=2"])
    quiet, watched = run(cfg), run(cfg, progress=lambda t: None)
    assert quiet.summary == watched.summary
    assert quiet.tables["states"].equals(watched.tables["states"])


def test_plain_lines_now_and_then_when_not_a_terminal(monkeypatch):
    stream = io.StringIO()
    bar = RunProgress(60.0, "demo.yaml", stream=stream)
    assert bar.bar is None  # a StringIO is no terminal
    bar(1.0)
    assert stream.getvalue() == ""  # less than LOG_INTERVAL since the start
    monkeypatch.setattr(progress, "LOG_INTERVAL", 0.0)
    bar.start -= 100.0  # as if 100 s had passed, most of it before the first sample
    bar(2.0)
    # 18 simulated s in the next 10 wall s, 40 to go: 22 s. A rate since the start (most of
    # it kernels compiling on a fresh install) would say 220 s.
    bar.start -= 10.0
    bar.previous = (bar.previous[0], bar.previous[1] - 10.0)
    bar(20.0)
    bar.close()
    first, second = stream.getvalue().splitlines()
    assert first == "demo.yaml: t = 2 of 60 s simulated; 100 s elapsed, ETA ?"
    assert second == "demo.yaml: t = 20 of 60 s simulated; 110 s elapsed, ETA 22 s"


def test_a_bar_with_simulated_time_and_eta_on_a_terminal(monkeypatch):
    pytest.importorskip("tqdm")
    monkeypatch.setattr(progress, "DELAY", 0.0)
    stream = io.StringIO()
    bar = RunProgress(60.0, "demo.yaml", stream=stream, bar=True)
    bar(30.0)
    bar.bar.refresh()
    text = stream.getvalue()
    bar.close()
    assert "demo.yaml:  50%" in text
    assert "t=30/60 s" in text
    assert "<" in text  # elapsed<remaining
