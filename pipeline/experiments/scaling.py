"""How the hierarchical planner's cost grows with the problem: one size varied at a time.

The base problem is the synthetic recipe (:mod:`pipeline.experiments.layouts`): a
3.5 x 3.5 domain, 12 convex obstacles, an 11-vertex / 22-edge roadmap, 35 test
points, 60 measurements, the paper's kernel and a 14-unit budget. Each axis
varies one of them from there and keeps the rest:

* ``vertices``: the roadmap has ``n`` vertices and ``2 n`` edges over the same map;
* ``obstacles``: the same roadmap, with ``n`` obstacles in the free space between its
  edges, each scaled by ``sqrt(12 / n)`` so that they cover the same area;
* ``test_points`` and ``measurements``: the counts of the instance.

:func:`measure_plan` plans one instance with ``hierarchical_polish`` (graph,
allocation, refinement, polish) in a fresh worker process and records each
stage's wall time, CPU time and peak resident memory (sampled every few
milliseconds, so native solver memory counts too), the whole plan's, and the
objectives of the graph-only, hierarchical and polished routes.
:func:`fit_exponent` fits ``runtime ~ size^k`` on log-log axes with a 95%
interval; :func:`check_targets` compares the results with the targets.
"""
from __future__ import annotations

import dataclasses
import math
import os
import threading
import time

import numpy as np

from ..core.geometry import Domain, Polygon
from ..core.gp import SEKernel
from ..core.scenario import LIMITS, Scenario
from ..planning.registry import plan
from .layouts import random_obstacles, roadmap_over_free_space
from .synthetic import synthetic_instance

__all__ = ["AXES", "BASE_SIZES", "STAGE_NAMES", "scaled_instance", "obstacles_between_edges", "PeakSampler",
           "measure_plan", "fit_exponent", "check_targets"]

#: Axes and the base (the synthetic recipe's) size on each.
BASE_SIZES = {"vertices": 11, "obstacles": 12, "test_points": 35, "measurements": 60}
AXES = tuple(BASE_SIZES)
#: Stages of ``hierarchical_polish`` timed separately, then ``hierarchical`` (graph, allocation
#: and refinement: the method without the polish) and the whole plan.
STAGE_NAMES = ("graph", "allocation", "refinement", "polish", "hierarchical", "plan")

_SIZE = 3.5
_KERNEL = SEKernel(0.35, 10.0, 0.1)
_BUDGET = 14.0


def _point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance (n, e) from points ``p`` (n, 2) to segments ``a -> b`` (e, 2)."""
    ab = b - a
    ap = p[:, None, :] - a[None]
    t = np.clip(np.sum(ap * ab[None], axis=2) / np.maximum(np.sum(ab * ab, axis=1), 1e-300)[None], 0.0, 1.0)
    return np.linalg.norm(ap - t[..., None] * ab[None], axis=2)


def obstacles_between_edges(rng: np.random.Generator, n: int, domain: Domain, a: np.ndarray, b: np.ndarray, *,
                            scale: float, clearance: float, max_tries: int = 200,
                            max_polygon_vertices: int | None = None) -> list:
    """``n`` disjoint convex obstacles (the recipe's shapes scaled by ``scale``) that keep
    ``clearance`` from every roadmap edge ``a -> b`` (e, 2) and the recipe's scaled gap
    from each other. Candidates are drawn in vectorised batches and spaced on a grid hash,
    so thousands cost seconds. Fewer than ``n`` only if ``max_tries`` batches run out.
    A polygon that would take the polygons' vertices past ``max_polygon_vertices`` (the
    scenario schema's bound) becomes the recipe's circle of the same centre and radius, with
    the same draws, so the instances within the bound are unchanged.
    """
    from .layouts import random_shape, recipe_circle

    r_min, r_max, gap = 0.15 * scale, 0.32 * scale, 0.15 * scale
    cell = 2 * r_max + gap
    grid: dict[tuple[int, int], list[tuple[np.ndarray, float]]] = {}
    obs, n_vertices = [], 0
    lo = np.array([domain.xmin, domain.ymin]) + r_max
    hi = np.array([domain.xmax, domain.ymax]) - r_max
    for _ in range(max_tries):
        if len(obs) >= n:
            break
        k = max(64, 4 * (n - len(obs)))
        r = rng.uniform(r_min, r_max, k)
        c = rng.uniform(lo, hi, (k, 2))
        ok = _point_segment_distance(c, a, b).min(axis=1) >= r + clearance
        for ci, ri in zip(c[ok], r[ok]):
            if len(obs) >= n:
                break
            key = (int(ci[0] // cell), int(ci[1] // cell))
            near = [q for dx in (-1, 0, 1) for dy in (-1, 0, 1) for q in grid.get((key[0] + dx, key[1] + dy), ())]
            if any(np.hypot(*(ci - c2)) < ri + r2 + gap for c2, r2 in near):
                continue
            shape = random_shape(rng, ci, ri, 0.33)
            if shape is None:
                continue
            if isinstance(shape, Polygon) and max_polygon_vertices is not None:
                if n_vertices + len(shape.vertices) > max_polygon_vertices:
                    shape = recipe_circle(ci, ri)
                else:
                    n_vertices += len(shape.vertices)
            obs.append(shape)
            grid.setdefault(key, []).append((ci, ri))
    return obs


def scaled_instance(seed: int, *, n_vertices: int, n_obstacles: int, n_test_points: int,
                    n_measurements: int) -> Scenario:
    """Instance ``seed`` of the synthetic recipe with the given sizes (module docstring).

    With ``n_obstacles`` above the recipe's 12 the roadmap is the recipe's over the
    same 12-obstacle map, and the obstacles are replaced by ``n_obstacles`` smaller
    ones placed between its edges (so the roadmap stays collision-free).
    Deterministic in ``seed``.
    """
    domain = Domain(0.0, _SIZE, 0.0, _SIZE)
    rng = np.random.default_rng([int(seed), 22])
    for attempt in range(100):
        rng = np.random.default_rng([int(seed), 22, attempt])
        obstacles = random_obstacles(rng, min(n_obstacles, 12), domain)
        graph = roadmap_over_free_space(rng, domain, obstacles, n_vertices=n_vertices, n_edges=2 * n_vertices,
                                        n_candidates=max(400, 20 * n_vertices))
        from ..core.graph import components

        if len(graph.vertices) >= 2 and len(set(components(graph).tolist())) == 1:
            break
    else:  # pragma: no cover - never seen
        raise RuntimeError(f"no connected roadmap for scaling seed {seed}")
    if n_obstacles > 12:
        v, e = graph.vertices, graph.edges
        obstacles = obstacles_between_edges(rng, n_obstacles, domain, v[e[:, 0]], v[e[:, 1]],
                                            scale=math.sqrt(12.0 / n_obstacles), clearance=0.02,
                                            max_polygon_vertices=LIMITS["total_polygon_vertices"])
    v = graph.vertices
    base = Scenario(name=f"scaling_{int(seed):03d}", domain=domain, obstacles=tuple(obstacles), kernel=_KERNEL,
                    test_points=v.copy(), start=v[0].copy(), goal=v[1].copy(), budget=_BUDGET,
                    n_measurements=int(n_measurements), graph=graph,
                    meta={"scaling_seed": int(seed), "n_vertices": int(n_vertices),
                          "n_obstacles": len(obstacles)})
    inst = synthetic_instance(base, seed, n_test_points=n_test_points, n_measurements=n_measurements,
                              min_separation=1.0)
    return dataclasses.replace(inst, name=(f"scaling_v{n_vertices}_o{n_obstacles}_t{n_test_points}"
                                           f"_n{n_measurements}_s{int(seed)}"))


class PeakSampler:
    """Samples this process's resident memory (MiB) and CPU time every ``interval`` s in a
    thread; :meth:`window` gives the peak RSS and the CPU seconds between two times."""

    def __init__(self, interval: float = 0.005):
        self.interval = interval
        self.samples: list[tuple[float, float, float]] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._page = os.sysconf("SC_PAGE_SIZE") / 2**20 if hasattr(os, "sysconf") else 0.0

    def _rss(self) -> float:
        try:
            with open("/proc/self/statm") as f:
                return int(f.read().split()[1]) * self._page
        except OSError:            # not Linux: the peak so far is the best there is
            import resource

            return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0

    def _run(self) -> None:
        while not self._stop.is_set():
            self.samples.append((time.perf_counter(), self._rss(), time.process_time()))
            self._stop.wait(self.interval)

    def __enter__(self) -> "PeakSampler":
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join()
        self.samples.append((time.perf_counter(), self._rss(), time.process_time()))

    def window(self, t0: float, t1: float) -> tuple[float, float]:
        """``(peak RSS MiB, CPU s)`` over ``[t0, t1]`` (perf_counter times)."""
        inside = [s for s in self.samples if t0 <= s[0] <= t1]
        before = [s for s in self.samples if s[0] < t0][-1:]
        after = [s for s in self.samples if s[0] > t1][:1]
        pts = before + inside + after
        if not pts:
            return float("nan"), float("nan")
        return max(p[1] for p in pts), pts[-1][2] - pts[0][2]


def measure_plan(scenario_dict: dict, params, route_path: str | None = None,
                 reference_time_limit_s: float | None = None, reference_node_limit: int | None = None) -> dict:
    """Plan one scaling instance with ``hierarchical_polish`` and time its stages (worker).

    Returns a JSON-ready row: sizes, per-stage ``<stage>_wall_s``, ``<stage>_cpu_s``,
    ``<stage>_rss_mb`` (peak resident memory), summed over every run when a graph-fraction retry
    planned more than once (``plan_runs``), the graph stage's gap, segments refined,
    and the objectives ``J_graph`` (graph-only route, full budget: :func:`_graph_reference`, under
    ``reference_node_limit`` explored nodes and ``reference_time_limit_s``; None: no node limit and
    ``params.graph.time_limit_s``), ``J_hierarchical``
    (the refined route before the polish), ``polish_start`` (the route the polish started from:
    ``refined`` or a graph route, ``polish.graph_start``) and ``J`` (the route planned),
    ``feasible`` (the verifier's).
    """
    from ..core.routes import write_route
    from ..core.scenario import scenario_from_dict
    from ..core.threads import one_thread

    sc = scenario_from_dict(scenario_dict)
    row = {"instance": sc.name, "seed": sc.meta.get("seed"), "vertices": len(sc.graph.vertices),
           "edges": len(sc.graph.edges), "obstacles": len(sc.obstacles), "test_points": len(sc.test_points),
           "measurements": int(sc.n_measurements)}
    with one_thread(), PeakSampler() as mem:
        t0 = time.perf_counter()
        route = plan(sc, "hierarchical_polish", params, fallback=False)
        t1 = time.perf_counter()
    st = route["stages"]
    tm = st.get("timings", {})
    polish = st.get("polish", {})
    # every run of the plan: one, or the graph-fraction retry's (stages["fraction_retry"]), each
    # from its own start; a stage's time is summed over the runs, its peak memory the largest
    retry = st.get("fraction_retry")
    runs = retry["runs"] if retry else [{"start_s": 0.0, "timings": tm, "polish_s": polish.get("runtime_s", 0.0)}]
    acc = {name: [0.0, 0.0, 0.0] for name in ("graph", "allocation", "refinement", "polish")}
    for run in runs:
        t = run.get("timings", {})
        # a run's stages run in this order; each window starts where the previous ended (the
        # safeguard's graph search before the polish, polish.graph_start, belongs to no stage here)
        spans = [("graph", t.get("graph_s", 0.0)), ("allocation", t.get("allocation_s", 0.0)),
                 ("refinement", t.get("refinement_s", 0.0) + t.get("redistribution_s", 0.0)),
                 (None, t.get("graph_start_s", 0.0)), ("polish", run.get("polish_s", 0.0))]
        cur = t0 + run["start_s"]
        for name, dur in spans:
            if name is not None:
                rss, cpu = mem.window(cur, cur + dur)
                a = acc[name]
                acc[name] = [a[0] + float(dur), a[1] + float(cpu), max(a[2], float(rss))]
            cur += dur
    for name, (wall, cpu, rss) in acc.items():
        row.update({f"{name}_wall_s": wall, f"{name}_cpu_s": cpu, f"{name}_rss_mb": rss})
    row["plan_runs"] = len(runs)
    parts = ("graph", "allocation", "refinement")
    row.update(hierarchical_wall_s=sum(row[f"{p}_wall_s"] for p in parts),
               hierarchical_cpu_s=sum(row[f"{p}_cpu_s"] for p in parts),
               hierarchical_rss_mb=max(row[f"{p}_rss_mb"] for p in parts))
    rss, cpu = mem.window(t0, t1)
    row.update(plan_wall_s=t1 - t0, plan_cpu_s=float(cpu), plan_rss_mb=float(rss))
    g = st.get("graph", {})
    ref = st.get("refinement", {})
    sel = st.get("selected", {})
    row.update(
        graph_gap=float(g.get("gap", float("nan"))), graph_status=g.get("status", ""),
        graph_lower_bound=float(g.get("stats", {}).get("lower_bound", float("nan"))),
        n_segments=int(ref.get("n_segments", 0)), n_refined=int(ref.get("n_refined", 0)),
        # straight on a failure (solver, collision, length, time limit); no_slack segments got no
        # budget beyond their edge from the allocation and are straight by design
        n_failed=sum(1 for v in ref.get("fallbacks", {}).values() if v != "no_slack"),
        fallbacks=";".join(f"{k}:{v}" for k, v in sorted(ref.get("fallbacks", {}).items())),
        J=float(route["objective"]), **_graph_reference(sc, params, sel, reference_time_limit_s, reference_node_limit),
        J_hierarchical=float(polish.get("objective_refined", polish.get("objective_before", float("nan")))),
        polish_start=str(polish.get("start", "")),
        J_refined=float(sel.get("objective_refined", float("nan"))),
        polish_accepted=bool(polish.get("accepted", False)), polish_failure=_polish_failure(polish),
        feasible=bool(route["feasible"]), status=route["status"], selected=sel.get("route", ""),
    )
    if route_path:
        write_route(route_path, route)
    return row


def _polish_failure(polish: dict) -> str:
    """Why the polish returned no new route: its last round's last attempt's IPOPT status and
    reason (``""`` when the polish's route was kept or the polish has no record)."""
    rounds = polish.get("rounds") or []
    if polish.get("accepted") or not rounds or rounds[-1].get("accepted"):
        return ""
    attempts = rounds[-1].get("attempts") or [{}]
    last = attempts[-1]
    return ", ".join(str(x) for x in (last.get("status"), last.get("reason")) if x)


def _graph_reference(sc, params, selected: dict, time_limit_s: float | None = None,
                     node_limit: int | None = None) -> dict:
    """``J_graph``, the graph-only route's J at the full budget, for ``J / J_graph``.

    The plan's safeguard (``stages["selected"]``) already searched the full budget, but under
    its own small limits (``refinement.graph_safeguard_node_limit`` and ``..._time_limit_s``):
    where that search stopped early, the reference would be a worse route than the graph-only
    baseline's and the ratio too small. Then the ``graph`` method runs too, outside the timed
    plan, and the better of the two routes is the reference. Its search stops at ``node_limit``
    explored nodes (None: none), not at ``graph.node_limit``, which stops the planners' searches
    far earlier; ``time_limit_s`` (None: ``graph.time_limit_s``) is a safety net. With a clock
    alone the reference would follow the machine's speed (a slower machine, fewer nodes, a
    worse reference and a better-looking ratio); a node count gives the same reference on any
    machine that reaches it within the clock. ``J_graph_status`` says which search gave it
    (``optimal``, ``node_limit``, ...) and ``J_graph_gap`` its certified gap (NaN: not known).
    """
    search = selected.get("search", {})
    j = float(selected.get("objective_graph", float("nan")))
    if search.get("status") == "reused_graph_stage":
        return {"J_graph": j, "J_graph_status": "optimal (graph stage reused)", "J_graph_gap": 0.0}
    status, gap = search.get("status", ""), float(search.get("gap", float("nan")))
    if status != "optimal":
        limits = {"node_limit": None if node_limit is None else int(node_limit)}
        if time_limit_s is not None:
            limits["time_limit_s"] = float(time_limit_s)
        g = plan(sc, "graph", params.with_overrides({"graph": limits}), fallback=False)
        st = g["stages"].get("graph", {})
        if g["feasible"] and not float(g["objective"]) > j:
            j, status, gap = float(g["objective"]), f"graph method: {st.get('status', '')}", float(st.get("gap", float("nan")))
    return {"J_graph": j, "J_graph_status": status, "J_graph_gap": gap}


def fit_exponent(sizes, values) -> dict:
    """Least-squares fit of ``log value = k log size + c`` over every (size, value) pair.

    Returns ``{"exponent": k, "ci95": [lo, hi], "n": pairs, "n_sizes": distinct sizes}``
    (Student-t interval on the slope); ``exponent`` is None with fewer than two sizes.
    """
    from scipy import stats

    x = np.log(np.asarray(sizes, float))
    y = np.log(np.maximum(np.asarray(values, float), 1e-9))
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    n_sizes = len(set(np.round(x, 12).tolist()))
    if n_sizes < 2:
        return {"exponent": None, "ci95": None, "n": int(len(x)), "n_sizes": n_sizes}
    fit = stats.linregress(x, y)
    if len(x) > 2:
        h = float(stats.t.ppf(0.975, len(x) - 2) * fit.stderr)
        ci = [float(fit.slope - h), float(fit.slope + h)]
    else:
        ci = None
    return {"exponent": float(fit.slope), "ci95": ci, "n": int(len(x)), "n_sizes": n_sizes}


def _reference_note(rows: list[dict]) -> str:
    """``; graph-only reference not proven optimal on k of n (gap up to g)``, or ``""``."""
    open_ = [r for r in rows if "optimal" not in str(r.get("J_graph_status", "optimal"))]
    if not open_:
        return ""
    gaps = [float(r.get("J_graph_gap", float("nan"))) for r in open_]
    gaps = [g for g in gaps if np.isfinite(g)]
    return (f"; graph-only reference not proven optimal on {len(open_)} of {len(rows)}"
            + (f" (gap up to {max(gaps):.0%})" if gaps else ""))


def _shortfall_note(rows: list[dict], goal: float) -> str:
    """``; short of the goal at <axis> <size> (<gain>: <why>), ...``, or ``""``: for every row
    whose J is less than ``goal`` below J_graph, the route it returned and, when the safeguard
    returned the graph-only route, the refined route's J it beat; the polish's failure."""
    parts = []
    for r in rows:
        if not (r["feasible"] and r["J_graph"] > 0) or 1 - r["J"] / r["J_graph"] >= goal:
            continue
        why = [str(r.get("status", "status unknown"))]
        if r.get("selected") == "graph_full_budget" and math.isfinite(r.get("J_refined", float("nan"))):
            why.append(f"the refined route's J {r['J_refined']:.4g} lost to the full-budget graph route's "
                       f"{r['J']:.4g}")
        if not r.get("polish_accepted", True):
            why.append("polish not accepted" + (f" ({r['polish_failure']})" if r.get("polish_failure") else ""))
        parts.append(f"{r['axis']} {r[r['axis']]} ({1 - r['J'] / r['J_graph']:.1%}: {'; '.join(why)})")
    return f"; short of the goal at {', '.join(parts)}" if parts else ""


def check_targets(rows: list[dict], fits: dict, targets) -> list[dict]:
    """The targets, each ``{"target", "value", "met"}`` (``met`` None when not measured).

    ``targets`` is the stage's params section (``large`` sizes per axis, exponent caps,
    the graph time limit and the J improvement).
    """
    out = []
    for axis, size in targets.large.items():
        big = [r for r in rows if r["axis"] == axis and r[axis] >= size]
        name = (f"{axis} >= {size}: every segment refined or retried to success, J <= J_graph, "
                f"J >= {targets.min_improvement:.0%} below")
        if not big:
            out.append({"target": name, "value": "not measured (larger sizes: benchmark_scaling.preset=full)",
                        "met": None})
            continue
        all_ref = all(r["n_failed"] == 0 for r in big)
        never_worse = all(r["feasible"] and r["J"] <= r["J_graph"] * (1 + 1e-9) for r in big)
        gains = [1 - r["J"] / r["J_graph"] for r in big if r["feasible"] and r["J_graph"] > 0]
        enough = bool(gains) and min(gains) >= targets.min_improvement
        out.append({"target": name, "met": bool(all_ref and never_worse and enough),
                    "value": (f"{sum(r['n_refined'] for r in big)}/{sum(r['n_segments'] for r in big)} segments "
                              f"refined, {sum(r['n_failed'] for r in big)} failed (the rest: no slack); never "
                              f"worse: {never_worse}; J below graph-only by "
                              f"{min(gains):.1%}..{max(gains):.1%} (n={len(big)}){_reference_note(big)}"
                              f"{_shortfall_note(big, targets.min_improvement)}"
                              if gains else "no feasible route")})
    for axis, cap in targets.max_exponent.items():
        f = fits.get(axis, {}).get("hierarchical_cpu_s", {})
        k = f.get("exponent")
        out.append({"target": f"hierarchical runtime exponent in {axis} <= {cap:g} (CPU time of graph, "
                              "allocation and refinement)",
                    "met": None if k is None else bool(k <= cap),
                    "value": "not measured" if k is None else
                    f"{k:.2f} (95% CI {f['ci95'][0]:.2f}..{f['ci95'][1]:.2f}, n={f['n']})" if f.get("ci95") else
                    f"{k:.2f} (n={f['n']})"})
    gv = [r for r in rows if r["axis"] == "vertices" and r["vertices"] >= targets.graph_vertices]
    name = f"graph stage on a >= {targets.graph_vertices}-vertex roadmap: a path within {targets.graph_time_s:g} s, gap reported"
    if not gv:
        out.append({"target": name, "value": "not measured (benchmark_scaling.preset=full)", "met": None})
    else:
        ok = all(r["graph_wall_s"] <= targets.graph_time_s * 1.05 and math.isfinite(r["graph_gap"]) for r in gv)
        out.append({"target": name, "met": bool(ok),
                    "value": f"graph stage {max(r['graph_wall_s'] for r in gv):.1f} s at most, gap "
                             f"{min(r['graph_gap'] for r in gv):.1%}..{max(r['graph_gap'] for r in gv):.1%} "
                             f"(n={len(gv)})"})
    return out
