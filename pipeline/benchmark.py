"""The synthetic cluttered-environment benchmark (paper Sec. "Comparisons in
obstacle-cluttered environments").

The map (domain, twelve convex obstacles, 11-vertex / 22-edge graph, kernel,
budget) is the fixed file ``data/scenarios/synthetic_cluttered.yaml``.
Instances differ by seed: start and goal are graph vertices at least
``min_separation`` apart and ``n_test_points`` test points are uniform in
free space. Every (instance, method) pair is planned in a joblib process
pool, every route is written and verified, and one CSV row per pair records
objective, runtime, length, feasibility (the verifier's) and solver status.
"""
from __future__ import annotations

import csv
import dataclasses
import traceback
from pathlib import Path

import numpy as np

from .scenario import Scenario, points_in_free_space, scenario_to_dict

__all__ = ["DEFAULT_PARAMS", "synthetic_instance", "run_pairs", "ROW_FIELDS", "write_rows", "read_rows"]

#: Defaults of the ``benchmark_synthetic`` params section.
DEFAULT_PARAMS: dict = {
    "map": "data/scenarios/synthetic_cluttered.yaml",
    "n_instances": 20,
    "seed": 0,
    "n_test_points": 35,
    # 60 samples over a 14 m budget are 0.23 m apart, 0.67 kernel lengthscales:
    # consecutive samples' kernels overlap, so the measurement model sees the
    # route continuously rather than as a few isolated points, and every
    # method is scored with the same count.
    "n_measurements": 60,
    "min_separation": 1.0,
    "methods": ["hierarchical", "graph", "direct_ipopt", "cmaes"],
    "n_jobs": 2,
    "backend": "loky",          # or "dask" (needs the 'distributed' package)
    "scheduler": None,          # dask scheduler address; None: a local cluster
    "out_dir": "data/processed/synthetic",
    "report_dir": "reports/synthetic",
    "metrics": "metrics/benchmark_synthetic.json",
    "figure_instance": 0,
    "direct_candidates": 4,     # nearby initial-guess pairs tried for the two-panel figure
    # the goal: hierarchical at least this many times faster (median runtime)
    "speedup_targets": {"direct_ipopt": 10.0, "cmaes": 20.0},
}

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


def synthetic_instance(base: Scenario, seed: int, *, n_test_points: int = 35,
                       n_measurements: int | None = None, min_separation: float = 1.0) -> Scenario:
    """Instance ``seed`` of the map ``base``: random start/goal vertices and test points.

    Start and goal are distinct graph vertices at least ``min_separation``
    apart (planning units); test points (n_test_points, 2) are uniform over
    the free space (rejection sampling). Deterministic in ``seed``.
    """
    rng = np.random.default_rng(seed)
    v = base.graph.vertices
    d = np.linalg.norm(v[:, None] - v[None], axis=2)
    pairs = np.argwhere(np.triu(d >= min_separation, 1))
    if len(pairs) == 0:
        raise ValueError(f"no pair of graph vertices is {min_separation} apart")
    i, j = pairs[rng.integers(len(pairs))]
    if rng.random() < 0.5:
        i, j = j, i
    dom = base.domain
    pts = np.empty((0, 2))
    while len(pts) < n_test_points:
        cand = rng.uniform([dom.xmin, dom.ymin], [dom.xmax, dom.ymax], size=(4 * n_test_points, 2))
        pts = np.vstack([pts, cand[points_in_free_space(base, cand, tol=0.0)]])
    return dataclasses.replace(
        base,
        name=f"{base.name}_{seed:03d}",
        start=v[i].copy(),
        goal=v[j].copy(),
        test_points=pts[:n_test_points],
        n_measurements=int(n_measurements or base.n_measurements),
        meta={**base.meta, "seed": int(seed), "start_vertex": int(i), "goal_vertex": int(j)},
    )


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
    from .planners import plan
    from .routes import write_route
    from .scenario import scenario_from_dict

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
            from .errors import PipelineError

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
    from .io import atomic_path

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
