"""Stage ``report``: ``reports/report.md``, a self-contained ``reports/report.html`` and ``docs/results.md``.

Reads the metrics and figure files of the other stages, found through their own
params sections, and hands them to :mod:`pipeline.reporting.cruise_report`;
nothing is typed by hand. ``metrics/report.json`` holds, besides the output paths,
everything the pages print that is no other stage's metric: the numbers computed from
the metrics (:func:`~pipeline.reporting.cruise_report.derived_values`), the params
context (region, sampling settings), the machine and the paper's reference values, so
every number of ``docs/results.md`` can be traced to a file in ``metrics/``
(``tests/reporting/test_results_numbers.py``).
"""
from __future__ import annotations

import os
import platform
from pathlib import Path

from ..core.io import atomic_write_text, read_json, write_json
from ..core.paths import project_path as _path
from .errors import StageError
from .params import Params

__all__ = ["run_report", "collect_inputs"]


def _read(path: Path, what: str):
    if not path.is_file():
        raise StageError(f"{path} not found; run the {what} stage first")
    return read_json(path)


def _optional(path: Path):
    return read_json(path) if path.is_file() else None


def _png(paths) -> str | None:
    return next((str(p) for p in paths or [] if str(p).endswith(".png")), None)


def _machine() -> str:
    return f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}"


def _resources() -> list[dict]:
    """The last recorded wall time, CPU time and peak RSS of every stage but this one."""
    from . import RESOURCES_DIR

    d = _path(RESOURCES_DIR)
    rows = [read_json(p) for p in sorted(d.glob("*.json"))] if d.is_dir() else []
    return [r for r in rows if r.get("stage") != "report"]


def collect_inputs(params: Params) -> dict:
    """Everything the report shows, read from the stages' outputs."""
    from .arctic_paths import case_metrics, shared_metrics

    ap = params.arctic
    cases = {c: _read(_path(params.arctic_plan.metrics_dir) / f"{c}.json", f"arctic_plan@{c}") for c in ap.cases}
    figures: dict = {}
    for c, res in cases.items():
        figures[f"case:{c}"] = {k: _png(v) for k, v in res.get("figures", {}).items() if _png(v)}
    summary = _optional(_path(params.arctic_summary.metrics))
    if summary:
        figures["summary"] = _png(summary.get("figure"))
    sweep = _optional(_path(params.arctic_sweep.metrics))
    if sweep:
        figures["sweep"] = _png(sweep.get("figure"))
    for key, p in (("ice_map", _path(params.arctic_ice.report_dir) / "ice_map.png"),
                   ("ice_vs_land_map", _path(params.arctic_ice.report_dir) / "ice_vs_land_map.png"),
                   ("replan_rmse", _path(params.replan.report_dir) / "replan_rmse.png")):
        if p.is_file():
            figures[key] = str(p)
    from ..reporting.cruise_report import LONG_SPLIT

    benchmarks, bench_tables = {}, {}
    rc = params.report
    for name, metrics, report_dir in (
            ("synthetic map", params.benchmark_synthetic.metrics, params.benchmark_synthetic.report_dir),
            ("random layouts", params.benchmark_random.metrics, params.benchmark_random.report_dir),
            (LONG_SPLIT, rc.long_benchmark_metrics, rc.long_benchmark_report_dir)):
        m = _optional(_path(metrics))
        if m is not None:
            benchmarks[name] = m
            md = _path(report_dir) / "summary.md"
            if md.is_file():
                bench_tables[name] = md.read_text()
    scaling = _optional(_path(params.benchmark_scaling.metrics))
    if scaling is not None:
        for key in ("scaling_cpu", "scaling_rss"):
            png = _path(params.benchmark_scaling.report_dir) / f"{key}.png"
            if png.is_file():
                figures[key] = str(png)
    from ..reporting.export import describe_files

    cruise_files = [{"case": c, "file": f"`{path}`", "format": fmt, "for": purpose}
                    for c, res in cases.items() for path, fmt, purpose in describe_files(res.get("cruise_plans", []))]
    return {
        "cases": cases, "summary": summary, "sweep": sweep,
        "gp": {c: _optional(case_metrics(ap, c, "gp")) or {} for c in ap.cases},
        "obstacles": _optional(shared_metrics(ap, "obstacles.json")) or {},
        "roadmap": _optional(shared_metrics(ap, "roadmap.json")) or {},
        "ice": _optional(_path(params.arctic_ice.ice_metrics)),
        "ice_plan": _optional(_path(params.arctic_ice.metrics)),
        "replan": _optional(_path(params.replan.metrics)),
        "benchmarks": benchmarks, "benchmark_tables": bench_tables,
        "scaling": scaling, "scaling_full": _optional(_path(params.report.full_scaling_metrics)),
        "arctic_large": _optional(_path(params.arctic_large.metrics)),
        "settings": {k: v.model_dump() for k, v in ap.settings.items()},
        "region": {k: getattr(ap.frame, k) for k in ("lat_min", "lat_max", "lon_min", "lon_max")},
        "figures": figures, "cruise_files": cruise_files, "resources": _resources(),
        "machine": _machine(),
    }


def run_report(params: Params) -> dict:
    """Stage ``report`` (see the module docstring)."""
    from ..reporting.cruise_report import derived_values, report_blocks, results_blocks
    from ..reporting.report import render_html, render_markdown
    from ..reporting.tables import PAPER_ARCTIC

    cfg = params.report
    inputs = collect_inputs(params)
    blocks = report_blocks(inputs)
    md_path, html_path, res_path = _path(cfg.out_md), _path(cfg.out_html), _path(cfg.results_md)
    atomic_write_text(md_path, render_markdown(blocks, md_path.parent))
    atomic_write_text(html_path, render_html(blocks, "Arctic cruise report"))
    atomic_write_text(res_path, render_markdown(results_blocks(inputs), res_path.parent))
    n_fig = sum(1 for b in blocks if b[0] == "figure")
    out = {"markdown": cfg.out_md, "html": cfg.out_html, "results": cfg.results_md, "n_figures": n_fig,
           "html_bytes": html_path.stat().st_size, "derived": derived_values(inputs),
           "context": {k: inputs[k] for k in ("region", "settings", "machine")}, "paper_arctic": PAPER_ARCTIC}
    write_json(_path(cfg.metrics), out)
    print(f"report: {md_path}, {html_path} ({n_fig} figures, {out['html_bytes'] / 1e6:.1f} MB) and {res_path}")
    return out
