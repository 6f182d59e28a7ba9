"""Compare planner variants on the random-layout benchmark's *tuning* split (never the
reporting split) against baselines run once on the same instances.

Each ``--variant NAME=JSON`` runs ``--method`` (default ``hierarchical_polish``) with
those planner overrides over params.yaml; ``--baselines`` (run once, cached in
``--out``) are the reference for the win rates. Prints median J, median runtime,
verified count and win rates against CMA-ES and graph-only, overall and per layout
kind. Used to choose the ``polish`` defaults (`docs/benchmarks.md`).

    python benchmarks/tune_polish.py --variant default='{}' \\
        --variant coupled='{"polish": {"start": "coupled"}}' [--out /tmp/tune_polish]
"""
from __future__ import annotations

import argparse
import json
import os
import pickle
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from pipeline.experiments.random_benchmark import random_instances  # noqa: E402
from pipeline.experiments.runner import run_pairs  # noqa: E402
from pipeline.stages.params import load_params  # noqa: E402


def _run(instances, methods, planner, out: Path, tag: str) -> list[dict]:
    cache = out / f"{tag}.pkl"
    if cache.exists():
        return pickle.loads(cache.read_bytes())
    rows = run_pairs(instances, methods, planner, out / tag, n_jobs=2, backend="processes", desc=tag)
    for r in rows:
        r["kind"] = instances[r["instance"]].meta["layout_kind"]
    cache.parent.mkdir(parents=True, exist_ok=True)
    cache.write_bytes(pickle.dumps(rows))
    return rows


def _table(rows: list[dict]) -> None:
    by = {(r["label"], r["instance"]): r for r in rows}
    labels = list(dict.fromkeys(r["label"] for r in rows))
    kinds = {r["instance"]: r["kind"] for r in rows}

    def j(label, i):
        r = by.get((label, i))
        return r["objective"] if r and r["feasible"] else np.inf

    for kind in [None, *dict.fromkeys(kinds.values())]:
        sub = sorted(i for i in kinds if kind is None or kinds[i] == kind)
        print(f"== {kind or 'all'} ({len(sub)} instances)")
        for lab in labels:
            js = [j(lab, i) for i in sub]
            ts = [by[(lab, i)]["runtime_s"] for i in sub if (lab, i) in by]
            wins = {b: np.mean([j(lab, i) < j(b, i) for i in sub]) for b in ("cmaes", "graph")
                    if ("cmaes" if b == "cmaes" else "graph", sub[0]) in by}
            print(f"  {lab:34s} median J {np.median(js):7.2f}  runtime {np.median(ts):6.2f} s  "
                  f"verified {int(np.isfinite(js).sum())}/{len(sub)}  "
                  + "  ".join(f"wins vs {b} {w:.0%}" for b, w in wins.items()))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--variant", action="append", default=[], help="NAME=JSON planner overrides")
    ap.add_argument("--method", default="hierarchical_polish")
    ap.add_argument("--baselines", default="graph,cmaes,hierarchical")
    ap.add_argument("--out", default="/tmp/tune_polish")
    a = ap.parse_args()
    params = load_params()
    instances = random_instances(params.benchmark_random, "tuning")
    out = Path(a.out)
    rows = []
    for r in _run(instances, a.baselines.split(","), params.planner(), out, "baselines"):
        rows.append({**r, "label": r["method"]})
    for v in a.variant or ["default={}"]:
        name, _, spec = v.partition("=")
        planner = params.planner().with_overrides(json.loads(spec or "{}"))
        for r in _run(instances, [a.method], planner, out, f"variant_{name}"):
            rows.append({**r, "label": f"{name}:{r['method']}"})
    _table(rows)


if __name__ == "__main__":
    main()
