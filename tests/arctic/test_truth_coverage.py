"""The truth field refuses a sea-ice file that leaves much of the planning domain beyond its data
(a file covering part of the domain, or a large gap): it used to be filled in silently."""
from __future__ import annotations

import numpy as np
import pyproj
import pytest
import xarray as xr

from pipeline.arctic import fields
from pipeline.arctic.frame import build_frame
from pipeline.arctic.params import ArcticError, FrameParams

FRAME = build_frame(FrameParams())          # EPSG:3413, 100 km units; the default planning domain


def _field(keep=None, source="partial.nc"):
    """A normalised 25 km field (0.5 everywhere) on the frame's CRS around the domain; cells where
    ``keep(x, y)`` (planning units) is False are masked."""
    x0, y0, x1, y1 = FRAME.rect
    x = np.arange(x0 - 1.5, x1 + 1.5, 0.25)
    y = np.arange(y1 + 1.5, y0 - 1.5, -0.25)
    xx, yy = np.meshgrid(x, y)
    lon, lat = pyproj.Transformer.from_crs(FRAME.crs, "EPSG:4326", always_xy=True).transform(
        xx * FRAME.scale, yy * FRAME.scale)
    sic = np.full(xx.shape, 0.5, np.float32)
    if keep is not None:
        sic[~keep(xx, yy)] = np.nan
    return xr.Dataset({"sic": (("y", "x"), sic)}, coords={"lat": (("y", "x"), lat), "lon": (("y", "x"), lon)},
                      attrs={"source": source})


def test_full_coverage_is_accepted():
    t = fields.build_truth(_field(), FRAME, [])
    assert t["info"]["n_nearest_filled"] == 0 and np.all(t["sic"] == pytest.approx(0.5))


def test_a_small_uncovered_edge_is_filled_as_before():
    x0, _, x1, _ = FRAME.rect
    t = fields.build_truth(_field(lambda x, y: x > x0 + 0.1 * (x1 - x0)), FRAME, [])   # west 10 % missing
    share = t["info"]["n_nearest_filled"] / t["info"]["n_water_cells"]
    assert 0.05 < share < fields.MAX_BEYOND_DATA_SHARE


def test_file_covering_half_the_domain_is_refused():
    mid = sum(FRAME.rect[::2]) / 2
    with pytest.raises(ArcticError, match=r"sea-ice input partial\.nc: \d+ of the \d+ water cells of the planning "
                                          r"domain \((4[5-9]|5\d)\.\d%\) lie beyond its valid data .*at most 25%"):
        fields.build_truth(_field(lambda x, y: x > mid), FRAME, [])


def test_large_gap_inside_the_data_is_refused(monkeypatch):
    # every 12th cell (300 km apart) kept over the middle of the domain: linear interpolation reaches
    # nearly every cell there, so few are "nearest filled", but most are far from any datum
    x0, y0, x1, y1 = FRAME.rect

    def keep(x, y):
        inner = (x > x0 + 2) & (x < x1 - 2) & (y > y0 + 2) & (y < y1 - 2)
        on_lattice = (np.round((x - x0) / 0.25) % 12 == 0) & (np.round((y - y0) / 0.25) % 12 == 0)
        return ~inner | on_lattice

    field = _field(keep, source="gap.nc")
    with pytest.raises(ArcticError, match=r"sea-ice input gap\.nc: .*lie beyond its valid data"):
        fields.build_truth(field, FRAME, [])
    monkeypatch.setattr(fields, "MAX_BEYOND_DATA_SHARE", 1.0)
    info = fields.build_truth(field, FRAME, [])["info"]
    assert info["n_nearest_filled"] < 0.05 * info["n_water_cells"]   # the fill count alone misses the gap


def test_a_constant_field_is_refused_before_the_gp_fit():
    # before: the fit ran to its bounds (l = 10,000 km) with warnings and the scenario went on
    with pytest.raises(ArcticError, match=r"partial.nc: the concentration is constant .* standard deviation"):
        fields.build_gp_fit(_field(), FRAME, [], 50, 0, 0)
    varied = _field()
    varied["sic"] = varied.sic + 0.3 * np.sin(varied.lat.values / 2.0) * np.cos(varied.lon.values / 5.0)
    fit = fields.build_gp_fit(varied, FRAME, [], 50, 0, 0)
    assert fit["lengthscale"] > 0 and fit["n_ocean_cells"] > 50


def test_an_importance_raster_with_too_few_cells_is_named():
    # before: "internal error: ValueError: No points given" / "QhullError" (exit 4)
    from pipeline.arctic.params import ImportanceParams

    xs, ys = FRAME.grid()
    free = np.ones((len(ys), len(xs)), bool)
    lat, lon = np.arange(80.0, 60.0, -0.5), np.arange(-140.0, -50.0, 0.5)
    ip = ImportanceParams(raster="imp.nc")
    for val, rule in ((np.full((lat.size, lon.size), np.nan), "0 valid cells"),
                      (None, "2 valid cells")):
        if val is None:
            val = np.full((lat.size, lon.size), np.nan)
            val[20, 80:82] = 1.0
        r = xr.Dataset({"imp": (("lat", "lon"), val)}, coords={"lat": lat, "lon": lon})
        with pytest.raises(ArcticError, match=f"imp.nc .*arctic.importance.raster.*{rule}"):
            fields.build_importance(FRAME, free, ip, r)


def test_valid_cells_on_one_line_are_refused_as_beyond_the_data():
    # before: a file of a single longitude ended in "QhullError: Initial simplex is flat" (exit 4)
    x0, y0, x1, y1 = FRAME.rect
    field = _field(keep=lambda x, y: np.abs(x - 0.5 * (x0 + x1)) < 0.1, source="one_line.nc")
    with pytest.raises(ArcticError, match=r"one_line.nc: .* lie beyond its valid data"):
        fields.build_truth(field, FRAME, [])
