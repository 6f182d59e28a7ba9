"""Stage ``arctic_summary``: one table and one figure across the ice cases, and the Arctic targets.

Reads ``<arctic_plan.metrics_dir>/<case>.json`` of every case; writes
``<report_dir>/summary.{csv,md,tex}``, ``summary.{pdf,png}`` (weighted RMSE of
graph-only and the best hierarchical variant per case, setting and budget,
with intervals, against the prior-only map) and the metrics file with every
target evaluated (met / missed, with the numbers).
"""
from __future__ import annotations

from ..core.io import read_json, write_json
from ..core.paths import project_path as _path
from .errors import StageError
from .params import Params

__all__ = ["run_arctic_summary", "evaluate_targets"]

def _headroom(best: dict, graph: dict, bound: dict) -> dict:
    """What limits the best variant's change against graph-only, as relative changes of the same
    cruise means: ``expected_vs_graph`` (the GP's own expected weighted RMSE, which the planner
    lowers) and ``greedy_vs_graph`` (the realised weighted RMSE of as many stations placed
    anywhere, with no route joining them; ``greedy_vs_prior`` against the prior-only map); None where a
    number is missing."""
    def rel(a, b):
        return None if a is None or not b else float(a / b - 1.0)

    gc, bc = graph.get("cruises", {}), best.get("cruises", {})
    greedy = bound.get("greedy_stations", {})
    return {"expected_vs_graph": rel(bc.get("expected_weighted_rmse"), gc.get("expected_weighted_rmse")),
            "greedy_vs_graph": rel(greedy.get("weighted_rmse"), gc.get("weighted_rmse")),
            "greedy_vs_prior": rel(greedy.get("weighted_rmse"), bc.get("prior_weighted_rmse"))}


def evaluate_targets(case_results: dict, target_case: str, min_below_graph: float, min_below_prior: float) -> dict:
    """Each Arctic target with its numbers and ``met``: on every case the best variant below graph-only
    at the high budget; on ``target_case`` at least ``min_below_graph`` (a fraction) below graph-only,
    the high budget below the low one, and at the high budget at least ``min_below_prior`` below the
    prior-only map.

    The best variant is chosen per (case, setting, budget) as the verified
    hierarchical variant with the lowest mean weighted RMSE; a target holds when
    it holds for some setting (say which) with the 95% interval of the paired
    difference excluding zero.
    """
    from ..reporting.arctic_tables import best_variant

    out = {"every_case_below_graph": {}, "target_case": target_case}
    for case, res in case_results.items():
        high, low = res["high_budget"], res["low_budget"]
        rows = []
        for st, sres in res["settings"].items():
            for b in (low, high):
                plans = sres["plans"].get(b, {})
                best = best_variant(plans)
                if best is None or "vs_graph" not in plans[best]:
                    continue
                vs = plans[best]["vs_graph"]
                hl = sres.get("high_vs_low", {}).get(best) if b == high else None
                rows.append({"setting": st, "budget": b, "budget_km": float(b) * res["budget_unit_km"], "best": best,
                             "objective": plans[best]["objective"],
                             "relative_vs_graph": vs["relative"],
                             "ci": [vs["relative_ci_low"], vs["relative_ci_high"]],
                             "below_graph": bool(vs["ci_high"] < 0),
                             "reduction_vs_prior": plans[best]["vs_prior"]["reduction"],
                             "high_vs_low_relative": None if hl is None else hl["relative"],
                             "high_vs_low_ci": None if hl is None else [hl["relative_ci_low"], hl["relative_ci_high"]],
                             "high_below_low": None if hl is None else bool(hl["ci_high"] < 0),
                             **_headroom(plans[best], plans.get("graph", {}), sres.get("bound", {}).get(b, {}))})
        out["every_case_below_graph"][case] = {"met": any(r["below_graph"] and r["budget"] == high for r in rows),
                                               "rows": rows}
        if case == target_case:
            at_high = [r for r in rows if r["budget"] == high]
            out["target_case_rows"] = rows
            # the rows of the best measured changes, with what limits them (see _headroom)
            best_vs_graph = min(rows, key=lambda r: r["relative_vs_graph"], default=None)
            best_vs_prior = max(at_high, key=lambda r: r["reduction_vs_prior"], default=None)
            out["below_graph_by_goal"] = {
                "goal": -min_below_graph, "met": any(r["below_graph"] and r["relative_vs_graph"] <= -min_below_graph
                                                     for r in rows),
                "best_measured": None if best_vs_graph is None else best_vs_graph["relative_vs_graph"],
                "best_row": best_vs_graph}
            # per setting: the best variant's paired change from the low to the high budget, and its J at
            # both (the planner's own objective, to tell a planner that got worse from a map that did)
            j_low = {r["setting"]: r["objective"] for r in rows if r["budget"] == low}
            out["high_below_low"] = {"met": any(r["high_below_low"] for r in at_high),
                                     "measured": [r["high_vs_low_relative"] for r in at_high],
                                     "settings": [{"setting": r["setting"], "best": r["best"],
                                                   "relative": r["high_vs_low_relative"], "ci": r["high_vs_low_ci"],
                                                   "below": r["high_below_low"], "objective_high": r["objective"],
                                                   "objective_low": j_low.get(r["setting"])} for r in at_high]}
            out["below_prior_at_high"] = {
                "goal": min_below_prior, "met": any(r["reduction_vs_prior"] >= min_below_prior for r in at_high),
                "best_measured": None if best_vs_prior is None else best_vs_prior["reduction_vs_prior"],
                "best_row": best_vs_prior}
    return out


def run_arctic_summary(params: Params) -> dict:
    """Stage ``arctic_summary`` (see the module docstring)."""
    from ..reporting import tables
    from ..reporting.arctic_figures import summary_figure
    from ..reporting.arctic_tables import summary_rows

    cfg = params.arctic_summary
    results = {}
    for case in params.arctic.cases:
        p = _path(params.arctic_plan.metrics_dir) / f"{case}.json"
        if not p.is_file():
            raise StageError(f"{p} not found; run arctic_plan@{case} first")
        results[case] = read_json(p)
    rep = _path(cfg.report_dir)
    rows = summary_rows(results)
    if not rows:
        raise StageError("no case has a verified graph-only and hierarchical route to summarise")
    n = next(iter(results.values()))["n_cruises"]
    table = tables.write_table(rows, rep / "summary", caption=(
        f"Arctic cases at the high budget: importance-weighted RMSE of the GP map (mean over {n} simulated "
        f"cruises, 95% bootstrap interval), the best hierarchical variant's paired change against graph-only and "
        f"from the low budget, and its change from the prior-only map."))
    figure = summary_figure(results, rep / "summary")
    targets = evaluate_targets(results, cfg.target_case, cfg.min_below_graph, cfg.min_below_prior)
    out = {"cases": {c: {"label": r["label"], "kind": r["kind"], "high_budget": r["high_budget"],
                         "low_budget": r["low_budget"], "prior_weighted_rmse": r["prior_weighted_rmse"]}
                     for c, r in results.items()},
           "rows": rows, "targets": targets, "table": [str(p) for p in table], "figure": [str(p) for p in figure]}
    write_json(_path(cfg.metrics), out)
    for r in rows:
        print(f"arctic_summary: {r['case']:40s} {r['setting']:9s} best {r['best variant']}: "
              f"{r['best variant wRMSE [95% CI]']} vs graph {r['vs graph-only [95% CI]']}")
    return out
