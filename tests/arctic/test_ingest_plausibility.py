"""ingest refuses implausible files with one clear error each (they used to exit 0 with a broken field)."""
from __future__ import annotations

import re

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from pipeline.arctic.ingest import IngestError, read_sea_ice
from pipeline.cli import main


def _era5(path, values=None, units="(0 - 1)", lat=None, lon=None, lat_units=None, lon_units=None,
          scale=None, times=("2024-08-20",)):
    lat = np.arange(80.0, 66.9, -1.0) if lat is None else np.asarray(lat, float)
    lon = np.arange(-130.0, -59.9, 2.0) if lon is None else np.asarray(lon, float)
    t = pd.to_datetime(list(times))
    rng = np.random.default_rng(0)
    data = (rng.uniform(0, 1, (len(t), lat.size, lon.size)) if values is None else values).astype(np.float32)
    ds = xr.Dataset({"siconc": (("valid_time", "latitude", "longitude"), data, {"units": units})},
                    coords={"valid_time": t, "latitude": lat, "longitude": lon})
    if lat_units:
        ds["latitude"].attrs["units"] = lat_units
    if lon_units:
        ds["longitude"].attrs["units"] = lon_units
    enc = {}
    if scale is not None:
        enc["siconc"] = {"dtype": "int16", "scale_factor": scale, "add_offset": 0.0, "_FillValue": -32767}
    ds.to_netcdf(path, encoding=enc)
    return path


def test_percent_values_labelled_fraction(tmp_path):
    f = _era5(tmp_path / "e.nc", values=np.random.default_rng(1).uniform(0, 100, (1, 14, 36)))
    with pytest.raises(IngestError, match=r"units' = '\(0 - 1\)' says a fraction.*outside it.*percent"):
        read_sea_ice(f)


def test_fraction_values_labelled_percent(tmp_path):
    f = _era5(tmp_path / "e.nc", units="%")
    with pytest.raises(IngestError, match=r"says percent, but every value is <= 1"):
        read_sea_ice(f)


def test_percent_labelled_percent_is_fine(tmp_path):
    f = _era5(tmp_path / "e.nc", values=np.random.default_rng(1).uniform(0, 100, (1, 14, 36)), units="%")
    ds = read_sea_ice(f)
    assert int((ds["mask"].values == 0).sum()) == 14 * 36


def test_latitude_out_of_range(tmp_path):
    f = _era5(tmp_path / "e.nc", lat=np.arange(100.0, 86.0, -1.0))
    with pytest.raises(IngestError, match=r"latitude must lie in \[-90, 90\]"):
        read_sea_ice(f)


def test_swapped_coordinates_by_range_and_by_units(tmp_path):
    # longitudes -130..-60 stored as latitude: out of [-90, 90]
    f = _era5(tmp_path / "a.nc", lat=np.arange(-130.0, -59.9, 5.0), lon=np.arange(67.0, 80.1, 1.0))
    with pytest.raises(IngestError, match="swapped"):
        read_sea_ice(f)
    g = _era5(tmp_path / "b.nc", lat_units="degrees_east", lon_units="degrees_north")
    with pytest.raises(IngestError, match="latitude and longitude look swapped"):
        read_sea_ice(g)


def test_field_outside_the_requested_region(tmp_path):
    # latitude and longitude swapped but both in range: the field lands at -90..-60
    f = _era5(tmp_path / "e.nc", lat=np.arange(-90.0, -59.9, 2.0), lon=np.arange(67.0, 80.1, 1.0))
    assert read_sea_ice(f) is not None                       # plausible on its own
    with pytest.raises(IngestError, match=r"no valid cell lies in the requested region lat \[67, 80\]"):
        read_sea_ice(f, region=(67.0, 80.0, -130.0, -60.0))


@pytest.mark.parametrize("scale", [0.0, float("nan"), float("inf")])
def test_zero_or_non_finite_scale_factor(tmp_path, scale):
    f = _era5(tmp_path / "e.nc", scale=scale)
    with pytest.raises(IngestError, match="scale_factor' = .*: must be finite and non-zero"):
        read_sea_ice(f)


def test_zero_length_time_axis_is_exit_1(tmp_path, capsys):
    f = _era5(tmp_path / "e.nc", values=np.zeros((0, 14, 36)), times=())
    with pytest.raises(IngestError, match="time coordinate 'valid_time' has length 0"):
        read_sea_ice(f)
    assert main(["ingest", "--input", str(f), "--out", str(tmp_path / "o.nc")]) == 1
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "length 0" in err and not (tmp_path / "o.nc").exists()


def _cmip6(path, n_times):
    """CMIP6-layout file (2-D latitude / longitude, percent) of ``n_times`` months, '365_day' calendar."""
    t = 62050.0 + 30.0 * np.arange(n_times)               # days since 1850-01-01: from 2020-01-01
    lat, lon = np.meshgrid(np.arange(67.0, 80.1, 1.0), np.arange(-130.0, -59.9, 2.0), indexing="ij")
    xr.Dataset({"siconc": (("time", "j", "i"), np.full((n_times,) + lat.shape, 50.0, np.float32), {"units": "%"})},
               coords={"time": ("time", t, {"units": "days since 1850-01-01", "calendar": "365_day"}),
                       "latitude": (("j", "i"), lat), "longitude": (("j", "i"), lon)}).to_netcdf(path)
    return path


def test_zero_length_cftime_axis_gets_the_documented_message(tmp_path, capsys):
    f = _cmip6(tmp_path / "c.nc", 0)
    with pytest.raises(IngestError, match=r"^c\.nc: time coordinate 'time' has length 0"):
        read_sea_ice(f)                  # was: xarray's "unable to decode time units ... installing cftime"
    assert main(["ingest", "--input", str(f), "--out", str(tmp_path / "o.nc")]) == 1
    err = capsys.readouterr().err
    assert err.startswith("error: c.nc: time coordinate 'time' has length 0") and "cftime" not in err
    assert not (tmp_path / "o.nc").exists()
    _cmip6(tmp_path / "b.nc", 2)         # in a glob, the empty file is named
    with pytest.raises(IngestError, match=r"^c\.nc: time coordinate 'time' has length 0"):
        read_sea_ice(str(tmp_path / "[bc].nc"))


def test_fifo_and_directory_inputs_refused_without_blocking(tmp_path, capsys):
    import os

    fifo = tmp_path / "f.nc"
    os.mkfifo(fifo)
    with pytest.raises(IngestError, match="is a FIFO"):
        read_sea_ice(str(fifo))
    (tmp_path / "d.nc").mkdir()
    with pytest.raises(IngestError, match="is a directory"):
        read_sea_ice(str(tmp_path / "d.nc"))


@pytest.mark.parametrize("content, match", [
    (b"", r"is an empty file \(0 bytes\), not a netCDF file"),
    (b"hello, this is text\n", r"is not a netCDF \(netCDF-3 or HDF5/netCDF-4\) file: it starts with b'hello, t'"),
    (b'{"sic": [0.5]}', r"is not a netCDF \(netCDF-3 or HDF5/netCDF-4\) file: it starts with b'\{\"sic\": '"),
    (b"CD", r"is not a netCDF"),
])
def test_empty_or_non_netcdf_file_is_named_without_an_install_hint(tmp_path, capsys, content, match):
    f = tmp_path / "f.nc"
    f.write_bytes(content)
    with pytest.raises(IngestError, match=f"input file {re.escape(str(f))} {match}"):
        read_sea_ice(f)
    assert main(["ingest", "--input", str(f), "--out", str(tmp_path / "o.nc")]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "install" not in err and "backend" not in err   # was: xarray's IO backends
    assert not (tmp_path / "o.nc").exists()


@pytest.mark.parametrize("fmt", ["NETCDF3_CLASSIC", "NETCDF3_64BIT", "NETCDF4_CLASSIC", "NETCDF4"])
def test_netcdf3_and_netcdf4_files_pass_the_signature_check(tmp_path, fmt):
    f = _era5(tmp_path / "e.nc")
    with xr.open_dataset(f) as ds:
        ds.load().to_netcdf(tmp_path / "g.nc", format=fmt)
    assert read_sea_ice(tmp_path / "g.nc").attrs["n_times"] == 1
