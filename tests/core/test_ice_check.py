"""The verifier's optional raster check of no-go ice (scenario.meta.ice_check)."""
from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from pipeline.core.evaluation import verify_route
from pipeline.core.ice_check import IceCheckError, route_ice_check
from pipeline.core.routes import PlanResult, finish_route
from pipeline.core.scenario import scenario_from_dict


def _write_raster(path):
    xs = np.arange(16) * 0.25 + 0.125          # covers the 4 x 4 tiny domain
    sic = np.zeros((16, 16), np.float32)
    sic[12, 2] = 0.9                           # cell x in [0.5, 0.75], y in [3.0, 3.25]
    ds = xr.Dataset({"sic": (("y", "x"), sic), "water": (("y", "x"), np.ones((16, 16), np.int8)),
                     "unknown": (("y", "x"), np.zeros((16, 16), np.int8))}, coords={"x": xs, "y": xs})
    ds.to_netcdf(path)
    return path


def _route(sc, path):
    return finish_route(sc, "test", PlanResult(path=np.asarray(path, float), status="ok"), 0.0)


def test_route_entering_a_nogo_cell_is_rejected(tmp_path, scenario_dict):
    r = _write_raster(tmp_path / "ice.nc")
    scenario_dict["meta"] = {"ice_check": {"raster": str(r), "variable": "sic", "water": "water",
                                           "unknown": "unknown", "limit": 0.7}}
    sc = scenario_from_dict(scenario_dict)
    # start -> (0.5, 2.0) -> (0.6, 3.5) crosses the ice cell -> goal along the top
    bad = _route(sc, [[0.5, 0.5], [0.5, 2.0], [0.6, 3.5], [3.5, 3.5]])
    assert not bad["feasible"] and bad["verification"]["violations"] == ["ice"]
    rep = verify_route(sc, bad)
    assert rep["checks"]["ice"]["first_nogo_concentration"] == pytest.approx(0.9)
    good = _route(sc, [[0.5, 0.5], [0.5, 2.0], [2.0, 3.5], [3.5, 3.5]])
    assert good["feasible"], good["verification"]
    # a higher limit opens the cell
    scenario_dict["meta"]["ice_check"]["limit"] = 0.95
    open_sc = scenario_from_dict(scenario_dict)
    assert _route(open_sc, bad["path"])["feasible"]


def test_scenarios_without_ice_check_are_unaffected(scenario):
    r = _route(scenario, [[0.5, 0.5], [0.5, 2.0], [0.6, 3.5], [3.5, 3.5]])
    assert r["feasible"] and "ice" not in verify_route(scenario, r)["checks"]


def test_missing_raster_is_a_clear_error(tmp_path):
    with pytest.raises(IceCheckError, match="ice raster .*nope.nc named by the scenario's meta.ice_check not found"):
        route_ice_check({"raster": str(tmp_path / "nope.nc"), "limit": 0.7}, np.zeros((2, 2)))
    with pytest.raises(IceCheckError, match="must be a mapping with 'raster' and 'limit'"):
        route_ice_check({"limit": 0.7}, np.zeros((2, 2)))


def test_a_raster_that_does_not_cover_the_route_counts_as_unknown_ice(tmp_path, scenario_dict):
    r = _write_raster(tmp_path / "ice.nc")
    far = xr.open_dataset(r).load()
    far = far.assign_coords(x=far.x * 1e5 - 4e5, y=far.y * 1e5 - 4e5)   # metres instead of planning units
    far.to_netcdf(tmp_path / "metres.nc")
    spec = {"raster": str(tmp_path / "metres.nc"), "variable": "sic", "water": "water", "limit": 0.7}
    path = np.array([[0.5, 0.5], [3.5, 3.5]])
    out = route_ice_check(spec, path)
    assert not out["ok"] and out["n_samples_outside_raster"] == out["n_samples"]
    assert route_ice_check({**spec, "unknown_is_nogo": False}, path)["ok"]
    # on the raster's own outer edge a point is inside (its last cell)
    edge = route_ice_check({**spec, "raster": str(r)}, np.array([[0.5, 0.5], [4.0, 4.0]]))
    assert edge["n_samples_outside_raster"] == 0


def test_a_transposed_raster_reads_the_same_and_a_one_column_raster_is_an_error(tmp_path):
    r = _write_raster(tmp_path / "ice.nc")
    xr.open_dataset(r).load().transpose("x", "y").to_netcdf(tmp_path / "t.nc")
    spec = {"raster": str(r), "variable": "sic", "water": "water", "limit": 0.7}
    path = np.array([[0.5, 0.5], [0.5, 2.0], [0.6, 3.5], [3.5, 3.5]])
    a, b = route_ice_check(spec, path), route_ice_check({**spec, "raster": str(tmp_path / "t.nc")}, path)
    assert not a["ok"] and a == b
    xr.open_dataset(r).load().isel(x=[4]).to_netcdf(tmp_path / "one.nc")
    with pytest.raises(IceCheckError, match="coordinate 'x' has 1 values"):
        route_ice_check({**spec, "raster": str(tmp_path / "one.nc")}, path)
    ds = xr.open_dataset(r).load()
    ds["sic"] = (("y", "x", "t"), ds.sic.values[:, :, None])
    ds.to_netcdf(tmp_path / "three.nc")
    with pytest.raises(IceCheckError, match="dimensions"):
        route_ice_check({**spec, "raster": str(tmp_path / "three.nc")}, path)
