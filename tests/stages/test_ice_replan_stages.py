"""Ice-limited planning end to end (synthetic raster, and the processed Arctic data when present),
the with/without-ice stage, clear messages for impossible limits, and the replan command."""
from __future__ import annotations

import copy
import shutil

import numpy as np
import pytest
import xarray as xr
import yaml

from pipeline.arctic.ice import IceError, build_ice_pieces, nogo_mask
from pipeline.cli import main
from pipeline.core.ice_check import route_ice_check
from pipeline.core.paths import PROJECT_ROOT
from pipeline.core.scenario import load_scenario, save_scenario, scenario_from_dict
from pipeline.planning.params import PlannerParams
from pipeline.planning.registry import plan
from pipeline.stages.params import params_from_dict

ARCTIC = PROJECT_ROOT / "data" / "processed" / "arctic"


def _ice_scenario(tmp_path, base: dict, with_ice: bool = True):
    xs = np.arange(16) * 0.25 + 0.125
    sic = np.zeros((16, 16))
    sic[3:13, 6:10] = 0.85                     # a tongue of heavy ice x in [1.5, 2.5], y in [0.75, 3.25]
    water = np.ones_like(sic, bool)
    xr.Dataset({"sic": (("y", "x"), sic.astype(np.float32)), "water": (("y", "x"), water.astype(np.int8)),
                "unknown": (("y", "x"), np.zeros((16, 16), np.int8))},
               coords={"x": xs, "y": xs}).to_netcdf(tmp_path / "ice.nc")
    pieces, _ = build_ice_pieces(nogo_mask(sic, water, 0.7), xs, xs, 0.25, 0.05, 0.01, (0, 0, 4, 4))
    d = copy.deepcopy(base)
    d["obstacles"] = [{"type": "polygon", "vertices": p.tolist()} for p in pieces] if with_ice else []
    d["graph"] = {"vertices": [[0.5, 0.5], [3.5, 3.5], [0.5, 3.7], [3.5, 0.3], [2.0, 3.7], [2.0, 0.3], [2.0, 2.0]],
                  "edges": [[0, 2], [2, 4], [4, 1], [0, 5], [5, 3], [3, 1]] + ([] if with_ice else [[0, 6], [6, 1]])}
    d["budget"] = 9.0
    d["meta"] = {"ice_check": {"raster": str(tmp_path / "ice.nc"), "variable": "sic", "water": "water",
                               "unknown": "unknown", "limit": 0.7}, "land_piece_count": 0}
    return d


def test_ice_limited_hierarchical_route_avoids_every_nogo_cell(tmp_path, scenario_dict):
    sc = scenario_from_dict(_ice_scenario(tmp_path, scenario_dict))
    r = plan(sc, "hierarchical", PlannerParams())
    assert r["feasible"], r["verification"]
    assert route_ice_check(sc.meta["ice_check"], np.asarray(r["path"]))["ok"]
    # without the ice pieces the straight way through the tongue is open, and the raster check catches it
    free = scenario_from_dict(_ice_scenario(tmp_path, scenario_dict, with_ice=False))
    through = plan(free, "graph", PlannerParams())
    if 6 in through["stages"]["graph"]["path_vertices"]:
        assert not through["feasible"] and "ice" in through["verification"]["violations"]


@pytest.mark.skipif(not (ARCTIC / "scenario_ice.yaml").is_file(), reason="run dvc repro arctic_ice first")
def test_arctic_ice_route_enters_no_cell_above_the_limit():
    sc = load_scenario(ARCTIC / "scenario_ice.yaml")
    r = plan(sc, "hierarchical", params_from_dict({}).planner())
    chk = route_ice_check(sc.meta["ice_check"], np.asarray(r["path"]))
    assert r["feasible"] and chk["ok"] and chk["max_concentration_on_route"] <= sc.meta["ice_check"]["limit"]


def test_ice_plan_stage_budget_too_short_is_a_row_not_a_crash(tmp_path, scenario_dict, capsys):
    from pipeline.stages import run_stage

    d = _ice_scenario(tmp_path, scenario_dict)
    land = copy.deepcopy(d)
    land["obstacles"], land["meta"] = [], {}
    for name, dd in (("land.yaml", land), ("ice.yaml", d)):
        save_scenario(scenario_from_dict(dd), tmp_path / name)
    p = params_from_dict({"arctic_ice": {
        "scenario": str(tmp_path / "land.yaml"), "scenario_ice": str(tmp_path / "ice.yaml"), "budgets": [4.3, 9.0],
        "out_dir": str(tmp_path / "routes"), "report_dir": str(tmp_path / "rep"),
        "metrics": str(tmp_path / "m.json"), "methods": ["graph"]}})
    res = run_stage("arctic_ice_plan", p, record=False)
    short = [r for r in res["rows"] if r["budget"] == 4.3]
    assert all(r["status"].startswith("error: no path within budget") for r in short)
    ok = [r for r in res["rows"] if r["budget"] == 9.0 and r["variant"] == "ice-limited"]
    assert ok[0]["verified"] and not ok[0]["enters_nogo_ice"]
    assert (tmp_path / "rep" / "ice_vs_land.md").is_file()


_INPUTS = ("frame.json", "obstacles.json", "roadmap.json", "truth.nc", "seaice.nc", "test_points.json",
           "importance.nc")


@pytest.mark.skipif(not all((ARCTIC / f).is_file() for f in _INPUTS)
                    or not (PROJECT_ROOT / "metrics" / "gp.json").is_file(), reason="Arctic inputs not built")
def test_a_limit_with_no_route_is_one_clear_line(tmp_path, capsys):
    out = tmp_path / "arctic"
    out.mkdir()
    for f in _INPUTS:
        shutil.copy(ARCTIC / f, out / f)
    (tmp_path / "metrics").mkdir()
    shutil.copy(PROJECT_ROOT / "metrics" / "gp.json", tmp_path / "metrics" / "gp.json")
    params = {"arctic": {"out_dir": str(out), "metrics_dir": str(tmp_path / "metrics")},
              "arctic_ice": {"report_dir": str(tmp_path / "rep")},
              "vessel": {"max_concentration": 0.0, "buffer_km": 50.0}}
    pf = tmp_path / "params.yaml"
    pf.write_text(yaml.safe_dump(params))
    assert main(["stage", "arctic_ice", "--params", str(pf)]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "\n" not in err
    assert "no-go ice" in err and ("lies in" in err or "no water path" in err)


def test_replan_command_errors_are_one_line(tmp_path, capsys):
    assert main(["replan", "--scenario", str(tmp_path / "none.yaml"), "--out-dir", str(tmp_path)]) == 1
    assert capsys.readouterr().err.strip().startswith("error: ") 
    assert main(["replan", "--scenario", "x.yaml", "--out-dir", str(tmp_path), "--stations-per-leg", "0"]) == 1
    assert "replan.stations_per_leg must be >= 1" in capsys.readouterr().err


def test_replan_on_a_scenario_without_fields_is_a_clear_error(tmp_path, scenario, capsys):
    save_scenario(scenario, tmp_path / "s.yaml")
    assert main(["replan", "--scenario", str(tmp_path / "s.yaml"), "--out-dir", str(tmp_path / "o")]) == 1
    assert "has no meta.truth_field" in capsys.readouterr().err


def test_ice_plan_stage_needs_an_ice_limited_scenario(tmp_path, scenario):
    from pipeline.stages import run_stage
    from pipeline.stages.errors import StageError

    save_scenario(scenario, tmp_path / "s.yaml")
    p = params_from_dict({"arctic_ice": {"scenario": str(tmp_path / "s.yaml"), "scenario_ice": str(tmp_path / "s.yaml")}})
    with pytest.raises(StageError, match="has no meta.ice_check; it is not an ice-limited scenario"):
        run_stage("arctic_ice_plan", p, record=False)
