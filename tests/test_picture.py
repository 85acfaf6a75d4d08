"""The run's picture drawn by a forked child is byte for byte the one drawn in process."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading

import pytest

from asyncmsn import picture, plots
from asyncmsn.config import load_config
from asyncmsn.picture import PictureProcess
from asyncmsn.simulation import run

pytestmark = pytest.mark.skipif(
    not sys.platform.startswith("linux"), reason="the drawing child is forked on Linux only"
)

# The embedded default scenario, small; pdt: the picture replays the topology table.
OVERRIDES = ["robots.count=10", "duration=1", "neighbourhood.kind=pdt"]


@pytest.fixture(scope="module")
def result():
    return run(load_config(None, OVERRIDES))


@pytest.fixture(scope="module")
def in_process(result, tmp_path_factory):
    path = tmp_path_factory.mktemp("in_process") / "final_deployment.png"
    plots.save_final_deployment(result, path)
    return path.read_bytes()


@pytest.fixture
def forking(monkeypatch):
    # The test process has imported matplotlib and may run threads (xdist): let it fork.
    monkeypatch.setattr(picture, "_worth_forking", lambda: True)


def forbid_in_process(monkeypatch):
    def fail(*args, **kwargs):
        raise AssertionError("drawn in process")

    monkeypatch.setattr(plots, "save_final_deployment", fail)


def reaped(pid: int) -> bool:
    try:
        os.waitpid(pid, os.WNOHANG)
    except ChildProcessError:
        return True
    return False


def test_the_child_draws_the_same_bytes(result, in_process, forking, monkeypatch, tmp_path):
    painter = PictureProcess.start()
    assert painter is not None
    pid = painter._pid
    # Only the parent's copy is replaced: a picture drawn here would fail.
    forbid_in_process(monkeypatch)
    painter.draw(result, tmp_path / "child.png")
    assert (tmp_path / "child.png").read_bytes() == in_process
    assert reaped(pid)


def test_a_dead_child_is_replaced_by_drawing_in_process(result, in_process, forking, tmp_path):
    painter = PictureProcess.start()
    os.kill(painter._pid, signal.SIGKILL)
    painter.draw(result, tmp_path / "fallback.png")
    assert (tmp_path / "fallback.png").read_bytes() == in_process


def test_an_error_in_drawing_is_raised_in_process(result, forking, tmp_path):
    painter = PictureProcess.start()
    # The child fails to write there, then the parent does, raising the error itself.
    with pytest.raises(FileNotFoundError):
        painter.draw(result, tmp_path / "missing" / "final_deployment.png")
    assert painter._pid is None


def test_closing_without_a_picture_ends_the_child(result, forking):
    with PictureProcess.start() as painter:
        pid = painter._pid
    assert reaped(pid)
    painter.close()  # idempotent


def test_no_fork_beside_other_threads(monkeypatch):
    monkeypatch.delitem(sys.modules, "matplotlib.figure")
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 1})
    assert picture._worth_forking() == (threading.active_count() == 1)
    stop = threading.Event()
    other = threading.Thread(target=stop.wait)
    other.start()
    try:
        assert not picture._worth_forking()
    finally:
        stop.set()
        other.join()


def test_no_fork_on_one_core_or_with_matplotlib_imported(monkeypatch):
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0})
    assert not picture._worth_forking()
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 1})
    monkeypatch.setitem(sys.modules, "matplotlib.figure", plots)
    assert not picture._worth_forking()


def test_asyncmsn_run_draws_the_in_process_picture(result, in_process, tmp_path):
    # The command as users run it: on two or more cores its picture comes from the child.
    command = [sys.executable, "-m", "asyncmsn", "run", "--out", "out"]
    command += [arg for item in OVERRIDES for arg in ("--set", item)]
    subprocess.run(command, cwd=tmp_path, check=True, capture_output=True, timeout=120)
    assert (tmp_path / "out" / "final_deployment.png").read_bytes() == in_process
