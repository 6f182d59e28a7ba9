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

__all__ = ["STAGES", "StageError", "run_stage"]

_PLANNER = ("seed", "graph", "allocation", "refinement", "coupled", "polish", "sgptools", "direct_ipopt", "cmaes")
_DATA = ("data_dir", "arctic.data_dir")

#: Stage name -> ("module:function", params keys it reads). Each function takes the params.
STAGES: dict[str, tuple[str, tuple[str, ...]]] = {
    "benchmark_synthetic": ("pipeline.stages.benchmark_synthetic:run_benchmark_synthetic",
                            _PLANNER + ("benchmark_synthetic",)),
    "benchmark_random": ("pipeline.stages.benchmark_random:run_benchmark_random", _PLANNER + ("benchmark_random",)),
    "benchmark_scaling": ("pipeline.stages.benchmark_scaling:run_benchmark_scaling",
                          _PLANNER + ("benchmark_scaling",)),
    "arctic_era5": ("pipeline.stages.arctic:run_era5",
                    ("arctic.ingest.source", "arctic.era5", "arctic.frame")),
    "arctic_ingest": ("pipeline.stages.arctic:run_ingest",
                      _DATA + ("arctic.ingest", "arctic.era5", "arctic.out_dir")),
    "arctic_frame": ("pipeline.stages.arctic:run_frame", ("arctic.frame", "arctic.out_dir")),
    "arctic_obstacles": ("pipeline.stages.arctic:run_obstacles",
                         _DATA + ("arctic.obstacles", "arctic.out_dir", "arctic.metrics_dir")),
    "arctic_roadmap": ("pipeline.stages.arctic:run_roadmap",
                       _DATA + ("arctic.obstacles.cartopy_dir", "arctic.obstacles.resolution", "arctic.roadmap",
                                "arctic.seed", "arctic.out_dir", "arctic.metrics_dir")),
    "arctic_truth": ("pipeline.stages.arctic:run_truth", ("arctic.out_dir",)),
    "arctic_gp": ("pipeline.stages.arctic:run_gp", ("arctic.gp", "arctic.seed", "arctic.out_dir", "arctic.metrics_dir")),
    "arctic_importance": ("pipeline.stages.arctic:run_importance",
                          _DATA + ("arctic.importance", "arctic.seed", "arctic.out_dir")),
    "arctic_scenario": ("pipeline.stages.arctic:run_scenario",
                        ("arctic.scenario", "arctic.frame", "arctic.roadmap.start", "arctic.roadmap.goal",
                         "arctic.out_dir", "arctic.metrics_dir")),
    "arctic_plan": ("pipeline.stages.arctic_plan:run_arctic_plan",
                    _PLANNER + _DATA + ("arctic_plan", "vessel.speed_knots")),
    "arctic_sweep": ("pipeline.stages.arctic_sweep:run_arctic_sweep",
                     _PLANNER + ("arctic_sweep", "arctic_plan.noise_seed")),
    "report": ("pipeline.stages.report:run_report", ("report",)),
    "arctic_ice": ("pipeline.stages.arctic_ice:run_arctic_ice",
                   ("vessel", "arctic.obstacles.simplify_tol", "arctic.obstacles.buffer_factors", "arctic.roadmap",
                    "arctic.scenario", "arctic.seed", "arctic.out_dir", "arctic.metrics_dir",
                    "arctic_ice.report_dir")),
    "arctic_ice_plan": ("pipeline.stages.arctic_ice_plan:run_arctic_ice_plan", _PLANNER + ("arctic_ice",)),
    "arctic_large": ("pipeline.stages.arctic_large:run_arctic_large", _PLANNER + _DATA + ("arctic_large",)),
    "arctic_replan": ("pipeline.stages.arctic_replan:run_arctic_replan",
                      _PLANNER + ("replan", "vessel.speed_knots")),
}


#: Where every stage's wall time and peak RSS go (``metrics/resources/<stage>.json``).
RESOURCES_DIR = "metrics/resources"


def run_stage(name: str, params, *, record: bool = True):
    """Run stage ``name`` with validated ``params`` (a :class:`~pipeline.stages.params.Params`),
    seen through a view restricted to the keys the stage declares; with ``record``, write
    its wall time and peak RSS (this process and its workers) to ``metrics/resources/<name>.json``."""
    from ..core.io import write_json
    from ..core.paths import project_path
    from .params import restrict
    from .resources import measure_stage

    if name not in STAGES:
        from ..core.schema import did_you_mean

        guess = did_you_mean(name, STAGES)
        hint = f"did you mean {guess!r}? " if guess else ""
        raise StageError(f"unknown stage {name!r}; {hint}choose one of {sorted(STAGES)}")
    target, keys = STAGES[name]
    mod, fn = target.split(":")
    with measure_stage(name) as res:
        out = getattr(importlib.import_module(mod), fn)(restrict(params, keys, name))
    if record:
        write_json(project_path(RESOURCES_DIR) / f"{name}.json", res)
        print(f"{name}: {res['wall_s']:.1f} s, peak RSS {res['peak_rss_mb']:.0f} MiB")
    return out
