"""Stage ``benchmark_random``: every method on instances of random layouts (cluttered,
sparse, open) of one split (``benchmark_random.split``: the test split by default);
tables with paired statistics, anytime profiles, metrics with the targets (met/missed),
wall time."""
from __future__ import annotations

import importlib.util
import sys
import time

from ..core.io import write_json
from ..core.paths import project_path as _path
from ..core.routes import read_route
from ..core.scenario import save_scenario
from ..experiments.comparisons import (add_median_intervals, add_ratio_intervals, benchmark_analysis,
                                         median_profiles)
from ..experiments.random_benchmark import check_random_targets, random_instances, reviewer_targets, unused_budget
from ..experiments.runner import read_rows, run_pairs, write_rows
from ..experiments.stats import median_ci
from ..reporting import figures, tables as report
from .params import Params

__all__ = ["run_benchmark_random"]


def _target_line(name: str, v: dict) -> str:
    """One printed line per target: measured value (interval, n), goal, met/MISSED."""
    ci = f" [{v['ci'][0]:.3g}, {v['ci'][1]:.3g}], n={v['n']}" if "ci" in v else ""
    return f"{name}: measured {v['measured']:.3g}{ci} (goal {v['goal']}): {'met' if v['met'] else 'MISSED'}"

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
    routes = {(r["instance"], r["method"]): read_route(r["route_file"]) if r["route_file"] else None for r in rows}
    for r in rows:
        r["kind"] = kinds[r["instance"]]
        route = routes[(r["instance"], r["method"])]
        r["unused_budget"] = unused_budget(route) if route else float("nan")

    st = params.statistics
    analysis = benchmark_analysis(rows, routes, instances, methods, st)
    result = {"split": bench.split, "n_instances": len(instances),
              "n_layouts": len({s.meta["layout_seed"] for s in instances}),
              "layout_seeds": sorted({int(s.meta["layout_seed"]) for s in instances}),
              "statistics": {"n_boot": st.n_boot, "level": st.level, "seed": st.seed},
              "methods": methods, "skipped_optional_methods": skipped, "by_kind": {}}
    summary = add_median_intervals(report.summarise(rows, methods), rows, st)
    report.write_table(summary, rep_dir / "summary",
                       caption=f"Random layouts ({bench.split} seeds), {len(instances)} instances: "
                               "objective over verified routes, runtime over all runs.")
    result["summary"] = {r["method"]: r for r in summary}
    what = f"Random layouts ({bench.split} split, {len(instances)} instances)"
    report.write_benchmark_tables(analysis, rep_dir, what)
    result.update(summary_stats=analysis["summary"], comparisons=analysis["comparisons"],
                  anytime=analysis["anytime"], roles=analysis["roles"])
    result["by_kind_stats"] = {}
    for kind in dict.fromkeys(kinds.values()):
        sub = [r for r in rows if r["kind"] == kind]
        s = add_median_intervals(report.summarise(sub, methods), sub, st)
        report.write_table(s, rep_dir / f"summary_{kind}", caption=f"Random {kind} layouts.")
        result["by_kind"][kind] = {r["method"]: r for r in s}
        sub_inst = {r["instance"] for r in sub}
        sub_an = benchmark_analysis(sub, {k: v for k, v in routes.items() if k[0] in sub_inst}, instances,
                                    methods, st)
        report.write_benchmark_tables(sub_an, rep_dir / kind, f"Random {kind} layouts ({len(sub_inst)} instances)")
        result["by_kind_stats"][kind] = {"summary_stats": sub_an["summary"], "comparisons": sub_an["comparisons"],
                                         "anytime": sub_an["anytime"], "best_variant": sub_an["best_variant"]}
    figures.anytime_figure(median_profiles(analysis["profiles"], kinds, methods), rep_dir / "anytime_profiles")
    # per-instance wins, ties and losses with the win rate's interval: the comparisons table
    result["wins"] = [{k: c[k] for k in ("method", "baseline", "wins", "ties", "losses", "win_rate",
                                         "win_rate_ci_low", "win_rate_ci_high", "wilcoxon_p", "n")}
                      for c in analysis["comparisons"]]
    ub = [{"method": m, **median_ci(x, seed=st.seed, n_boot=st.n_boot, level=st.level).as_dict("unused_budget_median_"),
           "unused_budget_max": max(x) if x else float("nan")}
          for m in methods for x in [[r["unused_budget"] for r in rows if r["method"] == m and r["feasible"]]]]
    report.write_table(ub, rep_dir / "unused_budget", caption="Unused budget (fraction of B) of verified routes.")
    result["unused_budget"] = {r["method"]: r for r in ub}
    result.update(check_random_targets(rows, kinds))
    rev = reviewer_targets(analysis, rows)
    result["reviewer_targets"] = rev["targets"]
    result["reviewer_targets_all_met"] = rev["all_met"]
    result["best_variant_stats"] = rev["best_variant"]
    result["wall_time_s"] = time.perf_counter() - t0
    lines = [_target_line(k, v) for k, v in {**result.get("targets", {}), **rev["targets"]}.items()]
    print(f"benchmark_random ({bench.split} seeds, best variant {result.get('best_variant')}):\n  "
          + "\n  ".join(lines) + f"\n  wall time {result['wall_time_s']:.1f} s", file=sys.stderr)
    write_json(_path(bench.metrics), result)
    return result
