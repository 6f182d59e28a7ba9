"""Baselines on large maps: ellipse pruning, softmin obstacle rows, wall-clock limits."""
import dataclasses

import numpy as np

from pipeline.planning.baselines import baseline_obstacles, plan_cmaes, plan_direct_ipopt
from pipeline.planning.registry import plan
from pipeline.planning.params import PlannerParams
from pipeline.core.geometry import Polygon


def _far_square(x, y, h=0.2):
    return Polygon(np.array([[x - h, y - h], [x + h, y - h], [x + h, y + h], [x - h, y + h]]))


def test_ellipse_pruning_keeps_only_reachable_obstacles(scenario):
    far = _far_square(3.8, 0.2, 0.1)                   # |p-s|+|p-g| > budget for every point
    sc = dataclasses.replace(scenario, obstacles=scenario.obstacles + (far,), budget=4.3)
    kept = baseline_obstacles(sc, PlannerParams().direct_ipopt)
    # the square on the start-goal line stays; the circle and the far square lie outside E(s, g, 4.3)
    assert len(kept) == 1 and kept[0] is scenario.obstacles[0]
    assert len(baseline_obstacles(sc, PlannerParams().direct_ipopt.model_copy(update={"prune": False}))) == len(sc.obstacles)


def test_direct_ipopt_wall_time_is_reported(scenario):
    p = PlannerParams().with_overrides({"direct_ipopt": {"n_control": 8, "n_obs": 40, "n_length": 100,
                                                 "time_limit_s": 1e-4}})
    res = plan_direct_ipopt(scenario, p)
    st = res.stages["direct_ipopt"]
    assert st["time_limit_hit"] and res.status.startswith("time_limit_")
    assert st["obstacle_form"] == "softmin" and st["n_obstacles_kept"] <= len(scenario.obstacles)
    route = plan(scenario, "direct_ipopt", p)           # still a verified (maybe infeasible) route
    assert "time_limit_" in route["status"]


def test_cmaes_wall_time_is_reported(scenario):
    p = PlannerParams().with_overrides({"cmaes": {"max_iter": 1000, "n_dense": 100, "time_limit_s": 1e-9}})
    res = plan_cmaes(scenario, p)
    assert res.stages["cmaes"]["time_limit_hit"] and "time_limit_" in res.status
    assert res.stages["cmaes"]["iterations"] == 0
    np.testing.assert_allclose(res.path[0], scenario.start)
    np.testing.assert_allclose(res.path[-1], scenario.goal)
