"""The planning methods by name: ``METHODS`` maps each to ``"module:function"``.

The one list of methods: the registry (:mod:`pipeline.planning.registry`) runs
them, the command line's help lists them, and the figures and tables style them
(:mod:`pipeline.reporting.styles`, a test checks every name has a style). This
module imports nothing, so listing the methods costs nothing; each function is
imported only when its method runs (the graph method does not pay for CasADi's
import). Adding a method is one line here (plus its style).
"""
from __future__ import annotations

__all__ = ["METHODS"]

#: Method name -> ``"package.module:function"`` of its ``f(scenario, params) -> PlanResult``.
METHODS = {
    "graph": "pipeline.planning.graph_stage:plan_graph",
    "hierarchical": "pipeline.planning.refinement:plan_hierarchical",
    "hierarchical_coupled": "pipeline.planning.coupled:plan_hierarchical_coupled",
    "hierarchical_polish": "pipeline.planning.polish:plan_hierarchical_polish",
    "direct_ipopt": "pipeline.planning.baselines:plan_direct_ipopt",
    "cmaes": "pipeline.planning.baselines:plan_cmaes",
    # optional extra [peers]; raises a PlanningError naming the extra when not installed
    "sgptools": "pipeline.planning.peers:plan_sgptools",
}
