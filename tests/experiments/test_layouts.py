"""Random layouts: deterministic, valid scenarios with a connected collision-free roadmap."""
import numpy as np
import pytest

from pipeline.core.graph import components
from pipeline.core.scenario import scenario_from_dict, scenario_to_dict, segments_collide
from pipeline.experiments.layouts import LAYOUT_KINDS, random_layout
from pipeline.experiments.random_benchmark import random_instances, split_layouts
from pipeline.stages.params import BenchmarkRandomParams, ParamsError, params_from_dict


@pytest.mark.parametrize("kind", sorted(LAYOUT_KINDS))
def test_layout_valid_and_deterministic(kind):
    n = BenchmarkRandomParams().n_measurements
    a, b = random_layout(7, kind, n_measurements=n), random_layout(7, kind, n_measurements=n)
    assert len(a.obstacles) == LAYOUT_KINDS[kind]
    assert np.array_equal(a.graph.vertices, b.graph.vertices)
    assert len(a.graph.vertices) == 11 and 15 <= len(a.graph.edges) <= 22
    v, e = a.graph.vertices, a.graph.edges
    assert not segments_collide(a.obstacles, v[e[:, 0]], v[e[:, 1]]).any()
    assert len(set(components(a.graph).tolist())) == 1
    scenario_from_dict(scenario_to_dict(a))          # passes the scenario validator


def test_tuning_and_validation_instances_disjoint():
    small = {"kinds": {"cluttered": 1, "sparse": 0, "open": 1}, "instances_per_layout": 2}
    bench = params_from_dict({"benchmark_random": small}).benchmark_random
    tune = random_instances(bench, "tuning")
    val = random_instances(bench, "validation")
    assert len(tune) == len(val) == 4
    assert not {s.meta["layout_seed"] for s in tune} & {s.meta["layout_seed"] for s in val}
    for s in val:
        assert np.linalg.norm(s.start - s.goal) >= 1.0


def _layout_seeds(bench, split):
    base, kinds = split_layouts(bench, split)
    return {base + 100 * k + j for k, n in enumerate(kinds.values()) for j in range(n)}


#: the long test split (60 instances over the six layout kinds); the default run's split is
#: smaller (6 instances) so that the whole dvc repro stays near its time budget.
LONG_TEST_SPLIT = {"test_kinds": {"cluttered": 4, "sparse": 4, "open": 4}, "instances_per_layout": 5}


@pytest.mark.parametrize("overrides", [{}, LONG_TEST_SPLIT], ids=["default", "long"])
def test_three_splits_disjoint_and_test_split_sizes(overrides):
    """The test split covers every layout kind on seeds no other split uses (checked from the
    seed arithmetic: no test instance is built here); the long split has >= 60 instances."""
    bench = params_from_dict({"benchmark_random": overrides}).benchmark_random
    assert bench.split == "test"
    seeds = {s: _layout_seeds(bench, s) for s in ("tuning", "validation", "test")}
    assert not seeds["test"] & (seeds["tuning"] | seeds["validation"])
    assert not seeds["tuning"] & seeds["validation"]
    _, test_kinds = split_layouts(bench, "test")
    n = sum(test_kinds.values()) * bench.instances_per_layout
    assert n == (60 if overrides else 6)
    assert set(test_kinds) == set(bench.kinds) and min(test_kinds.values()) >= 1
    with pytest.raises(ParamsError, match="test_seed"):
        params_from_dict({"benchmark_random": {"test_seed": 5100}})
