"""Ablations of the hierarchical method: what each of the paper's stages buys.

Each is the ``hierarchical`` method (:func:`pipeline.planning.refinement.plan_hierarchical`)
with one stage taken out, everything else (retries, redistribution, the refinement's
parameters) unchanged:

* ``hierarchical_no_allocation``: stage (ii) replaced by the budget split in proportion
  to the edge lengths (``allocation.mode: edge_length``);
* ``hierarchical_no_pruning``: every obstacle in every segment NLP (``refinement.prune:
  false``, no ``max_kept_obstacles`` cap) instead of those that may meet the segment's ellipse;
* ``hierarchical_no_graph``: no graph stage: one segment from the start to the goal with
  the whole budget, refined from the straight line (which may cross obstacles; the
  refinement's retries apply, and a segment that still collides falls back to the
  straight line, which the verifier then rejects). The graph-only safeguard is off, since
  it would bring the graph back.

The third overlaps ``direct_ipopt`` (one spline, straight start), but keeps the
refinement's NLP, sample counts and retries, so it isolates the graph stage alone.
"""
from __future__ import annotations

from ..core.graph import GraphError, snap_to_vertex
from ..core.routes import PlanResult
from ..core.scenario import Scenario
from .graph_stage import PlanningError
from .params import PlannerParams

__all__ = ["plan_hierarchical_no_allocation", "plan_hierarchical_no_pruning", "plan_hierarchical_no_graph"]


def plan_hierarchical_no_allocation(scenario: Scenario, params: PlannerParams) -> PlanResult:
    """``hierarchical`` with the budget split by edge length instead of the allocation NLP."""
    from .refinement import plan_hierarchical

    return plan_hierarchical(scenario, params.with_overrides({"allocation": {"mode": "edge_length"}}))


def plan_hierarchical_no_pruning(scenario: Scenario, params: PlannerParams) -> PlanResult:
    """``hierarchical`` with every obstacle in every segment NLP (no ellipse pruning)."""
    from .refinement import plan_hierarchical

    return plan_hierarchical(scenario, params.with_overrides({"refinement": {"prune": False,
                                                                            "max_kept_obstacles": None}}))


def plan_hierarchical_no_graph(scenario: Scenario, params: PlannerParams) -> PlanResult:
    """Stages (ii)-(iii) on the one segment start -> goal (the graph's start and goal vertices)."""
    from .refinement import refine_graph_path

    if scenario.graph is None:
        raise PlanningError(f"scenario {scenario.name!r} has no 'graph'; the ablation snaps start and goal to it")
    v = scenario.graph.vertices
    try:
        s = snap_to_vertex(v, scenario.start, params.graph.snap_tol)
        t = snap_to_vertex(v, scenario.goal, params.graph.snap_tol)
    except GraphError as exc:
        raise PlanningError(str(exc)) from None
    out = refine_graph_path(scenario, params, [s, t] if s != t else [s])
    out.stages["ablation"] = {"removed": "graph stage", "vertex_path": [int(s), int(t)]}
    return out
