"""Running many (scenario, method) plans in parallel and recording one CSV row per plan.

Every pair is planned in a joblib process pool (or a Dask cluster), every route
is written and verified, and each row records objective, runtime, length,
feasibility (the verifier's) and solver status.
"""
from __future__ import annotations

import csv
import traceback
from pathlib import Path

from ..core.scenario import Scenario, scenario_to_dict
from ..planning.params import PlannerParams

__all__ = ["run_pairs", "run_pair_list", "grid_pairs", "run_jobs", "submission_order", "COST_RANK", "check_backend", "BACKENDS",
           "ROW_FIELDS", "write_rows", "read_rows", "solver_build_seconds"]


ROW_FIELDS = [
    "instance", "seed", "method", "objective", "runtime_s", "build_s", "length", "budget",
    "feasible", "status", "violations", "graph_gap", "route_file",
]

#: Parallel engines of :func:`run_jobs`: long-lived local worker processes, or a
#: ``dask.distributed`` cluster.
BACKENDS = ("processes", "dask")


def check_backend(backend: str) -> str:
    """``backend`` if it is one of :data:`BACKENDS`; otherwise a :class:`~pipeline.core.errors.PipelineError` naming it."""
    if backend not in BACKENDS:
        from ..core.errors import PipelineError

        raise PipelineError(f"unknown parallel backend {backend!r}; choose one of {list(BACKENDS)}")
    return backend


def solver_build_seconds(stages: dict) -> float:
    """Seconds of a plan's runtime spent constructing CasADi solvers (0 if none).

    Solvers are built once per problem shape and process and then reused, so
    this is the part of ``runtime_s`` that later plans of the same shape skip.
    """
    total = 0.0
    for seg in stages.get("refinement", {}).get("segments", []):
        total += float(seg.get("build_time_s", 0.0) or 0.0)
    total += float(stages.get("allocation", {}).get("build_time_s", 0.0) or 0.0)
    total += float(stages.get("direct_ipopt", {}).get("build_time_s", 0.0) or 0.0)
    return total


def die_with_parent() -> None:
    """Worker initializer: on Linux, ask the kernel to send this process SIGTERM when its
    parent dies (even by SIGKILL), so no worker outlives its stage; elsewhere a no-op."""
    import ctypes
    import signal
    import sys

    if not sys.platform.startswith("linux"):
        return
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, int(signal.SIGTERM))   # PR_SET_PDEATHSIG
    except OSError:
        pass


def stop_workers(pool, before: set) -> None:
    """Cancel queued jobs and terminate the worker processes of a ``ProcessPoolExecutor``:
    the child processes of this process that were not alive (``before``, from
    ``multiprocessing.active_children()``) when the pool was created."""
    import multiprocessing as mp

    procs = [p for p in mp.active_children() if p not in before]
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in procs:
        if proc.is_alive():
            proc.terminate()
    for proc in procs:
        proc.join(timeout=5)


def _plan_one(scenario_dict: dict, method: str, params: PlannerParams, route_path: str, instance: int) -> dict:
    """Worker: plan one (instance, method), write its route, return its CSV row."""
    from ..planning.registry import plan
    from ..core.routes import write_route
    from ..core.scenario import scenario_from_dict

    scenario = scenario_from_dict(scenario_dict)
    row = {"instance": instance, "seed": scenario.meta.get("seed"), "method": method,
           "budget": scenario.budget}
    try:
        route = plan(scenario, method, params, fallback=False)   # a benchmark reports the raw method
    except Exception as exc:  # a crashed planner is a result to count, not a reason to stop
        row.update(objective=float("nan"), runtime_s=float("nan"), build_s=float("nan"), length=float("nan"),
                   feasible=False, status=f"error: {type(exc).__name__}: {exc}",
                   violations="no route", route_file="")
        row["traceback"] = traceback.format_exc()
        return row
    write_route(route_path, route)
    import resource

    row["worker_peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    row.update(objective=route["objective"], runtime_s=route["runtime_s"],
               build_s=solver_build_seconds(route["stages"]), length=route["length"],
               feasible=route["feasible"], status=route["status"],
               violations=";".join(route["verification"]["violations"]),
               graph_gap=route["stages"].get("graph", {}).get("gap", ""), route_file=route_path)
    return row


#: Expected cost rank of a method (0: slowest). :func:`run_pairs` submits the slow jobs first
#: (longest-processing-time order) so that no core idles behind one long job at the end.
COST_RANK = {"cmaes": 0, "cmaes_warm": 0, "direct_ipopt": 1, "direct_ipopt_warm": 1,
             "hierarchical_coupled": 2, "hierarchical_polish": 2, "graph": 9}


def submission_order(pairs: list[tuple[Scenario, str]]) -> list[int]:
    """Indices of ``pairs`` (scenario, method) slowest first: by :data:`COST_RANK` (unlisted
    methods rank 3), then the larger budget, then the input order."""
    return sorted(range(len(pairs)), key=lambda i: (COST_RANK.get(pairs[i][1], 3), -float(pairs[i][0].budget), i))


def run_pair_list(pairs: list[tuple[Scenario, str]], params: PlannerParams, out_dir: Path, *, n_jobs: int,
                  backend: str, scheduler: str | None = None, index: list[int] | None = None,
                  desc: str = "benchmark") -> list[dict]:
    """Plan each (scenario, method) of ``pairs`` in one pool (:func:`run_jobs`), the slow pairs
    submitted first (:func:`submission_order`); rows come back in ``pairs`` order, each with
    ``instance`` = ``index[i]`` (default: ``i``). Routes go to ``out_dir/routes/<scenario>__<method>.json``."""
    index = list(range(len(pairs))) if index is None else list(index)
    order = submission_order(pairs)
    jobs = [(scenario_to_dict(pairs[i][0]), pairs[i][1], params,
             str(Path(out_dir) / "routes" / f"{pairs[i][0].name}__{pairs[i][1]}.json"), index[i]) for i in order]
    done = run_jobs(_plan_one, jobs, n_jobs=n_jobs, backend=backend, scheduler=scheduler, desc=desc)
    rows: list = [None] * len(pairs)
    for i, row in zip(order, done):
        rows[i] = row
    return rows


def grid_pairs(instances: list[Scenario], methods: list[str]) -> tuple[list[tuple[Scenario, str]], list[int]]:
    """Every (instance, method) pair, instance-major, and each pair's instance index: the
    ``pairs`` and ``index`` of :func:`run_pair_list` for an instances x methods grid."""
    return ([(s, m) for s in instances for m in methods],
            [k for k in range(len(instances)) for _ in methods])


def run_pairs(instances: list[Scenario], methods: list[str], params: PlannerParams, out_dir: Path,
              *, n_jobs: int, backend: str, scheduler: str | None = None,
              desc: str = "benchmark") -> list[dict]:
    """Plan every (instance, method) pair in parallel (:func:`run_pair_list`, slow pairs first);
    returns CSV rows in a fixed order (instance-major, then ``methods``), whatever order the
    workers finish in."""
    pairs, index = grid_pairs(instances, methods)
    return run_pair_list(pairs, params, out_dir, n_jobs=n_jobs, backend=backend, scheduler=scheduler,
                         index=index, desc=desc)


def run_jobs(fn, jobs: list[tuple], *, n_jobs: int, backend: str, scheduler: str | None = None,
             desc: str = "jobs") -> list:
    """``[fn(*job) for job in jobs]`` in parallel, results in ``jobs`` order, with a progress bar.

    ``backend`` (one of :data:`BACKENDS`, anything else is an error): ``"processes"``
    runs ``n_jobs`` spawned worker processes that live for the whole run, so each
    keeps the solvers it built in its bounded
    :class:`~pipeline.planning.solver_cache.SolverCache`, and never outlive it;
    ``"dask"`` runs the same jobs on a ``dask.distributed`` cluster at ``scheduler``
    (an address such as ``tcp://host:8786``; ``None`` starts a local cluster of
    ``n_jobs`` single-threaded workers). ``fn`` must be importable by the workers.
    """
    from tqdm.auto import tqdm

    from ..core.threads import set_thread_env

    check_backend(backend)
    set_thread_env()                                   # inherited by the workers
    bar = tqdm(total=len(jobs), desc=desc, unit="job")
    out: list = [None] * len(jobs)
    if backend == "dask":
        try:
            from dask.distributed import Client, as_completed
        except ImportError:
            from ..core.errors import PipelineError

            raise PipelineError("backend 'dask' needs the 'distributed' package: "
                                'pip install -e ".[distributed]"') from None
        with (Client(scheduler) if scheduler else
              Client(n_workers=n_jobs, threads_per_worker=1, processes=True, dashboard_address=None)) as client:
            futures = {client.submit(fn, *job, pure=False): i for i, job in enumerate(jobs)}
            for fut in as_completed(futures):
                out[futures[fut]] = fut.result()
                bar.update()
    else:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor, as_completed

        before = set(mp.active_children())
        pool = ProcessPoolExecutor(max_workers=n_jobs, mp_context=mp.get_context("spawn"),
                                   initializer=die_with_parent)
        try:
            futures = {pool.submit(fn, *job): i for i, job in enumerate(jobs)}
            for fut in as_completed(futures):
                out[futures[fut]] = fut.result()
                bar.update()
        except BaseException:
            # interrupted (Ctrl-C, SIGTERM) or failed: stop the workers now instead of
            # letting them finish the queue behind a dead parent
            stop_workers(pool, before)
            raise
        pool.shutdown(wait=True)
    bar.close()
    return out


def write_rows(path: Path, rows: list[dict]) -> None:
    """Write benchmark rows as CSV (atomically)."""
    from ..core.io import atomic_path

    with atomic_path(path) as tmp:
        with open(tmp, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=ROW_FIELDS, extrasaction="ignore")
            w.writeheader()
            w.writerows(rows)


def read_rows(path: Path) -> list[dict]:
    """Read a benchmark CSV back with numeric and boolean columns typed."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        for k in ("objective", "runtime_s", "build_s", "length", "budget"):
            r[k] = float(r[k])
        r["instance"] = int(r["instance"])
        r["feasible"] = r["feasible"] == "True"
        r["graph_gap"] = float(r["graph_gap"]) if r.get("graph_gap") not in (None, "") else float("nan")
    return rows
