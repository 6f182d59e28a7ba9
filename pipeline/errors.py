"""The exception types that mean "bad input" (reported as one line, exit 1)."""
from __future__ import annotations

import importlib

__all__ = ["USER_ERRORS"]


def _collect() -> tuple[type[BaseException], ...]:
    found: list[type[BaseException]] = [FileNotFoundError]
    for mod, name in [
        ("pipeline.scenario", "ScenarioError"),
        ("pipeline.config", "ParamsError"),
        ("pipeline.routes", "RouteError"),
        ("pipeline.planners", "PlanningError"),
        ("pipeline.graph", "GraphError"),
        ("pipeline.ingest", "IngestError"),
        ("pipeline.obstacles", "ObstacleError"),
        ("pipeline.roadmap", "RoadmapError"),
        ("pipeline.arctic", "ArcticError"),
        ("pipeline.era5", "ERA5Error"),
        ("pipeline.stages", "StageError"),
    ]:
        try:
            found.append(getattr(importlib.import_module(mod), name))
        except (ImportError, AttributeError):
            continue
    return tuple(found)


USER_ERRORS = _collect()
