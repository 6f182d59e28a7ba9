"""The benchmarks on a real cluster engine: run_pairs on a dask.distributed LocalCluster gives
the process backend's routes, route for route; an unknown backend name is an error."""
from __future__ import annotations

import json

import numpy as np
import pytest

from pipeline.core.errors import PipelineError
from pipeline.experiments.budgets import budget_scenarios, plan_budgets
from pipeline.experiments.runner import check_backend, run_pairs
from pipeline.planning.params import PlannerParams

distributed = pytest.importorskip("distributed", reason='needs the [distributed] extra: pip install -e ".[distributed]"')

METHODS = ["hierarchical", "graph"]


def _routes(rows):
    out = {}
    for r in rows:
        route = json.loads(open(r["route_file"]).read())
        out[(r["instance"], r["method"])] = route
    return out


def test_dask_local_cluster_equals_process_backend(scenario, tmp_path):
    from dask.distributed import LocalCluster

    params = PlannerParams()
    instances, _ = budget_scenarios(scenario, [7.0, 8.0])
    proc = run_pairs(instances, METHODS, params, tmp_path / "proc", n_jobs=2, backend="processes")
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        dask_rows = run_pairs(instances, METHODS, params, tmp_path / "dask", n_jobs=2, backend="dask",
                              scheduler=cluster.scheduler_address)
    assert [(r["instance"], r["method"]) for r in dask_rows] == [(r["instance"], r["method"]) for r in proc]
    assert all(r["feasible"] for r in proc + dask_rows)
    a, b = _routes(proc), _routes(dask_rows)
    for key in a:
        np.testing.assert_array_equal(np.asarray(a[key]["path"]), np.asarray(b[key]["path"]))
        np.testing.assert_array_equal(np.asarray(a[key]["measurements"]), np.asarray(b[key]["measurements"]))
        assert a[key]["objective"] == b[key]["objective"]
        assert a[key]["status"] == b[key]["status"]
    for x, y in zip(proc, dask_rows):
        assert x["objective"] == y["objective"] and x["status"] == y["status"]


def test_unknown_backend_is_an_error_everywhere(scenario, tmp_path):
    with pytest.raises(PipelineError, match="unknown parallel backend 'loky'"):
        check_backend("loky")
    with pytest.raises(PipelineError, match="unknown parallel backend 'loky'"):
        run_pairs([scenario], ["graph"], PlannerParams(), tmp_path, n_jobs=1, backend="loky")
    with pytest.raises(PipelineError, match="unknown parallel backend 'threads'"):
        plan_budgets([([scenario], ["graph"])], PlannerParams(), tmp_path, n_jobs=1, backend="threads")
    assert not (tmp_path / "routes").exists()      # refused before any work
