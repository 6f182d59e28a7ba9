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
    "benchmark_random": "pipeline.stages.benchmark_random:run_benchmark_random",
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
}


def run_stage(name: str, params: dict):
    """Run stage ``name`` with ``params``."""
    if name not in STAGES:
        raise StageError(f"unknown stage {name!r}; choose one of {sorted(STAGES)}")
    mod, fn = STAGES[name].split(":")
    return getattr(importlib.import_module(mod), fn)(params)
