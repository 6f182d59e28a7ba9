"""Route files (the planner's output) and the one place routes are finished.

Every planner hands back a :class:`PlanResult` (its raw polyline plus stage
details); :func:`finish_route` scores it with the common evaluator, runs the
verifier on it and returns the route mapping that is written as JSON:

``{"scenario", "method", "path", "measurements", "length", "budget",
"objective", "runtime_s", "feasible", "status", "stages", "verification"}``
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import PipelineError
from .evaluation import evaluate_path, polyline_length, verify_route
from .io import read_json, write_json
from .scenario import Scenario

__all__ = ["PlanResult", "finish_route", "write_route", "read_route", "RouteError"]


class RouteError(PipelineError, ValueError):
    """A route file that cannot be read."""


@dataclass
class PlanResult:
    """What a planning method returns before evaluation.

    path : (k, 2) polyline from start to goal in planning units (curved parts
        sampled densely, >= 50 points per curved segment).
    status : short solver status, e.g. ``"optimal"`` or ``"Solve_Succeeded"``.
    stages : per-stage timings (seconds) and details, JSON-serialisable.
    """

    path: np.ndarray
    status: str
    stages: dict = field(default_factory=dict)


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


def finish_route(scenario: Scenario, method: str, result: PlanResult, runtime_s: float) -> dict:
    """Evaluate and verify ``result``; return the route mapping.

    ``feasible`` is the verifier's verdict, never the planner's claim.
    """
    path = np.asarray(result.path, dtype=float)
    objective, meas = evaluate_path(scenario, path)
    route = {
        "scenario": scenario.name,
        "method": method,
        "path": path.tolist(),
        "measurements": meas.tolist(),
        "length": polyline_length(path),
        "budget": float(scenario.budget),
        "objective": float(objective),
        "runtime_s": float(runtime_s),
        "feasible": False,
        "status": str(result.status),
        "stages": _jsonable(result.stages),
    }
    report = verify_route(scenario, route)
    route["feasible"] = bool(report["ok"])
    route["verification"] = {"ok": report["ok"], "violations": report["violations"]}
    return route


def write_route(path: str | Path, route: dict) -> None:
    """Write a route mapping as JSON atomically."""
    write_json(path, _jsonable(route))


def read_route(path: str | Path) -> dict:
    """Read a route JSON file; :class:`RouteError` if missing or corrupt."""
    path = Path(path)
    if not path.is_file():
        raise RouteError(f"route file not found: {path}")
    try:
        route = read_json(path)
    except ValueError as exc:
        raise RouteError(f"route file {path} is not valid JSON: {exc}") from None
    if not isinstance(route, dict):
        raise RouteError(f"route file {path} must hold a JSON object")
    return route

