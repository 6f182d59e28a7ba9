"""Ice-limited planning end to end (synthetic rasters and a tiny Arctic-stage project built in the
tests), the with/without-ice stage, clear messages for impossible limits, and the replan command."""
from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import yaml

from pipeline.arctic.ice import IceError, build_ice_pieces, nogo_mask
from pipeline.arctic.params import ObstacleParams
from pipeline.cli import main
from pipeline.core.ice_check import route_ice_check
from pipeline.core.routes import PlanResult, finish_route
from pipeline.core.scenario import load_scenario, save_scenario, scenario_from_dict
from pipeline.planning.params import PlannerParams
from pipeline.planning.registry import plan
from pipeline.stages.params import params_from_dict


def _ice_scenario(tmp_path, base: dict, with_ice: bool = True):
    xs = np.arange(16) * 0.25 + 0.125
    sic = np.zeros((16, 16))
    sic[3:13, 6:10] = 0.85                     # a tongue of heavy ice x in [1.5, 2.5], y in [0.75, 3.25]
    water = np.ones_like(sic, bool)
    xr.Dataset({"sic": (("y", "x"), sic.astype(np.float32)), "water": (("y", "x"), water.astype(np.int8)),
                "unknown": (("y", "x"), np.zeros((16, 16), np.int8))},
               coords={"x": xs, "y": xs}).to_netcdf(tmp_path / "ice.nc")
    pieces, _ = build_ice_pieces(nogo_mask(sic, water, 0.7, None, True), xs, xs, 0.25, 0.05, 0.01, (0, 0, 4, 4),
                                 tuple(ObstacleParams().buffer_factors))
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
    # without the ice pieces the straight way through the tongue (vertex 6) is open: the raster
    # check alone rejects it (no obstacle is in the way)
    free = scenario_from_dict(_ice_scenario(tmp_path, scenario_dict, with_ice=False))
    through = finish_route(free, "graph", PlanResult(path=free.graph.vertices[[0, 6, 1]], status="hand"), 0.0)
    assert not through["feasible"] and through["verification"]["violations"] == ["ice"]


def _tiny_ice_project(tmp_path, vessel: dict) -> Path:
    """The inputs of the ``arctic_ice`` stage for a 4 x 4 (100 km units) EPSG:3413 map, built here:
    a tongue of 0.85 ice across the roadmap's direct diagonal (0.2 elsewhere), one small land piece,
    frame, roadmap, field, test points and GP fit. Returns the params file of the stage."""
    from pipeline.arctic.frame import PlanningFrame
    from tests.conftest import EPSG3413

    out, met = tmp_path / "arctic", tmp_path / "metrics"
    cdir = out / "cases" / "tiny"
    (cdir / "scenarios").mkdir(parents=True)
    met.mkdir()
    x0, y0 = -12.0, -15.0
    frame = PlanningFrame(EPSG3413, 1e5, (x0, y0, x0 + 4, y0 + 4), 0.25, (60.0, 80.0, -130.0, -60.0))
    (out / "frame.json").write_text(json.dumps(frame.as_dict()))
    land = np.array([[-11.9, -12.6], [-11.6, -12.6], [-11.6, -12.3], [-11.9, -12.3]])
    (out / "obstacles.json").write_text(json.dumps({"pieces": [land.tolist()], "report": {}}))
    xs, ys = x0 + 0.125 + 0.25 * np.arange(16), y0 + 0.125 + 0.25 * np.arange(16)
    gx, gy = np.meshgrid(xs, ys)
    sic = np.full((16, 16), 0.2)
    sic[3:13, 6:10] = 0.85                  # x in [-10.5, -9.5], y in [-14.25, -11.75]
    water = ~((gx > -11.9) & (gx < -11.6) & (gy > -12.6) & (gy < -12.3))
    field = xr.Dataset({"sic": (("y", "x"), sic.astype(np.float32)), "water": (("y", "x"), water.astype(np.int8))},
                       coords={"x": xs, "y": ys}, attrs={"source": "TINY_ICE_FIELD", "date": "2024-08-20"})
    field.to_netcdf(cdir / "truth.nc")
    field.to_netcdf(cdir / "seaice.nc")      # no "mask": no cell of unknown concentration
    v = np.array([[0.5, 0.5], [3.5, 3.5], [0.5, 3.7], [3.5, 0.3], [2.0, 3.7], [2.0, 0.3], [2.0, 2.0]]) + [x0, y0]
    edges = [[0, 2], [2, 4], [4, 1], [0, 5], [5, 3], [3, 1], [0, 6], [6, 1]]
    (out / "roadmap.json").write_text(json.dumps({"vertices": v.tolist(), "edges": edges, "start_index": 0,
                                                  "goal_index": 1, "info": {}}))
    tp = np.array([[1.0, 1.0], [3.0, 3.0], [1.0, 3.0], [3.0, 1.5]]) + [x0, y0]
    (out / "test_points.json").write_text(json.dumps({"points": tp.tolist()}))
    from pipeline.arctic.assembly import build_scenario
    from pipeline.arctic.params import ScenarioAssemblyParams

    gp = {"lengthscale": 0.5, "variance": 1.0, "noise_variance": 0.1, "field_mean": 0.3}
    land_sc = build_scenario(frame, [land], {"vertices": v.tolist(), "edges": edges}, gp, tp,
                             ScenarioAssemblyParams(), {"gp_prior_mean": 0.3, "field_date": "2024-08-20"},
                             sampling={"n_measurements": 12}, name="tiny_arctic_tiny_paper")
    save_scenario(land_sc, cdir / "scenarios" / "paper.yaml")
    lon, lat = frame.to_lonlat(v[:2, 0], v[:2, 1])
    params = {"arctic": {"out_dir": str(out), "metrics_dir": str(met),
                         "roadmap": {"start": [float(lat[0]), float(lon[0])], "goal": [float(lat[1]), float(lon[1])]},
                         "cases": {"tiny": {"label": "tiny"}},
                         "settings": {"paper": {"n_measurements": 12}}},
              "arctic_plan": {"baseline_case": "tiny"}, "arctic_sweep": {"case": "tiny"},
              "arctic_summary": {"target_case": "tiny"},
              "arctic_ice": {"case": "tiny", "ice_dir": str(out / "ice"), "report_dir": str(tmp_path / "rep"),
                             "ice_metrics": str(met / "arctic_ice.json")}, "vessel": vessel}
    pf = tmp_path / "params.yaml"
    pf.write_text(yaml.safe_dump(params))
    return pf


def test_arctic_ice_route_enters_no_cell_above_the_limit(tmp_path, capsys):
    pf = _tiny_ice_project(tmp_path, {"max_concentration": 0.7, "buffer_km": 10.0})
    assert main(["stage", "arctic_ice", "--params", str(pf)]) == 0, capsys.readouterr().err
    sc = load_scenario(tmp_path / "arctic" / "ice" / "scenario_ice.yaml")
    limit = sc.meta["ice_check"]["limit"]
    assert limit == 0.7 and len(sc.obstacles) > 1            # land and ice pieces
    # the ice binds: the land roadmap's direct diagonal through the tongue enters no-go cells
    direct = np.array([sc.start, [-10.0, -13.0], sc.goal])
    assert not route_ice_check(sc.meta["ice_check"], direct)["ok"]
    r = plan(sc, "hierarchical", params_from_dict({}).planner())
    chk = route_ice_check(sc.meta["ice_check"], np.asarray(r["path"]))
    assert r["feasible"], r["verification"]
    assert chk["ok"] and chk["max_concentration_on_route"] <= limit


def test_ice_plan_stage_budget_too_short_is_a_row_not_a_crash(tmp_path, scenario_dict, capsys):
    from pipeline.stages import run_stage

    d = _ice_scenario(tmp_path, scenario_dict)
    land = copy.deepcopy(d)
    land["obstacles"], land["meta"] = [], {}
    for path, dd in ((tmp_path / "arctic" / "cases" / "summer" / "scenarios" / "paper.yaml", land),
                     (tmp_path / "ice" / "scenario_ice.yaml", d)):
        save_scenario(scenario_from_dict(dd), path)
    p = params_from_dict({"arctic": {"out_dir": str(tmp_path / "arctic")}, "arctic_ice": {
        "ice_dir": str(tmp_path / "ice"), "budgets": [4.3, 9.0],
        "out_dir": str(tmp_path / "routes"), "report_dir": str(tmp_path / "rep"),
        "metrics": str(tmp_path / "m.json"), "methods": ["graph"]}})
    res = run_stage("arctic_ice_plan", p, record=False)
    short = [r for r in res["rows"] if r["budget"] == 4.3]
    assert all(r["status"].startswith("error: no path within budget") for r in short)
    ok = [r for r in res["rows"] if r["budget"] == 9.0 and r["variant"] == "ice-limited"]
    assert ok[0]["verified"] and not ok[0]["enters_nogo_ice"]
    assert (tmp_path / "rep" / "ice_vs_land.md").is_file()


def test_a_limit_with_no_route_is_one_clear_line(tmp_path, capsys):
    pf = _tiny_ice_project(tmp_path, {"max_concentration": 0.0, "buffer_km": 50.0})
    assert main(["stage", "arctic_ice", "--params", str(pf)]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "\n" not in err
    assert "no-go ice" in err and "lies in" in err
    assert not (tmp_path / "arctic" / "ice" / "scenario_ice.yaml").exists()      # nothing half-written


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

    for path in (tmp_path / "arctic" / "cases" / "summer" / "scenarios" / "paper.yaml", tmp_path / "ice" / "scenario_ice.yaml"):
        save_scenario(scenario, path)
    p = params_from_dict({"arctic": {"out_dir": str(tmp_path / "arctic")}, "arctic_ice": {"ice_dir": str(tmp_path / "ice")}})
    with pytest.raises(StageError, match="has no meta.ice_check; it is not an ice-limited scenario"):
        run_stage("arctic_ice_plan", p, record=False)


def test_replan_into_a_used_out_dir_leaves_no_leg_of_the_earlier_run(tmp_path, monkeypatch):
    # before: a second run with fewer legs left plan_02.. and scenario_02.. of the first beside its own
    from tests.conftest import make_tiny_arctic

    monkeypatch.chdir(tmp_path)
    scen = make_tiny_arctic(tmp_path)
    out = tmp_path / "cruise"
    (out / "plans").mkdir(parents=True)
    stale = [out / "plans" / "plan_07.json", out / "plans" / "scenario_07.yaml"]
    mine = out / "plans" / "notes.txt"                       # not the command's: kept
    for f in stale + [mine]:
        f.write_text("from an earlier run")
    assert main(["replan", "--scenario", str(scen), "--out-dir", str(out), "--method", "graph",
                 "--stations-per-leg", "6"]) == 0
    n = json.loads((out / "replan.json").read_text())["n_plans"]
    assert 1 <= n <= 7                                       # so plan_07 is not one of its own
    names = sorted(f.name for f in (out / "plans").iterdir())
    assert names == sorted([f"plan_{i:02d}.json" for i in range(n)] + [f"scenario_{i:02d}.yaml" for i in range(n)]
                           + ["notes.txt"])
