"""One BLAS thread for the command line, unless the environment already says otherwise.

Imported by :mod:`asyncmsn.cli` before anything loads numpy, which reads these variables once,
as it loads OpenBLAS. The matrices asyncmsn multiplies and decomposes are small (the stability
analysis of a 19-robot patch: a few hundred rows), and OpenBLAS's threads, which spin while
they wait, cost more than they gain there, and far more on a busy machine or beside the other
workers of a batch (forked from this process, they inherit its setting): `asyncmsn stability
configs/stability/hex_patch.yaml` took 2.0-2.7 s on one thread against 3.1-4.5 s on two, at a
load average of 1.5 on two cores. A library user's process is left as it is; set
``OPENBLAS_NUM_THREADS`` (or ``MKL_NUM_THREADS``, ``OMP_NUM_THREADS``) before importing numpy
to choose.
"""

import os

VARIABLES = ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "OMP_NUM_THREADS")
"""The thread counts of OpenBLAS, MKL and OpenMP, each set to 1 if unset."""


def use_one_thread() -> None:
    """Set each of :data:`VARIABLES` to 1 where unset (before numpy loads, to take effect)."""
    for variable in VARIABLES:
        os.environ.setdefault(variable, "1")


use_one_thread()
