"""Tables: per-method summaries of benchmark rows, written as CSV, Markdown and LaTeX."""
from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np

from ..core.io import atomic_write_text
from .styles import method_label

__all__ = ["PAPER_SYNTHETIC", "PAPER_ARCTIC", "finite", "summarise", "ratios", "check_targets",
           "write_table", "format_table", "arctic_estimation_rows", "write_benchmark_tables"]

#: The paper's medians on its cluttered synthetic map (objective; runtime in s).
PAPER_SYNTHETIC = {
    "hierarchical": {"objective": 17.8, "runtime_s": 10.2},
    "cmaes": {"objective": 25.1, "runtime_s": 204.2},
    "direct_ipopt": {"objective": 25.8, "runtime_s": 92.0},
    "graph": {"objective": 27.4, "runtime_s": 0.27},
}


#: The paper's Arctic estimation results (hierarchical method; ERA5 sea ice, April 2025):
#: RMSE at the test points and importance-weighted RMSE, at its low and high budget.
PAPER_ARCTIC = {
    "low": {"budget_km": 4000.0, "rmse_test_points": 0.314, "weighted_rmse": 0.521},
    "high": {"budget_km": 6500.0, "rmse_test_points": 0.156, "weighted_rmse": 0.381},
}

def arctic_estimation_rows(results: dict, paper_budget_level: dict | None = None) -> list[dict]:
    """Estimation-performance rows with reader-facing headers.

    ``results`` maps budget label -> method -> metrics (``budget_km``,
    ``rmse_test_points``, ``weighted_rmse``, ``objective``, ``length_km``,
    ``runtime_s``, ``feasible``, ``violations``). ``paper_budget_level`` maps a
    budget label to ``"low"``/``"high"``: hierarchical rows at those budgets
    get the paper's values (:data:`PAPER_ARCTIC`) in their own columns.
    """
    out = []
    for b, by_method in results.items():
        level = (paper_budget_level or {}).get(b)
        for m, r in by_method.items():
            paper = PAPER_ARCTIC.get(level, {}) if (level and m.startswith("hierarchical")) else {}
            verified = "yes" if r.get("feasible") else ("no (" + (r.get("violations") or r.get("status") or "?") + ")")
            out.append({
                "budget (km)": r.get("budget_km", math.nan),
                "method": method_label(m),
                "RMSE at test points": r.get("rmse_test_points", math.nan),
                "weighted RMSE": r.get("weighted_rmse", math.nan),
                "J (posterior trace)": r.get("objective", math.nan),
                "length (km)": r.get("length_km", math.nan),
                "runtime (s)": r.get("runtime_s", math.nan),
                "verified": verified,
                "paper: RMSE at test points": paper.get("rmse_test_points", math.nan),
                "paper: weighted RMSE": paper.get("weighted_rmse", math.nan),
            })
    return out


def _stats(x: np.ndarray) -> dict:
    if x.size == 0:
        return {"median": math.nan, "mean": math.nan, "std": math.nan}
    return {"median": float(np.median(x)), "mean": float(np.mean(x)), "std": float(np.std(x))}


def summarise(rows: list[dict], methods: list[str], paper: dict | None = None) -> list[dict]:
    """One summary row per method.

    Objective statistics are over the routes the verifier accepted (an
    infeasible route's objective is not comparable); runtime statistics over
    every run, with the median also given without one-time solver
    construction (``build_s``). ``paper`` adds the paper's medians beside ours.
    (:func:`pipeline.experiments.comparisons.add_median_intervals` adds the intervals.)
    """
    out = []
    for m in methods:
        rs = [r for r in rows if r["method"] == m]
        obj = np.array([r["objective"] for r in rs if r["feasible"]], dtype=float)
        rt = np.array([r["runtime_s"] for r in rs if finite(r["runtime_s"])], dtype=float)
        solve = np.array([r["runtime_s"] - r.get("build_s", 0.0) for r in rs if finite(r["runtime_s"])])
        s_obj, s_rt = _stats(obj), _stats(rt)
        row = {
            "method": m,
            "runs": len(rs),
            "feasible": int(sum(r["feasible"] for r in rs)),
            "objective_median": s_obj["median"], "objective_mean": s_obj["mean"],
            "objective_std": s_obj["std"],
            "runtime_median_s": s_rt["median"], "runtime_mean_s": s_rt["mean"],
            "runtime_std_s": s_rt["std"],
            "runtime_excl_build_median_s": _stats(solve)["median"],
            # the graph stage's certified optimality gap (0: proven optimal), worst over the runs
            "graph_gap_max": max((float(r["graph_gap"]) for r in rs if finite(r.get("graph_gap"))), default=math.nan),
        }
        if paper is not None:
            row["paper_objective_median"] = paper.get(m, {}).get("objective", math.nan)
            row["paper_runtime_median_s"] = paper.get(m, {}).get("runtime_s", math.nan)
        out.append(row)
    return out


def finite(v) -> bool:
    """True for a finite number; False for NaN, infinities, None (JSON null) and non-numbers."""
    try:
        return math.isfinite(float(v))
    except (TypeError, ValueError):
        return False


def ratios(summary: list[dict], ours: str = "hierarchical", paper: dict | None = None) -> list[dict]:
    """Ratios of ``ours`` to each other method: medians of objective and runtime
    (:func:`pipeline.experiments.comparisons.add_ratio_intervals` adds their intervals)."""
    by = {r["method"]: r for r in summary}
    base = by[ours]
    out = []
    for m, r in by.items():
        if m == ours:
            continue
        row = {
            "baseline": m,
            "objective_ratio": base["objective_median"] / r["objective_median"],
            "runtime_ratio": base["runtime_median_s"] / r["runtime_median_s"],
            "speedup": r["runtime_median_s"] / base["runtime_median_s"],
        }
        if paper is not None:     # same keys on every row (nan where the paper has no number)
            have = m in paper and ours in paper
            row["paper_objective_ratio"] = paper[ours]["objective"] / paper[m]["objective"] if have else math.nan
            row["paper_runtime_ratio"] = paper[ours]["runtime_s"] / paper[m]["runtime_s"] if have else math.nan
            row["paper_speedup"] = paper[m]["runtime_s"] / paper[ours]["runtime_s"] if have else math.nan
        out.append(row)
    return out


def check_targets(summary: list[dict], ratio_rows: list[dict], speedups: dict[str, float],
                  ours: str = "hierarchical") -> dict:
    """Did ``ours`` reach the benchmark's goals? JSON-ready.

    Goals: a lower median objective than every baseline (the methods that are
    not a ``hierarchical*`` variant), and a median-runtime speed-up of at
    least ``speedups[m]`` over each baseline ``m``.
    """
    med = {r["method"]: r["objective_median"] for r in summary}
    known = {m: v for m, v in med.items() if finite(v) and (m == ours or not m.startswith("hierarchical"))}
    lowest = bool(known) and min(known, key=known.get) == ours
    by = {r["baseline"]: r for r in ratio_rows}
    speed = {m: {"required": float(x), "measured": float(by[m]["speedup"]),
                 "met": bool(by[m]["speedup"] >= x)} for m, x in speedups.items() if m in by}
    return {"lowest_median_objective": lowest, "speedups": speed,
            "all_met": bool(lowest and all(v["met"] for v in speed.values()))}


def write_benchmark_tables(analysis: dict, rep_dir: str | Path, what: str) -> dict:
    """Write a benchmark's statistics tables (CSV, Markdown, LaTeX) under ``rep_dir``:
    ``summary_stats`` (per method: median J and runtime with intervals, stage times),
    ``comparisons`` (paired ratios, win rates with intervals, Wilcoxon p) and ``anytime``
    (per baseline against the best variant). ``what`` names the instances in the captions.
    Returns ``{table: [paths]}``."""
    rep_dir = Path(rep_dir)
    out = {}
    if analysis["summary"]:
        out["summary_stats"] = write_table(
            analysis["summary"], rep_dir / "summary_stats",
            caption=f"{what}: median J over all runs (an unverified route counts as worst) and median "
                    "runtime, each with its bootstrap 95% interval; median time of each stage (s).")
    if analysis["comparisons"]:
        out["comparisons"] = write_table(
            analysis["comparisons"], rep_dir / "comparisons",
            caption=f"{what}: per-instance paired comparisons; median of J(method)/J(baseline) and the "
                    "win rate of the method, each with its bootstrap 95% interval; Wilcoxon signed-rank p.")
    if analysis["anytime"]:
        out["anytime"] = write_table(
            analysis["anytime"], rep_dir / "anytime",
            caption=f"{what}: each baseline against the best variant ({analysis['best_variant']}): time it "
                    "needs to reach the variant's J over the variant's runtime (median, inf = never), "
                    "share of instances where it holds a worse J at the variant's runtime, and that J's "
                    "ratio to the variant's (medians with bootstrap 95% intervals).")
    return out


def _fmt(v) -> str:
    if v is None:
        return "--"
    if isinstance(v, float):
        if math.isnan(v):
            return "--"
        return f"{v:.3g}" if abs(v) < 1e-2 or abs(v) >= 1e4 else f"{v:.3f}".rstrip("0").rstrip(".")
    return str(v)


def format_table(rows: list[dict], kind: str, caption: str = "") -> str:
    """Render rows (same keys) as ``"csv"``, ``"md"`` or ``"tex"`` text."""
    cols = list(rows[0].keys())
    if kind == "csv":
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=cols)
        w.writeheader()
        w.writerows(rows)
        return buf.getvalue()
    cells = [[_fmt(r[c]) for c in cols] for r in rows]
    if kind == "md":
        lines = ["| " + " | ".join(cols) + " |", "|" + "|".join("---" for _ in cols) + "|"]
        lines += ["| " + " | ".join(c) + " |" for c in cells]
        return (f"{caption}\n\n" if caption else "") + "\n".join(lines) + "\n"
    if kind == "tex":
        esc = lambda s: s.replace("_", r"\_").replace("%", r"\%").replace("&", r"\&")  # noqa: E731
        lines = [r"\begin{table}[t]", r"\centering"]
        if caption:
            lines.append(r"\caption{" + esc(caption) + "}")
        lines += [r"\begin{tabular}{l" + "r" * (len(cols) - 1) + "}", r"\toprule",
                  " & ".join(esc(c) for c in cols) + r" \\", r"\midrule"]
        lines += [" & ".join(esc(c) for c in row) + r" \\" for row in cells]
        lines += [r"\bottomrule", r"\end{tabular}", r"\end{table}"]
        return "\n".join(lines) + "\n"
    raise ValueError(f"unknown table kind {kind!r}")


def write_table(rows: list[dict], stem: str | Path, caption: str = "") -> list[Path]:
    """Write ``stem.csv``, ``stem.md`` and ``stem.tex``; returns the paths."""
    stem = Path(stem)
    paths = []
    for kind, ext in (("csv", ".csv"), ("md", ".md"), ("tex", ".tex")):
        p = stem.with_suffix(ext)
        atomic_write_text(p, format_table(rows, kind, caption))
        paths.append(p)
    return paths
