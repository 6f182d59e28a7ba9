"""Random layouts: deterministic, valid scenarios with a connected collision-free roadmap."""
import numpy as np
import pytest

from pipeline.core.graph import components
from pipeline.core.scenario import scenario_from_dict, scenario_to_dict, segments_collide
from pipeline.experiments.layouts import LAYOUT_KINDS, random_layout
from pipeline.experiments.random_benchmark import random_instances
from pipeline.stages.params import params_from_dict


@pytest.mark.parametrize("kind", sorted(LAYOUT_KINDS))
def test_layout_valid_and_deterministic(kind):
    a, b = random_layout(7, kind), random_layout(7, kind)
    assert len(a.obstacles) == LAYOUT_KINDS[kind]
    assert np.array_equal(a.graph.vertices, b.graph.vertices)
    assert len(a.graph.vertices) == 11 and 15 <= len(a.graph.edges) <= 22
    v, e = a.graph.vertices, a.graph.edges
    assert not segments_collide(a.obstacles, v[e[:, 0]], v[e[:, 1]]).any()
    assert len(set(components(a.graph).tolist())) == 1
    scenario_from_dict(scenario_to_dict(a))          # passes the scenario validator


def test_tuning_and_reporting_instances_disjoint():
    small = {"kinds": {"cluttered": 1, "sparse": 0, "open": 1}, "instances_per_layout": 2}
    bench = params_from_dict({"benchmark_random": small}).benchmark_random
    tune = random_instances(bench, "tuning")
    rep = random_instances(bench, "reporting")
    assert len(tune) == len(rep) == 4
    assert not {s.meta["layout_seed"] for s in tune} & {s.meta["layout_seed"] for s in rep}
    for s in rep:
        assert np.linalg.norm(s.start - s.goal) >= 1.0
