"""Interpreted kernels (``ASYNCMSN_JIT=0``, ``asyncmsn.jit``) give the compiled ones' results.

``asyncmsn run`` interprets the kernels of a small scenario, so a scenario's numbers must not
depend on the mode. One subprocess runs every case with interpreted kernels (the mode is
chosen once per process) and prints a digest of each run's summary and tables; this process
runs them compiled. The cases are ``asyncmsn.warmup.SCENARIOS``, which between them reach every
file of kernels (the same runs compile the kernels ahead of a parallel test run).
"""

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from asyncmsn.warmup import SCENARIOS, run_scenario

ROOT = Path(__file__).resolve().parent.parent
CASES = SCENARIOS

SCRIPT = """
import json, sys
from tests.test_interpreted import CASES, digest
from asyncmsn import jit
assert not jit.compiled()
print(json.dumps({name: digest(name) for name in CASES}))
assert "numba" not in sys.modules, "numba was imported by an interpreted run"
"""


def digest(name: str) -> str:
    """SHA-256 of case ``name``'s summary and every table, run in this process's mode."""
    result = run_scenario(name)
    sha = hashlib.sha256(json.dumps(result.summary, sort_keys=True, default=str).encode())
    for table_name in sorted(result.tables):
        table = result.tables[table_name]
        sha.update(table_name.encode())
        sha.update(repr(list(zip(table.columns, table.dtypes, strict=True))).encode())
        sha.update(pd.util.hash_pandas_object(table, index=True).to_numpy().tobytes())
    return sha.hexdigest()


@pytest.fixture(scope="module")
def interpreted() -> dict[str, str]:
    env = {**os.environ, "ASYNCMSN_JIT": "0", "PYTHONPATH": str(ROOT)}
    done = subprocess.run(
        [sys.executable, "-c", SCRIPT], cwd=ROOT, env=env, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.splitlines()[-1])


@pytest.mark.parametrize("name", CASES)
def test_interpreted_kernels_give_the_compiled_results(name, interpreted):
    from asyncmsn import jit

    assert jit.compiled()
    assert interpreted[name] == digest(name)


def test_the_choice_is_made_once_per_process():
    script = (
        "from asyncmsn import jit, kernels\n"
        "print(jit.compiled(), jit.interpret(), type(kernels.advance).__name__)\n"
    )
    env = {**os.environ, "ASYNCMSN_JIT": ""}
    done = subprocess.run(
        [sys.executable, "-c", script], env=env, capture_output=True, text=True, check=True
    )
    # Once a kernel module is imported compiled, asking for the interpreter changes nothing.
    assert done.stdout.split() == ["True", "False", "CPUDispatcher"]
    done = subprocess.run(
        [sys.executable, "-c", "from asyncmsn import jit\nprint(jit.interpret())\n" + script],
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    assert done.stdout.split() == ["True", "False", "True", "function"]
