"""Loading ns-3 into this process, once, with a clear error when the extra is missing.

``from ns import ns`` loads ns-3.44's libraries and headers through cppyy (about 20 s; it
prints harmless "Failed to materialize symbols" lines); C++ shims are then compiled with
``cppyy.cppdef``. Both ``validation/ns3`` and the radio backend (``asyncmsn.radio.ns3``) load
through here, so one process pays the import once.
"""

from __future__ import annotations

import importlib.util

MISSING = "needs the ns3 extra, not installed here: pip install -e '.[ns3]'"
"""Why ``radio.backend: ns3`` cannot run here (one line, after the key that asks for it)."""

_compiled: dict[str, object] = {}


class Ns3Missing(RuntimeError):
    """ns-3 was asked for but its Python package (the ``ns3`` extra) is not installed."""


def available() -> bool:
    """Whether the ``ns3`` extra is installed (without importing it)."""
    return all(importlib.util.find_spec(name) is not None for name in ("ns", "cppyy"))


def require() -> None:
    """Raise ``Ns3Missing`` with ``MISSING`` unless the ``ns3`` extra is installed."""
    if not available():
        raise Ns3Missing(f"radio.backend ns3 {MISSING}")


def compiled(namespace: str, source: str):
    """The C++ namespace ``namespace`` after compiling ``source`` once per process.

    Args:
        namespace: Name of the namespace ``source`` defines (its key in the cache).
        source: C++ source that includes the ns-3 headers it needs.

    Returns:
        ``cppyy.gbl.<namespace>``.

    Raises:
        Ns3Missing: The ``ns3`` extra is not installed.
    """
    if namespace not in _compiled:
        require()
        import cppyy
        from ns import ns  # noqa: F401  (loads ns-3's libraries and include paths)

        cppyy.cppdef(source)
        _compiled[namespace] = getattr(cppyy.gbl, namespace)
    return _compiled[namespace]
