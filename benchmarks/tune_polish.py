"""Compare planner variants on the random-layout benchmark's *tuning* split (never the
reporting split) against baselines run once on the same instances.

Each ``--variant NAME=JSON`` runs ``--method`` (default ``hierarchical_polish``) with
those planner overrides over params.yaml; ``--baselines`` (run once, cached in
``--out``) are the reference for the win rates. Prints median J, median runtime,
verified count and win rates against CMA-ES and graph-only, overall and per layout
kind. Used to choose the ``polish`` defaults (`docs/benchmarks.md`).

    python benchmarks/tune_polish.py --variant default='{}' \\
        --variant coupled='{"polish": {"start": "coupled"}}' [--out /tmp/tune_polish]

``--layouts K --instances N`` takes K layouts per kind and N instances per layout from the
split's seed range (more instances than the split's default, never another split's seeds);
``--budget-scale F`` multiplies every budget by F (budgets the benchmark never uses);
``--split validation`` is the one look at the validation split (``--split test`` only measures, after
a default was chosen, what it changed on the published split); ``--log FILE.md`` also writes
the overall table as Markdown (win rates and the geometric-mean J ratio against every baseline;
with ``--reference NAME`` also each variant's paired J and runtime ratios against variant NAME).
The polish's ``n_samples`` was chosen this way (``benchmarks/tune_polish.md``):

    python benchmarks/tune_polish.py --layouts 4 --instances 2 --baselines graph,direct_ipopt_warm,cmaes_warm \\
        --variant s32='{"polish": {"n_samples": 32}}' --variant s60='{"polish": {"n_samples": 60}}' \\
        --log benchmarks/tune_polish.md
"""
from __future__ import annotations

import argparse
import dataclasses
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


def _lookup(rows: list[dict]):
    """``(by, j)``: the rows by (label, instance), and ``j(label, instance)``, the row's J or
    infinity when it is missing or unverified."""
    by = {(r["label"], r["instance"]): r for r in rows}

    def j(label, i):
        r = by.get((label, i))
        return r["objective"] if r and r["feasible"] else np.inf

    return by, j


def _table(rows: list[dict]) -> None:
    by, j = _lookup(rows)
    labels = list(dict.fromkeys(r["label"] for r in rows))
    kinds = {r["instance"]: r["kind"] for r in rows}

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


def _paired_cells(by, j, lab: str, ref: str, inst: list) -> list[str]:
    """Against the variant ``ref`` on the same instances: the geometric mean of the per-instance
    J ratio, the counts of lower / higher / equal J, the Wilcoxon signed-rank p of log J ratios
    (ties dropped) and the geometric mean of the per-instance runtime ratio."""
    from scipy.stats import wilcoxon

    if lab == ref:
        return ["--"] * 4
    js, jr = np.array([j(lab, i) for i in inst]), np.array([j(ref, i) for i in inst])
    ok = np.isfinite(js) & np.isfinite(jr)
    d = np.log(js[ok] / jr[ok])
    p = wilcoxon(d[np.abs(d) > 1e-12]).pvalue if np.sum(np.abs(d) > 1e-12) >= 6 else float("nan")
    t = np.log([by[(lab, i)]["runtime_s"] / by[(ref, i)]["runtime_s"] for i in inst
                if (lab, i) in by and (ref, i) in by])
    return [f"{np.exp(d.mean()):.4f}", f"{np.sum(d < -1e-12)} / {np.sum(d > 1e-12)} / {np.sum(np.abs(d) <= 1e-12)}",
            f"{p:.2g}", f"{np.exp(t.mean()):.3f}"]


def _log(rows: list[dict], baselines: list[str], path: Path, header: str, reference: str | None = None) -> None:
    """The overall table as Markdown: per label median J and runtime, verified count, and per
    baseline the win rate and the geometric mean of the per-instance J ratio; with ``reference``
    (a variant's label) also the paired comparison with it (:func:`_paired_cells`)."""
    by, j = _lookup(rows)
    inst = sorted({r["instance"] for r in rows})
    labels = [lab for lab in dict.fromkeys(r["label"] for r in rows) if lab not in baselines]
    head = ["variant", "median J", "median runtime (s)", "verified"]
    for b in baselines:
        head += [f"wins vs {b}", f"J / {b} (geometric mean)"]
    if reference:
        head += [f"J / {reference} (geometric mean)", "lower / higher / equal J", "Wilcoxon p",
                 f"runtime / {reference} (geometric mean)"]
    lines = [header, "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for lab in [*baselines, *labels]:
        js = np.array([j(lab, i) for i in inst])
        ts = [by[(lab, i)]["runtime_s"] for i in inst if (lab, i) in by]
        cells = [lab, f"{np.median(js):.2f}", f"{np.median(ts):.2f}", f"{int(np.isfinite(js).sum())}/{len(inst)}"]
        for b in baselines:
            jb = np.array([j(b, i) for i in inst])
            ok = np.isfinite(js) & np.isfinite(jb)
            cells += ["--", "--"] if lab == b else [f"{np.mean(js < jb):.0%}",
                                                    f"{np.exp(np.mean(np.log(js[ok] / jb[ok]))):.3f}"]
        if reference:
            cells += ["--"] * 4 if lab in baselines else _paired_cells(by, j, lab, reference, inst)
        lines.append("| " + " | ".join(cells) + " |")
    path.write_text("\n".join(lines) + "\n")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--variant", action="append", default=[], help="NAME=JSON planner overrides")
    ap.add_argument("--method", default="hierarchical_polish")
    ap.add_argument("--baselines", default="graph,cmaes,hierarchical")
    ap.add_argument("--out", default="/tmp/tune_polish")
    ap.add_argument("--split", default="tuning", choices=["tuning", "validation", "test"],
                    help="test: only to measure a default already chosen against the rule it replaced, never to choose")
    ap.add_argument("--layouts", type=int, default=None, help="layouts per kind (default: the split's)")
    ap.add_argument("--instances", type=int, default=None, help="instances per layout")
    ap.add_argument("--log", default=None, help="also write the overall table here (Markdown)")
    ap.add_argument("--reference", default=None,
                    help="with --log: a variant NAME every other variant is compared with, instance by instance")
    ap.add_argument("--budget-scale", type=float, default=1.0,
                    help="multiply every instance's budget by this (the benchmarks use 1: B = 14)")
    a = ap.parse_args()
    params = load_params()
    bench = params.benchmark_random
    upd = {}
    if a.layouts:
        upd["kinds"] = {k: a.layouts for k in bench.kinds}
        upd["test_kinds"] = {k: a.layouts for k in bench.test_kinds}
    if a.instances:
        upd["instances_per_layout"] = a.instances
    instances = random_instances(bench.model_copy(update=upd), a.split)
    if a.budget_scale != 1.0:
        instances = [dataclasses.replace(s, budget=s.budget * a.budget_scale) for s in instances]
    out = Path(a.out)
    baselines = a.baselines.split(",")
    rows = []
    for r in _run(instances, baselines, params.planner(), out, "baselines"):
        rows.append({**r, "label": r["method"]})
    for v in a.variant or ["default={}"]:
        name, _, spec = v.partition("=")
        planner = params.planner().with_overrides(json.loads(spec or "{}"))
        for r in _run(instances, [a.method], planner, out, f"variant_{name}"):
            rows.append({**r, "label": f"{name}:{r['method']}"})
    _table(rows)
    if a.log:
        import platform

        _log(rows, baselines, Path(a.log),
             f"Written by `python benchmarks/{Path(__file__).name}` on the {a.split} split ({len(instances)} "
             f"instances, budgets x {a.budget_scale:g}; {platform.machine()}, {os.cpu_count()} cores, "
             f"2 plans at a time). Method "
             f"`{a.method}`; variants: " + "; ".join(f"`{v}`" for v in (a.variant or ["default={}"])) + ".",
             reference=f"{a.reference}:{a.method}" if a.reference else None)


if __name__ == "__main__":
    main()
