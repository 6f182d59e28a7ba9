"""The maps as data: per-plan posterior maps as CF-1.8 NetCDF that xarray, GDAL and QGIS georeference.

:func:`write_map_netcdf` takes the planning grid (cell-centre ``x`` (nx,) and
``y`` (ny,) in planning units, ascending), the water mask (ny, nx), the
scenario's projected CRS and scale (metres per planning unit) and named
layers (values per water cell (g,) in the mask's row-major order, as
:class:`pipeline.core.reconstruction.Reconstruction` holds them, or full
(ny, nx) grids) and writes one NetCDF-4 file:

* coordinates ``x``, ``y`` in metres of the CRS (``projection_x_coordinate``,
  ``projection_y_coordinate``) and 2-D auxiliary ``lat``, ``lon`` (degrees);
* a grid-mapping variable ``crs`` with pyproj's CF attributes
  (``grid_mapping_name`` and its parameters), ``crs_wkt`` and GDAL's
  ``spatial_ref`` and ``GeoTransform``;
* one float variable per layer with ``grid_mapping = "crs"``,
  ``coordinates = "lat lon"``, CF names and units from :data:`MAP_LAYERS`
  (land cells are ``NaN``, the fill value), plus the ``water`` mask.

Layers of a plan: ``posterior_mean``, ``posterior_std`` and
``weighted_sq_error`` (the importance-weighted squared error
``I~ (mu - f)^2``; it sums to the squared weighted RMSE).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ...core.errors import PipelineError
from ...core.io import atomic_path

__all__ = ["write_map_netcdf", "maps_dataset", "MAP_LAYERS", "MapError"]


class MapError(PipelineError, ValueError):
    """Grid arrays that do not make a georeferenced map (shapes, order, a CRS that is not projected)."""


#: Layer name -> CF attributes (``units`` "1": a fraction, the sea-ice concentration's unit).
MAP_LAYERS = {
    "posterior_mean": {"long_name": "GP posterior mean of the field given the route's measurements",
                       "units": "1"},
    "posterior_std": {"long_name": "GP posterior standard deviation of the field given the route's measurements",
                      "units": "1"},
    "weighted_sq_error": {"long_name": "importance-weighted squared error I~ (mu - f)^2 (sums to wRMSE^2)",
                          "units": "1"},
    "truth": {"long_name": "field the simulated cruise measured", "units": "1"},
    "importance": {"long_name": "importance weight", "units": "1"},
}


def _grid(values, water: np.ndarray, name: str) -> np.ndarray:
    v = np.asarray(values, float)
    if v.shape == water.shape:
        return np.where(water, v, np.nan)
    if v.ndim == 1 and len(v) == int(water.sum()):
        out = np.full(water.shape, np.nan)
        out[water] = v
        return out
    raise MapError(f"map layer {name!r}: {v.shape} values fit neither the grid {water.shape} "
                   f"nor its {int(water.sum())} water cells")


def maps_dataset(*, x, y, water, crs, scale: float, layers: dict, attrs: dict | None = None):
    """The CF-1.8 :class:`xarray.Dataset` that :func:`write_map_netcdf` writes (module docstring)."""
    import xarray as xr
    from pyproj import CRS, Transformer

    x, y = np.asarray(x, float), np.asarray(y, float)
    water = np.asarray(water).astype(bool)
    if water.shape != (len(y), len(x)):
        raise MapError(f"water mask shape {water.shape} is not (len(y), len(x)) = {(len(y), len(x))}")
    if len(x) < 2 or len(y) < 2 or not (np.all(np.diff(x) > 0) and np.all(np.diff(y) > 0)):
        raise MapError("grid coordinates x and y need at least two strictly ascending values each")
    if not (np.isfinite(scale) and scale > 0):
        raise MapError(f"scale = {scale!r}: must be a positive number of metres per planning unit")
    c = CRS.from_user_input(crs)
    if not c.is_projected:
        raise MapError(f"crs {crs!r} is not a projected CRS: the maps need projected x/y")
    xm, ym = x * scale, y * scale
    lon, lat = Transformer.from_crs(c, "EPSG:4326", always_xy=True).transform(*np.meshgrid(xm, ym))
    dx, dy = float(np.mean(np.diff(xm))), float(np.mean(np.diff(ym)))
    cf = c.to_cf()
    crs_attrs = {k: v for k, v in cf.items() if isinstance(v, (str, int, float)) or
                 (isinstance(v, (list, tuple)) and all(isinstance(e, (int, float)) for e in v))}
    crs_attrs["spatial_ref"] = cf.get("crs_wkt", c.to_wkt())
    # GDAL's north-up geotransform: top-left corner, pixel width, 0, 0, negative pixel height
    crs_attrs["GeoTransform"] = f"{xm[0] - dx / 2:.17g} {dx:.17g} 0 {ym[-1] + dy / 2:.17g} 0 {-dy:.17g}"
    data = {"crs": ((), np.int32(0), crs_attrs),
            "water": (("y", "x"), water.astype("int8"),
                      {"long_name": "water cell (1) or land (0)", "flag_values": np.array([0, 1], "int8"),
                       "flag_meanings": "land water", "grid_mapping": "crs", "coordinates": "lat lon"})}
    for name, vals in layers.items():
        meta = dict(MAP_LAYERS.get(name, {"long_name": name.replace("_", " "), "units": "1"}))
        data[name] = (("y", "x"), _grid(vals, water, name), {**meta, "grid_mapping": "crs", "coordinates": "lat lon"})
    ds = xr.Dataset(
        {k: xr.Variable(dims, v, attrs=a) for k, (dims, v, a) in data.items()},
        coords={"x": ("x", xm, {"standard_name": "projection_x_coordinate", "long_name": "x coordinate of projection",
                                "units": "m", "axis": "X"}),
                "y": ("y", ym, {"standard_name": "projection_y_coordinate", "long_name": "y coordinate of projection",
                                "units": "m", "axis": "Y"}),
                "lat": (("y", "x"), np.asarray(lat), {"standard_name": "latitude", "units": "degrees_north"}),
                "lon": (("y", "x"), np.asarray(lon), {"standard_name": "longitude", "units": "degrees_east"})},
        attrs={"Conventions": "CF-1.8", **(attrs or {})})
    return ds


def write_map_netcdf(path: str | Path, *, x, y, water, crs, scale: float, layers: dict,
                     attrs: dict | None = None) -> Path:
    """Write the maps (module docstring) to ``path`` atomically; returns the path.

    ``attrs``: global attributes (e.g. ``title``, ``source``); ``Conventions`` is CF-1.8.
    """
    ds = maps_dataset(x=x, y=y, water=water, crs=crs, scale=scale, layers=layers, attrs=attrs)
    enc = {k: {"_FillValue": np.nan, "zlib": True, "complevel": 4} for k in ds.data_vars if k not in ("crs", "water")}
    enc.update({k: {"_FillValue": None} for k in ("x", "y", "lat", "lon")})
    path = Path(path)
    with atomic_path(path) as tmp:
        ds.to_netcdf(tmp, format="NETCDF4", encoding=enc)
    return path
