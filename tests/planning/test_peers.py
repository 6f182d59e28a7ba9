"""The optional sgptools peer: a clear error naming the extra when it is not installed."""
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
