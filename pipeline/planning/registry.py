"""Method registry: ``plan(scenario, method, params)`` -> verified route mapping.

Each method is a function ``f(scenario, params) -> PlanResult`` living in the
module of its concept, named in :data:`pipeline.planning.methods.METHODS`
(re-exported here); they are imported lazily so that e.g. the graph method
does not pay for CasADi's import.
"""
from __future__ import annotations

import importlib
import time

import numpy as np

from ..core import interrupts
from ..core.errors import PipelineError
from ..core.routes import PlanResult, finish_route
from ..core.threads import one_thread
from ..core.scenario import Scenario
from .graph_stage import PlanningError
from .methods import METHODS
from .params import PlannerParams

__all__ = ["METHODS", "FALLBACKS", "PlanningError", "plan", "plan_result_to_route", "check_method"]


def check_method(name: str) -> None:
    """:class:`PlanningError` (with the nearest name) unless ``name`` is a method."""
    if name not in METHODS:
        from ..core.schema import did_you_mean

        guess = did_you_mean(name, METHODS)
        hint = f"did you mean {guess!r}? " if guess else ""
        raise PlanningError(f"unknown method {name!r}; {hint}choose one of {sorted(METHODS)}")


def _method(name: str):
    check_method(name)
    mod, fn = METHODS[name].split(":")
    return getattr(importlib.import_module(mod), fn)


def plan_result_to_route(scenario: Scenario, method: str, fn, params: PlannerParams) -> dict:
    """Time ``fn(scenario, params) -> PlanResult`` with one BLAS thread; evaluate and verify."""
    t0 = time.perf_counter()
    with one_thread():
        result = fn(scenario, params)
    runtime = time.perf_counter() - t0
    return finish_route(scenario, method, result, runtime)


def _straight_line(scenario: Scenario, params: PlannerParams) -> PlanResult:
    return PlanResult(path=np.vstack([scenario.start, scenario.goal]), status="straight_line",
                      stages={"straight_line": {}})


#: What a method degrades to when it raises a solver error or its route fails the
#: verifier: the graph-only route for the graph-based hierarchical methods, the
#: straight start->goal line for the continuous baselines. Only a fallback that
#: verifies is used.
FALLBACKS = {
    "hierarchical": ("graph", "pipeline.planning.graph_stage:plan_graph"),
    "hierarchical_coupled": ("graph", "pipeline.planning.graph_stage:plan_graph"),
    "hierarchical_polish": ("graph", "pipeline.planning.graph_stage:plan_graph"),
    "direct_ipopt": ("straight_line", _straight_line),
    "cmaes": ("straight_line", _straight_line),
    "direct_ipopt_warm": ("graph", "pipeline.planning.graph_stage:plan_graph"),
    "cmaes_warm": ("graph", "pipeline.planning.graph_stage:plan_graph"),
    "hierarchical_no_allocation": ("graph", "pipeline.planning.graph_stage:plan_graph"),
    "hierarchical_no_pruning": ("graph", "pipeline.planning.graph_stage:plan_graph"),
    "hierarchical_no_graph": ("straight_line", _straight_line),
}


def _fallback_route(scenario, method, params, reason, original, runtime) -> dict | None:
    if method not in FALLBACKS:
        return None
    name, fn = FALLBACKS[method]
    if isinstance(fn, str):
        mod, attr = fn.split(":")
        fn = getattr(importlib.import_module(mod), attr)
    t0 = time.perf_counter()
    try:
        with one_thread():
            res = fn(scenario, params)
    except PlanningError:
        return None
    finally:
        interrupts.check()
    route = finish_route(scenario, method, res, runtime + time.perf_counter() - t0)
    if not route["feasible"]:
        return None
    route["status"] = f"fallback_{name}"
    route["stages"] = {**route["stages"], "fallback": {
        "used": name, "reason": reason,
        "original_status": None if original is None else original["status"],
        "original_violations": None if original is None else original["verification"]["violations"],
        "original_objective": None if original is None else original["objective"],
    }, **({"original_stages": original["stages"]} if original is not None else {})}
    return route


def plan(scenario: Scenario, method: str, params: PlannerParams, *, fallback: bool = True) -> dict:
    """Run ``method`` on ``scenario`` and return the evaluated, verified route.

    Faults degrade instead of crashing: a solver that raises (anything but a
    :class:`~pipeline.core.errors.PipelineError`, which means bad input, or an interrupt / memory
    error) or a route the verifier rejects is replaced by the method's
    verified fallback (:data:`FALLBACKS`), with the reason in
    ``stages["fallback"]``. With no verified fallback the rejected route is
    returned (``feasible: false``), or, when the method raised, the straight
    line with the error in ``stages["fault"]`` (the verifier's verdict decides).
    ``fallback=False`` skips the fallback (a benchmark that wants the raw
    method's verdict); faults are still caught and reported the same way.

    An interrupt (SIGINT / SIGTERM, :mod:`pipeline.core.interrupts`) is never a
    fault: a solver that turned it into a failed solve, an exception or a
    degraded result still ends here in :class:`KeyboardInterrupt`, before any
    fallback is tried.
    """
    fn = _method(method)
    t0 = time.perf_counter()
    route, reason = None, None
    try:
        route = plan_result_to_route(scenario, method, fn, params)
    except (PipelineError, MemoryError):
        raise
    except Exception as exc:  # noqa: BLE001 - a solver fault is a result to degrade from
        reason = f"error: {type(exc).__name__}: {' '.join(str(exc).split())[:200]}"
    finally:
        interrupts.check()              # an interrupted solve is not a failed one: never fall back
    runtime = time.perf_counter() - t0
    if route is not None and route["feasible"]:
        return route
    if route is not None:
        reason = "rejected by the verifier: " + ", ".join(route["verification"]["violations"])
    fb = _fallback_route(scenario, method, params, reason, route, runtime) if fallback else None
    if fb is not None:
        return fb
    if route is not None:
        return route
    out = finish_route(scenario, method, _straight_line(scenario, params), runtime)
    out["status"] = "failed"
    out["stages"] = {"fault": {"reason": reason}}
    return out
