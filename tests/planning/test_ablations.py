"""Ablations of the hierarchical method: each removes exactly its stage."""
import numpy as np
import pytest

from pipeline.planning.allocation import proportional_allocation
from pipeline.planning.params import PlannerParams
from pipeline.planning.registry import plan


def test_proportional_allocation_splits_by_edge_length():
    u = np.array([[0.0, 0.0], [1.0, 0.0]])
    v = np.array([[1.0, 0.0], [4.0, 0.0]])
    a = proportional_allocation(u, v, 8.0)
    np.testing.assert_allclose(a.lengths, [2.0, 6.0])
    assert a.lengths.sum() <= 8.0 and np.all(a.lengths >= a.lower)


@pytest.mark.parametrize("method", ["hierarchical_no_allocation", "hierarchical_no_pruning", "hierarchical_no_graph"])
def test_ablation_removes_its_stage(scenario, method):
    r = plan(scenario, method, PlannerParams(), fallback=False)
    st = r["stages"]
    assert r["method"] == method and r["length"] <= scenario.budget * (1 + 1e-9)
    if method == "hierarchical_no_allocation":
        alloc = np.array(st["allocation"]["lengths"])
        edges = np.array(st["allocation"]["edge_lengths"])
        assert st["allocation"]["status"] == "edge_length"
        np.testing.assert_allclose(alloc / alloc.sum(), edges / edges.sum(), rtol=1e-9)
        assert r["feasible"]
    if method == "hierarchical_no_pruning":
        assert all(k == len(scenario.obstacles) for k in st["refinement"]["obstacles_kept"])
        assert r["feasible"]
    if method == "hierarchical_no_graph":
        assert st["refinement"]["n_segments"] == 1 and "graph" not in st and "selected" not in st
        assert st["ablation"]["removed"] == "graph stage"
    full = plan(scenario, "hierarchical", PlannerParams(), fallback=False)
    if method == "hierarchical_no_pruning":       # pruning is exact: it never changes the answer much
        assert r["objective"] == pytest.approx(full["objective"], rel=0.05)


def test_no_pruning_ablation_also_lifts_the_obstacle_cap(scenario):
    # the cap (refinement.max_kept_obstacles) is pruning too: the ablation keeps every obstacle
    params = PlannerParams().with_overrides({"refinement": {"max_kept_obstacles": 2}})
    r = plan(scenario, "hierarchical_no_pruning", params, fallback=False)
    assert all(k == len(scenario.obstacles) for k in r["stages"]["refinement"]["obstacles_kept"])
    capped = plan(scenario, "hierarchical", params, fallback=False)
    assert max(capped["stages"]["refinement"]["obstacles_kept"]) <= 2
    assert capped["feasible"] and r["feasible"]
