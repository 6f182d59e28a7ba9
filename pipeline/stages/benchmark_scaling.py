"""Stage ``benchmark_scaling``: how each hierarchical stage's runtime and peak memory grow with
roadmap vertices, obstacles, test points and measurements (each varied alone); log-log plots
with fitted exponents, a table, and the targets printed as met / missed."""
from __future__ import annotations

import csv
import os
import sys
import time

from ..core.io import atomic_path, write_json
from ..core.paths import project_path as _path
from ..core.scenario import scenario_to_dict
from ..experiments.runner import run_jobs
from ..experiments.scaling import AXES, BASE_SIZES, STAGE_NAMES, check_targets, fit_exponent, measure_plan, \
    scaled_instance
from ..reporting.tables import write_table
from .params import Params

__all__ = ["run_benchmark_scaling", "scaling_points"]


def scaling_points(sizes: dict[str, list[int]], seeds: list[int]) -> list[tuple[str, dict, int]]:
    """``(axis, sizes, seed)`` of every plan; the base point (the recipe's sizes) is planned once
    and shared by every axis (its axis is ``"base"``)."""
    out = [("base", dict(BASE_SIZES), s) for s in seeds]
    for axis in AXES:
        for n in sizes.get(axis, []):
            if n == BASE_SIZES[axis]:
                continue
            out += [(axis, {**BASE_SIZES, axis: int(n)}, s) for s in seeds]
    return out


def _write_csv(path, rows: list[dict]) -> None:
    keys = list(dict.fromkeys(k for r in rows for k in r))
    with atomic_path(path) as tmp:
        with open(tmp, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=keys)
            w.writeheader()
            w.writerows(rows)


def _expand_base(rows: list[dict]) -> list[dict]:
    """Each row once per axis it lies on (the base rows on every axis)."""
    out = []
    for r in rows:
        for axis in (AXES if r["axis"] == "base" else (r["axis"],)):
            out.append({**r, "axis": axis})
    return out


def _fits(rows: list[dict]) -> dict:
    """Fitted exponent of every stage's wall/CPU time and peak memory, per axis."""
    fits: dict = {}
    for axis in AXES:
        sub = [r for r in rows if r["axis"] == axis]
        fits[axis] = {f"{st}_{q}": fit_exponent([r[axis] for r in sub], [r[f"{st}_{q}"] for r in sub])
                      for st in STAGE_NAMES for q in ("cpu_s", "wall_s", "rss_mb")}
    return fits


def _summary(rows: list[dict], fits: dict) -> list[dict]:
    """One table row per (axis, size): medians over seeds of every stage's CPU time and the
    plan's peak memory, the objectives, and the fitted exponents on the axis's first row."""
    import numpy as np

    out = []
    for axis in AXES:
        sizes = sorted({r[axis] for r in rows if r["axis"] == axis})
        for i, n in enumerate(sizes):
            sub = [r for r in rows if r["axis"] == axis and r[axis] == n]
            rec = {"axis": axis, "size": n, "n": len(sub)}
            for st in STAGE_NAMES:
                rec[f"{st} CPU s"] = float(np.median([r[f"{st}_cpu_s"] for r in sub]))
            rec["plan wall s"] = float(np.median([r["plan_wall_s"] for r in sub]))
            rec["peak MiB"] = float(np.max([r["plan_rss_mb"] for r in sub]))
            rec["refined"] = f"{sum(r['n_refined'] for r in sub)}/{sum(r['n_segments'] for r in sub)}"
            rec["failed"] = sum(r["n_failed"] for r in sub)
            rec["J / J_graph"] = float(np.median([r["J"] / r["J_graph"] for r in sub]))
            rec["graph gap"] = float(np.max([r["graph_gap"] for r in sub]))
            for st, col in (("hierarchical", "hierarchical CPU exponent"), ("plan", "plan CPU exponent")):
                k = fits[axis][f"{st}_cpu_s"]["exponent"]
                rec[col] = "" if i or k is None else round(k, 2)
            out.append(rec)
    return out


def _plot(rows: list[dict], fits: dict, stem) -> None:
    import matplotlib
    import matplotlib.ticker

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from ..reporting.figures import STYLE, save_figure

    colours = {"graph": "#0072B2", "allocation": "#009E73", "refinement": "#D55E00", "polish": "#CC79A7",
               "hierarchical": "#E69F00", "plan": "black"}
    for q, label in (("cpu_s", "CPU time (s)"), ("rss_mb", "peak resident memory (MiB)")):
        with matplotlib.rc_context(STYLE):
            fig, axes = plt.subplots(1, len(AXES), figsize=(3.0 * len(AXES), 3.4), sharey=(q == "rss_mb"))
            for ax, axis in zip(axes, AXES):
                sub = [r for r in rows if r["axis"] == axis]
                sizes = np.array(sorted({r[axis] for r in sub}))
                for st in STAGE_NAMES:
                    med = np.array([np.median([r[f"{st}_{q}"] for r in sub if r[axis] == n]) for n in sizes])
                    k = fits[axis][f"{st}_{q}"]["exponent"]
                    lab = f"{st} ({'k=%.2f' % k if k is not None else 'k=n/a'})"
                    ax.loglog(sizes, np.maximum(med, 1e-3), "o-", color=colours[st], lw=1.4 if st == "plan" else 1,
                              ms=3, label=lab)
                ax.set_xticks(sizes)
                ax.set_xticklabels([str(int(n)) for n in sizes], rotation=45 if len(sizes) > 4 else 0)
                ax.xaxis.set_minor_locator(matplotlib.ticker.NullLocator())
                ax.set_xlabel(axis.replace("_", " "))
                ax.set_title(f"{axis.replace('_', ' ')} varied alone")
                ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=2, frameon=False, fontsize=6,
                          columnspacing=0.8, handlelength=1.2)
            axes[0].set_ylabel(label)
            save_figure(fig, f"{stem}_{q.split('_')[0]}")


def run_benchmark_scaling(params: Params) -> dict:
    """Stage ``benchmark_scaling`` (see the module docstring)."""
    t0 = time.perf_counter()
    cfg = params.benchmark_scaling
    planner = params.planner().with_overrides(cfg.overrides)
    seeds = [cfg.seed + i for i in range(cfg.n_seeds)]
    points = scaling_points(cfg.axis_sizes(), seeds)
    out_dir, rep_dir = _path(cfg.out_dir), _path(cfg.report_dir)
    jobs = []
    for axis, sz, seed in points:
        sc = scaled_instance(seed, n_vertices=sz["vertices"], n_obstacles=sz["obstacles"],
                             n_test_points=sz["test_points"], n_measurements=sz["measurements"])
        jobs.append((scenario_to_dict(sc), planner, str(out_dir / "routes" / f"{sc.name}.json"),
                     cfg.reference_time_limit_s, cfg.reference_node_limit))
    # largest problems first, so that the pool stays busy at the end
    order = sorted(range(len(jobs)), key=lambda i: -sum(points[i][1][a] / BASE_SIZES[a] for a in AXES))
    done = run_jobs(measure_plan, [jobs[i] for i in order], n_jobs=cfg.n_jobs, backend=cfg.backend,
                    scheduler=cfg.scheduler, desc="benchmark_scaling")
    raw = [None] * len(jobs)
    for i, r in zip(order, done):
        raw[i] = {"axis": points[i][0], **r}
    _write_csv(out_dir / "results.csv", raw)
    rows = _expand_base(raw)
    fits = _fits(rows)
    table = _summary(rows, fits)
    write_table(table, rep_dir / "scaling",
                caption=f"Hierarchical (+ polish) cost against each size varied alone: medians over "
                        f"{cfg.n_seeds} seeds (n per row), CPU seconds per stage (hierarchical: graph + "
                        "allocation + refinement; plan: all, with the polish), peak memory of the plan, J "
                        "relative to the graph-only route; CPU-time exponents fitted on log-log axes.")
    _plot(rows, fits, rep_dir / "scaling")
    targets = check_targets(rows, fits, cfg.targets)
    cpu = sum(r["plan_cpu_s"] for r in raw)
    result = {"preset": cfg.preset, "sizes": cfg.axis_sizes(), "seeds": seeds, "n_plans": len(raw),
              "fits": fits, "summary": table, "targets": targets, "plans_cpu_s": cpu,
              "wall_time_s": time.perf_counter() - t0, "load_average_1min": os.getloadavg()[0]}
    lines = [f"{t['target']}: {t['value']}: "
             f"{'met' if t['met'] else 'not measured' if t['met'] is None else 'MISSED'}" for t in targets]
    exps = [f"{a}: CPU-time exponent " + ", ".join(
        f"{st} {fits[a][f'{st}_cpu_s']['exponent']:.2f}" if fits[a][f"{st}_cpu_s"]["exponent"] is not None
        else f"{st} n/a" for st in STAGE_NAMES) for a in AXES]
    print(f"benchmark_scaling ({cfg.preset}, {len(raw)} plans, {cpu:.0f} CPU s in plans, "
          f"wall {result['wall_time_s']:.0f} s, load {result['load_average_1min']:.1f}):\n  "
          + "\n  ".join(exps + lines), file=sys.stderr)
    write_json(_path(cfg.metrics), result)
    return result
