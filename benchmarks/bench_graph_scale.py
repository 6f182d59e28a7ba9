"""The graph stage on large roadmaps: anytime vs best-first vs plain depth-first search.

Roadmaps of the synthetic recipe's kind over ten times its area (an 11.1 x 11.1 domain,
30 obstacles, ``--vertices`` vertices, ``2.8 x`` as many edges, 350 test points), the graph
stage's budget (0.8 x 44.3). Prints, per seed and search, the path's trace, the certified
gap at ``--time-limit`` and the time the incumbent heuristic took. Usage::

    python benchmarks/bench_graph_scale.py [--vertices 150] [--seeds 3] [--time-limit 30]
"""
from __future__ import annotations

import argparse
import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import numpy as np  # noqa: E402

from pipeline.core.graph import snap_to_vertex  # noqa: E402
from pipeline.experiments.layouts import random_layout  # noqa: E402
from pipeline.experiments.synthetic import synthetic_instance  # noqa: E402
from pipeline.planning.graph_search import SEARCHES, branch_and_bound  # noqa: E402
from pipeline.stages.params import BenchmarkRandomParams  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--vertices", type=int, default=150)
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--time-limit", type=float, default=30.0)
    a = ap.parse_args()
    f = float(np.sqrt(10))
    print(f"load average {os.getloadavg()[0]:.1f}; {a.vertices} vertices, time limit {a.time_limit:g} s")
    for seed in range(a.seeds):
        base = random_layout(seed, size=3.5 * f, n_vertices=a.vertices, n_edges=int(2.8 * a.vertices),
                             n_obstacles=30, budget=14 * f, n_measurements=BenchmarkRandomParams().n_measurements)
        sc = synthetic_instance(base, 1, n_test_points=350, min_separation=3.0 * f)
        v = sc.graph.vertices
        s, g = snap_to_vertex(v, sc.start, 1e-9), snap_to_vertex(v, sc.goal, 1e-9)
        for search in SEARCHES:
            r = branch_and_bound(sc.graph, sc.kernel, sc.test_points, s, g, 0.8 * sc.budget,
                                 time_limit=a.time_limit, search=search)
            st = r.stats
            print(f"seed {seed} {search:>11}: trace {r.objective:9.1f}  gap {r.gap:6.1%}  {r.status:>10}  "
                  f"explored {st['explored']:>7}  heuristic {st.get('heuristic_trace', float('nan')):9.1f} "
                  f"in {st.get('heuristic_s', 0.0):5.2f} s  ({r.runtime_s:.1f} s)", flush=True)


if __name__ == "__main__":
    main()
