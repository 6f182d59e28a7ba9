"""Rows of the Arctic tables (per case, and across cases) from the plan stages' metrics.

Every number comes from ``metrics/arctic/plans/<case>.json``; this module only
selects, labels and formats. Intervals are printed as ``value [low, high]``;
differences against graph-only as percentages of graph-only's mean weighted
RMSE.
"""
from __future__ import annotations

import math

from .styles import method_label
from .tables import PAPER_ARCTIC, finite

__all__ = ["fmt_interval", "fmt_percent", "estimation_rows", "summary_rows", "error_rows", "best_variant",
           "near_error_share"]


def fmt_interval(v: float, lo: float, hi: float, digits: int = 4) -> str:
    """``"0.0421 [0.0418, 0.0424]"``."""
    if not all(finite(x) for x in (v, lo, hi)):
        return "--"
    return f"{v:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def fmt_percent(rel: float, lo: float | None = None, hi: float | None = None) -> str:
    """A relative change as ``"-5.4% [-5.9, -4.9]"``."""
    if not finite(rel):
        return "--"
    if lo is None or hi is None:
        return f"{100 * rel:+.1f}%"
    return f"{100 * rel:+.1f}% [{100 * lo:+.1f}, {100 * hi:+.1f}]"


def near_error_share(error_split: dict) -> float:
    """The share of a map's weighted squared error within two length scales of the stations
    (the complement of the plan metrics' ``far_error_share``)."""
    return 1.0 - error_split["far_error_share"]


def best_variant(plans_at_budget: dict) -> str | None:
    """The hierarchical variant with the lowest mean weighted RMSE among verified routes, or None."""
    cands = {m: r for m, r in plans_at_budget.items()
             if m.startswith("hierarchical") and r.get("feasible") and "cruises" in r}
    if not cands:
        return None
    return min(cands, key=lambda m: cands[m]["cruises"]["weighted_rmse"])


def _verified(r: dict) -> str:
    return "yes" if r.get("feasible") else "no (" + (r.get("violations") or r.get("status") or "?") + ")"


def estimation_rows(case_result: dict) -> list[dict]:
    """One row per (setting, budget, method) of a case: the weighted RMSE over the cruises with its
    interval, the paired change against graph-only, the GP's expected weighted RMSE, J, length,
    runtime and the verifier's verdict; the paper's values on the paper's method (``hierarchical``,
    fixed-count sampling with the trace objective) at its two budgets."""
    out = []
    low, high = case_result["low_budget"], case_result["high_budget"]
    for st_name, st in case_result["settings"].items():
        paper_setting = st.get("objective") == "trace" and st.get("sampling", {}).get("n_measurements") is not None
        for b, plans in st["plans"].items():
            level = "low" if b == low else ("high" if b == high else None)
            for m, r in plans.items():
                c = r.get("cruises", {})
                vs = r.get("vs_graph")
                paper = PAPER_ARCTIC.get(level, {}) if (level and m == "hierarchical" and paper_setting) else {}
                out.append({
                    "setting": st_name,
                    "budget (km)": f"{r['budget_km']:.0f}",
                    "method": method_label(m),
                    "measurements": c.get("n_measurements", "--"),
                    "weighted RMSE, mean [95% CI]": fmt_interval(c.get("weighted_rmse", math.nan),
                                                                 c.get("weighted_rmse_ci_low", math.nan),
                                                                 c.get("weighted_rmse_ci_high", math.nan)),
                    "vs graph-only [95% CI]": (fmt_percent(vs["relative"], vs["relative_ci_low"],
                                                           vs["relative_ci_high"]) if vs else "--"),
                    "GP-expected weighted RMSE": c.get("expected_weighted_rmse", math.nan),
                    "RMSE at test points": c.get("rmse_test_points", math.nan),
                    "J": r.get("objective", math.nan),
                    "length (km)": f"{r['length_km']:.0f}" if finite(r.get("length_km")) else "--",
                    "runtime (s)": f"{r['runtime_s']:.1f}" if finite(r.get("runtime_s")) else "--",
                    "verified": _verified(r),
                    "paper: weighted RMSE": paper.get("weighted_rmse", math.nan),
                    "paper: RMSE at test points": paper.get("rmse_test_points", math.nan),
                })
    return out


def error_rows(case_result: dict) -> list[dict]:
    """Where the error is, per (setting, budget) for graph-only and the best variant: the share of the
    weighted squared error within two length scales of the stations and beyond, and the bound on the
    share of the prior map's error that no route of the budget can bring that close."""
    out = []
    for st_name, st in case_result["settings"].items():
        for b, plans in st["plans"].items():
            bound = st["bound"][b]
            best = best_variant(plans)
            for m in dict.fromkeys(x for x in ("graph", best) if x):
                r = plans.get(m)
                if not r or "error_split" not in r:
                    continue
                es = r["error_split"]
                out.append({
                    "setting": st_name, "budget (km)": f"{r['budget_km']:.0f}", "method": method_label(m),
                    "weight within 2 l of stations": f"{100 * es['near_weight_share']:.1f}%",
                    "squared error within 2 l": f"{100 * near_error_share(es):.1f}%",
                    "squared error beyond 2 l": f"{100 * es['far_error_share']:.1f}%",
                    "prior-map error no route of this budget can bring within 2 l (bound)":
                        f"{100 * bound['untouchable_share']:.1f}%",
                    "weight any such route could see (bound)": f"{100 * bound['max_weight_share_seen']:.1f}%",
                    "same number of stations anywhere (greedy, no route): wRMSE":
                        bound.get("greedy_stations", {}).get("weighted_rmse", math.nan),
                })
    return out


def summary_rows(case_results: dict) -> list[dict]:
    """One row per (case, setting) at the high budget: graph-only's and the best variant's weighted
    RMSE with intervals, the paired change, the change from the low budget and from the prior map."""
    out = []
    for case, res in case_results.items():
        high, low = res["high_budget"], res["low_budget"]
        for st_name, st in res["settings"].items():
            plans = st["plans"].get(high, {})
            best = best_variant(plans)
            g = plans.get("graph", {})
            if best is None or "cruises" not in g:
                continue
            r = plans[best]
            c, gc = r["cruises"], g["cruises"]
            vs = r["vs_graph"]
            hl = st.get("high_vs_low", {}).get(best)
            out.append({
                "case": res["label"], "field": res["kind"], "setting": st_name,
                "budget (km)": f"{r['budget_km']:.0f}", "best variant": method_label(best),
                "prior-only wRMSE": c["prior_weighted_rmse"],
                "graph-only wRMSE [95% CI]": fmt_interval(gc["weighted_rmse"], gc["weighted_rmse_ci_low"],
                                                          gc["weighted_rmse_ci_high"]),
                "best variant wRMSE [95% CI]": fmt_interval(c["weighted_rmse"], c["weighted_rmse_ci_low"],
                                                            c["weighted_rmse_ci_high"]),
                "vs graph-only [95% CI]": fmt_percent(vs["relative"], vs["relative_ci_low"], vs["relative_ci_high"]),
                f"vs budget {float(low) * res['budget_unit_km']:.0f} km [95% CI]":
                    fmt_percent(hl["relative"], hl["relative_ci_low"], hl["relative_ci_high"]) if hl else "--",
                "vs prior-only map": fmt_percent(-r["vs_prior"]["reduction"]),
                "cruises": c["n_cruises"],
            })
    return out
