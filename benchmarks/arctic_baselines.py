"""The continuous baselines on the Arctic scenario at several budgets: do they respond?

For each method and budget: J, length (km), verified or not (and why), the
machine-independent work done (CMA-ES evaluations / IPOPT iterations), whether the
wall-time safety net fired, CPU and wall seconds (with the load average), and
whether two budgets gave the identical route. Also the number of obstacles each
budget's start-goal ellipse keeps (when it keeps all of them at every budget, the
cold CMA-ES fitness is the same function at every budget as long as the route stays
under the lower budget). Planner overrides (JSON) are merged over params.yaml.

    python benchmarks/arctic_baselines.py --scenario data/processed/arctic/scenario.yaml \\
        --methods cmaes,cmaes_warm,direct_ipopt_warm --budgets 40,65 \\
        [--overrides '{"cmaes": {"max_iter": 100}}']
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from pipeline.core.scenario import load_scenario  # noqa: E402
from pipeline.planning.baselines import baseline_obstacles  # noqa: E402
from pipeline.planning.registry import plan  # noqa: E402
from pipeline.stages.params import load_params  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenario", default="data/processed/arctic/scenario.yaml")
    ap.add_argument("--methods", default="cmaes,cmaes_warm,direct_ipopt_warm")
    ap.add_argument("--budgets", default="40,65")
    ap.add_argument("--overrides", default="{}")
    a = ap.parse_args()
    params = load_params()
    planner = params.planner().with_overrides(params.arctic_plan.overrides).with_overrides(json.loads(a.overrides))
    base = load_scenario(a.scenario)
    scale_km = base.scale / 1000.0
    paths = {}
    for m in a.methods.split(","):
        for b in (float(x) for x in a.budgets.split(",")):
            sc = dataclasses.replace(base, budget=b)
            cfg = getattr(planner, m, None)
            kept = len(baseline_obstacles(sc, cfg)) if cfg is not None else None
            c0, w0 = time.process_time(), time.perf_counter()
            r = plan(sc, m, planner, fallback=False)
            cpu, wall = time.process_time() - c0, time.perf_counter() - w0
            st = r["stages"].get(m, {})
            paths[(m, b)] = np.asarray(r["path"])
            print(f"{m:18s} B={b:5.1f} J={r['objective']:.4f} length={r['length'] * scale_km:7.0f} km "
                  f"verified={r['feasible']} ({','.join(r['verification']['violations']) or 'ok'}) "
                  f"status={r['status'][:50]} iters={st.get('iterations')} evals={st.get('evaluations')} "
                  f"time_limit_hit={st.get('time_limit_hit')} selected={r['stages'].get('selected', {}).get('route')} "
                  f"obstacles kept {kept}/{len(sc.obstacles)} cpu={cpu:.1f}s wall={wall:.1f}s "
                  f"load={os.getloadavg()[0]:.1f}", flush=True)
        bs = [float(x) for x in a.budgets.split(",")]
        if len(bs) >= 2:
            p, q = paths[(m, bs[0])], paths[(m, bs[1])]
            same = p.shape == q.shape and np.array_equal(p, q)
            print(f"{m}: identical route at budgets {bs[0]:g} and {bs[1]:g}: {same}", flush=True)


if __name__ == "__main__":
    main()
