"""One thread per process for the libraries that start thread pools (OpenMP, the BLAS, numba): a sweep runs
one record at a time in each of its processes, so pools of several threads would only compete for the cores.

The pools read these variables once, when numpy or numba loads, so :func:`one_thread_per_process` runs
before that (the sweep command before it imports the sweep engine; a fresh worker before it simulates).
A value the user set is kept.  This module imports nothing heavy, so that it can run first.
"""

from __future__ import annotations

import os

THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "BLIS_NUM_THREADS",
               "VECLIB_MAXIMUM_THREADS", "NUMEXPR_NUM_THREADS", "NUMBA_NUM_THREADS")


def one_thread_per_process() -> None:
    """Set each of :data:`THREAD_VARS` to 1 unless it is set already."""
    for var in THREAD_VARS:
        os.environ.setdefault(var, "1")
