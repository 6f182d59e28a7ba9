"""The random-layout benchmark: instances over seeded layouts, and its targets.

Three disjoint seed ranges, one per role: ``tuning`` (``tuning_seed``: every tuned
parameter is chosen on these layouts only), ``validation`` (``validation_seed``:
looked at sparingly while developing) and ``test`` (``test_seed``, with its own layout
counts ``test_kinds``: run once for the published numbers). Layout ``j`` of kind
``k`` (``k``-th entry of the split's kinds) has seed ``base + 100 k + j``; its
instance ``i`` has seed ``1000 * layout_seed + i``.
"""
from __future__ import annotations

import math

import numpy as np

from .layouts import random_layout
from .synthetic import synthetic_instance, win_counts

__all__ = ["random_instances", "split_layouts", "unused_budget", "check_random_targets", "reviewer_targets",
           "TUNED_BASELINES"]

def random_instances(bench, split: str | None = None) -> list:
    """All instances (scenarios) of ``split`` (default: ``bench.split``), in a fixed order.

    ``bench`` is the validated ``benchmark_random`` section
    (:class:`~pipeline.stages.params.BenchmarkRandomParams`).
    """
    split = split or bench.split
    base_seed, kinds = split_layouts(bench, split)
    out = []
    for k, (kind, count) in enumerate(kinds.items()):
        for j in range(int(count)):
            lseed = base_seed + 100 * k + j
            lay = random_layout(lseed, kind, n_measurements=bench.n_measurements)
            for i in range(bench.instances_per_layout):
                s = synthetic_instance(lay, 1000 * lseed + i, n_test_points=bench.n_test_points,
                                       n_measurements=bench.n_measurements,
                                       min_separation=bench.min_separation)
                s.meta.update(layout_kind=kind, layout_seed=lseed)
                out.append(s)
    return out


def split_layouts(bench, split: str) -> tuple[int, dict]:
    """(first layout seed, layouts per kind) of ``split`` (tuning, validation or test)."""
    if split == "tuning":
        return bench.tuning_seed, dict(bench.kinds)
    if split == "validation":
        return bench.validation_seed, dict(bench.kinds)
    if split == "test":
        return bench.test_seed, dict(bench.test_kinds)
    raise ValueError(f"unknown split {split!r}; choose tuning, validation or test")


def unused_budget(route: dict) -> float:
    """Budget left unused by a route, as a fraction of B."""
    return max(0.0, 1.0 - float(route["length"]) / float(route["budget"]))


def _median(x) -> float:
    x = [v for v in x if np.isfinite(v)]
    return float(np.median(x)) if x else math.nan


def _win_rate(rows, ours, other) -> float:
    w = win_counts(rows, ours, [ours, other]).get(other)
    if not w:
        return math.nan
    n = w["wins"] + w["ties"] + w["losses"]
    return w["wins"] / n if n else math.nan


def _target(measured, op, goal, *, never_ok: bool = False) -> dict:
    """``{"measured", "goal", "met"}``; NaN never meets a goal. With ``never_ok`` a measured
    +infinity (a baseline that never reached our J) meets a ``>=`` goal, and the record says
    ``never_reached`` (strict JSON writes the infinity as null)."""
    m = float(measured)
    if never_ok and op == ">=" and m == np.inf:
        return {"measured": m, "goal": f"{op} {goal:g}", "met": True, "never_reached": True}
    ok = bool(np.isfinite(m) and (m <= goal if op == "<=" else m >= goal))
    return {"measured": m, "goal": f"{op} {goal:g}", "met": ok}


def check_random_targets(rows: list[dict], kinds: dict) -> dict:
    """The random-layout benchmark's targets on its rows (one row per instance and method).

    ``kinds`` maps instance index -> layout kind. ``rows`` need ``unused_budget``
    for ``hierarchical``. Returns a JSON-ready mapping with measured/goal/met.
    """
    methods = sorted({r["method"] for r in rows})
    hier = [m for m in methods if m.startswith("hierarchical")]

    def med(m, subset=None, key="objective", feasible=True):
        return _median([r[key] for r in rows if r["method"] == m and (r["feasible"] or not feasible)
                        and (subset is None or r["instance"] in subset)])

    best = min(hier, key=lambda m: med(m)) if hier else None
    out: dict = {"best_variant": best}
    if best is None:
        return out
    t: dict = {}
    if "graph" in methods:
        t["best_median_J_over_graph"] = _target(med(best) / med("graph"), "<=", 0.65)
        t["best_win_rate_vs_graph"] = _target(_win_rate(rows, best, "graph"), ">=", 0.95)
    if "cmaes" in methods:
        t["best_win_rate_vs_cmaes"] = _target(_win_rate(rows, best, "cmaes"), ">=", 0.80)
        t["cmaes_runtime_over_best"] = _target(
            med("cmaes", key="runtime_s", feasible=False) / med(best, key="runtime_s", feasible=False), ">=", 20.0)
    if "hierarchical" in methods:
        t["best_runtime_over_hierarchical"] = _target(
            med(best, key="runtime_s", feasible=False) / med("hierarchical", key="runtime_s", feasible=False),
            "<=", 3.0)
        by = {(r["instance"], r["method"]): r for r in rows}
        worse = [k for (k, m), r in by.items() if m == "hierarchical" and (k, "graph") in by
                 and (not r["feasible"] or r["objective"] > by[(k, "graph")]["objective"] + 1e-9)]
        t["hierarchical_instances_worse_than_graph"] = _target(float(len(worse)), "<=", 0)
        out["hierarchical_worse_than_graph"] = sorted(worse)
        t["hierarchical_median_unused_budget_fraction"] = _target(
            med("hierarchical", key="unused_budget", feasible=False), "<=", 0.02)
    open_set = {k for k, kind in kinds.items() if kind == "open"}
    if open_set:
        bo = min(hier, key=lambda m: med(m, open_set))
        out["best_variant_open"] = bo
        if "sgptools" in methods:
            sub = [r for r in rows if r["instance"] in open_set]
            t["open_best_median_J_over_sgptools"] = _target(med(bo, open_set) / med("sgptools", open_set), "<=", 1.0)
            t["open_best_win_rate_vs_sgptools"] = _target(_win_rate(sub, bo, "sgptools"), ">=", 0.70)
        else:
            out["sgptools"] = "not installed: open-water targets against it not measured"
        t["open_best_median_runtime_s"] = _target(med(bo, open_set, key="runtime_s", feasible=False), "<=", 1.0)
    ours = [r for r in rows if r["method"] in hier + ["graph"]]
    t["all_our_routes_verified"] = _target(float(sum(not r["feasible"] for r in ours)), "<=", 0)
    out["targets"] = t
    out["all_met"] = bool(all(v["met"] for v in t.values()))
    return out


#: the tuned, warm-started baselines the best variant must beat.
TUNED_BASELINES = ("direct_ipopt_warm", "cmaes_warm")


def reviewer_targets(analysis: dict, rows: list[dict]) -> dict:
    """Targets against tuned baselines, with intervals (JSON-ready, measured/goal/met each):

    * the best variant beats each tuned warm baseline on >= 80% of instances, with the
      interval's lower end >= 65%;
    * at the best variant's runtime, every baseline holds a worse J on >= 90% of instances;
    * CMA-ES (cold and warm) needs >= 20x the best variant's runtime to reach its J
      (median over instances; never reaching counts as infinite);
    * ``hierarchical`` >= 20x faster than cold CMA-ES in median runtime;
    * every route of the hierarchical variants and ablations verified.
    """
    best = analysis["best_variant"]
    t: dict = {}
    comp = {(c["method"], c["baseline"]): c for c in analysis["comparisons"]}
    for b in TUNED_BASELINES:
        c = comp.get((best, b))
        if c is None:
            continue
        t[f"best_win_rate_vs_{b}"] = {**_target(c["win_rate"], ">=", 0.80),
                                      "ci": [c["win_rate_ci_low"], c["win_rate_ci_high"]], "n": c["n"]}
        t[f"best_win_rate_ci_low_vs_{b}"] = _target(c["win_rate_ci_low"], ">=", 0.65)
    for a in analysis["anytime"]:
        t[f"{a['baseline']}_worse_at_best_runtime"] = {
            **_target(a["worse_at_our_runtime"], ">=", 0.90),
            "ci": [a["worse_ci_low"], a["worse_ci_high"]], "n": a["n"]}
        if a["baseline"] in ("cmaes", "cmaes_warm"):
            t[f"{a['baseline']}_time_to_reach_best_over_best_runtime"] = {
                **_target(a["reach_ratio_median"], ">=", 20.0, never_ok=True),
                "ci": [a["reach_ratio_ci_low"], a["reach_ratio_ci_high"]], "n": a["n"],
                "reached_share": a["reached_share"]}
    summ = {s["method"]: s for s in analysis["summary"]}
    if "hierarchical" in summ and "cmaes" in summ:
        t["cmaes_runtime_over_hierarchical"] = _target(
            summ["cmaes"]["runtime_median_s"] / summ["hierarchical"]["runtime_median_s"], ">=", 20.0)
    ours = [r for r in rows if r["method"] in analysis["roles"]["variants"] + analysis["roles"]["ablations"]]
    t["all_hierarchical_routes_verified"] = _target(float(sum(not r["feasible"] for r in ours)), "<=", 0)
    return {"best_variant": best, "targets": t, "all_met": bool(all(v["met"] for v in t.values()))}
