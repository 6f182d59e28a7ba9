"""Stage ``benchmark_random``: every method on instances of random layouts (cluttered,
sparse, open); tables, metrics with the issue's targets (met/missed), wall time."""
from __future__ import annotations

import importlib.util
import sys
import time

from ..core.io import write_json
from ..core.paths import project_path as _path
from ..core.routes import read_route
from ..core.scenario import save_scenario
from ..experiments.random_benchmark import check_random_targets, random_instances, unused_budget
from ..experiments.runner import read_rows, run_pairs, write_rows
from ..experiments.synthetic import win_counts
from ..reporting import tables as report
from .params import Params

__all__ = ["run_benchmark_random"]

#: optional method -> module it needs
_OPTIONAL = {"sgptools": "sgptools"}


def run_benchmark_random(params: Params) -> dict:
    """Stage ``benchmark_random`` (see the module docstring)."""
    t0 = time.perf_counter()
    bench = params.benchmark_random
    planner = params.planner().with_overrides(bench.overrides)
    methods = list(bench.methods)
    skipped = []
    for m in bench.optional_methods:
        if importlib.util.find_spec(_OPTIONAL.get(m, m)) is not None:
            methods.append(m)
        else:
            skipped.append(m)
    out_dir, rep_dir = _path(bench.out_dir), _path(bench.report_dir)
    instances = random_instances(bench)
    for s in instances:
        save_scenario(s, out_dir / "scenarios" / f"{s.name}.yaml")
    rows = run_pairs(instances, methods, planner, out_dir, n_jobs=bench.n_jobs,
                     backend=bench.backend, desc="benchmark_random")
    write_rows(out_dir / "results.csv", rows)
    rows = read_rows(out_dir / "results.csv")
    kinds = {k: s.meta["layout_kind"] for k, s in enumerate(instances)}
    for r in rows:
        r["kind"] = kinds[r["instance"]]
        r["unused_budget"] = unused_budget(read_route(r["route_file"])) if r["route_file"] else float("nan")

    result = {"split": bench.split, "n_instances": len(instances),
              "n_layouts": int(sum(int(c) for c in bench.kinds.values())),
              "methods": methods, "skipped_optional_methods": skipped, "by_kind": {}}
    summary = report.summarise(rows, methods)
    report.write_table(summary, rep_dir / "summary",
                       caption=f"Random layouts ({bench.split} seeds), {len(instances)} instances: "
                               "objective over verified routes, runtime over all runs.")
    result["summary"] = {r["method"]: r for r in summary}
    for kind in bench.kinds:
        sub = [r for r in rows if r["kind"] == kind]
        s = report.summarise(sub, methods)
        report.write_table(s, rep_dir / f"summary_{kind}", caption=f"Random {kind} layouts.")
        result["by_kind"][kind] = {r["method"]: r for r in s}
    hier = [m for m in methods if m.startswith("hierarchical")]
    wins = []
    for h in hier:
        for m, w in win_counts(rows, h, methods).items():
            wins.append({"method": h, "baseline": m, **w})
    if wins:
        report.write_table(wins, rep_dir / "wins", caption="Per-instance wins of each hierarchical variant.")
        result["wins"] = wins
    ub = [{"method": m, "unused_budget_median": float(sorted(x)[len(x) // 2]) if x else float("nan"),
           "unused_budget_max": max(x) if x else float("nan")}
          for m in methods for x in [[r["unused_budget"] for r in rows if r["method"] == m and r["feasible"]]]]
    report.write_table(ub, rep_dir / "unused_budget", caption="Unused budget (fraction of B) of verified routes.")
    result["unused_budget"] = {r["method"]: r for r in ub}
    result.update(check_random_targets(rows, kinds))
    result["wall_time_s"] = time.perf_counter() - t0
    lines = [f"{k}: measured {v['measured']:.3g} (goal {v['goal']}): {'met' if v['met'] else 'MISSED'}"
             for k, v in result.get("targets", {}).items()]
    print(f"benchmark_random ({bench.split} seeds, best variant {result.get('best_variant')}):\n  "
          + "\n  ".join(lines) + f"\n  wall time {result['wall_time_s']:.1f} s", file=sys.stderr)
    write_json(_path(bench.metrics), result)
    return result
