"""asyncmsn: a discrete-event, asynchronous simulator of mobile sensor networks."""

__version__ = "0.1.0"

__all__ = ["__version__", "load_batch"]


def __getattr__(name: str):
    # Lazy, so that ``import asyncmsn`` (and ``asyncmsn validate``) stays free of pandas.
    if name == "load_batch":
        from asyncmsn.experiments.batch import load_batch

        return load_batch
    raise AttributeError(f"module 'asyncmsn' has no attribute {name!r}")
