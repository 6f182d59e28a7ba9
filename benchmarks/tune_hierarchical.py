"""Tune the hierarchical planner's two free knobs on held-out instances.

Grid over ``graph.budget_fraction`` (share of B the graph stage may use) and
``allocation.eps_rel`` (kernel-radius tolerance) on synthetic instances whose
seeds (default 100..109) are disjoint from the benchmark's (0..19). Prints a
table of median objective and verified count per setting.

    python benchmarks/tune_hierarchical.py [--seeds 10] [--first-seed 100]
        [--fractions 1.0,0.8] [--eps 0.01] [--override '{refinement: {hessian: exact}}']

``--override`` is a YAML mapping merged over params.yaml, e.g. to compare
refinement settings on the same held-out seeds.

``--random`` tunes on the random-layout benchmark's *tuning* split instead
(``benchmark_random.tuning_seed``; never the reporting split), and
``--method`` picks the variant (hierarchical, hierarchical_coupled, ...):

    python benchmarks/tune_hierarchical.py --random --method hierarchical_coupled --fractions 1.0,0.8 --eps 0.01
"""
from __future__ import annotations

import argparse
import itertools
import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import yaml  # noqa: E402

from pipeline.experiments.synthetic import synthetic_instance  # noqa: E402
from pipeline.core.paths import PROJECT_ROOT  # noqa: E402
from pipeline.stages.params import load_params  # noqa: E402
from pipeline.planning.registry import plan  # noqa: E402
from pipeline.core.scenario import load_scenario  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--first-seed", type=int, default=100)
    ap.add_argument("--fractions", default="1.0,0.9,0.8,0.7,0.6")
    ap.add_argument("--eps", default="0.1,0.01,0.001")
    ap.add_argument("--override", default="{}", help="YAML mapping merged over params.yaml")
    ap.add_argument("--random", action="store_true", help="tune on the random layouts' tuning split")
    ap.add_argument("--method", default="hierarchical")
    a = ap.parse_args()
    params = load_params().planner().with_overrides(yaml.safe_load(a.override) or {})
    if a.random:
        from pipeline.experiments.random_benchmark import random_instances

        insts = random_instances(load_params().benchmark_random, "tuning")
    else:
        base = load_scenario(PROJECT_ROOT / "data/scenarios/synthetic_cluttered.yaml")
        bench = load_params().benchmark_synthetic
        insts = [synthetic_instance(base, a.first_seed + k, n_test_points=bench.n_test_points,
                                    min_separation=bench.min_separation) for k in range(a.seeds)]
    graph_obj = np.median([plan(s, "graph", params)["objective"] for s in insts])
    print(f"graph-only median objective: {graph_obj:.2f}")
    print("budget_fraction  eps_rel  median_J  mean_J  verified  median_runtime_s")
    for frac, eps in itertools.product(map(float, a.fractions.split(",")), map(float, a.eps.split(","))):
        p = params.with_overrides({"graph": {"budget_fraction": frac}, "allocation": {"eps_rel": eps}})
        routes = [plan(s, a.method, p) for s in insts]
        j = np.array([r["objective"] for r in routes])
        print(f"{frac:15.2f}  {eps:7.3g}  {np.median(j):8.2f}  {j.mean():6.2f}  "
              f"{sum(r['feasible'] for r in routes):4d}/{len(routes)}  "
              f"{np.median([r['runtime_s'] for r in routes]):8.2f}", flush=True)


if __name__ == "__main__":
    main()
