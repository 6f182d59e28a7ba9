"""Benchmark the graph-stage solvers (``python benchmarks/bench_graph.py``).

Random planar graphs (Delaunay triangulations of uniform points in the unit
square, the same density as the Arctic roadmap: ~40 vertices / ~110-120
edges), a grid of test points, an SE kernel, and budgets that bind (a
multiple of the shortest start-goal distance). Prints, per instance, the
branch-and-bound and SCIP MIQP timings, node counts, objectives and gaps.

Options: ``--sizes 8 20 40``, ``--factors 1.3 1.6``, ``--seeds 3``,
``--time-limit 60``, ``--no-miqp``, ``--miqp-max-n 40``.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from pipeline.core.gp import SEKernel
from pipeline.planning.graph_miqp import solve_miqp
from pipeline.planning.graph_search import branch_and_bound
from pipeline.core.graph import delaunay_graph, shortest_path_lengths
from pipeline.core.graph import Graph


def far_pair(graph: Graph) -> tuple[int, int]:
    """Start/goal: the vertices nearest to the corners (0.1, 0.1) and (0.9, 0.9)."""
    v = graph.vertices
    s = int(np.argmin(np.linalg.norm(v - [0.1, 0.1], axis=1)))
    g = int(np.argmin(np.linalg.norm(v - [0.9, 0.9], axis=1)))
    return s, g


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[8, 20, 40])
    ap.add_argument("--factors", type=float, nargs="+", default=[1.3, 1.6, 2.0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--grid", type=int, default=8, help="test points per axis")
    ap.add_argument("--lengthscale", type=float, default=0.12)
    ap.add_argument("--time-limit", type=float, default=60.0)
    ap.add_argument("--no-miqp", action="store_true")
    ap.add_argument("--miqp-max-n", type=int, default=40)
    args = ap.parse_args()

    g1 = (np.arange(args.grid) + 0.5) / args.grid
    test = np.stack(np.meshgrid(g1, g1), axis=-1).reshape(-1, 2)
    kernel = SEKernel(lengthscale=args.lengthscale, variance=1.0, noise_variance=0.05)
    print(f"kernel {kernel}, {len(test)} test points, time limit {args.time_limit:g} s")
    hdr = (f"{'n':>3} {'e':>4} {'seed':>4} {'B/sp':>5} | {'bnb s':>7} {'explored':>9} {'pruned':>9} "
           f"{'evals':>7} {'opt':>4} {'gap':>8} {'obj':>9} | {'miqp s':>7} {'status':>9} {'gap':>8} {'obj':>9}")
    print(hdr)
    print("-" * len(hdr))
    for n in args.sizes:
        for seed in range(args.seeds):
            rng = np.random.default_rng(1000 * n + seed)
            graph = delaunay_graph(rng.random((n, 2)))
            s, g = far_pair(graph)
            sp_len = float(shortest_path_lengths(graph, s)[g])
            for f in args.factors:
                budget = f * sp_len
                bb = branch_and_bound(graph, kernel, test, s, g, budget, time_limit=args.time_limit)
                st = bb.stats
                pruned = st["pruned_bound"] + st["pruned_budget"] + st["pruned_dominance"]
                line = (f"{n:>3} {len(graph.edges):>4} {seed:>4} {f:>5.2f} | {bb.runtime_s:>7.2f} "
                        f"{st['explored']:>9} {pruned:>9} {st['trace_evaluations']:>7} "
                        f"{'yes' if bb.optimal else 'no':>4} {bb.gap:>8.1e} {bb.objective:>9.4f} |")
                if not args.no_miqp and n <= args.miqp_max_n:
                    t0 = time.perf_counter()
                    mq = solve_miqp(graph, kernel, test, s, g, budget, time_limit=args.time_limit)
                    line += (f" {time.perf_counter() - t0:>7.2f} {mq.status:>9} {mq.gap:>8.1e} "
                             f"{mq.objective:>9.4f}")
                print(line, flush=True)


if __name__ == "__main__":
    main()
