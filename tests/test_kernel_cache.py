"""numba's cache follows kernels of other files (asyncmsn.kernel_cache)."""

import os
import subprocess
import sys
import textwrap

USER = """
import sys
from numba import njit
from asyncmsn import kernel_cache
from . import dep

@njit(cache=True)
def twice():
    return 2 * dep.value()

kernel_cache.follow(sys.modules[__name__], dep)
"""


def dep_source(value):
    return f"from numba import njit\n\n@njit(cache=True)\ndef value():\n    return {value}\n"


def call(tmp_path):
    code = "from pkg import user; print(user.twice())"
    env_path = f"{tmp_path}:{':'.join(sys.path)}"
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, check=True,
        env={"PYTHONPATH": env_path, "PATH": "/usr/bin:/bin"},
    )  # fmt: skip
    return int(out.stdout.strip())


def test_a_caller_is_compiled_afresh_when_the_file_it_calls_changes(tmp_path):
    package = tmp_path / "pkg"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "user.py").write_text(textwrap.dedent(USER))
    (package / "dep.py").write_text(dep_source(3))
    assert call(tmp_path) == 6
    assert any(package.joinpath("__pycache__").glob("user.twice-*.nbi"))  # it was cached
    edited = package / "dep.py"
    edited.write_text(dep_source(5))
    # Python checks a .pyc against its source's mtime in whole seconds (and size, the same
    # here): an edit within the second of the first write would run the stale bytecode, which
    # no cache of ours can see. A real edit comes later; say so.
    later = edited.stat().st_mtime + 10
    os.utime(edited, (later, later))
    assert call(tmp_path) == 10  # not the cached 6
    assert call(tmp_path) == 10
