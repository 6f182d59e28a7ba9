"""The optional sgptools peer: a clear error naming the extra when it is not installed, and a
scored, verified route when it is."""
import importlib.util

import pytest

from pipeline.planning.registry import METHODS, PlanningError, plan
from pipeline.planning.params import PlannerParams

DEFAULTS = PlannerParams()


def test_sgptools_registered_and_errors_clearly_without_extra(scenario):
    assert "sgptools" in METHODS
    if importlib.util.find_spec("sgptools") is not None:
        pytest.skip("sgptools installed")
    with pytest.raises(PlanningError, match=r"\[peers\]"):
        plan(scenario, "sgptools", DEFAULTS)


_NO_PEERS = importlib.util.find_spec("sgptools") is None


@pytest.mark.skipif(_NO_PEERS, reason="the optional extra [peers] (sgptools==2.0.7) is not installed; "
                                      "pip install -e \".[peers]\" runs this test")
def test_sgptools_plans_a_scored_route_when_installed(scenario_dict):
    import numpy as np

    from pipeline.core.evaluation import evaluate_path
    from pipeline.core.scenario import scenario_from_dict

    scenario_dict["obstacles"] = []          # the peer knows no obstacles: an open map
    g = np.linspace(0.8, 3.2, 3)
    scenario_dict["test_points"] = [[x, y] for x in g for y in g]      # 9 points for its k-means tour
    sc = scenario_from_dict(scenario_dict)
    p = DEFAULTS.with_overrides({"sgptools": {"num_waypoints": 8, "max_steps": 50}})
    r = plan(sc, "sgptools", p, fallback=False)
    assert r["method"] == "sgptools" and r["status"] == "sgptools", r["status"]
    path = np.asarray(r["path"])
    assert len(path) == 8 and np.array_equal(path[0], sc.start) and np.array_equal(path[-1], sc.goal)
    st = r["stages"]["sgptools"]
    assert st["num_waypoints"] == 8 and st["max_steps"] == 50 and st["soft_budget"]
    # scored and verified like every method: J is the common evaluator's, and the only rule an
    # obstacle-free soft-budget route may break is the budget
    assert r["objective"] == evaluate_path(sc, path)[0]
    assert set(r["verification"]["violations"]) <= {"budget"}
    j_line, _ = evaluate_path(sc, np.vstack([sc.start, sc.goal]))
    assert r["objective"] < j_line            # its ELBO optimisation gathers information
