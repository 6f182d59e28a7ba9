"""Route files (the planner's output) and the one place routes are finished.

Every planner hands back a :class:`PlanResult` (its raw polyline plus stage
details); :func:`finish_route` scores it with the common evaluator, runs the
verifier on it and returns the route mapping that is written as JSON:

``{"scenario", "scenario_sha256", "method", "path", "measurements", "length", "budget",
"objective", "runtime_s", "feasible", "status", "stages", "verification"}``
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import PipelineError
from .evaluation import evaluate_path, polyline_length, verify_route
from .io import InputFileError, read_json, strict_json, write_json
from .scenario import LIMITS, Scenario, scenario_hash
from .schema import check_keys

__all__ = ["PlanResult", "finish_route", "write_route", "read_route", "segment_counts", "planned_budget",
           "RouteError"]


class RouteError(PipelineError, ValueError):
    """A route file that cannot be read."""


@dataclass
class PlanResult:
    """What a planning method returns before evaluation.

    Attributes
    ----------
    path : numpy.ndarray
        (k, 2) polyline from start to goal in planning units (curved parts
        sampled densely, >= 50 points per curved segment).
    status : str
        Short solver status, e.g. ``"optimal"`` or ``"Solve_Succeeded"``.
    stages : dict
        Per-stage timings (seconds) and details, JSON-serialisable.
    """

    path: np.ndarray
    status: str
    stages: dict = field(default_factory=dict)


def _jsonable(obj):
    """Plain JSON types with string keys; NaN and Infinity become None (strict JSON)."""
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    return strict_json(obj)


def finish_route(scenario: Scenario, method: str, result: PlanResult, runtime_s: float) -> dict:
    """Evaluate and verify ``result``; return the route mapping.

    ``feasible`` is the verifier's verdict, never the planner's claim.
    """
    path = np.asarray(result.path, dtype=float).reshape(-1, 2)
    if len(path) == 1:          # start == goal planned as a single point: a zero-length route
        path = np.vstack([path, path])
    objective, meas = evaluate_path(scenario, path)
    route = {
        "scenario": scenario.name,
        "scenario_sha256": scenario_hash(scenario),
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


def segment_counts(route: dict) -> dict | None:
    """How a hierarchical route's segments used the budget (None for a route without the
    refinement stage, e.g. a baseline's).

    ``n``: segments of its graph path; ``curved``: those refined into curves in the route held
    (the refinement record's ``n_refined``, which the coupled sweeps update; all after the joint
    polish, none when a graph route was kept); ``no_slack``: those left straight because the allocation gave
    them no budget beyond their edge and no redistribution round curved them; ``allocated``: the allocation's sum of segment budgets
    (planning units); ``redistribution_rounds`` run and ``redistribution_kept`` (those that
    lowered J); ``redistribution_to_straight``: whether it also handed budget to straight
    segments (underway sampling, ``refinement.redistribute_straight``); ``planned_budget``: the
    budget (planning units) the route held was planned for, below the scenario's when the budget
    ladder (:mod:`pipeline.planning.ladder`) kept a lower rung.
    """
    stages = route.get("stages") or {}
    ref = stages.get("refinement") or {}
    if "n_segments" not in ref:
        return None
    n = int(ref["n_segments"])
    status = str(route.get("status", ""))
    curved = 0 if status == "graph_fallback" else n if status == "polished" else int(ref.get("n_refined", 0))
    no_slack = sum(1 for why in (ref.get("fallbacks") or {}).values() if why == "no_slack")
    rounds = stages.get("redistribution") or []
    return {"n": n, "curved": curved, "no_slack": int(no_slack),
            "allocated": float(np.sum((stages.get("allocation") or {}).get("lengths", [np.nan]))),
            "redistribution_rounds": len(rounds),
            "redistribution_kept": sum(1 for x in rounds if x.get("accepted")),
            "redistribution_to_straight": any(bool(x.get("to_straight")) for x in rounds),
            "planned_budget": planned_budget(route)}


def planned_budget(route: dict) -> float:
    """The budget (planning units) ``route`` was planned for: its ``budget``, or the budget of the
    lowest rung of the budget ladder it climbed down to (``stages["ladder"]``, ``kept == "half"``:
    the rung's ``lower_budget``; half the budget in route files written before that key)."""
    lad = (route.get("stages") or {}).get("ladder")
    b = float(lad["budget"]) if lad else float(route.get("budget", np.nan))
    while lad and lad.get("kept") == "half":
        b = float(lad.get("lower_budget", 0.5 * b))
        lad = lad.get("below")
    return b


def write_route(path: str | Path, route: dict) -> None:
    """Write a route mapping as JSON atomically."""
    write_json(path, _jsonable(route))


#: Keys of a route file (see the module docstring).
ROUTE_KEYS = ("scenario", "scenario_sha256", "method", "path", "measurements", "length", "budget",
              "objective", "runtime_s", "feasible", "status", "stages", "verification")
#: Keys without which a route file cannot be verified or exported.
ROUTE_REQUIRED = ("path", "measurements", "length", "objective")
#: At most this many polyline points (the verifier is linear in points x obstacle faces).
MAX_PATH_POINTS = 1_000_000


def _pairs(route: dict, key: str, path: Path, max_count: int) -> None:
    v = route[key]
    if not isinstance(v, list) or len(v) > max_count or not all(
            isinstance(q, list) and len(q) == 2
            and all(isinstance(c, (int, float)) and not isinstance(c, bool) for c in q) for q in v):
        what = (f"has {len(v)} entries; at most {max_count} are allowed" if isinstance(v, list) and len(v) > max_count
                else "must be a list of [x, y] number pairs")
        raise RouteError(f"route file {path}: key '{key}': {what}")


def read_route(path: str | Path) -> dict:
    """Read a route JSON file; :class:`RouteError` if missing, corrupt or not route-shaped.

    Checked here (exit code 1 at the command line): a JSON object, only known
    keys (nearest key suggested), the required keys present, ``path`` and
    ``measurements`` lists of number pairs of bounded size, ``length`` and
    ``objective`` numbers; a regular file of
    at most :data:`pipeline.core.io.MAX_TEXT_BYTES`. Whether the route is *right* is the verifier's
    business (:func:`pipeline.core.evaluation.verify_route`).
    """
    path = Path(path)
    try:
        route = read_json(path, "route file")       # regular file, size-bounded, strict JSON
    except InputFileError as exc:
        raise RouteError(str(exc)) from None
    except UnicodeDecodeError as exc:
        raise RouteError(f"route file {path} is not UTF-8 text (byte {exc.start})") from None
    except ValueError as exc:
        raise RouteError(f"route file {path} is not valid JSON: {exc}") from None
    if not isinstance(route, dict):
        raise RouteError(f"route file {path} must hold a JSON object, got {type(route).__name__}")
    msg = check_keys(route, ROUTE_KEYS)
    if msg:
        raise RouteError(f"route file {path}: {msg}")
    for k in ROUTE_REQUIRED:
        if k not in route:
            raise RouteError(f"route file {path}: key '{k}': missing (required)")
    _pairs(route, "path", path, MAX_PATH_POINTS)
    _pairs(route, "measurements", path, LIMITS["n_measurements"])
    for k in ("length", "objective"):
        v = route[k]
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise RouteError(f"route file {path}: key '{k}' = {v!r}: must be a number")
    return route
