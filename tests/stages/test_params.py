"""Typed params: one source of truth for defaults, one-line errors at the boundary."""
from __future__ import annotations

import subprocess
import sys

import pytest
import yaml

from pipeline.cli import main
from pipeline.core.paths import PROJECT_ROOT
from pipeline.planning.params import PlannerParams
from pipeline.stages.params import Params, ParamsError, load_params, params_from_dict

SYN = PROJECT_ROOT / "data" / "scenarios" / "synthetic_cluttered.yaml"


def _leaves(d, path=""):
    if isinstance(d, dict) and d:
        for k, v in d.items():
            yield from _leaves(v, f"{path}{k}.")
    else:
        yield path.rstrip(".")


def test_code_defaults_equal_params_yaml():
    raw = yaml.safe_load((PROJECT_ROOT / "params.yaml").read_text())
    defaults = Params().model_dump(mode="json")
    assert load_params().model_dump(mode="json") == defaults
    # the file spells out every default, so a reader sees every knob
    assert sorted(_leaves(raw)) == sorted(_leaves(defaults))


@pytest.mark.parametrize("doc, message", [
    ({"refinement": {"n_contorl": 7}}, "params.yaml: refinement: unknown key 'n_contorl'; did you mean 'n_control'?"),
    ({"grpah": {"method": "bnb"}}, "params.yaml: unknown key 'grpah'; did you mean 'graph'?"),
    ({"refinement": {"backend": "composd"}},
     "params.yaml: refinement.backend must be one of 'composed', 'mx' or 'sx'; got 'composd'"),
    ({"refinement": {"backend": 3}}, "params.yaml: refinement.backend must be one of"),
    ({"graph": {"budget_fraction": 1.5}}, "params.yaml: graph.budget_fraction must be <= 1"),
    ({"cmaes": {"max_iter": True}}, "params.yaml: cmaes.max_iter must be a number, not a boolean"),
    ({"graph": {"time_limit_s": "soon"}}, "params.yaml: graph.time_limit_s must be a number; got 'soon'"),
    ({"graph": 5}, "params.yaml: graph must be a mapping; got 5"),
    ({"arctic_plan": {"methods": ["hierarchial"]}}, "params.yaml: arctic_plan.methods.0 must be one of"),
    ({"benchmark_synthetic": {"overrides": {"cmaes": {"max_itr": 3}}}},
     "params.yaml: benchmark_synthetic.overrides.cmaes: unknown key 'max_itr'; did you mean 'max_iter'?"),
    ({"arctic": {"frame": {"lat_min": 85.0}}}, "params.yaml: arctic.frame lat_min (85.0) must be < lat_max"),
    ({"arctic": {"roadmap": {"start": [95.0, 0.0]}}}, "params.yaml: arctic.roadmap.start"),
])
def test_bad_params_are_one_line_naming_key_value_rule(doc, message):
    with pytest.raises(ParamsError) as err:
        params_from_dict(doc, "params.yaml")
    assert str(err.value).startswith(message) and "\n" not in str(err.value)


def test_yaml_numbers_and_duplicate_keys(tmp_path):
    p = tmp_path / "params.yaml"
    p.write_text("refinement: {tol: 1e-3, max_iter: 1e2}\n")      # YAML 1.1 reads these as strings
    got = load_params(p)
    assert got.refinement.tol == 1e-3 and got.refinement.max_iter == 100
    p.write_text("graph: {method: bnb}\ngraph: {method: miqp}\n")
    with pytest.raises(ParamsError, match="duplicate key 'graph'"):
        load_params(p)
    p.write_bytes(b"graph: {method: \xff}\n")
    with pytest.raises(ParamsError, match="not UTF-8"):
        load_params(p)


def test_overrides_are_validated_and_merged():
    base = PlannerParams()
    p = base.with_overrides({"refinement": {"n_control": 7, "max_control": 7}})
    assert p.refinement.n_control == 7 and p.refinement.degree == base.refinement.degree
    assert base.refinement.n_control == 5                      # frozen: the original is untouched
    with pytest.raises(Exception):
        base.with_overrides({"refinement": {"n_control": 1}})


@pytest.mark.parametrize("argv", [
    ["plan", "--scenario", str(SYN), "--method", "graph", "--out", "{out}"],
    ["stage", "arctic_frame"],
])
def test_every_command_fails_at_once_on_bad_params(tmp_path, capsys, argv):
    bad = tmp_path / "params.yaml"
    bad.write_text("refinement: {backend: composd}\n")
    out = tmp_path / "r.json"
    argv = [a.replace("{out}", str(out)) for a in argv] + ["--params", str(bad)]
    assert main(argv) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "refinement.backend must be one of" in err[0] and "got 'composd'" in err[0]
    assert not out.exists()


def test_bad_params_through_the_module_entry_point_has_no_traceback(tmp_path):
    bad = tmp_path / "params.yaml"
    bad.write_text("refinement: {n_contorl: 7}\n")
    proc = subprocess.run([sys.executable, "-m", "pipeline", "stage", "benchmark_synthetic", "--params", str(bad)],
                          capture_output=True, text=True, cwd=PROJECT_ROOT)
    assert proc.returncode == 1
    assert "Traceback" not in proc.stderr and "did you mean 'n_control'" in proc.stderr


def test_times_are_text_not_base_60(tmp_path):
    # YAML 1.1 reads 12:00 as 720; DVC's `-S` rewrites params.yaml without the quotes
    p = tmp_path / "params.yaml"
    p.write_text("arctic:\n  era5:\n    times: [12:00, '18:00']\n")
    assert load_params(p).arctic.era5.times == ["12:00", "18:00"]
