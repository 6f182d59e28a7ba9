"""One scenario planned at several budgets: the scenarios, the shortest-path check, the parallel run."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from ..core.scenario import Scenario
from .runner import grid_pairs, run_pair_list

__all__ = ["budget_label", "shortest_path_length", "budget_scenarios", "plan_budgets"]


def budget_label(b: float) -> str:
    """The key of budget ``b`` (planning units) in files and metrics: ``40``, ``27.5``."""
    return f"{float(b):g}"


def shortest_path_length(scenario: Scenario) -> float:
    """Length of the shortest start-goal path on the scenario's roadmap (planning units;
    for a round trip the shortest closed route, out and back along the start's shortest edge).

    Without a roadmap, or when start/goal are not roadmap vertices, the
    straight-line distance (a lower bound of any route).
    """
    straight = float(np.linalg.norm(scenario.goal - scenario.start))
    g = scenario.graph
    if g is None:
        return straight
    from ..core.graph import GraphError, route_distance, snap_to_vertex

    v = np.asarray(g.vertices, float)
    tol = 1e-9 * max(1.0, float(np.abs(v).max()))
    try:
        si, gi = snap_to_vertex(v, scenario.start, tol), snap_to_vertex(v, scenario.goal, tol)
    except GraphError:
        return straight
    dist = route_distance(g, si, gi)
    return dist if np.isfinite(dist) else straight


def budget_scenarios(scenario: Scenario, budgets) -> tuple[list[Scenario], dict[str, str]]:
    """One copy of ``scenario`` per budget (name ``<name>_B<label>``), and the skipped budgets.

    A budget shorter than the shortest roadmap path cannot be planned by the
    graph-based methods; it is skipped with a message naming both lengths (in
    planning units and km).
    """
    need = shortest_path_length(scenario)
    km = scenario.scale / 1e3
    out, skipped = [], {}
    for b in budgets:
        b = float(b)
        label = budget_label(b)
        if not np.isfinite(b) or b < need:
            skipped[label] = (f"budget {b:g} ({b * km:.0f} km) is shorter than the shortest start-goal "
                              f"path on the roadmap, {need:.3f} ({need * km:.0f} km)")
            continue
        out.append(dataclasses.replace(scenario, budget=b, name=f"{scenario.name}_B{label}"))
    return out, skipped


def plan_budgets(groups: list[tuple[list[Scenario], list[str]]], params, out_dir: Path, *,
                 n_jobs: int, backend: str, desc: str = "budgets") -> list[list[dict]]:
    """Every (budget scenario, method) pair of every group ``(scenarios, methods)`` in one pool
    of :func:`~pipeline.experiments.runner.run_pair_list` (the slowest pairs first, so the pool
    stays busy). Per group, its rows in (scenario, method) order, each with ``instance`` (the
    scenario's index in its group) and ``budget_label``.
    """
    pairs, index, sizes = [], [], []
    for scens, methods in groups:
        p, i = grid_pairs(scens, methods)
        pairs += p
        index += i
        sizes.append(len(p))
    rows = run_pair_list(pairs, params, out_dir, n_jobs=n_jobs, backend=backend, index=index, desc=desc)
    for r in rows:
        r["budget_label"] = budget_label(r["budget"])
    out, at = [], 0
    for n in sizes:
        out.append(rows[at:at + n])
        at += n
    return out
