"""``asyncmsn.warmup``: its scenarios reach every file of kernels; its stamp is kept honestly."""

import json
import os
import subprocess
import sys

import pytest

from asyncmsn import warmup

# Kernels called only from other kernels appear among their own dispatcher's signatures only
# when compiled afresh (a caller loaded from the cache brings them inside it), and never when
# the caller is built with other flags (``run_contended``, without reference counting): their
# caller stands for them. ``jit._libm_hypot`` is the C library's, bound at import.
REACHED_THROUGH = {
    "asyncmsn.radio.contention": "asyncmsn.robot.beacons.run_contended",
    "asyncmsn.jit": None,
}

SCRIPT = """
import importlib, json, pkgutil
import asyncmsn
from asyncmsn.warmup import SCENARIOS, warm
from numba.core.registry import CPUDispatcher

warm(SCENARIOS)
reached = {}
for info in pkgutil.walk_packages(asyncmsn.__path__, "asyncmsn."):
    if ".ns3" in info.name or info.name.endswith("__main__"):
        continue  # the optional ns-3 backend; the command line
    module = importlib.import_module(info.name)
    own = {
        name: value for name, value in vars(module).items()
        if isinstance(value, CPUDispatcher) and value.__module__ == info.name
    }
    if own:
        reached[info.name] = [f"{info.name}.{n}" for n, k in own.items() if k.signatures]
print(json.dumps(reached))
"""


@pytest.mark.slow  # 10 s: every scenario again, in a process of its own
def test_the_scenarios_reach_every_file_of_kernels():
    done = subprocess.run(
        [sys.executable, "-c", SCRIPT],
        capture_output=True,
        text=True,
        env={**os.environ, "ASYNCMSN_JIT": "1"},
    )
    assert done.returncode == 0, done.stderr
    reached = json.loads(done.stdout.splitlines()[-1])
    compiled = {kernel for kernels in reached.values() for kernel in kernels}
    assert len(reached) >= 15  # the walk found the kernel files
    for module, kernels in reached.items():
        if module in REACHED_THROUGH:
            caller = REACHED_THROUGH[module]
            assert caller is None or caller in compiled, (module, caller)
        else:
            assert kernels, f"no warm-up scenario compiles a kernel of {module}"


def test_a_current_stamp_starts_nothing_and_a_failure_says_which_group(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    stamp, current = warmup._stamp()
    assert stamp.is_relative_to(tmp_path)
    # A group that fails (an unknown scenario: exit 2) is reported, and leaves no stamp.
    with pytest.raises(RuntimeError, match="no_such_scenario: exit 2"):
        warmup.warm_in_parallel([["no_such_scenario"]])
    assert not stamp.exists()
    stamp.parent.mkdir(parents=True)
    stamp.write_text(current)

    def refuse(*args, **kwargs):
        raise AssertionError("a current stamp must not start a warm-up process")

    monkeypatch.setattr(subprocess, "Popen", refuse)
    assert warmup.warm_in_parallel() is False
    stamp.write_text("stale")
    with pytest.raises(AssertionError, match="must not start"):
        warmup.warm_in_parallel()
