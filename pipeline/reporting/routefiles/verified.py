"""The first step of every export: verify the route and keep only what the verifier vouches for.

:func:`verify_for_export` runs the independent verifier
(:func:`pipeline.core.evaluation.verify_route`) on a route mapping and returns
a :class:`VerifiedRoute`: the polyline, the station count and the *certified*
properties, the only route facts a route file may state:

* ``scenario``, ``scenario_sha256``: the scenario's own name and hash (the
  verifier checks that the route was planned on it);
* ``feasible`` and ``violations``: the verifier's verdict, never the file's;
* ``length`` (planning units) and ``length_km``: recomputed from the polyline;
* ``budget`` and ``budget_km``: the scenario's budget, not the file's;
* ``objective``: the planning objective J recomputed from the measurements
  (left out when it cannot be computed);
* ``method``: kept only when it names a registered planning method (the name
  is provenance; no verifier can check which planner drew a polyline).

Solver status, runtime and stage details are the planner's claims and are
not exported. Every number is finite, so the JSON written from it is strict.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ...core.scenario import Scenario

__all__ = ["VerifiedRoute", "verify_for_export"]


@dataclass(frozen=True)
class VerifiedRoute:
    """A route after the verifier: what :func:`pipeline.reporting.routefiles.cruise_plan` accepts.

    ``path`` (k, 2) planning units; ``n_stations`` the number of measurements;
    ``ok`` the verdict; ``properties`` the certified fields (module docstring).
    """

    scenario: Scenario
    path: np.ndarray
    n_stations: int
    ok: bool
    violations: tuple
    properties: dict = field(default_factory=dict)

    @property
    def method(self) -> str | None:
        return self.properties.get("method")


def _finite(v) -> float | None:
    try:
        v = float(v)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def _registered(method) -> str | None:
    from ...planning.registry import METHODS

    return method if isinstance(method, str) and method in METHODS else None


def verify_for_export(route: dict, scenario: Scenario) -> VerifiedRoute:
    """Verify ``route`` (a route-file mapping) against ``scenario``; see the module docstring.

    The verdict may be negative (``ok`` False): the caller decides whether a
    rejected route is written (``--allow-infeasible``). A path or measurement
    list that is not a list of number pairs is a rejected route with no
    points (the verifier's ``format`` check).
    """
    from ...core.evaluation import polyline_length, verify_route
    from ...core.scenario import scenario_hash

    report = verify_route(scenario, route)
    checks = report["checks"]
    try:
        path = np.asarray(route.get("path"), float).reshape(-1, 2)
        n = len(route.get("measurements") or [])
    except (TypeError, ValueError, AttributeError):
        path, n = np.zeros((0, 2)), 0
    km = scenario.scale / 1e3
    props = {"scenario": scenario.name, "scenario_sha256": scenario_hash(scenario)}
    method = _registered(route.get("method") if isinstance(route, dict) else None)
    if method:
        props["method"] = method
    props["feasible"] = bool(report["ok"])
    props["violations"] = list(report["violations"])
    length = _finite(checks.get("budget", {}).get("length")) if "budget" in checks else (
        _finite(polyline_length(path)) if len(path) >= 2 and np.all(np.isfinite(path)) else None)
    if length is not None:
        props["length"] = length
        props["length_km"] = length * km
    props["budget"] = float(scenario.budget)
    props["budget_km"] = float(scenario.budget) * km
    obj = _finite(checks.get("objective", {}).get("recomputed"))
    if obj is not None:
        props["objective"] = obj
    return VerifiedRoute(scenario=scenario, path=path, n_stations=int(n), ok=bool(report["ok"]),
                         violations=tuple(report["violations"]), properties=props)
