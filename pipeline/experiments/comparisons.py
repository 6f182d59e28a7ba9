"""Paired method comparisons and anytime analysis of benchmark rows.

A benchmark row is one (instance, method) plan: ``instance``, ``method``,
``objective`` (J), ``feasible`` (the verifier's verdict), ``runtime_s``. An
unverified route scores ``J = +inf`` (worse than any verified route), as in
:mod:`pipeline.experiments.stats`.

Anytime profiles. A method's profile on an instance is a list of ``(t, J)``
pairs: J of the best verified route it holds ``t`` seconds after it started
(:func:`route_profile`): the planner's own record (``[t_s, J, label]`` entries in
``stages[method]["anytime"]`` or ``stages["anytime"]``: CMA-ES per generation,
IPOPT per verified iterate, the hierarchical methods at each stage boundary) where
it has one, else the graph stage's route when that stage ended (the graph-based
methods); then the final route at ``runtime_s`` when it verified. ``J(t)`` is a step function (``+inf`` before the first entry).
"""
from __future__ import annotations

import math

import numpy as np

from . import stats

__all__ = ["objective_vectors", "paired_comparisons", "route_profile", "best_so_far", "time_to_reach",
           "anytime_comparison", "median_profile", "stage_times", "STAGE_TIME_KEYS", "ABLATIONS",
           "method_roles", "summary_rows", "benchmark_analysis", "add_median_intervals", "add_ratio_intervals",
           "median_profiles"]

#: stage timings a route may carry in ``stages["timings"]`` (seconds), in pipeline order.
STAGE_TIME_KEYS = ("graph_s", "allocation_s", "refinement_s", "redistribution_s", "coupled_s", "polish_s",
                   "safeguard_s")


def objective_vectors(rows: list[dict], methods: list[str]) -> tuple[list[int], dict[str, np.ndarray]]:
    """``(instances, {method: J (n,)})`` over the instances every method ran on, in order;
    J is ``+inf`` where the route did not verify."""
    by = {(r["instance"], r["method"]): r for r in rows}
    inst = sorted({r["instance"] for r in rows if all((r["instance"], m) in by for m in methods)})
    out = {m: np.array([by[(k, m)]["objective"] if by[(k, m)]["feasible"] else np.inf for k in inst], float)
           for m in methods}
    return inst, out


def paired_comparisons(rows: list[dict], pairs: list[tuple[str, str]], st) -> list[dict]:
    """One row per ``(ours, other)`` pair: per-instance ratio J_ours / J_other (median, interval,
    Wilcoxon p of the log-ratios), win rate of ``ours`` (share of instances with a lower J,
    interval, Wilcoxon p of the differences), the wins/ties/losses counts and ``n``.
    ``st`` has ``seed``, ``n_boot``, ``level`` (:class:`~pipeline.stages.params.StatisticsParams`)."""
    out = []
    for ours, other in pairs:
        _, j = objective_vectors(rows, [ours, other])
        a, b = j[ours], j[other]
        kw = dict(seed=st.seed, n_boot=st.n_boot, level=st.level)
        ratio = stats.paired_ratio(a, b, **kw)
        win = stats.win_rate(a, b, **kw)
        loss = stats.win_rate(b, a, **kw).estimate
        n = win.n
        out.append({
            "method": ours, "baseline": other, "n": n,
            "J_ratio_median": ratio.estimate, "J_ratio_ci_low": ratio.ci_low, "J_ratio_ci_high": ratio.ci_high,
            "win_rate": win.estimate, "win_rate_ci_low": win.ci_low, "win_rate_ci_high": win.ci_high,
            "wins": int(round(win.estimate * n)) if n else 0,
            "losses": int(round(loss * n)) if n else 0,
            "ties": n - int(round(win.estimate * n)) - int(round(loss * n)) if n else 0,
            "wilcoxon_p": win.p_value,
        })
    return out


def route_profile(route: dict, graph_objective: float | None = None) -> np.ndarray:
    """Anytime profile (k, 2) of ``[t_s, J]`` of one route mapping (see the module docstring).

    ``graph_objective``: J of the graph stage's route, used for methods that record no
    profile of their own but report ``stages["timings"]["graph_s"]``."""
    method, st = route.get("method"), route.get("stages", {})
    own = st.get(method, {}).get("anytime") if isinstance(st.get(method), dict) else None
    if own is None:
        own = st.get("anytime")
    pts = [[float(p[0]), float(p[1])] for p in own] if own is not None else []   # [t, J(, label)]
    if own is None:
        g = st.get("timings", {}).get("graph_s")
        if g is not None and graph_objective is not None and math.isfinite(graph_objective):
            pts.append([float(g), float(graph_objective)])
        if route.get("feasible"):
            pts.append([float(route["runtime_s"]), float(route["objective"])])
    elif route.get("feasible"):
        # the route returned, at the end of the run, is the method's last word
        pts.append([float(route["runtime_s"]), float(route["objective"])])
    if not pts:
        return np.empty((0, 2))
    p = np.array(sorted(pts), float)
    p[:, 1] = np.minimum.accumulate(p[:, 1])
    return p


def best_so_far(profile: np.ndarray, t: float) -> float:
    """J held at time ``t`` (s): the last profile entry at or before ``t``; ``+inf`` if none."""
    p = np.asarray(profile, float).reshape(-1, 2)
    held = p[p[:, 0] <= t + 1e-12, 1]
    return float(held.min()) if held.size else math.inf


def time_to_reach(profile: np.ndarray, target: float, rtol: float = 1e-9) -> float:
    """First time (s) the profile's J is at most ``target`` (relative ``rtol``); ``+inf`` if never."""
    p = np.asarray(profile, float).reshape(-1, 2)
    hit = p[p[:, 1] <= target * (1 + rtol) + 1e-12, 0]
    return float(hit.min()) if hit.size else math.inf


def anytime_comparison(profiles: dict, rows: list[dict], ours: str, baselines: list[str], st) -> list[dict]:
    """Per baseline against ``ours`` (the best hierarchical variant), over the instances both ran:

    * ``reach_ratio_median``: median over instances of (time the baseline needs to reach
      ours' final J) / ours' runtime (``inf`` where it never does), with its interval;
    * ``reached_share``: share of instances where it ever does;
    * ``worse_at_our_runtime``: share of instances where the J it holds at ours' runtime is
      higher than ours' final J (interval, Wilcoxon p of the differences);
    * ``J_at_our_runtime_ratio_median``: median of that J / ours' J (interval).

    ``profiles`` maps ``(instance, method)`` to a profile (:func:`route_profile`)."""
    by = {(r["instance"], r["method"]): r for r in rows}
    kw = dict(seed=st.seed, n_boot=st.n_boot, level=st.level)
    out = []
    for b in baselines:
        inst = sorted(k for (k, m) in by if m == ours and (k, b) in by and by[(k, ours)]["feasible"])
        if not inst:
            continue
        j_ours = np.array([by[(k, ours)]["objective"] for k in inst])
        t_ours = np.array([by[(k, ours)]["runtime_s"] for k in inst])
        reach = np.array([time_to_reach(profiles[(k, b)], j) for k, j in zip(inst, j_ours)])
        held = np.array([best_so_far(profiles[(k, b)], t) for k, t in zip(inst, t_ours)])
        rr = stats.median_ci(reach / t_ours, **kw)
        worse = stats.win_rate(j_ours, held, **kw)        # ours lower = the baseline is worse
        ratio = stats.paired_ratio(held, j_ours, **kw)
        out.append({
            "method": ours, "baseline": b, "n": len(inst),
            "reach_ratio_median": rr.estimate, "reach_ratio_ci_low": rr.ci_low, "reach_ratio_ci_high": rr.ci_high,
            "reached_share": float(np.mean(np.isfinite(reach))),
            "reach_time_median_s": float(np.median(reach)),
            "worse_at_our_runtime": worse.estimate, "worse_ci_low": worse.ci_low,
            "worse_ci_high": worse.ci_high, "worse_wilcoxon_p": worse.p_value,
            "J_at_our_runtime_ratio_median": ratio.estimate, "J_at_our_runtime_ratio_ci_low": ratio.ci_low,
            "J_at_our_runtime_ratio_ci_high": ratio.ci_high,
            "our_runtime_median_s": float(np.median(t_ours)),
        })
    return out


def median_profile(profiles: list[np.ndarray], grid: np.ndarray) -> np.ndarray:
    """Median over instances of the held J at each time of ``grid`` (g,): (g,), ``inf`` where
    fewer than half the instances hold a verified route yet."""
    if not profiles:
        return np.full(len(grid), np.inf)
    held = np.array([[best_so_far(p, t) for t in grid] for p in profiles])
    with np.errstate(invalid="ignore"):
        return np.median(held, axis=0)


def stage_times(route: dict) -> dict:
    """Seconds of each stage a route records (:data:`STAGE_TIME_KEYS`; the polish's from its
    stage record), nan where the method has no such stage."""
    st = route.get("stages", {})
    t = dict(st.get("timings", {}))
    if "polish" in st and "polish_s" not in t:
        t["polish_s"] = st["polish"].get("runtime_s", math.nan)
    return {k: float(t.get(k, math.nan)) for k in STAGE_TIME_KEYS}


#: methods that are ablations of the hierarchical method (a row each, never the "best variant").
ABLATIONS = ("hierarchical_no_allocation", "hierarchical_no_pruning", "hierarchical_no_graph")


def method_roles(methods: list[str]) -> dict:
    """``{"variants": [...], "ablations": [...], "baselines": [...]}``: our hierarchical variants,
    the ablations of the hierarchical method, and everything else (graph-only, the
    continuous baselines, peers)."""
    abl = [m for m in methods if m in ABLATIONS]
    var = [m for m in methods if m.startswith("hierarchical") and m not in abl]
    return {"variants": var, "ablations": abl, "baselines": [m for m in methods if m not in var + abl]}


def _median(x) -> float:
    x = np.asarray([v for v in x if np.isfinite(v)], float)
    return float(np.median(x)) if x.size else math.nan


def summary_rows(rows: list[dict], routes: dict, methods: list[str], st) -> list[dict]:
    """One row per method: runs, verified count, median J over all runs (unverified = +inf)
    with its interval, median runtime with its interval, and the median time of each stage.
    ``routes`` maps ``(instance, method)`` to the route mapping (or None)."""
    kw = dict(seed=st.seed, n_boot=st.n_boot, level=st.level)
    out = []
    for m in methods:
        rs = [r for r in rows if r["method"] == m]
        j = np.array([r["objective"] if r["feasible"] else np.inf for r in rs], float)
        t = np.array([r["runtime_s"] for r in rs if np.isfinite(r["runtime_s"])], float)
        mj, mt = stats.median_ci(j, **kw), stats.median_ci(t, **kw)
        times = [stage_times(routes[(r["instance"], m)]) for r in rs if routes.get((r["instance"], m))]
        row = {"method": m, "runs": len(rs), "verified": int(np.isfinite(j).sum()),
               "J_median": mj.estimate, "J_ci_low": mj.ci_low, "J_ci_high": mj.ci_high,
               "runtime_median_s": mt.estimate, "runtime_ci_low_s": mt.ci_low, "runtime_ci_high_s": mt.ci_high}
        for k in STAGE_TIME_KEYS:
            row[f"{k[:-2]}_median_s"] = _median([x[k] for x in times])
        out.append(row)
    return out


def benchmark_analysis(rows: list[dict], routes: dict, instances: list, methods: list[str], st) -> dict:
    """Everything the benchmark tables and targets need, from the rows and their routes.

    ``instances``: the scenarios, by row ``instance`` index (for the graph-stage J of
    methods without a profile of their own). Returns ``summary`` (:func:`summary_rows`),
    ``comparisons`` (every variant and ablation against every baseline, and every
    ablation against ``hierarchical``: :func:`paired_comparisons`), ``best_variant``
    (the variant with the lowest median J), ``anytime`` (:func:`anytime_comparison` of
    every baseline against it), ``profiles`` ((instance, method) -> profile) and ``roles``.
    """
    from ..core.evaluation import evaluate_path

    roles = method_roles(methods)
    profiles = {}
    graph_j: dict[int, float] = {}
    for r in rows:
        key = (r["instance"], r["method"])
        route = routes.get(key)
        if route is None:
            profiles[key] = np.empty((0, 2))
            continue
        gv = route.get("stages", {}).get("graph", {}).get("path_vertices")
        gj = None
        if gv is not None:
            sc = instances[r["instance"]]
            cache = (r["instance"], tuple(gv))
            if cache not in graph_j:
                path = sc.graph.vertices[np.asarray(gv, int)].copy()
                path[0], path[-1] = sc.start, sc.goal
                graph_j[cache] = float(evaluate_path(sc, path)[0])
            gj = graph_j[cache]
        profiles[key] = route_profile(route, gj)
    summary = summary_rows(rows, routes, methods, st)
    med = {s["method"]: s["J_median"] for s in summary}
    best = min(roles["variants"], key=lambda m: med[m]) if roles["variants"] else None
    pairs = [(h, b) for h in roles["variants"] + roles["ablations"] for b in roles["baselines"]]
    if "hierarchical" in methods:
        pairs += [(a, "hierarchical") for a in roles["ablations"]]
    comps = paired_comparisons(rows, pairs, st)
    anytime = anytime_comparison(profiles, rows, best, roles["baselines"], st) if best else []
    return {"summary": summary, "comparisons": comps, "best_variant": best, "anytime": anytime,
            "profiles": profiles, "roles": roles}


def add_median_intervals(summary: list[dict], rows: list[dict], st) -> list[dict]:
    """Copies of ``summary`` rows (``pipeline.reporting.tables.summarise``) with the bootstrap
    interval of each median: ``objective_median_ci_low/high`` (verified routes) and
    ``runtime_median_ci_low/high_s`` (all runs)."""
    kw = dict(seed=st.seed, n_boot=st.n_boot, level=st.level)
    out = []
    for s in summary:
        rs = [r for r in rows if r["method"] == s["method"]]
        co = stats.median_ci([r["objective"] for r in rs if r["feasible"]], **kw)
        ct = stats.median_ci([r["runtime_s"] for r in rs if np.isfinite(r["runtime_s"])], **kw)
        out.append({**s, "objective_median_ci_low": co.ci_low, "objective_median_ci_high": co.ci_high,
                    "runtime_median_ci_low_s": ct.ci_low, "runtime_median_ci_high_s": ct.ci_high})
    return out


def add_ratio_intervals(ratio_rows: list[dict], rows: list[dict], ours: str, st) -> list[dict]:
    """Copies of ``ratio_rows`` (``pipeline.reporting.tables.ratios``) with the paired-bootstrap
    interval of each ratio of medians over the instances both methods ran: the objective
    ratio over those both verified (``objective_ratio_ci_low/high``, ``_n``), the speed-up
    over all (``speedup_ci_low/high``, ``_n``)."""
    kw = dict(seed=st.seed, n_boot=st.n_boot, level=st.level)
    cell = {(r["instance"], r["method"]): r for r in rows}
    out = []
    for row in ratio_rows:
        m = row["baseline"]
        both = [k for (k, mm) in cell if mm == ours and (k, m) in cell]
        fe = [k for k in both if cell[(k, ours)]["feasible"] and cell[(k, m)]["feasible"]]
        o = stats.ratio_of_medians([cell[(k, ours)]["objective"] for k in fe],
                                   [cell[(k, m)]["objective"] for k in fe], **kw)
        ok = [k for k in both if cell[(k, ours)]["runtime_s"] > 0 and cell[(k, m)]["runtime_s"] > 0]
        sp = stats.ratio_of_medians([cell[(k, m)]["runtime_s"] for k in ok],
                                    [cell[(k, ours)]["runtime_s"] for k in ok], **kw)
        out.append({**row, "objective_ratio_ci_low": o.ci_low, "objective_ratio_ci_high": o.ci_high,
                    "objective_ratio_n": o.n, "speedup_ci_low": sp.ci_low, "speedup_ci_high": sp.ci_high,
                    "speedup_n": sp.n})
    return out


def median_profiles(profiles: dict, kinds: dict, methods: list[str], n_grid: int = 200) -> dict:
    """Median anytime profiles per layout kind for the figure: ``{"grid": (g,) log-spaced
    seconds, "kinds": {kind: {"n": instances, "median": {method: (g,) J}}}}`` (``inf`` where
    fewer than half of the kind's instances hold a verified route yet)."""
    ts = [p[:, 0] for p in profiles.values() if len(p)]
    all_t = np.concatenate(ts) if ts else np.array([1e-3, 1.0])
    pos = all_t[all_t > 0]
    lo = max(1e-4, float(pos.min()) / 2) if pos.size else 1e-3
    grid = np.geomspace(lo, max(float(all_t.max()) * 1.5, 2 * lo), n_grid)
    by_kind: dict = {}
    for k, kind in kinds.items():
        by_kind.setdefault(kind, []).append(k)
    return {"grid": grid, "kinds": {
        kind: {"n": len(inst), "median": {m: median_profile([profiles.get((k, m), np.empty((0, 2))) for k in inst],
                                                            grid) for m in methods}}
        for kind, inst in by_kind.items()}}
