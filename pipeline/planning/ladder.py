"""Plan again and keep the better route: the budget ladder and the graph-fraction retry.

**The budget ladder**: a loose budget never buys a worse route than half of it.

With a fixed count of measurements the hierarchical methods are not monotone in the budget
``B``: where the allocation's coverage saturates it hands out the whole budget, the segment
NLPs use much of it, and the longer route spreads its measurements thinner (on the tuning
split J at B = 56 was above J at B = 28 on 19 of 48 instances; `docs/benchmarks.md`). Every
route planned for ``B / 2`` is feasible for ``B``, so when ``B`` is at least
``refinement.budget_ladder`` times the length of the graph path the method chose, the method
also plans for ``B / 2`` (which may climb down again) and keeps the route with the lower J,
evaluated for the scenario as given. ``stages["ladder"]`` records the rungs; the anytime log
(``stages["anytime"]``, :func:`chain_anytime`) runs on over both plans.

**The graph-fraction retry**: the graph stage plans within ``graph.budget_fraction * B`` and
leaves the rest of ``B`` to the curves. Where curves buy little (many small obstacles, or underway
sampling, where the longer full-budget graph route simply takes more measurements), the refined
route can lose to the best graph route within the whole budget, and the safeguard returns that
graph route (status ``graph_fallback``): the method then gains nothing. On a fallback
:func:`with_fraction_retry` plans again with the fraction halfway to 1 (0.8 -> 0.9 -> 0.95), at
most ``refinement.fallback_fraction_retries`` times while the route still falls back, and keeps the
lowest J (scaling benchmark, 2,000 obstacles, seed 0: 164.7, the graph route, -> 162.2 at 0.9; the
large Arctic case: 6.480 -> 6.400). ``stages["fraction_retry"]`` records each run.
"""
from __future__ import annotations

import dataclasses
import math
import time
from typing import Callable

from ..core.routes import PlanResult
from ..core.scenario import Scenario
from .graph_stage import PlanningError
from .params import PlannerParams

__all__ = ["with_budget_ladder", "with_fraction_retry", "chain_anytime"]


def with_budget_ladder(plan_once: Callable[[Scenario, PlannerParams], PlanResult], scenario: Scenario,
                       params: PlannerParams) -> PlanResult:
    """``plan_once(scenario, params)``, or its run at half the budget when that scores a lower J.

    ``refinement.budget_ladder`` (null: off) is the ratio ``B / L_graph`` at or above which
    the half budget is tried; ``L_graph`` is the length (planning units) of the graph path in
    ``stages["graph"]["length"]``. The half-budget run applies the same rule, so the rungs
    are ``B, B/2, B/4, ...`` while the ratio holds; when that would be more than
    ``refinement.budget_ladder_rungs`` rungs below B, the rung below B is the one from which
    that many reach the bottom (:func:`_next_rung`; ``lower_budget`` in the record).
    ``stages["ladder"]`` of the returned result: ``objective`` and ``half_budget_objective``
    (J of the two routes, both evaluated with ``scenario``), ``kept`` (``"full"`` or ``"half"``),
    ``runtime_s`` of the half-budget run, and ``below``: the half-budget run's own ladder record,
    if it climbed down again.
    """
    from .refinement import route_objective

    t_start = time.perf_counter()
    result = plan_once(scenario, params)
    ratio = params.refinement.budget_ladder
    length = result.stages.get("graph", {}).get("length")
    if ratio is None or not length or scenario.budget < ratio * float(length):
        return result
    t0 = time.perf_counter()
    half = dataclasses.replace(scenario, budget=_next_rung(float(scenario.budget), float(length), ratio,
                                                           params.refinement.budget_ladder_rungs))
    try:
        lower = with_budget_ladder(plan_once, half, params)
    except PlanningError:       # no graph path within the smaller budget: keep the one rung
        return result
    j_full = route_objective(scenario, result.path)
    j_low = route_objective(scenario, lower.path)
    chosen = result if j_full <= j_low else lower
    stages = dict(chosen.stages)
    if "anytime" in result.stages:
        stages["anytime"] = chain_anytime(
            [(0.0, result.stages["anytime"], ""), (t0 - t_start, lower.stages.get("anytime", []), "half_budget:")],
            time.perf_counter() - t_start, min(j_full, j_low), "ladder")
    stages["ladder"] = {"budget": float(scenario.budget), "objective": float(j_full),
                        "half_budget_objective": float(j_low), "lower_budget": float(half.budget),
                        "ratio": float(ratio),
                        "graph_length": float(length), "kept": "full" if chosen is result else "half",
                        "runtime_s": time.perf_counter() - t0,
                        **({"below": lower.stages["ladder"]} if "ladder" in lower.stages else {})}
    return PlanResult(path=chosen.path, status=chosen.status, stages=stages)


def _next_rung(budget: float, length: float, ratio: float, max_rungs: int) -> float:
    """The budget of the rung below ``budget``: ``budget / 2``, or, when the halvings that keep
    ``budget / 2^i >= ratio x length`` (then one more) would be more than ``max_rungs``, the
    budget from which ``max_rungs`` rungs reach the bottom (the rungs near the graph path's
    length are the ones whose routes can differ; a budget of 1e9 took 25 plans)."""
    n_rungs = math.floor(math.log2(budget / (ratio * length))) + 1
    return budget / 2.0 ** max(1, n_rungs - max_rungs + 1)


def with_fraction_retry(plan_once: Callable[[Scenario, PlannerParams], PlanResult], scenario: Scenario,
                        params: PlannerParams) -> PlanResult:
    """``plan_once(scenario, params)``, or a run with a larger ``graph.budget_fraction`` when the
    first falls back to a graph route and the retry scores a lower J (module docstring).

    A retry runs only when the result's status is ``graph_fallback``, ``graph.budget_fraction``
    is below 1 and ``refinement.fallback_fraction_retries`` is positive; retry ``k`` uses the
    fraction ``f_k = (1 + f_{k-1}) / 2``, and the retries stop at the first run that does not
    fall back. ``stages["fraction_retry"]`` of the returned result: ``runs``, one record per run
    (``budget_fraction``, ``objective``: J evaluated with ``scenario``, ``status``,
    ``start_s`` / ``end_s``: its wall-clock window in seconds from the first run's start, and its
    stage ``timings`` and ``polish_s``, so that a benchmark can time every run's stages),
    ``kept`` (the index of the run returned) and ``runtime_s`` of all runs. The anytime log runs
    on over every run (:func:`chain_anytime`).
    """
    t0 = time.perf_counter()
    result = plan_once(scenario, params)
    n, frac = params.refinement.fallback_fraction_retries, params.graph.budget_fraction
    if n <= 0 or frac >= 1.0 or result.status != "graph_fallback":
        return result
    runs = [_run_record(scenario, result, frac, 0.0, time.perf_counter() - t0)]
    results = [result]
    for _ in range(n):
        frac = 0.5 * (1.0 + frac)
        start = time.perf_counter() - t0
        try:
            r = plan_once(scenario, params.with_overrides({"graph": {"budget_fraction": frac}}))
        except PlanningError:       # no graph path within the new fraction: keep what there is
            break
        results.append(r)
        runs.append(_run_record(scenario, r, frac, start, time.perf_counter() - t0))
        if r.status != "graph_fallback":
            break
    kept = min(range(len(runs)), key=lambda i: (runs[i]["objective"], i))
    chosen = results[kept]
    stages = dict(chosen.stages)
    if "anytime" in result.stages:
        stages["anytime"] = chain_anytime(
            [(run["start_s"], res.stages.get("anytime", []), "" if i == 0 else f"fraction_{run['budget_fraction']:g}:")
             for i, (run, res) in enumerate(zip(runs, results))],
            runs[-1]["end_s"], runs[kept]["objective"], "fraction_retry")
    stages["fraction_retry"] = {"runs": runs, "kept": int(kept), "runtime_s": runs[-1]["end_s"]}
    return PlanResult(path=chosen.path, status=chosen.status, stages=stages)


def chain_anytime(runs: list, t_end: float, j_final: float, label: str) -> list:
    """The anytime log (``[t_s, J, label]`` entries) of consecutive plans on the first one's clock.

    ``runs``: ``(start_s, entries, tag)`` per plan, ``start_s`` its start in seconds on that clock;
    its entries are shifted by ``start_s`` (never before the previous entry) and their labels
    prefixed with ``tag``. J is the best held so far (the method keeps the best route of all its
    plans), and a last entry ``[t_end, J, label]`` holds the route returned, of J ``j_final``.
    """
    merged, best = [], float("inf")
    for start, entries, tag in runs:
        offset = max(float(start), merged[-1][0] if merged else 0.0)
        for t, j, lab in entries:
            best = min(best, float(j))
            merged.append([offset + float(t), best, f"{tag}{lab}"])
    t_end = max(float(t_end), merged[-1][0] if merged else 0.0)
    return [*merged, [t_end, min(best, float(j_final)), label]]


def _run_record(scenario: Scenario, result: PlanResult, fraction: float, start: float, end: float) -> dict:
    """One run's record in ``stages["fraction_retry"]["runs"]`` (:func:`with_fraction_retry`)."""
    from .refinement import route_objective

    return {"budget_fraction": float(fraction), "objective": float(route_objective(scenario, result.path)),
            "status": result.status, "start_s": float(start), "end_s": float(end),
            "timings": {k: float(v) for k, v in result.stages.get("timings", {}).items()},
            "polish_s": float(result.stages.get("polish", {}).get("runtime_s", 0.0))}
