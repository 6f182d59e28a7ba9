"""Posterior maps as CF-1.8 NetCDF: xarray reads them, the CRS round-trips, GDAL georeferences them."""
from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from pipeline.reporting.routefiles import MapError, write_map_netcdf


@pytest.fixture
def maps(route_and_scenario, tmp_path):
    """A plan's maps from the simulated cruise on the tiny Arctic scenario, written to NetCDF."""
    from pipeline.core.reconstruction import GridField, MapSetup, reconstruct, simulate_measurements

    route, sc = route_and_scenario
    with xr.open_dataset(sc.meta["truth_field"]) as ds:
        truth = GridField.from_arrays(ds["x"].values, ds["y"].values, ds["sic"].values, ds["water"].values == 1)
    with xr.open_dataset(sc.meta["importance_field"]) as ds:
        imp = ds["importance"].values
    meas = np.asarray(route["measurements"])
    rec = reconstruct(MapSetup.from_fields(truth, imp, 0.5), sc.kernel, meas,
                      simulate_measurements(truth, meas, sc.kernel.noise_variance, seed=0))
    layers = {"posterior_mean": rec.mean, "posterior_std": np.sqrt(rec.var),
              "weighted_sq_error": rec.weighted_sq_error}
    path = write_map_netcdf(tmp_path / "maps.nc", x=truth.x, y=truth.y, water=truth.water, crs=sc.crs,
                            scale=sc.scale, layers=layers, attrs={"title": "tiny maps"})
    return path, truth, rec, sc


def test_xarray_reads_cf_maps(maps):
    path, truth, rec, sc = maps
    with xr.open_dataset(path) as ds:
        assert ds.attrs["Conventions"] == "CF-1.8" and ds.attrs["title"] == "tiny maps"
        np.testing.assert_allclose(ds["x"].values, truth.x * sc.scale)
        np.testing.assert_allclose(ds["y"].values, truth.y * sc.scale)
        assert ds["x"].attrs["standard_name"] == "projection_x_coordinate" and ds["x"].attrs["units"] == "m"
        for name in ("posterior_mean", "posterior_std", "weighted_sq_error"):
            v = ds[name]
            assert v.attrs["grid_mapping"] == "crs" and v.dims == ("y", "x")
            assert set(v.coords) >= {"lat", "lon", "x", "y"}
            assert np.isnan(v.values[~truth.water]).all()
        np.testing.assert_allclose(ds["posterior_mean"].values[truth.water], rec.mean)
        np.testing.assert_allclose(ds["posterior_std"].values[truth.water] ** 2, rec.var, rtol=1e-12, atol=1e-15)
        assert float(np.nansum(ds["weighted_sq_error"].values)) == pytest.approx(rec.metrics["weighted_rmse"] ** 2)
        assert ds["lat"].attrs["units"] == "degrees_north" and ds["lat"].shape == truth.water.shape
        # 2-D lat/lon agree with the CRS
        from pyproj import Transformer

        lon, lat = Transformer.from_crs(sc.crs, "EPSG:4326", always_xy=True).transform(
            ds["x"].values[3], ds["y"].values[5])
        assert ds["lat"].values[5, 3] == pytest.approx(lat) and ds["lon"].values[5, 3] == pytest.approx(lon)


def test_grid_mapping_round_trips_the_crs(maps):
    from pyproj import CRS

    path, _, _, sc = maps
    with xr.open_dataset(path) as ds:
        attrs = dict(ds["crs"].attrs)
    assert attrs["grid_mapping_name"] == "polar_stereographic"
    assert CRS.from_cf(attrs).equals(CRS.from_user_input(sc.crs), ignore_axis_order=True)


def test_gdal_georeferences_the_maps(maps):
    rasterio = pytest.importorskip("rasterio")
    from pyproj import CRS

    path, truth, rec, sc = maps
    with rasterio.open(f'netcdf:"{path}":posterior_mean') as src:
        assert CRS.from_wkt(src.crs.to_wkt()).equals(CRS.from_user_input(sc.crs), ignore_axis_order=True)
        dx = (truth.x[1] - truth.x[0]) * sc.scale
        a = src.transform
        assert (a.a, a.e) == pytest.approx((dx, -dx))
        assert a.c == pytest.approx(truth.x[0] * sc.scale - dx / 2)
        assert a.f == pytest.approx(truth.y[-1] * sc.scale + dx / 2)
        band = src.read(1)
    # north-up: GDAL's first row is the largest y
    expect = np.full(truth.water.shape, np.nan)
    expect[truth.water] = rec.mean
    np.testing.assert_allclose(band, expect[::-1], equal_nan=True)
    # a cell's centre from GDAL's transform is the grid's cell centre
    col, row = 4, 2
    x, y = rasterio.transform.xy(src.transform, row, col)
    assert x == pytest.approx(truth.x[col] * sc.scale) and y == pytest.approx(truth.y[::-1][row] * sc.scale)


def test_bad_grids_are_refused(tmp_path):
    x, y = np.arange(3.0), np.arange(2.0)
    water = np.ones((2, 3), bool)
    with pytest.raises(MapError, match="water cells"):
        write_map_netcdf(tmp_path / "m.nc", x=x, y=y, water=water, crs="EPSG:3413", scale=1e5,
                         layers={"posterior_mean": np.zeros(5)})
    with pytest.raises(MapError, match="not a projected CRS"):
        write_map_netcdf(tmp_path / "m.nc", x=x, y=y, water=water, crs="EPSG:4326", scale=1.0, layers={})
    with pytest.raises(MapError, match="ascending"):
        write_map_netcdf(tmp_path / "m.nc", x=x[::-1], y=y, water=water, crs="EPSG:3413", scale=1e5, layers={})
    assert not (tmp_path / "m.nc").exists()
