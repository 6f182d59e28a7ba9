"""Stage (i) as the planners call it: the globally optimal graph path within a budget,
and the graph-only baseline that follows it."""
from __future__ import annotations

import numpy as np

from ..core.errors import PipelineError
from ..core.graph import GraphError, route_distance, snap_to_vertex
from ..core.routes import PlanResult
from ..core.scenario import Scenario
from .graph_search import solve_graph_stage
from .params import GraphParams, PlannerParams

__all__ = ["PlanningError", "graph_stage", "graph_stage_details", "plan_graph"]


class PlanningError(PipelineError, RuntimeError):
    """The problem has no answer a planner can give (e.g. budget too short)."""


def graph_stage(scenario: Scenario, params: PlannerParams, *, budget_fraction: float):
    """Stage (i): the globally optimal graph path within ``budget_fraction * B``
    (never below the shortest path). Returns a ``GraphPathResult``.

    The hierarchical methods pass ``params.graph.budget_fraction``; the graph-only
    baseline passes 1.0 (the whole budget)."""

    if scenario.graph is None:
        raise PlanningError(f"scenario {scenario.name!r} has no 'graph'; graph-based methods need one")
    g = params.graph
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
            budget, method=g.method, time_limit=g.time_limit_s, snap_tol=g.snap_tol,
            weights=scenario.test_weights, node_limit=g.node_limit,
        )
    except GraphError as exc:
        raise PlanningError(str(exc)) from None


def _shortest_length(scenario: Scenario, g: GraphParams) -> float:
    """Shortest start-goal route on the scenario's graph (planning units; a round trip's
    shortest closed route when start and goal are one vertex)."""

    v = scenario.graph.vertices
    try:
        s = snap_to_vertex(v, scenario.start, g.snap_tol)
        t = snap_to_vertex(v, scenario.goal, g.snap_tol)
    except GraphError as exc:
        raise PlanningError(str(exc)) from None
    return route_distance(scenario.graph, s, t)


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


def plan_graph(scenario: Scenario, params: PlannerParams) -> PlanResult:
    """Graph-only baseline: the polyline through the optimal path's vertices (full budget)."""
    res = graph_stage(scenario, params, budget_fraction=1.0)
    path = scenario.graph.vertices[np.asarray(res.path)]
    path[0], path[-1] = scenario.start, scenario.goal
    return PlanResult(path=path, status=res.status, stages={"graph": graph_stage_details(res)})
