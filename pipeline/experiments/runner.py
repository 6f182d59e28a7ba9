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

__all__ = ["run_pairs", "ROW_FIELDS", "write_rows", "read_rows", "solver_build_seconds"]


ROW_FIELDS = [
    "instance", "seed", "method", "objective", "runtime_s", "build_s", "length", "budget",
    "feasible", "status", "violations", "route_file",
]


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


def _keep_solver_cache(limit_bytes: int = 16 * 2**30) -> None:
    """Stop loky from recycling this worker when its memory grows.

    The per-process CasADi solver cache (:func:`pipeline.splines.get_spline_nlp`)
    grows by design; loky's leak check (300 MB) would restart the worker and
    throw the built solvers away, so every plan would pay their construction
    again. Best effort: a no-op outside a loky worker.
    """
    try:
        from joblib.externals.loky import process_executor
    except ImportError:  # pragma: no cover - joblib without loky
        return
    process_executor._MAX_MEMORY_LEAK_SIZE = max(process_executor._MAX_MEMORY_LEAK_SIZE, limit_bytes)


def _plan_one(scenario_dict: dict, method: str, params: dict, route_path: str, instance: int) -> dict:
    """Worker: plan one (instance, method), write its route, return its CSV row."""
    _keep_solver_cache()
    from ..planning.registry import plan
    from ..core.routes import write_route
    from ..core.scenario import scenario_from_dict

    scenario = scenario_from_dict(scenario_dict)
    row = {"instance": instance, "seed": scenario.meta.get("seed"), "method": method,
           "budget": scenario.budget}
    try:
        route = plan(scenario, method, params)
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
               violations=";".join(route["verification"]["violations"]), route_file=route_path)
    return row


def run_pairs(instances: list[Scenario], methods: list[str], params: dict, out_dir: Path,
              *, n_jobs: int = 2, backend: str = "loky", scheduler: str | None = None,
              desc: str = "benchmark") -> list[dict]:
    """Plan every (instance, method) pair in parallel; returns CSV rows in a fixed order.

    ``backend`` is any joblib backend: ``"loky"`` (processes, default) or
    ``"dask"``, which connects a ``dask.distributed.Client`` to ``scheduler``
    (an address such as ``tcp://host:8786``; ``None`` starts a local cluster).
    """
    from joblib import Parallel, delayed, parallel_backend
    from tqdm.auto import tqdm

    client = None
    if backend == "dask":
        try:
            from dask.distributed import Client
        except ImportError:
            from ..core.errors import PipelineError

            raise PipelineError("backend 'dask' needs the 'distributed' package: pip install distributed") from None
        client = Client(scheduler) if scheduler else Client(n_workers=n_jobs, threads_per_worker=1)

    jobs = [
        (k, m, scenario_to_dict(s), str(Path(out_dir) / "routes" / f"{s.name}__{m}.json"))
        for k, s in enumerate(instances) for m in methods
    ]
    with parallel_backend(backend, n_jobs=n_jobs):
        gen = Parallel(return_as="generator")(
            delayed(_plan_one)(sd, m, params, rp, k) for k, m, sd, rp in jobs
        )
        rows = list(tqdm(gen, total=len(jobs), desc=desc, unit="route"))
    if client is not None:
        client.close()
    return rows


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
    return rows
