"""Check that a refactor keeps every plan as it was: objective, length, verdict, status, path hash.

Usage (from the root of the tree whose code is to be run)::

    python benchmarks/check_refactor.py REF.json [--arctic]              # before the change
    python benchmarks/check_refactor.py NEW.json [--arctic] --compare REF.json   # after it

Plans every method of ``pipeline.planning.methods.METHODS`` except ``sgptools`` on 3
instances of the synthetic benchmark and on 3 random layouts (one per kind), and with
``--arctic`` the graph and hierarchical methods on the Arctic scenario at the
``arctic_plan`` budgets (needs ``dvc repro arctic_scenario``). The baselines' 60 s
wall-clock caps are lifted so that the result does not depend on the machine's load.
``--compare`` prints every plan that differs and exits 1 if any does. To record the
reference of an older commit, run this file from an export of it
(``git archive COMMIT | tar -x -C DIR``, with ``data/processed`` linked in).
"""
from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time
from pathlib import Path

import numpy as np


def path_hash(path) -> str:
    return hashlib.sha256(np.ascontiguousarray(np.asarray(path, float)).tobytes()).hexdigest()[:16]


def record(route) -> dict:
    return {"objective": float(route["objective"]), "length": float(route["length"]),
            "feasible": bool(route["feasible"]), "status": route["status"],
            "path": path_hash(route["path"]), "runtime_s": float(route["runtime_s"])}


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--arctic", action="store_true")
    ap.add_argument("--compare")
    ap.add_argument("--only", default="")
    a = ap.parse_args()
    sys.path.insert(0, str(Path.cwd()))
    from pipeline.core.paths import project_path
    from pipeline.core.scenario import load_scenario
    from pipeline.experiments.budgets import budget_scenarios
    from pipeline.experiments.layouts import random_layout
    from pipeline.experiments.synthetic import synthetic_instance
    from pipeline.planning.registry import METHODS, plan
    from pipeline.stages.params import load_params

    import pipeline
    print("pipeline from", pipeline.__file__, file=sys.stderr)
    params = load_params()
    # the two baselines' 60 s wall-clock caps make their result depend on the machine's load;
    # lifted here so that two runs of the same code agree (the plans are otherwise deterministic)
    uncap = {"direct_ipopt": {"time_limit_s": None}, "cmaes": {"time_limit_s": None}}
    methods = [m for m in METHODS if m != "sgptools"]     # the optional peer needs its own extra
    cases = []
    bs = params.benchmark_synthetic
    planner = params.planner().with_overrides(bs.overrides).with_overrides(uncap)
    base = load_scenario(project_path(bs.map))
    for k in range(3):
        s = synthetic_instance(base, bs.seed + k, n_test_points=bs.n_test_points,
                               n_measurements=bs.n_measurements, min_separation=bs.min_separation)
        cases += [(f"synthetic/{s.name}", s, planner, m) for m in methods]
    br = params.benchmark_random
    planner_r = params.planner().with_overrides(br.overrides).with_overrides(uncap)
    for k, (lseed, kind) in enumerate([(5000, "cluttered"), (5100, "sparse"), (5200, "open")]):
        lay = random_layout(lseed, kind, n_measurements=br.n_measurements)
        s = synthetic_instance(lay, 1000 * lseed + k, n_test_points=br.n_test_points,
                               n_measurements=br.n_measurements, min_separation=br.min_separation)
        cases += [(f"random/{s.name}", s, planner_r, m) for m in methods]
    if a.arctic:
        apl = params.arctic_plan
        planner_a = params.planner().with_overrides(apl.overrides)
        sc = load_scenario(project_path(apl.scenario))
        scens, _ = budget_scenarios(sc, list(apl.budgets))
        for s in scens:
            for m in ("graph", "hierarchical", "hierarchical_coupled", "hierarchical_polish"):
                cases.append((f"arctic/B{s.budget:g}", s, planner_a, m))
    out = {}
    for key, s, pp, m in cases:
        if a.only and a.only not in f"{key}/{m}":
            continue
        t0 = time.perf_counter()
        out[f"{key}/{m}"] = record(plan(s, m, pp))
        print(f"{key}/{m}: J={out[f'{key}/{m}']['objective']!r} ({time.perf_counter() - t0:.1f} s)",
              file=sys.stderr, flush=True)
    Path(a.out).write_text(json.dumps(out, indent=1) + "\n")
    if a.compare:
        ref = json.loads(Path(a.compare).read_text())
        bad = 0
        for k, r in out.items():
            if k not in ref:
                print("MISSING in ref", k)
                bad += 1
                continue
            diffs = [f for f in ("objective", "length", "feasible", "status", "path") if ref[k][f] != r[f]]
            if diffs:
                bad += 1
                print(f"DIFF {k}: " + ", ".join(f"{f} {ref[k][f]!r} -> {r[f]!r}" for f in diffs))
        print(f"{len(out) - bad}/{len(out)} plans identical (objective, length, feasibility, status, path hash)")
        return 1 if bad else 0
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
