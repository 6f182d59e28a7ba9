"""Benchmark of the hierarchical planner (stages ii + iii) and the spline baselines.

Usage::

    python benchmarks/bench_refinement.py [--seeds 5] [--baselines] [--n-jobs 1]

Uses ``data/scenarios/synthetic_cluttered.yaml`` when present (with fresh
test-point draws per seed), otherwise a synthetic-like map built here: a
3.5 x 3.5 domain with 12 convex obstacles (6 polygons, 6 circles), an
11-vertex / 22-edge graph, kernel l=0.35, s2=10, noise 0.1, budget 14,
35 test points uniform in free space, 60 measurements. The graph path comes
from :func:`pipeline.planning.graph_stage.graph_stage`, else (when it cannot be
imported) from an exhaustive simple-path search scored by the common evaluator.
Prints per-seed objectives and timings and the medians.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from pipeline.planning.params import PlannerParams  # noqa: E402
from pipeline.core.evaluation import evaluate_path, polyline_length  # noqa: E402
from pipeline.core.gp import SEKernel  # noqa: E402
from pipeline.core.routes import finish_route  # noqa: E402
from pipeline.core.geometry import Circle, Domain, Polygon, segments_collide  # noqa: E402
from pipeline.core.graph import Graph  # noqa: E402
from pipeline.core.scenario import Scenario, points_in_free_space  # noqa: E402

#: Parameter overrides used by the benchmark; the refinement runs with the PlannerParams defaults.
PARAMS = {
    "direct_ipopt": {"n_samples": None, "n_obs": 200, "n_length": 600, "clearance": 2.5e-2,
                     "lse_sharpness": 30.0, "hessian": "limited-memory", "tol": 1e-6,
                     "polygon_form": "lse", "length_form": "energy", "length_rtol": 1e-7,
                     "backend": "mx"},
    "cmaes": {"n_dense": 400, "penalty": 1e3, "clearance": 2.5e-2},
}


def synthetic_like(seed: int = 0, n_test: int = 35) -> Scenario:
    """A synthetic map like the paper's (see the module docstring); deterministic in ``seed``."""
    rng = np.random.default_rng(seed)
    dom = Domain(0.0, 3.5, 0.0, 3.5)
    start, goal = np.array([0.2, 0.2]), np.array([3.3, 3.3])
    obstacles: list = []
    tries = 0
    while len(obstacles) < 12 and tries < 10000:
        tries += 1
        c = rng.uniform(0.4, 3.1, 2)
        r = rng.uniform(0.12, 0.25)
        if min(np.linalg.norm(c - start), np.linalg.norm(c - goal)) < r + 0.3:
            continue
        if any(np.linalg.norm(c - _centre(o)) < r + _radius(o) + 0.12 for o in obstacles):
            continue
        if len(obstacles) % 2 == 0:
            k = int(rng.integers(4, 7))
            ang = np.sort(rng.uniform(0, 2 * np.pi, k))
            ang = np.linspace(0, 2 * np.pi, k, endpoint=False) + rng.uniform(0, 2 * np.pi)
            ang += rng.uniform(-0.25, 0.25, k)
            obstacles.append(Polygon(c + r * np.stack([np.cos(ang), np.sin(ang)], axis=1)))
        else:
            obstacles.append(Circle(c, r))
    obstacles = tuple(obstacles)
    kernel = SEKernel(0.35, 10.0, 0.1)
    base = dict(name=f"synthetic_like_{seed}", domain=dom, obstacles=obstacles, kernel=kernel,
                start=start, goal=goal, budget=14.0, n_measurements=60)
    tmp = Scenario(test_points=np.zeros((1, 2)), **base)
    # graph: start, goal + 9 free vertices; 22 shortest collision-free edges, connected
    verts = [start, goal]
    while len(verts) < 11:
        p = rng.uniform(0.15, 3.35, 2)
        if points_in_free_space(tmp, p[None])[0] and all(o.signed_distance(p[None])[0] > 0.1 for o in obstacles) \
                and min(np.linalg.norm(p - q) for q in verts) > 0.5:
            verts.append(p)
    verts = np.array(verts)
    pairs = [(i, j) for i in range(11) for j in range(i + 1, 11)]
    pairs.sort(key=lambda e: np.linalg.norm(verts[e[0]] - verts[e[1]]))
    free = [e for e in pairs if not segments_collide(obstacles, verts[[e[0]]], verts[[e[1]]])[0]]
    free = [e for e in free if np.linalg.norm(verts[e[0]] - verts[e[1]]) < 2.2]
    edges = free[:22]
    test = []
    while len(test) < n_test:
        p = rng.uniform(0.0, 3.5, 2)
        if points_in_free_space(tmp, p[None])[0]:
            test.append(p)
    return Scenario(test_points=np.array(test), graph=Graph(verts, np.array(edges)), **base)


def _centre(o):
    return o.center if isinstance(o, Circle) else o.vertices.mean(axis=0)


def _radius(o):
    return o.radius if isinstance(o, Circle) else float(np.max(np.linalg.norm(o.vertices - _centre(o), axis=1)))


def best_graph_path(scenario: Scenario, max_paths: int = 200000) -> list[int]:
    """Exhaustive search over simple start->goal graph paths within budget (vertex 0 -> 1).

    Scores each by the common evaluator on its polyline; a stand-in for the
    graph stage when :mod:`pipeline.planning.graph_stage` cannot be imported.
    """
    g = scenario.graph
    n = len(g.vertices)
    adj = {i: [] for i in range(n)}
    for a, b in g.edges:
        adj[int(a)].append(int(b))
        adj[int(b)].append(int(a))
    s = int(np.argmin(np.linalg.norm(g.vertices - scenario.start, axis=1)))
    t = int(np.argmin(np.linalg.norm(g.vertices - scenario.goal, axis=1)))
    best, best_j, count = None, np.inf, 0
    stack = [(s, [s], 0.0)]
    while stack and count < max_paths:
        node, path, length = stack.pop()
        if node == t:
            count += 1
            j, _ = evaluate_path(scenario, g.vertices[path])
            if j < best_j:
                best, best_j = path, j
            continue
        for w in adj[node]:
            if w in path:
                continue
            lw = length + float(np.linalg.norm(g.vertices[node] - g.vertices[w]))
            if lw <= scenario.budget:
                stack.append((w, path + [w], lw))
    return best


def graph_path(scenario: Scenario, params: dict) -> list[int]:
    try:
        from pipeline.planning.graph_stage import graph_stage

        return list(graph_stage(scenario, params, budget_fraction=1.0).path)
    except ImportError:
        return best_graph_path(scenario)


MAP = Path(__file__).resolve().parent.parent / "data" / "scenarios" / "synthetic_cluttered.yaml"


def instance(seed: int) -> Scenario:
    """Benchmark instance ``seed``: the synthetic cluttered map if present, else :func:`synthetic_like`."""
    if MAP.is_file():
        from pipeline.experiments.synthetic import synthetic_instance
        from pipeline.core.scenario import load_scenario

        from pipeline.stages.params import BenchmarkSyntheticParams

        b = BenchmarkSyntheticParams()
        return synthetic_instance(load_scenario(MAP), seed, n_test_points=b.n_test_points,
                                  n_measurements=b.n_measurements, min_separation=b.min_separation)
    return synthetic_like(seed)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--n-jobs", type=int, default=1)
    ap.add_argument("--baselines", action="store_true")
    ap.add_argument("--cmaes-iter", type=int, default=1000)
    args = ap.parse_args(argv)

    from threadpoolctl import threadpool_limits

    from pipeline.planning.refinement import refine_graph_path

    params = PlannerParams().with_overrides(PARAMS).with_overrides(
        {"refinement": {"n_jobs": args.n_jobs}, "cmaes": {"max_iter": args.cmaes_iter}})
    rows = []
    for seed in range(args.seeds):
        sc = instance(seed)
        t0 = time.perf_counter()
        vp = graph_path(sc, params)
        t_graph = time.perf_counter() - t0
        gpath = sc.graph.vertices[vp].copy()
        gpath[0], gpath[-1] = sc.start, sc.goal
        j_graph, _ = evaluate_path(sc, gpath)
        with threadpool_limits(1):
            t0 = time.perf_counter()
            res = refine_graph_path(sc, params, vp)
            t_plan = time.perf_counter() - t0
        route = finish_route(sc, "hierarchical", res, t_plan)
        ref = res.stages["refinement"]
        row = {
            "seed": seed, "graph_J": j_graph, "hier_J": route["objective"],
            "feasible": route["feasible"], "graph_len": polyline_length(gpath),
            "hier_len": route["length"], "t_graph": t_graph, "t_ii_iii": t_plan,
            "seg_solve_ms": 1e3 * np.median(ref["solve_time_s"]),
            "build_s": sum(s["build_time_s"] for s in ref["segments"]),
            "refined": f"{ref['n_refined']}/{ref['n_segments']}", "fallbacks": ref["fallbacks"],
            "kept": ref["obstacles_kept"],
        }
        if args.baselines:
            from pipeline.planning.baselines import plan_cmaes, plan_direct_ipopt

            for name, fn in (("direct", plan_direct_ipopt), ("cmaes", plan_cmaes)):
                with threadpool_limits(1):
                    t0 = time.perf_counter()
                    r = fn(sc, params)
                    dt = time.perf_counter() - t0
                rr = finish_route(sc, name, r, dt)
                row[f"{name}_J"] = rr["objective"]
                row[f"{name}_feasible"] = rr["feasible"]
                row[f"{name}_t"] = dt
                row[f"{name}_status"] = rr["status"]
        rows.append(row)
        print({k: (round(v, 3) if isinstance(v, float) else v) for k, v in row.items()}, flush=True)
    med = {k: float(np.median([r[k] for r in rows])) for k in rows[0]
           if isinstance(rows[0][k], float) and k != "seed"}
    print("median:", {k: round(v, 3) for k, v in med.items()})
    print("feasible:", sum(r["feasible"] for r in rows), "/", len(rows))


if __name__ == "__main__":
    main()
