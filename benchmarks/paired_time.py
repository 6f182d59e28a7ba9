"""Paired CPU time of two planner variants on the random-layout *tuning* split, in one process
(``--split test`` only to measure a default already chosen).

``tune_polish.py`` runs each variant as its own batch, two plans at a time, and compares wall
times taken minutes apart; on a shared 2-core machine those move by 10% between two batches of the
same computation (identical J on every instance, benchmarks/tune_mu_oracle.md). This tool plans
every instance with variant A and variant B back to back (the order alternating per instance),
one plan at a time, and compares their CPU times instance by instance, so that drift of the
machine falls on both alike:

    python benchmarks/paired_time.py --method hierarchical \\
        --a '{"refinement":{"mu_oracle":"quality-function"}}' --b '{"refinement":{"mu_oracle":"loqo"}}'

Prints the geometric-mean CPU-time ratio B / A with the Wilcoxon signed-rank p-value of the
log-ratios, the medians, and the geometric-mean J ratio B / A.
"""
from __future__ import annotations

import argparse
import json
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from scipy.stats import wilcoxon  # noqa: E402

from pipeline.experiments.random_benchmark import random_instances  # noqa: E402
from pipeline.planning.registry import plan  # noqa: E402
from pipeline.stages.params import load_params  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--method", default="hierarchical")
    ap.add_argument("--a", default="{}", help="planner overrides of variant A (JSON)")
    ap.add_argument("--b", default="{}", help="planner overrides of variant B (JSON)")
    ap.add_argument("--json", default=None, help="also write every instance's CPU time and J here")
    ap.add_argument("--layouts", type=int, default=8, help="layouts per kind")
    ap.add_argument("--instances", type=int, default=2, help="instances per layout")
    ap.add_argument("--split", default="tuning", choices=["tuning", "validation", "test"],
                    help="test: only to measure a default already chosen against the rule it replaced, never to choose")
    a = ap.parse_args()
    params = load_params()
    bench = params.benchmark_random
    upd = {"kinds": {k: a.layouts for k in bench.kinds}, "test_kinds": {k: a.layouts for k in bench.test_kinds},
           "instances_per_layout": a.instances}
    instances = random_instances(bench.model_copy(update=upd), a.split)
    pa = params.planner().with_overrides(json.loads(a.a))
    pb = params.planner().with_overrides(json.loads(a.b))
    plan(instances[0], a.method, pa)         # build the solvers of both once before timing
    plan(instances[0], a.method, pb)
    t = {"a": [], "b": []}
    j = {"a": [], "b": []}
    for i, sc in enumerate(instances):
        for name in (("a", "b") if i % 2 == 0 else ("b", "a")):
            c0 = time.process_time()
            r = plan(sc, a.method, pa if name == "a" else pb)
            t[name].append(time.process_time() - c0)
            j[name].append(r["objective"])
    ta, tb, ja, jb = (np.array(x) for x in (t["a"], t["b"], j["a"], j["b"]))
    lr = np.log(tb / ta)
    print(f"{a.method} on {len(ta)} {a.split} instances, one plan at a time, order alternating")
    print(f"CPU time B / A: geometric mean {np.exp(lr.mean()):.3f} (Wilcoxon p {wilcoxon(lr).pvalue:.3g}); "
          f"median A {np.median(ta):.3f} s, B {np.median(tb):.3f} s; total A {ta.sum():.1f} s, B {tb.sum():.1f} s")
    jr = jb / ja
    ljr = np.log(jr)
    p_j = wilcoxon(ljr).pvalue if np.any(np.abs(ljr) > 1e-12) else 1.0
    print(f"J B / A: geometric mean {np.exp(np.mean(ljr)):.4f} (Wilcoxon p {p_j:.3g}); lower / higher / equal "
          f"{int(np.sum(jr < 1 - 1e-9))} / {int(np.sum(jr > 1 + 1e-9))} / {int(np.sum(abs(jr - 1) <= 1e-9))}; "
          f"median J A {np.median(ja):.3f}, B {np.median(jb):.3f}")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump({"method": a.method, "split": a.split, "a": json.loads(a.a), "b": json.loads(a.b),
                       "cpu_s": {"a": ta.tolist(), "b": tb.tolist()}, "objective": {"a": ja.tolist(), "b": jb.tolist()}},
                      fh, indent=1)


if __name__ == "__main__":
    main()
