"""DVC stage commands (``python -m pipeline stage NAME``): read validated params and
files, call the library, write outputs atomically, print progress. Nothing outside
this package reads params or project paths, or writes stage outputs.

Each stage declares the params keys it reads (:data:`STAGES`); it is handed a
view of the params that refuses any other key, and a test checks that
``dvc.yaml`` lists every declared key for the stage, so no params edit can
change a stage's output without DVC seeing it.
"""
from __future__ import annotations

import importlib

from .errors import StageError

__all__ = ["STAGES", "CASE_STAGES", "StageError", "run_stage", "split_stage_name", "stage_keys"]

_PLANNER = ("seed", "graph", "allocation", "refinement", "coupled", "polish", "sgptools", "direct_ipopt", "cmaes",
            "direct_ipopt_warm", "cmaes_warm")
_DATA = ("data_dir", "arctic.data_dir")
_CASE = "arctic.cases.{case}"

#: Stage name -> ("module:function", params keys it reads). Each function takes the params; a
#: per-case stage (:data:`CASE_STAGES`, run as ``NAME@CASE``, a DVC ``foreach`` over
#: ``arctic.cases``) also takes the case name, and ``{case}`` in its keys is that name.
STAGES: dict[str, tuple[str, tuple[str, ...]]] = {
    "benchmark_synthetic": ("pipeline.stages.benchmark_synthetic:run_benchmark_synthetic",
                            _PLANNER + ("benchmark_synthetic", "statistics")),
    "benchmark_random": ("pipeline.stages.benchmark_random:run_benchmark_random", _PLANNER + ("benchmark_random", "statistics")),
    "benchmark_scaling": ("pipeline.stages.benchmark_scaling:run_benchmark_scaling",
                          _PLANNER + ("benchmark_scaling",)),
    "arctic_era5": ("pipeline.stages.arctic:run_era5", ("arctic.cases", "arctic.era5", "arctic.frame")),
    "arctic_frame": ("pipeline.stages.arctic:run_frame", ("arctic.frame", "arctic.out_dir")),
    "arctic_obstacles": ("pipeline.stages.arctic:run_obstacles",
                         _DATA + ("arctic.obstacles", "arctic.out_dir", "arctic.metrics_dir")),
    "arctic_roadmap": ("pipeline.stages.arctic:run_roadmap",
                       _DATA + ("arctic.obstacles.cartopy_dir", "arctic.obstacles.resolution", "arctic.roadmap",
                                "arctic.seed", "arctic.out_dir", "arctic.metrics_dir")),
    "arctic_importance": ("pipeline.stages.arctic:run_importance",
                          _DATA + ("arctic.importance", "arctic.objective", "arctic.seed", "arctic.out_dir")),
    "arctic_ingest": ("pipeline.stages.arctic:run_ingest",
                      _DATA + (_CASE, "arctic.era5", "arctic.out_dir", "arctic.frame")),
    "arctic_truth": ("pipeline.stages.arctic:run_truth", ("arctic.out_dir",)),
    "arctic_gp": ("pipeline.stages.arctic:run_gp", ("arctic.gp", "arctic.seed", "arctic.out_dir", "arctic.metrics_dir")),
    "arctic_scenario": ("pipeline.stages.arctic:run_scenario",
                        (_CASE, "arctic.settings", "arctic.scenario", "arctic.frame", "arctic.roadmap.start",
                         "arctic.roadmap.goal", "arctic.out_dir", "arctic.metrics_dir")),
    "arctic_plan": ("pipeline.stages.arctic_plan:run_arctic_plan",
                    _PLANNER + _DATA + (_CASE, "arctic.settings", "arctic.out_dir", "arctic_plan", "vessel.speed_knots",
                                        "vessel.name", "vessel.portside_xtd_nm", "vessel.starboard_xtd_nm")),
    "arctic_summary": ("pipeline.stages.arctic_summary:run_arctic_summary",
                       ("arctic.cases", "arctic.settings", "arctic_plan", "arctic_summary")),
    "arctic_sweep": ("pipeline.stages.arctic_sweep:run_arctic_sweep",
                     _PLANNER + ("arctic.settings", "arctic.out_dir", "arctic_sweep", "arctic_plan.n_cruises",
                                 "arctic_plan.noise_seed")),
    "report": ("pipeline.stages.report:run_report",
               ("report", "arctic.cases", "arctic.settings", "arctic.frame", "arctic.metrics_dir",
                "arctic_plan.metrics_dir", "arctic_summary.metrics", "arctic_sweep.metrics", "arctic_ice.report_dir",
                "arctic_ice.ice_metrics", "arctic_ice.metrics", "replan.report_dir", "replan.metrics",
                "benchmark_synthetic.metrics", "benchmark_synthetic.report_dir", "benchmark_random.metrics",
                "benchmark_random.report_dir", "benchmark_scaling.metrics", "benchmark_scaling.report_dir",
                "arctic_large.metrics")),
    "arctic_ice": ("pipeline.stages.arctic_ice:run_arctic_ice",
                   ("vessel", "arctic.obstacles.simplify_tol", "arctic.obstacles.buffer_factors", "arctic.roadmap",
                    "arctic.scenario", "arctic.settings", "arctic.seed", "arctic.out_dir", "arctic.metrics_dir",
                    "arctic_ice")),
    "arctic_ice_plan": ("pipeline.stages.arctic_ice_plan:run_arctic_ice_plan",
                        _PLANNER + ("arctic.out_dir", "arctic_ice", "arctic_plan.n_cruises", "arctic_plan.noise_seed")),
    "arctic_large": ("pipeline.stages.arctic_large:run_arctic_large", _PLANNER + _DATA + ("arctic_large",)),
    "arctic_replan": ("pipeline.stages.arctic_replan:run_arctic_replan",
                      _PLANNER + ("replan", "vessel.speed_knots")),
}

#: Stages run once per case of ``arctic.cases`` (``NAME@CASE``).
CASE_STAGES = frozenset({"arctic_ingest", "arctic_truth", "arctic_gp", "arctic_scenario", "arctic_plan"})


#: Where every stage's wall time and peak RSS go (``metrics/resources/<stage>.json``).
RESOURCES_DIR = "metrics/resources"


def split_stage_name(name: str) -> tuple[str, str | None]:
    """``"arctic_plan@april"`` -> ``("arctic_plan", "april")``; ``"report"`` -> ``("report", None)``."""
    base, sep, case = name.partition("@")
    return base, (case if sep else None)


def stage_keys(name: str, case: str | None) -> tuple[str, ...]:
    """The params keys stage ``name`` reads, with ``{case}`` filled in."""
    return tuple(k.format(case=case) for k in STAGES[name][1])


def _check_name(name: str, params) -> tuple[str, str | None]:
    from ..core.schema import did_you_mean

    base, case = split_stage_name(name)
    if base not in STAGES:
        guess = did_you_mean(base, STAGES)
        hint = f"did you mean {guess!r}? " if guess else ""
        raise StageError(f"unknown stage {base!r}; {hint}choose one of {sorted(STAGES)}")
    if base in CASE_STAGES and case is None:
        raise StageError(f"stage {base!r} runs per case: name one as {base}@CASE, CASE one of "
                         f"{sorted(params.arctic.cases)} (arctic.cases)")
    if base not in CASE_STAGES and case is not None:
        raise StageError(f"stage {base!r} does not run per case; drop '@{case}'")
    if case is not None and case not in params.arctic.cases:
        guess = did_you_mean(case, params.arctic.cases)
        hint = f"did you mean {guess!r}? " if guess else ""
        raise StageError(f"unknown case {case!r} in stage name {name!r}; {hint}arctic.cases has "
                         f"{sorted(params.arctic.cases)}")
    return base, case


def run_stage(name: str, params, *, record: bool = True):
    """Run stage ``name`` (``NAME`` or ``NAME@CASE``) with validated ``params`` (a
    :class:`~pipeline.stages.params.Params`), seen through a view restricted to the keys the stage
    declares; with ``record``, write its wall time and peak RSS (this process and its workers) to
    ``metrics/resources/<name>.json``."""
    from ..core.io import write_json
    from ..core.paths import project_path
    from .params import restrict
    from .resources import measure_stage

    base, case = _check_name(name, params)
    target, _ = STAGES[base]
    mod, fn = target.split(":")
    view = restrict(params, stage_keys(base, case), name)
    args = (view,) if case is None else (view, case)
    with measure_stage(name) as res:
        out = getattr(importlib.import_module(mod), fn)(*args)
    if record:
        write_json(project_path(RESOURCES_DIR) / f"{name}.json", res)
        print(f"{name}: {res['wall_s']:.1f} s, peak RSS {res['peak_rss_mb']:.0f} MiB")
    return out
