"""Anytime records: J of the best verified route a method holds, against wall time.

A method that holds several routes while it runs (the hierarchical methods at each stage
boundary, IPOPT at its iterates, CMA-ES at each generation) records ``[t_s, J, label]``
entries, ``t_s`` seconds after it started; the benchmark's anytime profiles
(:func:`pipeline.experiments.comparisons.route_profile`) take the running minimum. Only
routes that pass the verifier's rules are recorded (:func:`verified_objective`).
"""
from __future__ import annotations

import math
import time

import numpy as np

from ..core.evaluation import LAND_META_KEY, LENGTH_RTOL, evaluate_path, polyline_length
from ..core.geometry import CONTACT_TOL, segments_collide
from ..core.scenario import Scenario, inside_domain

__all__ = ["passes_route_rules", "verified_objective", "AnytimeLog", "IterateTracker"]


def passes_route_rules(scenario: Scenario, path: np.ndarray) -> bool:
    """Whether ``path`` (k, 2) passes the rules of :func:`pipeline.core.evaluation.verify_route`
    that a planner's polyline can fail.

    Finite points, ends at the scenario's start and goal, length within the budget
    (relative ``LENGTH_RTOL``), every point in the domain and no piece penetrating an
    obstacle (both with ``CONTACT_TOL``). The verifier's other checks (reported length,
    measurement spacing, J) hold by construction for a route built from the path. A
    scenario with extra checks (an ice raster, a land file) goes through the verifier itself.
    """
    path = np.asarray(path, float).reshape(-1, 2)
    if len(path) < 2 or not np.all(np.isfinite(path)):
        return False
    meta = scenario.meta or {}
    if meta.get("ice_check") is not None or meta.get(LAND_META_KEY):
        from ..core.routes import PlanResult, finish_route

        return bool(finish_route(scenario, "anytime", PlanResult(path=path, status="", stages={}), 0.0)["feasible"])
    scale = max(1.0, float(np.max(np.abs(path))))
    if (np.linalg.norm(path[0] - scenario.start) > 1e-9 * scale
            or np.linalg.norm(path[-1] - scenario.goal) > 1e-9 * scale):
        return False
    if polyline_length(path) > scenario.budget * (1 + LENGTH_RTOL):
        return False
    if not inside_domain(scenario, path):
        return False
    return not (len(scenario.obstacles)
                and segments_collide(scenario.obstacles, path[:-1], path[1:], CONTACT_TOL).any())


def verified_objective(scenario: Scenario, path: np.ndarray) -> float:
    """The evaluator's J of ``path`` (k, 2) if it passes :func:`passes_route_rules`, else ``+inf``."""
    if not passes_route_rules(scenario, path):
        return math.inf
    return float(evaluate_path(scenario, np.asarray(path, float).reshape(-1, 2))[0])


class AnytimeLog:
    """``[t_s, J, label]`` entries of the routes a method holds (see the module docstring).

    ``t0``: the method's start (``time.perf_counter()``; default now).
    """

    def __init__(self, scenario: Scenario, t0: float | None = None):
        self.scenario = scenario
        self.t0 = time.perf_counter() if t0 is None else float(t0)
        self.entries: list[list] = []

    def record(self, label: str, path: np.ndarray) -> float:
        """Check ``path`` (:func:`verified_objective`) and record its J at the current time if
        it verifies; returns the J (``+inf`` when it does not verify, nothing recorded)."""
        t = time.perf_counter() - self.t0
        j = verified_objective(self.scenario, path)
        if math.isfinite(j):
            self.entries.append([t, j, str(label)])
        return j

    def record_value(self, label: str, j: float) -> None:
        """Record J ``j`` of a route already verified (e.g. still the one held at a stage boundary)."""
        if math.isfinite(j):
            self.entries.append([time.perf_counter() - self.t0, float(j), str(label)])

    @property
    def best(self) -> float:
        """The lowest J recorded (``+inf`` if none)."""
        return min((e[1] for e in self.entries), default=math.inf)


class IterateTracker:
    """Follows an optimiser's iterates: every ``every``-th one is turned into a polyline by
    ``to_path(x)``, and recorded in ``log`` (label ``label``) when it verifies and beats the
    best J so far; keeps the best verified iterate (``best_x``, ``best_j``).

    Cost per tracked iterate: its polyline, its length and (within the budget) one
    evaluation of J; the collision and domain tests only for an iterate that would lower
    the best J.
    """

    def __init__(self, log: AnytimeLog, to_path, every: int, label: str):
        self.log, self.to_path, self.every, self.label = log, to_path, max(1, int(every)), label
        self.count = 0
        self.checked = 0
        self.best_x = None
        self.best_j = math.inf
        #: the call number (1 = the initial point) of ``best_x``
        self.best_count = 0

    def __call__(self, x) -> None:
        self.count += 1
        if (self.count - 1) % self.every:
            return
        t = time.perf_counter() - self.log.t0
        path = np.asarray(self.to_path(x), float)
        if polyline_length(path) > self.log.scenario.budget * (1 + LENGTH_RTOL):
            return              # the cheap test first: over the budget, never verified
        j = float(evaluate_path(self.log.scenario, path)[0])
        if not j < self.best_j:
            return              # cannot improve: not worth the collision test
        self.checked += 1
        if not passes_route_rules(self.log.scenario, path):
            return
        self.best_x, self.best_j, self.best_count = np.array(x, float, copy=True), j, self.count
        if j < self.log.best:
            self.log.entries.append([t, j, self.label])
