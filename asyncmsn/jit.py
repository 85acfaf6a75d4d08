"""The kernels compiled by numba, or run as the plain Python they are written in.

Every kernel module decorates its functions with this module's :func:`njit` instead of
numba's. By default that is numba's ``njit``. A process that calls :func:`interpret` before
the first kernel module is imported gets the undecorated functions instead: numba is never
imported, which saves about 0.4 s of start-up (its import and loading the cached kernels),
more than a run of a few thousand packet copies spends in the interpreted kernels. ``asyncmsn run``
does so for small scenarios (:data:`INTERPRET_AT_MOST`); the environment variable
``ASYNCMSN_JIT`` (``1`` compiled, ``0`` interpreted) overrides that choice for any process.

The choice cannot change results: the kernels do nothing whose value depends on being
compiled (integer overflow, fast-math, reductions whose order numba and numpy take
differently); ``hypot`` (this module's) is the C library's in both modes, where Python's own
``math.hypot`` rounds differently; and squares are written ``x * x``, which numba makes of
``x ** 2`` too, where Python calls ``pow`` (off by one bit about once in a thousand).
``tests/test_interpreted.py`` runs scenarios covering every kernel file in both modes and
compares their tables bit for bit.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from typing import Any

import numpy as np

__all__ = ["INTERPRET_AT_MOST", "compiled", "interpret", "njit"]

INTERPRET_AT_MOST = 2500
"""Most packet copies a scenario ``asyncmsn run`` interprets may take, counted as if every robot
heard every other (beacons × (robots − 1), an upper bound known before the run). A copy costs
about 0.15 ms of interpreted kernels, so at this bound they cost about what importing numba
and loading the compiled kernels would (0.4 s): ``benchmarks/startup.py`` compares the two."""

_mode: str | None = None
"""``"compiled"`` or ``"interpreted"`` once the first kernel module decided; ``None`` before."""


def interpret() -> bool:
    """Run the kernels as Python in this process, if no kernel module is imported yet.

    Returns:
        Whether the kernels will be interpreted: ``False`` when a kernel module was already
        imported compiled, or ``ASYNCMSN_JIT=1`` asks for compiled kernels.
    """
    global _mode
    if _mode is None and os.environ.get("ASYNCMSN_JIT", "") != "1":
        _mode = "interpreted"
    return _mode == "interpreted"


def compiled() -> bool:
    """Whether this process's kernels are (or will be) compiled by numba."""
    global _mode
    if _mode is None:
        _mode = "interpreted" if os.environ.get("ASYNCMSN_JIT", "") == "0" else "compiled"
    return _mode == "compiled"


def njit(*args: Any, **options: Any) -> Any:
    """Numba's ``njit`` (same arguments), or, in an interpreted process, no decorator at all.

    Returns:
        The decorated function, or the decorator, as numba's ``njit`` does.
    """
    if compiled():
        import numba

        return numba.njit(*args, **options)
    if len(args) == 1 and callable(args[0]) and not options:
        return args[0]

    def keep(function: Callable) -> Callable:
        return function

    return keep


_hypot: Callable[[float, float], float] | None = None


def __getattr__(name: str) -> Any:
    # ``hypot`` is made on first use, in the mode the importing kernel module decides.
    global _hypot
    if name != "hypot":
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    if _hypot is None:
        _hypot = njit(cache=True, inline="always")(_libm_hypot) if compiled() else _numpy_hypot
    return _hypot


def _libm_hypot(x: float, y: float) -> float:
    """√(x² + y²) without undue overflow: numba compiles ``math.hypot`` to the C library's."""
    return math.hypot(x, y)


def _numpy_hypot(x: float, y: float) -> float:
    """√(x² + y²) without undue overflow: numpy's ``hypot`` is the C library's too."""
    return float(np.hypot(x, y))
