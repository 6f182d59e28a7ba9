"""DVC stage commands (``python -m pipeline stage NAME``): read validated params and
files, call the library, write outputs atomically, print progress. Nothing outside
this package reads params or project paths, or writes stage outputs."""
from __future__ import annotations

import importlib

from .errors import StageError

__all__ = ["STAGES", "StageError", "run_stage"]

#: Stage name -> "module:function"; each function takes the params mapping.
STAGES = {
    "benchmark_synthetic": "pipeline.stages.benchmark_synthetic:run_benchmark_synthetic",
    "arctic_era5": "pipeline.stages.arctic:run_era5",
    "arctic_ingest": "pipeline.stages.arctic:run_ingest",
    "arctic_frame": "pipeline.stages.arctic:run_frame",
    "arctic_obstacles": "pipeline.stages.arctic:run_obstacles",
    "arctic_roadmap": "pipeline.stages.arctic:run_roadmap",
    "arctic_truth": "pipeline.stages.arctic:run_truth",
    "arctic_gp": "pipeline.stages.arctic:run_gp",
    "arctic_importance": "pipeline.stages.arctic:run_importance",
    "arctic_scenario": "pipeline.stages.arctic:run_scenario",
    "arctic_plan": "pipeline.stages.arctic_plan:run_arctic_plan",
    "arctic_sweep": "pipeline.stages.arctic_sweep:run_arctic_sweep",
    "report": "pipeline.stages.report:run_report",
}


#: Where every stage's wall time and peak RSS go (``metrics/resources/<stage>.json``).
RESOURCES_DIR = "metrics/resources"


def run_stage(name: str, params: dict, *, record: bool = True):
    """Run stage ``name`` with ``params``; with ``record``, write its wall time and
    peak RSS (this process and its worker processes) to ``metrics/resources/<name>.json``."""
    from ..core.io import write_json
    from ..core.paths import project_path
    from .resources import measure_stage

    if name not in STAGES:
        raise StageError(f"unknown stage {name!r}; choose one of {sorted(STAGES)}")
    mod, fn = STAGES[name].split(":")
    with measure_stage(name) as res:
        out = getattr(importlib.import_module(mod), fn)(params)
    if record:
        write_json(project_path(RESOURCES_DIR) / f"{name}.json", res)
        print(f"{name}: {res['wall_s']:.1f} s, peak RSS {res['peak_rss_mb']:.0f} MiB")
    return out
