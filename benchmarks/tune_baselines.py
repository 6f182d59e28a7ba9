"""Tune the warm-started baselines on the random-layout benchmark's *tuning* split only.

The hierarchical variants were chosen from about eight configurations each on this
split (``benchmarks/tune_polish.py``, ``benchmarks/tune_hierarchical.py``); this
harness gives ``cmaes_warm`` and ``direct_ipopt_warm`` a search of the same size:
the configurations in :data:`SEARCH` (planner overrides of the method's own section),
each over every tuning instance, beside one run of the reference methods
(``hierarchical_polish``, ``hierarchical``) on the same instances (the cold baselines'
tuning-split numbers are in CHANGELOG.md; rerunning them here would double the cost of
the search on a shared machine). Every configuration's row gives the median J with its bootstrap 95%
interval, the verified count, the win rate against the reference's best variant
with its interval and Wilcoxon p-value, the median machine-independent cost
(CMA-ES evaluations, IPOPT iterations) and the median wall time (with the load
average, since the machine may be shared). The log goes to ``--log`` (``.csv`` and
``.md``; committed as ``benchmarks/tune_baselines.*``).

    python benchmarks/tune_baselines.py [--method cmaes_warm,direct_ipopt_warm] [--out /tmp/tune_baselines]

Runs are cached per configuration under ``--out`` (delete a ``.pkl`` to rerun it).
"""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import pickle
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from pipeline.core.routes import read_route  # noqa: E402
from pipeline.experiments import stats  # noqa: E402
from pipeline.experiments.random_benchmark import random_instances  # noqa: E402
from pipeline.experiments.runner import run_pairs  # noqa: E402
from pipeline.reporting.tables import write_table  # noqa: E402
from pipeline.stages.params import load_params  # noqa: E402

#: method -> (configuration name, overrides of the method's section); the first entry
#: of each method is "the cold method's settings, warm-started", the rest vary one or
#: two knobs around the chosen default (the section's defaults in params.yaml).
SEARCH = {
    "cmaes_warm": [
        ("cold settings, warm start", {"sigma0_rel": None, "sigma0": 0.3, "restarts": 0, "max_evals": None}),
        ("sigma 0.01, 2 restarts, 6k evals", {"sigma0_rel": 0.01}),
        ("sigma 0.02, 2 restarts, 6k evals", {}),
        ("sigma 0.05, 2 restarts, 6k evals", {"sigma0_rel": 0.05}),
        ("sigma 0.10, 2 restarts, 6k evals", {"sigma0_rel": 0.10}),
        ("sigma 0.02, no restart, 6k evals", {"restarts": 0}),
        ("sigma 0.02, 2 restarts, 3k evals", {"max_evals": 3000}),
        ("sigma 0.02, 2 restarts, 13k evals", {"max_evals": 13000}),
    ],
    "direct_ipopt_warm": [
        ("cold settings (14 control points), warm start", {"n_control": 14}),
        ("10 control points", {"n_control": 10}),
        ("20 control points", {"n_control": 20}),
        ("28 control points (default)", {"n_control": 28}),
        ("max_iter 200", {"max_iter": 200}),
        ("tol 1e-4", {"tol": 1e-4}),
        ("clearance 0.01", {"clearance": 0.01}),
        ("exact Hessian", {"hessian": "exact"}),
    ],
}

REFERENCE = ["hierarchical_polish", "hierarchical"]


def _run(instances, methods, planner, out: Path, tag: str) -> list[dict]:
    cache = out / f"{tag}.pkl"
    if cache.exists():
        return pickle.loads(cache.read_bytes())
    rows = run_pairs(instances, methods, planner, out / tag, n_jobs=2, desc=tag)
    for r in rows:
        route = read_route(r["route_file"]) if r["route_file"] else {"stages": {}}
        st = route["stages"].get(r["method"], {})
        r["cost"] = st.get("evaluations", st.get("iterations", np.nan))
        r["load"] = os.getloadavg()[0]
    cache.parent.mkdir(parents=True, exist_ok=True)
    cache.write_bytes(pickle.dumps(rows))
    return rows


def _nanmedian(x) -> float:
    x = np.asarray(x, float)
    return float(np.median(x[np.isfinite(x)])) if np.isfinite(x).any() else float("nan")


def _j(rows) -> np.ndarray:
    return np.array([r["objective"] if r["feasible"] else np.inf for r in sorted(rows, key=lambda r: r["instance"])])


def _row(label: str, method: str, rows: list[dict], ref: np.ndarray, ref_name: str, st) -> dict:
    j = _j(rows)
    med = stats.median_ci(j, seed=st.seed, n_boot=st.n_boot, level=st.level)
    win = stats.win_rate(j, ref, seed=st.seed, n_boot=st.n_boot, level=st.level)
    ratio = stats.paired_ratio(j, ref, seed=st.seed, n_boot=st.n_boot, level=st.level)
    return {
        "method": method, "configuration": label, "n": len(j), "verified": int(np.isfinite(j).sum()),
        "median J": med.estimate, "J ci low": med.ci_low, "J ci high": med.ci_high,
        f"J / {ref_name} (median ratio)": ratio.estimate,
        f"wins vs {ref_name}": win.estimate, "wins ci low": win.ci_low, "wins ci high": win.ci_high,
        "Wilcoxon p": win.p_value,
        "median cost (evals / iters)": _nanmedian([r.get("cost", np.nan) for r in rows]),
        "median wall s": float(np.median([r["runtime_s"] for r in rows])),
        "load avg": float(np.mean([r.get("load", np.nan) for r in rows])),
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--method", default="cmaes_warm,direct_ipopt_warm")
    ap.add_argument("--out", default="/tmp/tune_baselines")
    ap.add_argument("--log", default="benchmarks/tune_baselines")
    a = ap.parse_args()
    params = load_params()
    st = params.statistics
    instances = random_instances(params.benchmark_random, "tuning")
    out = Path(a.out)
    ref_rows = _run(instances, REFERENCE, params.planner(), out, "reference")
    by_ref = {m: [r for r in ref_rows if r["method"] == m] for m in REFERENCE}
    best_ref = min(["hierarchical", "hierarchical_polish"], key=lambda m: np.median(_j(by_ref[m])))
    ref_j = _j(by_ref[best_ref])
    log = [_row("(reference)", m, by_ref[m], ref_j, best_ref, st) for m in REFERENCE]
    todo = [(m, label, ov, f"{m}__{hashlib.sha1(json.dumps(ov, sort_keys=True).encode()).hexdigest()[:10]}")
            for m in a.method.split(",") for label, ov in SEARCH[m]]
    todo.sort(key=lambda t: not (out / f"{t[3]}.pkl").exists())      # logged runs first, then the new ones
    for method, label, ov, tag in todo:
        planner = params.planner().with_overrides({method: ov})
        rows = _run(instances, [method], planner, out, tag)
        log.append(_row(label, method, rows, ref_j, best_ref, st))
        print(f"{method:18s} {label:36s} median J {log[-1]['median J']:7.2f}  wins vs {best_ref} "
              f"{log[-1][f'wins vs {best_ref}']:.0%}  cost {log[-1]['median cost (evals / iters)']:.0f}  "
              f"wall {log[-1]['median wall s']:.2f} s (load {log[-1]['load avg']:.1f})", flush=True)
        # the log grows one configuration at a time, so an interrupted search keeps what it did
        write_table(log, a.log, caption=f"Baseline tuning on the random-layout tuning split ({len(instances)} "
                                        f"instances): median J with its bootstrap {st.level:.0%} interval, "
                                        f"win rate against {best_ref} with its interval and the Wilcoxon "
                                        "p-value; cost: CMA-ES evaluations or IPOPT iterations; wall time "
                                        "under the load average shown (a shared machine).")


if __name__ == "__main__":
    main()
