"""Method registry: ``plan(scenario, method, params)`` -> verified route mapping.

Each method is a function ``f(scenario, params) -> PlanResult`` living in the
module of its concept; they are imported lazily so that e.g. the graph method
does not pay for CasADi's import.
"""
from __future__ import annotations

import importlib
import time

import numpy as np
from threadpoolctl import threadpool_limits

from .errors import PipelineError
from .routes import PlanResult, finish_route
from .scenario import Scenario

__all__ = ["METHODS", "PlanningError", "plan", "plan_result_to_route", "plan_graph", "graph_stage",
           "graph_stage_details"]

METHODS = {
    "graph": "pipeline.planners:plan_graph",
    "hierarchical": "pipeline.refinement:plan_hierarchical",
    "direct_ipopt": "pipeline.baselines:plan_direct_ipopt",
    "cmaes": "pipeline.baselines:plan_cmaes",
}


class PlanningError(PipelineError, RuntimeError):
    """The problem has no answer a planner can give (e.g. budget too short)."""


def _method(name: str):
    if name not in METHODS:
        raise PlanningError(f"unknown method {name!r}; choose one of {sorted(METHODS)}")
    mod, fn = METHODS[name].split(":")
    return getattr(importlib.import_module(mod), fn)


def graph_stage(scenario: Scenario, params: dict, budget_fraction: float = 1.0):
    """Stage (i): the globally optimal graph path within ``budget_fraction * B``
    (never below the shortest path). Returns a ``GraphPathResult``."""
    from .graph import GraphError, solve_graph_stage

    if scenario.graph is None:
        raise PlanningError(f"scenario {scenario.name!r} has no 'graph'; graph-based methods need one")
    g = params["graph"]
    frac = float(budget_fraction)
    if not 0.0 < frac <= 1.0:
        raise PlanningError(f"params key 'graph.budget_fraction' must lie in (0, 1], got {frac}")
    budget = scenario.budget
    if frac < 1.0:
        budget = max(frac * budget, _shortest_length(scenario, g) * (1 + 1e-12))
        budget = min(budget, scenario.budget)
    try:
        return solve_graph_stage(
            scenario.graph, scenario.kernel, scenario.test_points, scenario.start, scenario.goal,
            budget, method=g["method"], time_limit=float(g["time_limit_s"]),
            snap_tol=float(g["snap_tol"]),
        )
    except GraphError as exc:
        raise PlanningError(str(exc)) from None


def _shortest_length(scenario: Scenario, g: dict) -> float:
    """Shortest start-goal distance on the scenario's graph (planning units)."""
    from .graph import GraphError, shortest_path_lengths, snap_to_vertex

    v = scenario.graph.vertices
    try:
        s = snap_to_vertex(v, scenario.start, float(g["snap_tol"]))
        t = snap_to_vertex(v, scenario.goal, float(g["snap_tol"]))
    except GraphError as exc:
        raise PlanningError(str(exc)) from None
    return float(shortest_path_lengths(scenario.graph, s)[t])


def graph_stage_details(res) -> dict:
    """JSON-ready summary of a ``GraphPathResult`` for a route's ``stages``."""
    return {
        "path_vertices": [int(i) for i in res.path],
        "objective_at_vertices": float(res.objective),
        "length": float(res.length),
        "optimal": bool(res.optimal),
        "gap": float(res.gap),
        "solver": res.solver,
        "status": res.status,
        "stats": res.stats,
        "runtime_s": float(res.runtime_s),
    }


def plan_graph(scenario: Scenario, params: dict) -> PlanResult:
    """Graph-only baseline: the polyline through the optimal path's vertices (full budget)."""
    res = graph_stage(scenario, params, budget_fraction=1.0)
    path = scenario.graph.vertices[np.asarray(res.path)]
    path[0], path[-1] = scenario.start, scenario.goal
    return PlanResult(path=path, status=res.status, stages={"graph": graph_stage_details(res)})


def plan_result_to_route(scenario: Scenario, method: str, fn, params: dict) -> dict:
    """Time ``fn(scenario, params) -> PlanResult`` with one BLAS thread; evaluate and verify."""
    t0 = time.perf_counter()
    with threadpool_limits(1):
        result = fn(scenario, params)
    runtime = time.perf_counter() - t0
    return finish_route(scenario, method, result, runtime)


def plan(scenario: Scenario, method: str, params: dict) -> dict:
    """Run ``method`` on ``scenario`` and return the evaluated, verified route."""
    return plan_result_to_route(scenario, method, _method(method), params)
