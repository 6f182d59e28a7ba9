"""The one place that limits BLAS / OpenMP threads.

Planning runs many small dense solves; on a 2-core machine parallelism comes
from processes, so each process keeps one BLAS thread. :func:`set_thread_env`
sets the environment variables that freshly started worker processes inherit;
:func:`one_thread` limits the already-loaded libraries of this process.
"""
from __future__ import annotations

import os
from contextlib import contextmanager

__all__ = ["THREAD_VARS", "set_thread_env", "one_thread"]

THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def set_thread_env() -> None:
    """One thread per BLAS / OpenMP pool for this process's children (user settings win)."""
    for var in THREAD_VARS:
        os.environ.setdefault(var, "1")


@contextmanager
def one_thread():
    """Limit every loaded BLAS / OpenMP pool of this process to one thread inside the block."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(1):
        yield
