"""Shared fixtures: small scenarios built in code (no files from ../shared)."""
from __future__ import annotations

import copy

import numpy as np
import pytest

from pipeline.core.scenario import scenario_from_dict

BASE = {
    "name": "tiny",
    "domain": {"xmin": 0.0, "xmax": 4.0, "ymin": 0.0, "ymax": 4.0},
    "obstacles": [
        {"type": "polygon", "vertices": [[1.5, 1.5], [2.5, 1.5], [2.5, 2.5], [1.5, 2.5]]},
        {"type": "circle", "center": [3.2, 0.8], "radius": 0.3},
    ],
    "graph": {
        "vertices": [[0.5, 0.5], [2.0, 0.5], [3.5, 2.0], [2.0, 3.5], [0.5, 2.0], [3.5, 3.5]],
        "edges": [[0, 1], [1, 2], [2, 5], [0, 4], [4, 3], [3, 5], [2, 3]],
    },
    "kernel": {"lengthscale": 0.5, "variance": 1.0, "noise_variance": 0.1},
    "test_points": [[1.0, 1.0], [3.0, 3.0], [1.0, 3.0], [3.0, 1.5]],
    "start": [0.5, 0.5],
    "goal": [3.5, 3.5],
    "budget": 8.0,
    "n_measurements": 12,
}


@pytest.fixture
def scenario_dict():
    return copy.deepcopy(BASE)


@pytest.fixture
def scenario(scenario_dict):
    return scenario_from_dict(scenario_dict)


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
