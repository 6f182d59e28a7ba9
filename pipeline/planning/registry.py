"""Method registry: ``plan(scenario, method, params)`` -> verified route mapping.

Each method is a function ``f(scenario, params) -> PlanResult`` living in the
module of its concept; they are imported lazily so that e.g. the graph method
does not pay for CasADi's import.
"""
from __future__ import annotations

import importlib
import time

from threadpoolctl import threadpool_limits

from ..core.routes import finish_route
from ..core.scenario import Scenario
from .graph_stage import PlanningError

__all__ = ["METHODS", "PlanningError", "plan", "plan_result_to_route"]

METHODS = {
    "graph": "pipeline.planning.graph_stage:plan_graph",
    "hierarchical": "pipeline.planning.refinement:plan_hierarchical",
    "hierarchical_coupled": "pipeline.planning.coupled:plan_hierarchical_coupled",
    "hierarchical_polish": "pipeline.planning.polish:plan_hierarchical_polish",
    "direct_ipopt": "pipeline.planning.baselines:plan_direct_ipopt",
    "cmaes": "pipeline.planning.baselines:plan_cmaes",
    # optional extra [peers]; raises a PlanningError naming the extra when not installed
    "sgptools": "pipeline.planning.peers:plan_sgptools",
}


def _method(name: str):
    if name not in METHODS:
        raise PlanningError(f"unknown method {name!r}; choose one of {sorted(METHODS)}")
    mod, fn = METHODS[name].split(":")
    return getattr(importlib.import_module(mod), fn)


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
