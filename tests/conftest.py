import io
import json
import os
from contextlib import redirect_stdout
from pathlib import Path

# pytester's in-process runs (tests/test_testing_toolkit.py) drop from sys.modules what they
# imported; pandas' Arrow extension types, imported on a first to_parquet there, would then be
# imported again by the next write and refused by pyarrow ("already defined"). Import them once
# before any test.
import pandas.core.arrays.arrow.extension_types  # noqa: F401
import pytest
from hypothesis import HealthCheck, settings

settings.register_profile(
    "default", max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
# CI draws the same examples on every run, so a red CI always names a reproducible case; random
# exploration (the default profile) is for the machines of those who write the code.
settings.register_profile(
    "ci",
    max_examples=60,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)
# HYPOTHESIS_PROFILE=stress hunts for rare failures before a release (a few minutes more).
settings.register_profile(
    "stress", max_examples=2000, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.load_profile(
    os.environ.get("HYPOTHESIS_PROFILE") or ("ci" if os.environ.get("CI") else "default")
)


HEX_PATH = Path(__file__).resolve().parents[1] / "configs" / "stability" / "hex_patch.yaml"


def computed_once(tmp_path_factory, name: str, produce) -> str:
    """``produce()`` (a str) computed by the first xdist worker to ask, read by the others.

    A session fixture alone runs once per worker: with ``-n 2`` a costly one would run twice.
    The text is kept in the run's shared base temporary folder, under an exclusive lock.
    """
    if not os.environ.get("PYTEST_XDIST_WORKER"):
        return produce()
    import fcntl

    path = tmp_path_factory.getbasetemp().parent / name
    with open(f"{path}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not path.is_file():
            path.write_text(produce())
        return path.read_text()


@pytest.fixture(scope="session")
def hex_stability_text(tmp_path_factory) -> str:
    """``asyncmsn stability --json`` of the hexagonal patch, computed once for the session.

    Several tests read this one report (its critical-rate scan takes seconds); each parses its
    own copy (``hex_stability``), so none can see another's edits.
    """

    def produce() -> str:
        from asyncmsn.cli import main

        out = io.StringIO()
        with redirect_stdout(out):
            assert main(["stability", str(HEX_PATH), "--json"]) == 0
        return out.getvalue()

    return computed_once(tmp_path_factory, "hex_stability.json", produce)


@pytest.fixture
def hex_stability(hex_stability_text) -> dict:
    """The shared report of ``hex_stability_text``, parsed afresh for the test."""
    return json.loads(hex_stability_text)


def pytest_configure(config):
    """One BLAS thread per worker; compile the kernels before xdist starts its workers.

    The suite's workers already fill the cores, and OpenBLAS's own threads, spinning while
    they wait for a core, starved the other worker: the mean-square stability analysis of the
    hexagonal patch took 14-17 s with them against 1.7 s without, and the default suite 232 s
    against 159 s. The variables are set before xdist starts its workers and the warm-up its
    processes, which inherit them (numpy reads them as it loads OpenBLAS).

    Workers that start on a cold cache each compile the same kernels side by side; two warm-up
    processes (``asyncmsn.warmup``) share that work instead. On a warm cache this only loads
    the kernels, a few seconds.
    """
    workers = config.getoption("numprocesses", default=None)
    if getattr(config, "workerinput", None) is not None or not workers or workers == 1:
        return  # an xdist worker, or no workers to come
    from asyncmsn.blas import use_one_thread

    use_one_thread()
    if os.environ.get("ASYNCMSN_JIT") == "0" or config.getoption("collectonly"):
        return
    from asyncmsn.warmup import warm_in_parallel

    warm_in_parallel()
