"""The command line runs BLAS on one thread unless told otherwise, set before numpy loads."""

import os
import subprocess
import sys

import pytest

from asyncmsn.blas import VARIABLES

# Prints each BLAS variable as numpy's first import sees it, then imports the command line.
PROBE = """
import os, sys

class SeeNumpy:
    def find_spec(self, name, path=None, target=None):
        if name == "numpy":
            print(" ".join(os.environ.get(v, "unset") for v in {variables!r}))
        return None

sys.meta_path.insert(0, SeeNumpy())
import asyncmsn.cli
"""


def first_numpy_import_sees(**preset: str) -> list[str]:
    env = {k: v for k, v in os.environ.items() if k not in VARIABLES}
    env.update(preset)
    code = PROBE.format(variables=VARIABLES)
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    )
    return out.stdout.split()


def test_one_thread_by_default():
    assert first_numpy_import_sees() == ["1"] * len(VARIABLES)


@pytest.mark.parametrize("variable", VARIABLES)
def test_a_users_setting_is_kept(variable):
    seen = first_numpy_import_sees(**{variable: "4"})
    assert seen == ["4" if v == variable else "1" for v in VARIABLES]
