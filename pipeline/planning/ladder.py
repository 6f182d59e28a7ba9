"""The budget ladder: a loose budget never buys a worse route than half of it.

With a fixed count of measurements the hierarchical methods are not monotone in the budget
``B``: where the allocation's coverage saturates it hands out the whole budget, the segment
NLPs use much of it, and the longer route spreads its measurements thinner (on the tuning
split J at B = 56 was above J at B = 28 on 19 of 48 instances; `docs/benchmarks.md`). Every
route planned for ``B / 2`` is feasible for ``B``, so when ``B`` is at least
``refinement.budget_ladder`` times the length of the graph path the method chose, the method
also plans for ``B / 2`` (which may climb down again) and keeps the route with the lower J,
evaluated for the scenario as given. ``stages["ladder"]`` records the rungs; the anytime log
(``stages["anytime"]``) runs on over both plans.
"""
from __future__ import annotations

import dataclasses
import time
from typing import Callable

from ..core.routes import PlanResult
from ..core.scenario import Scenario
from .graph_stage import PlanningError
from .params import PlannerParams

__all__ = ["with_budget_ladder"]


def with_budget_ladder(plan_once: Callable[[Scenario, PlannerParams], PlanResult], scenario: Scenario,
                       params: PlannerParams) -> PlanResult:
    """``plan_once(scenario, params)``, or its run at half the budget when that scores a lower J.

    ``refinement.budget_ladder`` (null: off) is the ratio ``B / L_graph`` at or above which
    the half budget is tried; ``L_graph`` is the length (planning units) of the graph path in
    ``stages["graph"]["length"]``. The half-budget run applies the same rule, so the rungs
    are ``B, B/2, B/4, ...`` while the ratio holds. ``stages["ladder"]`` of the returned
    result: ``objective`` and ``half_budget_objective`` (J of the two routes, both evaluated
    with ``scenario``), ``kept`` (``"full"`` or ``"half"``), ``runtime_s`` of the half-budget
    run, and ``below``: the half-budget run's own ladder record, if it climbed down again.
    """
    from .refinement import route_objective

    result = plan_once(scenario, params)
    ratio = params.refinement.budget_ladder
    length = result.stages.get("graph", {}).get("length")
    if ratio is None or not length or scenario.budget < ratio * float(length):
        return result
    t0 = time.perf_counter()
    half = dataclasses.replace(scenario, budget=0.5 * scenario.budget)
    try:
        lower = with_budget_ladder(plan_once, half, params)
    except PlanningError:       # no graph path within the smaller budget: keep the one rung
        return result
    j_full = route_objective(scenario, result.path)
    j_low = route_objective(scenario, lower.path)
    chosen = result if j_full <= j_low else lower
    stages = dict(chosen.stages)
    if "anytime" in result.stages:      # the routes held over both runs, on the first run's clock
        first = result.stages["anytime"]
        offset = first[-1][0] if first else 0.0
        merged = [*first, *([t + offset, j, f"half_budget:{lab}"]
                            for t, j, lab in lower.stages.get("anytime", []))]
        t_end = max(offset + time.perf_counter() - t0, merged[-1][0] if merged else 0.0)
        stages["anytime"] = [*merged, [t_end, float(min(j_full, j_low)), "ladder"]]
    stages["ladder"] = {"budget": float(scenario.budget), "objective": float(j_full),
                        "half_budget_objective": float(j_low), "ratio": float(ratio),
                        "graph_length": float(length), "kept": "full" if chosen is result else "half",
                        "runtime_s": time.perf_counter() - t0,
                        **({"below": lower.stages["ladder"]} if "ladder" in lower.stages else {})}
    return PlanResult(path=chosen.path, status=chosen.status, stages=stages)
