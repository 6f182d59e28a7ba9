"""Wall time and peak resident memory of a stage (and of its worker processes)."""
from __future__ import annotations

import resource
import sys
import time
from contextlib import contextmanager

__all__ = ["peak_rss_mb", "measure_stage", "shutdown_workers"]


def _maxrss_mb(who) -> float:
    r = resource.getrusage(who).ru_maxrss
    return r / 2**20 if sys.platform == "darwin" else r / 1024.0   # bytes on macOS, KiB on Linux


def peak_rss_mb() -> dict:
    """Peak RSS (MiB) of this process and of its largest waited-for child process."""
    return {"self": _maxrss_mb(resource.RUSAGE_SELF), "children": _maxrss_mb(resource.RUSAGE_CHILDREN)}


def shutdown_workers() -> None:
    """Shut joblib's reusable loky pool down so that its workers count as waited-for children.

    ``get_reusable_executor`` returns the live pool, or a new one that has started no
    worker yet (loky starts workers on the first submitted job), so this never spawns one.
    """
    from joblib.externals.loky import get_reusable_executor

    get_reusable_executor().shutdown(wait=True)


def _cpu_s() -> float:
    a, b = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return a.ru_utime + a.ru_stime + b.ru_utime + b.ru_stime


@contextmanager
def measure_stage(name: str):
    """Yield a dict that, on exit, holds ``stage``, ``wall_s``, ``cpu_s`` (this process and
    its waited-for workers) and ``peak_rss_mb`` (max over this process and its workers), plus
    the parts and the 1-minute load average (the machine may be shared)."""
    import os

    out: dict = {"stage": name}
    t0, c0 = time.perf_counter(), _cpu_s()
    try:
        yield out
    finally:
        shutdown_workers()
        rss = peak_rss_mb()
        out.update(wall_s=round(time.perf_counter() - t0, 3), cpu_s=round(_cpu_s() - c0, 3),
                   peak_rss_mb=round(max(rss.values()), 1), peak_rss_self_mb=round(rss["self"], 1),
                   peak_rss_children_mb=round(rss["children"], 1),
                   load_average_1min=round(os.getloadavg()[0], 2), n_cpus=os.cpu_count())
