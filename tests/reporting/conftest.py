"""Verified routes on small georeferenced scenarios for the route-file tests (no files from ../shared)."""
from __future__ import annotations

import pytest

from pipeline.core.routes import PlanResult, finish_route
from pipeline.core.scenario import scenario_from_dict
from tests.reporting.helpers import EPSG3413, wiggly_path


@pytest.fixture(scope="session")
def wiggly():
    """``(route, scenario)``: a verified route along :func:`wiggly_path` on an open-water scenario."""
    path = wiggly_path()
    d = {
        "name": "wiggly_arctic",
        "domain": {"xmin": -13.0, "xmax": -7.0, "ymin": -16.0, "ymax": -10.0},
        "obstacles": [],
        "kernel": {"lengthscale": 0.6, "variance": 0.05, "noise_variance": 1e-3},
        "test_points": [[-11.0, -14.0], [-9.0, -12.0], [-8.0, -11.0]],
        "start": path[0].tolist(), "goal": path[-1].tolist(), "budget": 40.0, "n_measurements": 25,
        "crs": EPSG3413, "scale": 1e5,
    }
    sc = scenario_from_dict(d)
    route = finish_route(sc, "hierarchical", PlanResult(path, "refined"), 1.0)
    assert route["feasible"], route["verification"]
    return route, sc


@pytest.fixture
def route_and_scenario(tiny_arctic):
    """``(route, scenario)``: the verified graph route of the tiny Arctic scenario (straight edges)."""
    from pipeline.core.scenario import load_scenario
    from pipeline.planning.params import PlannerParams
    from pipeline.planning.registry import plan

    sc = load_scenario(tiny_arctic)
    route = plan(sc, "graph", PlannerParams())
    assert route["feasible"]
    return route, sc
