"""The obstacle cap of a segment NLP (``refinement.max_kept_obstacles``) on the problems it touches.

Only segments whose ellipse keeps more obstacles than the cap change, so the random-layout and
synthetic benchmarks (at most 12 obstacles) do not move. This script plans the two kinds of
problem that do: the scaling recipe's dense clutter (``--obstacles``, ``--seeds``, with
``hierarchical``) and the Arctic underway setting at the high budget (``--cases``, with
``hierarchical_coupled``, the method whose long segments keep most of the coastline). Each
problem runs once per cap (``none``: the ellipse alone) in this process, one after another, and
prints J, J against graph-only, runtime and the kept obstacles; ``--log FILE.md`` also writes the
table. The default cap (128) was chosen from this run (``benchmarks/tune_max_kept.md``):

    python benchmarks/tune_max_kept.py --caps none,64,128,256 --log benchmarks/tune_max_kept.md
"""
from __future__ import annotations

import argparse
import os
import platform
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

from pipeline.experiments.budgets import budget_label  # noqa: E402
from pipeline.experiments.scaling import scaled_instance  # noqa: E402
from pipeline.planning.registry import plan  # noqa: E402
from pipeline.stages.arctic_paths import scenario_path  # noqa: E402
from pipeline.stages.arctic_plan import load_budget_scenarios  # noqa: E402
from pipeline.stages.params import load_params  # noqa: E402


def _problems(params, a) -> list[tuple[str, object, str, dict]]:
    """(label, scenario, method, planner overrides of the problem) to run under every cap."""
    out = []
    for n in a.obstacles:
        for seed in a.seeds:
            s = scaled_instance(seed, n_vertices=11, n_obstacles=n, n_test_points=35, n_measurements=60)
            out.append((f"scaling, {n} obstacles, seed {seed}", s, "hierarchical", {}))
    for case in a.cases:
        _, scens, _ = load_budget_scenarios("tune_max_kept", scenario_path(params.arctic, case, "underway"),
                                            params.arctic_plan.budgets)
        s = scens[-1]
        out.append((f"Arctic {case}, underway, {budget_label(s.budget)}", s, "hierarchical_coupled",
                    dict(params.arctic_plan.overrides)))
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--caps", default="none,128")
    ap.add_argument("--obstacles", default="1000", type=lambda s: [int(x) for x in s.split(",") if x])
    ap.add_argument("--seeds", default="0,1", type=lambda s: [int(x) for x in s.split(",") if x])
    ap.add_argument("--cases", default="april,summer", type=lambda s: [x for x in s.split(",") if x])
    ap.add_argument("--log", default=None)
    a = ap.parse_args()
    params = load_params()
    caps = [None if c == "none" else int(c) for c in a.caps.split(",")]
    lines = ["| problem | method | cap | J | J / J_graph | runtime (s) | segments refined | most obstacles kept |",
             "|---|---|---|---|---|---|---|---|"]
    for label, s, method, over in _problems(params, a):
        base = params.planner().with_overrides(over)
        j_graph = plan(s, "graph", base)["objective"]
        for cap in caps:
            pl = base.with_overrides({"refinement": {"max_kept_obstacles": cap}})
            t0 = time.perf_counter()
            r = plan(s, method, pl)
            dt = time.perf_counter() - t0
            segs = r["stages"].get("refinement", {}).get("segments", [])
            kept = max((x["n_obstacles_kept"] for x in segs), default=0)
            row = (f"| {label} | {method} | {cap if cap is not None else 'none'} | {r['objective']:.4g} | "
                   f"{r['objective'] / j_graph:.3f} | {dt:.1f} | {sum(x['refined'] for x in segs)}/{len(segs)} | "
                   f"{kept} |")
            print(row + ("" if r["feasible"] else " UNVERIFIED"), flush=True)
            lines.append(row)
    if a.log:
        head = (f"# refinement.max_kept_obstacles\n\nWritten by `python benchmarks/tune_max_kept.py --caps {a.caps}"
                f" --log {a.log}` on {platform.node() or 'this machine'} ({os.cpu_count()} cores), one problem "
                "at a time, one seed per problem as listed; J is the planner's objective (the Arctic underway "
                "setting: the importance-weighted variance of the map).\n\n")
        with open(a.log, "w") as fh:
            fh.write(head + "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
