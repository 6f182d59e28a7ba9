"""Anytime profiles and paired comparisons of benchmark rows."""
import math

import numpy as np
import pytest

from pipeline.experiments import comparisons as cmp
from pipeline.stages.params import StatisticsParams

ST = StatisticsParams(n_boot=200)


def test_profile_steps_and_queries():
    route = {"method": "cmaes", "feasible": True, "runtime_s": 5.0, "objective": 3.0,
             "stages": {"cmaes": {"anytime": [[1.0, 10.0], [2.0, 12.0], [3.0, 4.0]]}}}
    p = cmp.route_profile(route)
    np.testing.assert_allclose(p, [[1, 10], [2, 10], [3, 4], [5, 3]])       # best so far never rises
    assert cmp.best_so_far(p, 0.5) == math.inf and cmp.best_so_far(p, 2.5) == 10.0
    assert cmp.time_to_reach(p, 4.0) == 3.0 and cmp.time_to_reach(p, 2.0) == math.inf
    # a method without its own record: the graph stage's route at its end, then the final route
    h = {"method": "hierarchical", "feasible": True, "runtime_s": 2.0, "objective": 5.0,
         "stages": {"timings": {"graph_s": 0.1}}}
    np.testing.assert_allclose(cmp.route_profile(h, graph_objective=9.0), [[0.1, 9.0], [2.0, 5.0]])
    bad = {**h, "feasible": False}
    np.testing.assert_allclose(cmp.route_profile(bad, graph_objective=9.0), [[0.1, 9.0]])


def _rows():
    rows = []
    for k in range(6):
        rows.append({"instance": k, "method": "hierarchical", "objective": 10.0 + k, "feasible": True, "runtime_s": 1.0})
        rows.append({"instance": k, "method": "cmaes", "objective": 12.0 + k, "feasible": k != 5, "runtime_s": 30.0})
    return rows


def test_paired_comparisons_count_unverified_as_losses():
    (c,) = cmp.paired_comparisons(_rows(), [("hierarchical", "cmaes")], ST)
    assert c["n"] == 6 and c["wins"] == 6 and c["losses"] == 0 and c["win_rate"] == 1.0
    assert c["J_ratio_median"] < 1 and c["wilcoxon_p"] < 0.05


def test_anytime_comparison_reach_and_hold():
    rows = _rows()
    profiles = {}
    for k in range(6):
        profiles[(k, "hierarchical")] = np.array([[1.0, 10.0 + k]])
        # CMA-ES reaches our J at 25 s on instances 0-2, never on 3-5; holds 50 at our runtime
        cm = [[0.5, 50.0]] + ([[25.0, 10.0 + k]] if k < 3 else [])
        profiles[(k, "cmaes")] = np.array(cm)
    (a,) = cmp.anytime_comparison(profiles, rows, "hierarchical", ["cmaes"], ST)
    assert a["reached_share"] == pytest.approx(0.5)
    assert a["reach_ratio_median"] == math.inf               # 3 of 6 never: the median is infinite
    assert a["worse_at_our_runtime"] == 1.0
    assert a["J_at_our_runtime_ratio_median"] > 3


def test_roles_and_stage_times():
    roles = cmp.method_roles(["hierarchical", "hierarchical_polish", "hierarchical_no_graph", "graph", "cmaes_warm"])
    assert roles == {"variants": ["hierarchical", "hierarchical_polish"], "ablations": ["hierarchical_no_graph"],
                     "baselines": ["graph", "cmaes_warm"]}
    t = cmp.stage_times({"stages": {"timings": {"graph_s": 0.1}, "polish": {"runtime_s": 2.0}}})
    assert t["graph_s"] == 0.1 and t["polish_s"] == 2.0 and math.isnan(t["allocation_s"])
