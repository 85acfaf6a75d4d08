"""numba's on-disk cache kept sound when kernels call kernels of other files.

numba keys a cached function on its own source file alone: when a kernel calls one defined in
another file and that file changes, the cached caller keeps the old callee compiled into it,
and runs it silently (wrong numbers, or a crash). ``follow(module, *dependencies)``, called at
the end of a module whose kernels call those of other files, empties that module's cache
whenever the sources of those files differ from the ones it was compiled against; a digest of
them is kept beside the cache. Interpreted kernels (``asyncmsn.jit``) have no cache to keep.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from types import ModuleType

from asyncmsn import jit


def digest(*modules: ModuleType) -> str:
    """SHA-256 of the source files of ``modules``, in order."""
    sha = hashlib.sha256()
    for module in modules:
        sha.update(Path(module.__file__).read_bytes())
    return sha.hexdigest()


def follow(module: ModuleType, *dependencies: ModuleType) -> None:
    """Drop ``module``'s cached kernels if any of ``dependencies`` changed since they were cached.

    Args:
        module: The module whose compiled functions call those of others (call this at its
            end, before any of them runs).
        dependencies: Every module whose compiled functions they call, directly or not.
    """
    if not jit.compiled():
        return  # interpreted kernels (asyncmsn.jit): nothing is cached
    from numba.core.registry import CPUDispatcher

    kernels = [
        value
        for value in vars(module).values()
        if isinstance(value, CPUDispatcher) and value.__module__ == module.__name__
    ]
    paths = {kernel.stats.cache_path for kernel in kernels} - {None}
    if not paths:
        return
    current = digest(*dependencies)
    for path in paths:
        stamp = Path(path) / f"{module.__name__}.depends"
        try:
            if stamp.read_text() == current:
                continue
        except OSError:
            pass
        for kernel in kernels:
            kernel._cache.flush()
        try:
            stamp.parent.mkdir(parents=True, exist_ok=True)
            stamp.write_text(current)
        except OSError:
            pass  # a read-only cache: numba then keeps none either
