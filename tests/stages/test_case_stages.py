"""Per-case stages: names, params of cases and settings, quadrature nodes of the weighted-variance objective."""
import numpy as np
import pytest

from pipeline.arctic.fields import objective_nodes
from pipeline.stages import StageError, run_stage, split_stage_name, stage_keys
from pipeline.stages.params import ParamsError, params_from_dict


def test_stage_names():
    assert split_stage_name("arctic_plan@april") == ("arctic_plan", "april")
    assert split_stage_name("report") == ("report", None)
    assert "arctic.cases.april" in stage_keys("arctic_plan", "april")


@pytest.mark.parametrize("name, match", [
    ("arctic_plan", "runs per case"),
    ("arctic_plan@aprl", "unknown case 'aprl'.*did you mean 'april'"),
    ("report@april", "does not run per case"),
    ("arctc_plan@april", "unknown stage"),
])
def test_bad_stage_names(name, match):
    with pytest.raises(StageError, match=match):
        run_stage(name, params_from_dict({}), record=False)


@pytest.mark.parametrize("d, match", [
    ({"arctic": {"cases": {"Summer": {"label": "x"}}}}, "lower-case"),
    ({"arctic": {"settings": {"a": {"n_measurements": 10, "measurement_spacing": 0.5}}}}, "exactly one"),
    ({"arctic": {"settings": {"a": {"objective": "trace"}}}}, "exactly one"),
    ({"arctic_plan": {"baseline_case": "spring"}}, "arctic_plan.baseline_case = 'spring' is not one of"),
    ({"arctic_ice": {"setting": "fast"}}, "arctic_ice.setting"),
    ({"arctic_plan": {"methods": ["hierarchical"]}}, "must include 'graph'"),
])
def test_bad_case_params(d, match):
    with pytest.raises(ParamsError, match=match):
        params_from_dict(d)


def test_renamed_cases_list_every_stage_that_names_a_missing_case_at_once():
    """Replacing arctic.cases leaves four stages naming old cases: one error lists them all."""
    cases = {"september": {"label": "x", "ingest": {"source": "preset", "preset": "cmip6_2020-04"}}}
    with pytest.raises(ParamsError) as exc:
        params_from_dict({"arctic": {"cases": cases}})
    msg = str(exc.value)
    for where in ("arctic_plan.baseline_case", "arctic_sweep.case", "arctic_ice.case", "arctic_summary.target_case"):
        assert f"{where} = " in msg


def test_a_case_stage_reads_only_its_own_case():
    from pipeline.stages.params import restrict

    p = params_from_dict({})
    view = restrict(p, stage_keys("arctic_ingest", "april"), "arctic_ingest@april")
    assert view.arctic.cases["april"].ingest.preset == "cmip6_2020-04"
    with pytest.raises(ParamsError, match="arctic.cases.summer"):
        view.arctic.cases["summer"]


def test_objective_nodes_are_a_weighted_quadrature():
    rng = np.random.default_rng(0)
    xy = rng.uniform(0, 10, (2000, 2))
    w = np.where(xy[:, 0] < 3, 10.0, 1.0)                         # important on the left
    nodes, wn = objective_nodes(xy, w, 60, seed=0)
    assert len(nodes) == len(wn) <= 60 and wn.mean() == pytest.approx(1.0)
    # every node is one of the cells
    assert np.all(np.min(np.linalg.norm(nodes[:, None] - xy[None], axis=2), axis=1) < 1e-12)
    # denser where the weight is high, and the left's share of the weight is kept
    left = nodes[:, 0] < 3
    assert left.mean() > 0.3 + 0.1
    assert wn[left].sum() / wn.sum() == pytest.approx(w[xy[:, 0] < 3].sum() / w.sum(), abs=0.05)
    # a smooth function's weighted mean is reproduced
    f = lambda p: np.exp(-((p[:, 0] - 5) ** 2 + (p[:, 1] - 5) ** 2) / 20)   # noqa: E731
    exact = np.sum(w * f(xy)) / w.sum()
    assert np.sum(wn * f(nodes)) / wn.sum() == pytest.approx(exact, rel=0.03)
