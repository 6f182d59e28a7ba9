"""Ingest inputs at the boundary: ranges with ':', coordinates and 1-D/0-D variables, --out checks."""
import numpy as np
import pytest
import xarray as xr

from pipeline.arctic.ingest import IngestError, parse_date_spec, read_sea_ice
from pipeline.cli import main

from tests.arctic.test_ingest import write_era5


def test_colon_range_as_documented():
    assert parse_date_spec("2024-08-01:2024-08-31")[:2] == (20240801, 20240831)
    assert parse_date_spec("2024-08-01/2024-08-31")[:2] == (20240801, 20240831)
    with pytest.raises(IngestError, match="ends before"):
        parse_date_spec("2024-08-31:2024-08-01")


def test_coordinate_and_low_dimensional_variables(tmp_path):
    f = write_era5(tmp_path / "e.nc", ["2024-08-20", "2024-08-21"])
    with xr.open_dataset(f) as ds:
        ds = ds.load()
    ds["profile"] = (("latitude",), np.zeros(ds.sizes["latitude"]))
    ds["scalar"] = ((), 1.0)
    ds["series"] = (("valid_time",), np.zeros(2))
    g = tmp_path / "g.nc"
    ds.to_netcdf(g)
    with pytest.raises(IngestError, match="'latitude' is a coordinate"):
        read_sea_ice(g, "latitude")
    for v in ("profile", "scalar", "series"):
        with pytest.raises(IngestError, match=f"variable '{v}' has dimensions"):
            read_sea_ice(g, v)
    out = read_sea_ice(g, "siconc", "2024-08-20:2024-08-21")
    assert out.attrs["n_times"] == 2


def test_ingest_cli_out_checks(tmp_path, capsys):
    f = write_era5(tmp_path / "e.nc", ["2024-08-20"])
    before = f.read_bytes()
    assert main(["ingest", "--input", str(f), "--out", str(f)]) == 1
    assert "overwrite the input" in capsys.readouterr().err and f.read_bytes() == before
    assert main(["ingest", "--input", str(f), "--out", str(tmp_path)]) == 1
    assert "is a directory" in capsys.readouterr().err
    assert main(["ingest", "--input", str(f), "--variable", "longitude", "--out", str(tmp_path / "o.nc")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "coordinate" in err[0] and not (tmp_path / "o.nc").exists()
