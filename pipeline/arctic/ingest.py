"""Gridded sea-ice concentration reader: ERA5, NSIDC polar stereographic, CMIP6.

One reader for three grid families, decoded from each file's own CF
attributes (``_FillValue``, ``missing_value``, ``flag_values`` /
``flag_meanings``, ``valid_range``, ``scale_factor`` / ``add_offset``,
``_Unsigned``, ``units``):

``era5``
    regular ``latitude`` / ``longitude`` (latitude descending, longitude in
    0..360 or -180..180), time as ``time`` or ``valid_time``, optional
    ``expver`` / ``number`` coordinates, fraction with NaN on land.
``nsidc``
    polar stereographic (EPSG:3411) ``x`` / ``y`` or ``xgrid`` / ``ygrid`` in
    metres, packed uint8 with flags 251-255 (G02202 ``cdr_seaice_conc``,
    NSIDC-0081 ``F1x_ICECON``).
``cmip6``
    curvilinear 2-D ``latitude`` / ``longitude`` (e.g. ORCA1), percent, NaN
    on land.

The output of :func:`read_sea_ice` is always a normalised
:class:`xarray.Dataset` on dims ``(y, x)`` with

* ``sic`` - sea-ice concentration as a fraction in [0, 1], NaN where masked;
* ``mask`` - int8 reason code (:data:`MASK_MEANINGS`; 0 = valid);
* 2-D ``lat`` / ``lon`` coordinates (degrees, lon in [-180, 180));
* 1-D ``x`` / ``y`` (metres, in the file's CRS) for projected grids;
* attributes ``layout``, ``variable``, ``source``, ``date``, ``n_times``,
  ``time_reduction`` and ``crs``.

Multi-file inputs (a glob of daily files) are opened lazily with dask and
only the selected dates are read; a date range is reduced by its mean.
"""
from __future__ import annotations

import datetime as _dt
import glob as _glob
import os
import re
import warnings
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import xarray as xr
from ..core.paths import resolve_data_dir
from ..core.errors import PipelineError
from ..core.io import InputFileError, check_input_file

#: Largest input file read (bytes); netCDF is read lazily, so this bounds disk reads, not memory.
MAX_INPUT_BYTES = 8 * 2**30

__all__ = [
    "IngestError",
    "MASK_MEANINGS",
    "PRESETS",
    "resolve_data_dir",
    "resolve_inputs",
    "check_netcdf_signature",
    "open_inputs",
    "check_files_agree",
    "detect_layout",
    "check_layout",
    "select_variable",
    "decode_concentration",
    "check_plausible",
    "check_region",
    "parse_date_spec",
    "check_unique_times",
    "read_sea_ice",
    "write_field",
    "open_field",
    "ingest_file",
    "ingest_command",
]

#: ``mask`` codes of the normalised field, index = code.
MASK_MEANINGS = ("valid", "land", "coast", "lake", "pole_hole", "missing")

#: Known sea-ice concentration variable names, in order of preference.
KNOWN_VARIABLES = (
    "siconc", "sea_ice_cover", "ci", "cdr_seaice_conc", "F18_ICECON", "F17_ICECON",
    "F16_ICECON", "F13_ICECON", "nsidc_nt_seaice_conc", "nsidc_bt_seaice_conc",
    "sic", "ice_conc", "seaice_conc", "sea_ice_area_fraction",
)

#: Input presets; paths are relative to the data directory.
PRESETS: dict[str, dict] = {
    "nsidc0081_2024-08-20": {
        "input": "seaice/NSIDC0081_SEAICE_PS_N25km_20240820_v2.0.nc",
        "variable": "F18_ICECON",
        "date": "2024-08-20",
    },
    "g02202_2021-12-31": {
        "input": "seaice/seaice_conc_daily_nh_20211231_f17_v04r00.nc",
        "variable": "cdr_seaice_conc",
        "date": "2021-12-31",
    },
    "cmip6_2020-04": {
        "input": "seaice/sic_SImon_CCCma-CanESM5_ssp245_r13i1p2f1_2020.nc",
        "variable": "siconc",
        "date": "2020-04",
    },
}



class IngestError(PipelineError, ValueError):
    """Bad sea-ice input: missing file, unknown variable or layout, absent date, all masked."""


class DateSpecError(IngestError):
    """A bad date selection: malformed, a day that does not exist, or a date not in the file."""


def resolve_inputs(spec: str | os.PathLike | Sequence, data_dir: str | os.PathLike | None = None) -> list[Path]:
    """Expand an input spec (path, glob or list of them) to existing files, sorted.

    Relative paths are tried against the working directory first, then
    against ``data_dir``. Raises :class:`IngestError` naming what was tried
    when nothing matches.
    """
    specs = [spec] if isinstance(spec, (str, os.PathLike)) else list(spec)
    if not specs:
        raise IngestError("no input file given")
    found: list[Path] = []
    for s in specs:
        s = str(s)
        bases = [Path(s)] if Path(s).is_absolute() else [Path.cwd() / s] + (
            [Path(data_dir) / s] if data_dir is not None else []
        )
        hits: list[str] = []
        for b in bases:
            hits = sorted(_glob.glob(str(b))) if _glob.has_magic(s) else ([str(b)] if os.path.lexists(b) else [])
            if hits:
                break
        if not hits:
            tried = ", ".join(str(b) for b in bases)
            raise IngestError(f"input file not found: {s} (tried {tried})")
        for h in hits:              # a FIFO, device, directory or symlink loop is never opened
            try:
                check_input_file(h, "input file", MAX_INPUT_BYTES)
            except InputFileError as exc:
                raise IngestError(str(exc)) from None
            check_netcdf_signature(h)
        found.extend(Path(h) for h in hits)
    return found


#: First bytes of a netCDF-3 file (classic, 64-bit offset, 64-bit data).
NETCDF3_MAGIC = (b"CDF\x01", b"CDF\x02", b"CDF\x05")
#: The HDF5 signature (netCDF-4): at offset 0, or after a user block of 512, 1024, 2048, ... bytes.
HDF5_MAGIC = b"\x89HDF\r\n\x1a\n"


def _has_hdf5_signature(f, size: int) -> bool:
    """Whether the open binary file ``f`` of ``size`` bytes has ``HDF5_MAGIC`` where HDF5 looks for it."""
    offset = 0
    while offset + len(HDF5_MAGIC) <= size:
        f.seek(offset)
        if f.read(len(HDF5_MAGIC)) == HDF5_MAGIC:
            return True
        offset = 512 if offset == 0 else 2 * offset
    return False


def check_netcdf_signature(path: str | os.PathLike) -> None:
    """:class:`IngestError` naming ``path`` when the (regular) file is empty or has neither the
    netCDF-3 (``NETCDF3_MAGIC``) nor the HDF5 / netCDF-4 (``HDF5_MAGIC``) signature,
    before xarray would answer with a list of IO backends to install."""
    size = os.path.getsize(path)
    if size == 0:
        raise IngestError(f"input file {path} is an empty file (0 bytes), not a netCDF file")
    with open(path, "rb") as f:
        head = f.read(8)
        if head[:4] in NETCDF3_MAGIC or _has_hdf5_signature(f, size):
            return
    raise IngestError(f"input file {path} is not a netCDF (netCDF-3 or HDF5/netCDF-4) file: it starts with "
                      f"{head!r}, but netCDF-3 starts with b'CDF\\x01', b'CDF\\x02' or b'CDF\\x05' and "
                      "HDF5 with b'\\x89HDF\\r\\n\\x1a\\n'")


# --------------------------------------------------------------------------- opening

def _time_dim(ds: xr.Dataset) -> str | None:
    """Name of the dimension that carries time in ``ds`` (or None)."""
    for name in ("valid_time", "time"):
        if name in ds.variables and ds[name].ndim == 1:
            return ds[name].dims[0]
    for name, v in ds.variables.items():
        if v.ndim == 1 and (v.attrs.get("standard_name") == "time" or v.attrs.get("axis") == "T"):
            return v.dims[0]
    return None


def open_inputs(paths: Sequence[Path], chunks: dict | None = None) -> xr.Dataset:
    """Open one or more files raw (no masking or scaling), lazily.

    Several files are concatenated along their time dimension with
    ``xarray.open_mfdataset`` (dask, one chunk per file by default), so a
    season of daily files is not loaded until the selected dates are
    computed. Times are decoded (cftime for non-standard calendars).
    """
    kw = dict(mask_and_scale=False, decode_times=True)
    try:
        if len(paths) == 1:
            return xr.open_dataset(paths[0], **kw)
        with xr.open_dataset(paths[0], **kw) as first:
            tdim = _time_dim(first)
        if tdim is None:
            raise IngestError(f"cannot combine {len(paths)} files: {paths[0]} has no time coordinate")
        if tdim not in xr.open_dataset(paths[0], **kw).dims:
            raise IngestError(f"cannot combine files along {tdim!r}: not a dimension")
        return xr.open_mfdataset(
            [str(p) for p in paths], combine="nested", concat_dim=tdim, chunks=chunks or {},
            data_vars="minimal", coords="minimal", compat="override", join="override",
            parallel=False, **kw,
        )
    except IngestError:
        raise
    except (OSError, ValueError) as exc:
        empty = _empty_time_axis(paths)      # xarray cannot decode an empty cftime axis (365_day)
        if empty:
            raise IngestError(empty) from None
        raise IngestError(f"cannot read {paths[0]}{' and others' if len(paths) > 1 else ''}: {exc}") from None


def _empty_time_axis(paths: Sequence[Path]) -> str | None:
    """The documented error for the first file of ``paths`` whose time axis has length 0, else None.

    Read with ``decode_times=False``: decoding a time axis of length 0 on a non-standard
    calendar fails in xarray with a hint to install cftime.
    """
    for p in paths:
        try:
            with xr.open_dataset(p, mask_and_scale=False, decode_times=False) as ds:
                tdim = _time_dim(ds)
                if tdim is not None and ds.sizes.get(tdim) == 0:
                    return f"{p.name}: time coordinate {_time_name(ds, tdim)!r} has length 0 (no time step to read)"
        except (OSError, ValueError):
            continue
    return None


def _grid_coordinates(ds: xr.Dataset, var: str) -> dict[str, np.ndarray]:
    """The values of the coordinates that place ``var``'s cells (lat/lon, x/y and the dimension
    coordinates of its dims), time-dependent ones excluded."""
    tdim = _time_dim(ds)
    names = {n for n in (*_lat_lon_names(ds), *_xy_names(ds)) if n is not None}
    names |= {d for d in ds[var].dims if d in ds.variables}
    return {n: np.asarray(ds[n].values) for n in sorted(names, key=str) if tdim not in ds[n].dims}


def _same_values(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal shape and values (NaN equal to NaN for floats)."""
    nan = a.dtype.kind == "f" and b.dtype.kind == "f"
    return a.shape == b.shape and bool(np.array_equal(a, b, equal_nan=nan))


def _difference(a: np.ndarray | None, b: np.ndarray | None) -> str:
    """How the coordinate values ``b`` of a file differ from the first file's ``a``."""
    if a is None or b is None:
        return "this file lacks it" if b is None else "the first file lacks it"
    if a.shape != b.shape:
        return f"shape {b.shape} against {a.shape}"
    if a.dtype.kind in "fiu" and b.dtype.kind in "fiu" and a.size:
        n = int(np.sum(~((a == b) | (np.isnan(a.astype(float)) & np.isnan(b.astype(float))))))
        return (f"{n} of {a.size} values differ (this file spans [{np.nanmin(b):g}, {np.nanmax(b):g}], "
                f"the first [{np.nanmin(a):g}, {np.nanmax(a):g}])")
    return "other values"


def _file_grid(path: Path, variable: str | None) -> tuple[str, dict[str, np.ndarray]]:
    """The concentration variable of the file ``path`` (:func:`select_variable`) and its
    :func:`_grid_coordinates`; an :class:`IngestError` that names the file otherwise."""
    try:
        ds = xr.open_dataset(path, mask_and_scale=False, decode_times=False)
    except (OSError, ValueError) as exc:
        raise IngestError(f"cannot read {path}: {exc}") from None
    with ds:
        try:
            var = select_variable(ds, variable)
        except IngestError as exc:
            raise IngestError(f"{path}: {exc} (every file of a multi-file input must hold it)") from None
        return var, _grid_coordinates(ds, var)


def check_files_agree(paths: Sequence[Path], variable: str | None = None) -> str:
    """The variable that every file of a multi-file input holds on one grid; else an :class:`IngestError`
    naming the first file that differs.

    ``variable`` (None: the one :func:`select_variable` picks in the first file) must be a data
    variable of each file (xarray would fill a file without it with NaN, so a "mean over n
    days" would silently be over fewer), and the coordinates that place its cells
    (``_grid_coordinates``) must equal the first file's (the files are combined by
    position, so a file on other longitudes would mix cells far apart).
    """
    reference: dict[str, np.ndarray] | None = None
    for path in paths:
        variable, coords = _file_grid(path, variable)
        if reference is None:
            reference = coords
            continue
        for name in sorted(set(reference) | set(coords), key=str):
            a, b = reference.get(name), coords.get(name)
            if a is None or b is None or not _same_values(a, b):
                raise IngestError(f"{path}: coordinate {name!r} differs from the first file's ({paths[0]}): "
                                  f"{_difference(a, b)}; the files of one input must share one grid")
    return variable


def _coord_name(ds: xr.Dataset, names: Sequence[str], standard_name: str) -> str | None:
    for n in names:
        if n in ds.variables:
            return n
    for n, v in ds.variables.items():
        if v.attrs.get("standard_name") == standard_name:
            return n
    return None


def _lat_lon_names(ds: xr.Dataset) -> tuple[str | None, str | None]:
    lat = _coord_name(ds, ("latitude", "lat", "nav_lat"), "latitude")
    lon = _coord_name(ds, ("longitude", "lon", "nav_lon"), "longitude")
    return lat, lon


def _xy_names(ds: xr.Dataset) -> tuple[str | None, str | None]:
    x = _coord_name(ds, ("x", "xgrid", "xc"), "projection_x_coordinate")
    y = _coord_name(ds, ("y", "ygrid", "yc"), "projection_y_coordinate")
    if x is not None and (ds[x].ndim != 1 or not np.issubdtype(ds[x].dtype, np.number)):
        x = None
    if y is not None and (ds[y].ndim != 1 or not np.issubdtype(ds[y].dtype, np.number)):
        y = None
    return x, y


#: What each grid layout needs in the file, in the order :func:`detect_layout` tries them.
LAYOUT_NEEDS = {
    "cmip6": "2-D latitude and longitude coordinates",
    "nsidc": "1-D numeric projected x and y coordinates (x/y, xgrid/ygrid or xc/yc)",
    "era5": "1-D latitude and longitude coordinates",
}


def _layout_fits(ds: xr.Dataset, layout: str) -> bool:
    """Whether ``ds`` has the coordinates that ``layout`` reads (:data:`LAYOUT_NEEDS`)."""
    if layout == "nsidc":
        return None not in _xy_names(ds)
    lat, lon = _lat_lon_names(ds)
    ndim = 2 if layout == "cmip6" else 1
    return lat is not None and lon is not None and ds[lat].ndim == ndim and ds[lon].ndim == ndim


def _coordinates_found(ds: xr.Dataset) -> str:
    """What latitude/longitude and x/y coordinates ``ds`` has, for an error message."""
    found = [f"{n!r} ({ds[n].ndim}-D)" for n in (*_lat_lon_names(ds), *_xy_names(ds)) if n is not None]
    return f"the file has {', '.join(found)}" if found else "the file has no latitude/longitude or x/y coordinate"


def detect_layout(ds: xr.Dataset) -> str:
    """Grid family of ``ds``: ``"cmip6"`` (2-D lat/lon), ``"nsidc"`` (projected x/y) or ``"era5"``."""
    for layout in LAYOUT_NEEDS:
        if _layout_fits(ds, layout):
            return layout
    raise IngestError(
        "cannot detect the grid layout: expected 1-D latitude/longitude (ERA5), "
        "projected x/y or xgrid/ygrid (NSIDC) or 2-D latitude/longitude (CMIP6); "
        f"variables are {sorted(ds.variables)}"
    )


def _layout_dims(ds: xr.Dataset, layout: str) -> tuple[str, str]:
    """The (y, x) dimensions that ``layout``'s coordinates lie on."""
    if layout == "nsidc":
        xn, yn = _xy_names(ds)
        return ds[yn].dims[0], ds[xn].dims[0]
    latn, lonn = _lat_lon_names(ds)
    return (ds[latn].dims[0], ds[lonn].dims[0]) if layout == "era5" else tuple(ds[latn].dims)


def check_layout(ds: xr.Dataset, layout: str, var: str, source: str) -> tuple[str, str]:
    """The (y, x) dimensions of ``var`` under ``layout``; :class:`IngestError` when the file lacks
    what ``layout`` needs (an explicit ``layout`` that does not match the file) or ``var`` does
    not lie on the layout's coordinates."""
    if layout not in LAYOUT_NEEDS:
        raise IngestError(f"layout must be 'era5', 'nsidc' or 'cmip6', got {layout!r}")
    if not _layout_fits(ds, layout):
        try:
            hint = f"; the file looks like layout {detect_layout(ds)!r} (leave layout unset to detect it)"
        except IngestError:
            hint = ""
        raise IngestError(f"{source}: layout {layout!r} needs {LAYOUT_NEEDS[layout]}, but "
                          f"{_coordinates_found(ds)}{hint}")
    dims = _layout_dims(ds, layout)
    if dims[0] == dims[1]:
        raise IngestError(f"{source}: the coordinates of layout {layout!r} share the one dimension {dims[0]!r} "
                          "(an unstructured mesh?); only regular or curvilinear (y, x) grids can be read")
    if not set(dims) <= set(ds[var].dims):
        raise IngestError(f"{source}: variable {var!r} has dimensions {tuple(ds[var].dims)}, but the "
                          f"coordinates of layout {layout!r} lie on {dims}")
    return dims


def select_variable(ds: xr.Dataset, variable: str | None = None) -> str:
    """The concentration variable: ``variable`` if given (must exist), else the first known name."""
    candidates = [v for v in ds.data_vars if ds[v].ndim >= 2]
    if variable is not None:
        if variable in ds.coords or (variable in ds.variables and variable not in ds.data_vars):
            raise IngestError(f"variable {variable!r} is a coordinate, not a data variable; "
                              f"gridded data variables: {candidates}")
        if variable in ds.data_vars:
            tdim = _time_dim(ds)
            space = [d for d in ds[variable].dims if d != tdim]
            if len(space) < 2:
                raise IngestError(f"variable {variable!r} has dimensions {tuple(ds[variable].dims)}; "
                                  f"a sea-ice field needs two spatial dimensions (y, x) plus an optional time; "
                                  f"gridded variables: {candidates}")
        if variable not in ds.data_vars:
            known = [v for v in candidates if v in KNOWN_VARIABLES or "ICECON" in v]
            raise IngestError(
                f"unknown variable {variable!r}; sea-ice variables in the file: {known or 'none'}; "
                f"all gridded variables: {candidates}"
            )
        return variable
    for name in KNOWN_VARIABLES:
        if name in ds.data_vars:
            return name
    for name in candidates:
        if ds[name].attrs.get("standard_name") == "sea_ice_area_fraction":
            return name
    raise IngestError(f"no sea-ice concentration variable found; gridded variables: {candidates}")


# --------------------------------------------------------------------------- decoding

def _attr_values(attrs: dict, key: str) -> np.ndarray:
    v = attrs.get(key)
    return np.atleast_1d(np.asarray(v)) if v is not None else np.array([])


def _flag_code(meaning: str) -> int:
    m = meaning.lower()
    if "pole" in m:
        return MASK_MEANINGS.index("pole_hole")
    if "coast" in m:
        return MASK_MEANINGS.index("coast")
    if "lake" in m:
        return MASK_MEANINGS.index("lake")
    if "land" in m:
        return MASK_MEANINGS.index("land")
    return MASK_MEANINGS.index("missing")


def _units_factor(units: str | None, name: str) -> float:
    """Multiplier that turns decoded values into a fraction, from the CF ``units``."""
    if units is None:
        raise IngestError(f"variable {name!r} has no 'units' attribute; cannot tell fraction from percent")
    u = str(units).strip().lower()
    if u in ("%", "percent", "percentage", "pct") or u.startswith("percent") or u == "0-100":
        return 0.01
    if u in ("1", "", "fraction", "(0 - 1)", "0-1", "dimensionless", "-") or "fraction" in u:
        return 1.0
    raise IngestError(f"variable {name!r} has unsupported units {units!r} (expected a fraction or percent)")


def decode_concentration(raw: xr.DataArray, nan_code: int = 1, fill_code: int = 5,
                         stats: dict | None = None) -> tuple[xr.DataArray, xr.DataArray]:
    """Decode a raw (undecoded) concentration variable to fraction and mask code.

    Applies, from ``raw.attrs``: ``_Unsigned``, ``_FillValue`` and
    ``missing_value`` (code ``fill_code``, "missing" by default), ``flag_values`` with
    ``flag_meanings`` (land / coast / lake / pole hole / missing),
    ``valid_range`` / ``valid_min`` / ``valid_max`` (outside: missing), then
    ``scale_factor`` / ``add_offset`` and the ``units`` (percent -> /100).
    Float NaN cells get ``nan_code``. ERA5 and CMIP6 mark land as NaN (or the
    fill value when packed), so their reader passes the land code for both.
    Returns ``(fraction float32 in [0, 1] with NaN, code int8)``, same dims.
    Values more than 1 % outside [0, 1] are masked as missing; the rest are clipped.
    A zero or non-finite ``scale_factor`` (or non-finite ``add_offset``) is an
    :class:`IngestError`. When ``stats`` (a dict) is given, it receives lazy counts for
    :func:`check_plausible`: ``n_valid``, ``n_out_of_range``, ``n_fractional`` (decoded
    values strictly between 0 and 1 before the percent conversion) and ``max``.
    """
    attrs = dict(raw.attrs)
    attrs.update({k: v for k, v in raw.encoding.items() if k in ("_FillValue", "missing_value", "scale_factor", "add_offset")})
    data = raw
    if str(attrs.get("_Unsigned", "false")).lower() == "true" and data.dtype.kind == "i":
        data = data.copy(data=data.data.view(f"u{data.dtype.itemsize}"))
    code = xr.zeros_like(data, dtype=np.int8)
    missing = MASK_MEANINGS.index("missing")
    if data.dtype.kind == "f":
        code = xr.where(np.isnan(data), np.int8(nan_code), code)
    for key in ("_FillValue", "missing_value"):
        for fv in _attr_values(attrs, key):
            if np.issubdtype(np.asarray(fv).dtype, np.number) and not np.isnan(fv):
                code = xr.where((data == fv) & (code == 0), np.int8(fill_code), code)
    flags = _attr_values(attrs, "flag_values")
    meanings = str(attrs.get("flag_meanings", "")).split()
    if flags.size and len(meanings) == flags.size:
        for fv, m in zip(flags, meanings):
            code = xr.where((data == fv) & (code == 0), np.int8(_flag_code(m)), code)
    vr = _attr_values(attrs, "valid_range")
    vmin = vr[0] if vr.size == 2 else (attrs.get("valid_min"))
    vmax = vr[1] if vr.size == 2 else (attrs.get("valid_max"))
    if vmin is not None:
        code = xr.where((data < vmin) & (code == 0), np.int8(missing), code)
    if vmax is not None:
        code = xr.where((data > vmax) & (code == 0), np.int8(missing), code)
    scale = float(np.asarray(attrs.get("scale_factor", 1.0)).ravel()[0])
    offset = float(np.asarray(attrs.get("add_offset", 0.0)).ravel()[0])
    if scale == 0 or not np.isfinite(scale):
        raise IngestError(f"variable {raw.name!r}: attribute 'scale_factor' = {scale!r}: must be finite and "
                          "non-zero (every value would decode to the offset)")
    if not np.isfinite(offset):
        raise IngestError(f"variable {raw.name!r}: attribute 'add_offset' = {offset!r}: must be finite")
    decoded = data.astype(np.float64) * scale + offset
    factor = _units_factor(attrs.get("units"), str(raw.name))
    value = decoded * factor
    out_of_range = (value < -0.01) | (value > 1.01)
    if stats is not None:
        ok = code == 0
        stats.update(n_valid=ok.sum(), n_out_of_range=(out_of_range & ok).sum(),
                     n_fractional=(ok & (decoded > 0) & (decoded < 1)).sum(), max=decoded.where(ok).max(),
                     factor=factor, units=attrs.get("units"))
    code = xr.where(out_of_range & (code == 0), np.int8(missing), code).astype(np.int8)
    frac = xr.where(code == 0, value.clip(0.0, 1.0), np.nan).astype(np.float32)
    return frac, code


def check_plausible(stats: dict, name: str, source: str) -> None:
    """:class:`IngestError` when the values contradict their ``units`` (computed ``stats``
    of :func:`decode_concentration`).

    * labelled a fraction, but more than 5 % of the valid cells lie outside [0, 1]
      (e.g. 0-100 percent values labelled ``1``): they would all be masked;
    * labelled percent, but every value is at most 1 and more than 10 % of the
      valid cells lie strictly between 0 and 1: a fraction labelled percent.
    """
    n = int(stats["n_valid"])
    if n == 0:
        return
    units, vmax = stats["units"], float(stats["max"])
    if stats["factor"] == 1.0 and int(stats["n_out_of_range"]) > 0.05 * n:
        raise IngestError(f"{source}: variable {name!r}: attribute 'units' = {units!r} says a fraction in [0, 1], "
                          f"but {int(stats['n_out_of_range'])} of {n} valid values lie outside it (maximum {vmax:g}); "
                          "percent values need units '%' or 'percent'")
    if stats["factor"] == 0.01 and vmax <= 1.0 and int(stats["n_fractional"]) > 0.1 * n:
        raise IngestError(f"{source}: variable {name!r}: attribute 'units' = {units!r} says percent, but every "
                          f"value is <= 1 and {int(stats['n_fractional'])} of {n} lie strictly between 0 and 1: "
                          "a fraction needs units '1' or 'fraction'")


def _check_coordinates(ds: xr.Dataset, latn: str, lonn: str, source: str) -> None:
    """Latitude in [-90, 90] and the CF units of latitude / longitude (``degrees_north`` /
    ``degrees_east``) the right way round: a swapped pair is an :class:`IngestError`."""
    lu = str(ds[latn].attrs.get("units", "")).lower()
    ou = str(ds[lonn].attrs.get("units", "")).lower()
    if "east" in lu or "north" in ou:
        raise IngestError(f"{source}: coordinate {latn!r} has units {lu!r} and {lonn!r} has units {ou!r}: "
                          "latitude and longitude look swapped")
    lat = np.asarray(ds[latn].values, float)
    fin = lat[np.isfinite(lat)]
    if fin.size and (fin.min() < -90 or fin.max() > 90):
        raise IngestError(f"{source}: coordinate {latn!r} spans [{fin.min():g}, {fin.max():g}]: latitude must lie "
                          "in [-90, 90] (latitude and longitude swapped?)")


def check_region(lat: np.ndarray, lon: np.ndarray, valid: np.ndarray, region, source: str) -> None:
    """:class:`IngestError` unless some valid cell lies in ``region`` = (lat_min, lat_max, lon_min, lon_max)."""
    s_, n_, w_, e_ = region
    inside = valid & (lat >= s_) & (lat <= n_) & (lon >= w_) & (lon <= e_)
    if not inside.any():
        fl, fo = lat[valid], lon[valid]
        raise IngestError(f"{source}: no valid cell lies in the requested region lat [{s_:g}, {n_:g}], "
                          f"lon [{w_:g}, {e_:g}] (valid cells span lat [{fl.min():g}, {fl.max():g}], "
                          f"lon [{fo.min():g}, {fo.max():g}]; wrong file, or latitude and longitude swapped?)")


# --------------------------------------------------------------------------- dates

_DAY = re.compile(r"^(\d{4})-(\d{2})-(\d{2})$")
_MONTH = re.compile(r"^(\d{4})-(\d{2})$")
_MONTH_DAYS = (31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31)


def _days_in_month(year: int, month: int, calendar: str = "standard") -> int:
    """Number of days of ``month`` in ``year`` under a CF ``calendar``.

    ``360_day`` has 30 every month, ``noleap`` / ``365_day`` and ``all_leap`` /
    ``366_day`` never / always have a 29 February, ``julian`` (and ``standard`` /
    ``gregorian`` before 1583) a leap year every fourth year, the others the
    Gregorian rule.
    """
    cal = str(calendar).lower()
    if cal == "360_day":
        return 30
    if month != 2:
        return _MONTH_DAYS[month - 1]
    if cal in ("noleap", "365_day"):
        return 28
    if cal in ("all_leap", "366_day"):
        return 29
    julian = cal == "julian" or (cal in ("standard", "gregorian") and year < 1583)
    leap = year % 4 == 0 if julian else (year % 4 == 0 and (year % 100 != 0 or year % 400 == 0))
    return 29 if leap else 28


def _day_key(text: str, calendar: str | None = None, source: str = "the input") -> int:
    """YYYYMMDD key of the day ``text`` (``YYYY-MM-DD``); the day must exist in ``calendar``,
    the one of ``source`` (None: any day 1-31, since model calendars differ)."""
    m = _DAY.match(text.strip())
    if not m:
        raise DateSpecError(f"date {text!r} is not YYYY-MM-DD")
    y, mo, d = map(int, m.groups())
    if not 1 <= mo <= 12:
        raise DateSpecError(f"date {text!r} is not a valid date: the month must lie in 1..12")
    if calendar is None and not 1 <= d <= 31:
        raise DateSpecError(f"date {text!r} is not a valid date: the day must lie in 1..31")
    if calendar is not None and not 1 <= d <= _days_in_month(y, mo, calendar):
        raise DateSpecError(f"date {text!r} does not exist in the {calendar!r} calendar of {source} "
                            f"({y:04d}-{mo:02d} has days 1..{_days_in_month(y, mo, calendar)})")
    return y * 10000 + mo * 100 + d


def _month_keys(text: str) -> tuple[int, int] | None:
    """Keys of the first and (at most) last day of the month ``text`` (``YYYY-MM``); None if it is no month."""
    m = _MONTH.match(text.strip())
    if not m:
        return None
    y, mo = map(int, m.groups())
    if not 1 <= mo <= 12:
        raise DateSpecError(f"date {text!r} has an invalid month")
    return y * 10000 + mo * 100 + 1, y * 10000 + mo * 100 + 31


def _range_end_key(text: str, last: bool, calendar: str | None, source: str) -> int:
    """Key of one end of a range: a day, or a month ``YYYY-MM`` (its first day as the start, its last as the end)."""
    month = _month_keys(text)
    if month is not None:
        return month[1] if last else month[0]
    if not _DAY.match(text.strip()):
        raise DateSpecError(f"date {text!r} is not YYYY-MM-DD or YYYY-MM")
    return _day_key(text, calendar, source)


def parse_date_spec(spec: Any, calendar: str | None = None,
                    source: str = "the input") -> tuple[int, int, str] | None:
    """Parse a date selection into an inclusive ``(lo, hi, label)`` of YYYYMMDD keys.

    Accepts ``None`` (no selection), ``"YYYY-MM-DD"``, ``"YYYY-MM"`` (that
    month), ``"START/END"`` or ``"START:END"``, or a two-element list ``[START, END]``;
    each end of a range is a day or a month (``2020-04:2020-06`` runs from 1 April to
    the end of June).
    With a CF ``calendar`` (the one of the input file ``source``), every day given
    must exist in it (``2020-02-30`` only in ``360_day``, ``2020-02-29`` not in
    ``noleap``); without, any day 1-31 passes.
    """
    if spec is None:
        return None
    if isinstance(spec, (_dt.date, _dt.datetime)):
        spec = spec.strftime("%Y-%m-%d")
    if isinstance(spec, (list, tuple)):
        if len(spec) != 2:
            raise DateSpecError(f"a date range must be [START, END], got {spec!r}")
        a, b = (s.strftime("%Y-%m-%d") if isinstance(s, _dt.date) else str(s) for s in spec)
        spec = f"{a}/{b}"
    if not isinstance(spec, str):
        raise DateSpecError(f"date must be YYYY-MM-DD, YYYY-MM or START/END, got {spec!r}")
    s = spec.strip()
    if "/" in s or ":" in s:
        a, b = s.split("/" if "/" in s else ":", 1)
        lo, hi = _range_end_key(a, False, calendar, source), _range_end_key(b, True, calendar, source)
        if lo > hi:
            raise DateSpecError(f"date range {spec!r} ends before it starts")
        return lo, hi, s
    month = _month_keys(s)
    if month is not None:
        return month[0], month[1], s
    k = _day_key(s, calendar, source)
    return k, k, s


def _calendar(time: xr.DataArray) -> str:
    """CF calendar of a decoded time coordinate: its encoding's, else a cftime value's own,
    else ``standard`` (numpy datetime64)."""
    cal = time.encoding.get("calendar")
    if cal:
        return str(cal)
    values = np.asarray(time.values).ravel()
    if values.dtype.kind == "O" and values.size:
        return str(getattr(values[0], "calendar", "standard") or "standard")
    return "standard"


def _time_keys(values: np.ndarray) -> np.ndarray:
    """YYYYMMDD integer keys (n,) of datetime64 or cftime values."""
    values = np.asarray(values).ravel()
    if values.dtype.kind == "M":
        d = values.astype("datetime64[D]")
        y = d.astype("datetime64[Y]").astype(int) + 1970
        mo = d.astype("datetime64[M]").astype(int) % 12 + 1
        day = (d - d.astype("datetime64[M]")).astype(int) + 1
        return (y * 10000 + mo * 100 + day).astype(np.int64)
    return np.array([t.year * 10000 + t.month * 100 + t.day for t in values], dtype=np.int64)


def _fmt_key(k: int) -> str:
    return f"{k // 10000:04d}-{k // 100 % 100:02d}-{k % 100:02d}"


def _time_name(ds: xr.Dataset, tdim: str) -> str:
    """The time coordinate on the dimension ``tdim``: ``valid_time`` or ``time``, else ``tdim`` itself."""
    return next((n for n in ("valid_time", "time") if n in ds.variables and ds[n].dims == (tdim,)), tdim)


def _fmt_time(value) -> str:
    """A numpy datetime64 or cftime value as ``YYYY-MM-DD HH:MM:SS``."""
    if isinstance(value, np.datetime64):
        return np.datetime_as_string(value, unit="s").replace("T", " ")
    return value.strftime("%Y-%m-%d %H:%M:%S") if hasattr(value, "strftime") else str(value)


def _steps_of_files(paths: Sequence[Path], tdim: str) -> list[str]:
    """``"<file> step <k>"`` for each step of the time dimension ``tdim`` that ``paths`` are
    concatenated along (read only to name the files in an error)."""
    steps: list[str] = []
    for p in paths:
        with xr.open_dataset(p, decode_times=False) as d:
            steps += [f"{p.name} step {k}" for k in range(d.sizes.get(tdim, 0))]
    return steps


def check_unique_times(ds: xr.Dataset, tdim: str, idx: np.ndarray, paths: Sequence[Path], source: str) -> None:
    """:class:`IngestError` when a time is selected more than once (``idx`` along ``tdim``): a file
    that repeats a step, or a glob of files holding the same day, would count it twice in the
    mean. The message names the repeated times and the file and step of each copy."""
    values = np.asarray(ds[_time_name(ds, tdim)].values)
    where: dict = {}
    for i in idx:
        where.setdefault(values[i], []).append(int(i))
    repeated = [(t, steps) for t, steps in where.items() if len(steps) > 1]
    if not repeated:
        return
    names = _steps_of_files(paths, tdim)
    said = "; ".join(f"{_fmt_time(t)} at {', '.join(names[k] for k in steps)}" for t, steps in repeated[:3])
    more = f"; and {len(repeated) - 3} more" if len(repeated) > 3 else ""
    raise IngestError(f"{source}: repeated time among the selected times: {said}{more}; each time must appear "
                      "once (a repeated step would count twice in the mean): remove the duplicate steps or files")


def _select_times(ds: xr.Dataset, tdim: str | None, spec, source: str) -> tuple[np.ndarray | None, str]:
    """Indices along ``tdim`` selected by ``spec`` and a label; None means no time axis."""
    if tdim is None:
        if spec is not None:
            raise DateSpecError(f"date {spec!r} requested but {source} has no time coordinate")
        return None, ""
    tname = _time_name(ds, tdim)
    keys = _time_keys(ds[tname].values)
    if len(keys) == 0:
        raise IngestError(f"{source}: time coordinate {tname!r} has length 0 (no time step to read)")
    parsed = parse_date_spec(spec, _calendar(ds[tname]), source)
    if parsed is None:
        return np.arange(len(keys)), f"{_fmt_key(keys.min())}..{_fmt_key(keys.max())}" if len(keys) > 1 else _fmt_key(keys[0])
    lo, hi, label = parsed
    idx = np.flatnonzero((keys >= lo) & (keys <= hi))
    if idx.size == 0 and lo == hi:
        bname = ds[tname].attrs.get("bounds")
        if bname and bname in ds.variables:
            b = ds[bname].values
            blo, bhi = _time_keys(b[:, 0]), _time_keys(b[:, 1])
            idx = np.flatnonzero((blo <= lo) & (lo < bhi))
    if idx.size == 0:
        avail = f"{_fmt_key(keys.min())} .. {_fmt_key(keys.max())}, {len(keys)} time(s)"
        raise DateSpecError(f"date {label} is not in {source} (available: {avail})")
    return idx, label


# --------------------------------------------------------------------------- reading

#: ``grid_mapping`` attributes that hold a whole CRS (a PROJ string or WKT), in order of preference.
_CRS_TEXT_KEYS = ("proj4text", "crs_wkt", "spatial_ref")

#: CRS of a projected file that carries no grid-mapping information at all (NSIDC polar stereographic).
DEFAULT_PROJECTED_CRS = "EPSG:3411"


def _grid_mapping_name(ds: xr.Dataset, var: str, source: str) -> str | None:
    """Name of the CF grid-mapping variable of ``var``; None when the file carries none.

    The variable's ``grid_mapping`` attribute, else the one variable of the file with a
    ``grid_mapping_name`` attribute. A ``grid_mapping`` that names no variable, or several
    candidate variables, is an :class:`IngestError`.
    """
    gm = ds[var].attrs.get("grid_mapping")
    if gm:
        if str(gm) not in ds.variables:
            raise IngestError(f"{source}: variable {var!r}: attribute 'grid_mapping' = {gm!r} names no "
                              "variable of the file (its CRS is unknown)")
        return str(gm)
    found = [str(n) for n, v in ds.variables.items() if v.attrs.get("grid_mapping_name")]
    if len(found) > 1:
        raise IngestError(f"{source}: variable {var!r} has no 'grid_mapping' attribute and the file has "
                          f"several grid-mapping variables {found}: set 'grid_mapping' to say which one applies")
    return found[0] if found else None


def _crs_from_attrs(attrs: dict):
    """The CRS that grid-mapping attributes define, and why the other encodings failed.

    Tried in order: ``proj4text``, ``crs_wkt``, ``spatial_ref``, an EPSG code in ``srid``,
    then the CF parameters (``grid_mapping_name`` etc., :meth:`pyproj.CRS.from_cf`).
    Returns ``(crs or None, [reasons])``.
    """
    import pyproj

    tries = [(k, pyproj.CRS.from_user_input, attrs[k]) for k in _CRS_TEXT_KEYS if attrs.get(k)]
    m = re.search(r"EPSG::?(\d+)", str(attrs.get("srid", "")))
    if m:
        tries.append(("srid", pyproj.CRS.from_epsg, int(m.group(1))))
    if attrs.get("grid_mapping_name"):
        tries.append(("CF grid_mapping_name parameters", pyproj.CRS.from_cf, attrs))
    reasons = []
    for key, make, arg in tries:
        try:
            return make(arg), reasons
        except (pyproj.exceptions.CRSError, KeyError, ValueError, TypeError) as exc:
            reasons.append(f"{key}: {type(exc).__name__}: {exc}")
    return None, reasons


def _grid_crs(ds: xr.Dataset, var: str, source: str):
    """pyproj CRS of a projected variable from its CF grid mapping.

    EPSG:3411 (:data:`DEFAULT_PROJECTED_CRS`) only when the file carries no grid-mapping
    information at all; a grid-mapping variable that defines no usable CRS is an
    :class:`IngestError` naming the file and that variable.
    """
    import pyproj

    gm = _grid_mapping_name(ds, var, source)
    if gm is None:
        return pyproj.CRS.from_user_input(DEFAULT_PROJECTED_CRS)
    crs, reasons = _crs_from_attrs(dict(ds[gm].attrs))
    if crs is None:
        why = "; ".join(r[:200] for r in reasons) or (
            "it has none of 'proj4text', 'crs_wkt', 'spatial_ref', 'srid' (EPSG) or 'grid_mapping_name'")
        raise IngestError(f"{source}: grid_mapping variable {gm!r} of {var!r} does not define a CRS ({why}); "
                          "the cells cannot be placed")
    return crs


def _metres(v: xr.DataArray) -> np.ndarray:
    units = str(v.attrs.get("units", "m")).lower()
    f = 1000.0 if units in ("km", "kilometers", "kilometres") else 1.0
    return np.asarray(v.values, dtype=float) * f


def _drop_extra_dims(frac: xr.DataArray, code: xr.DataArray, keep: set) -> tuple[xr.DataArray, xr.DataArray]:
    """Collapse ERA5 ``expver`` (first valid value wins) and size-1 ``number``-like dims."""
    for dim in [d for d in frac.dims if d not in keep]:
        n = frac.sizes[dim]
        if dim == "expver" and n > 1:
            f0, c0 = frac.isel({dim: 0}), code.isel({dim: 0})
            for i in range(1, n):
                fi, ci = frac.isel({dim: i}), code.isel({dim: i})
                take = f0.isnull() & fi.notnull()
                f0, c0 = xr.where(take, fi, f0), xr.where(take, ci, c0)
            frac, code = f0, c0
        elif n == 1:
            frac, code = frac.isel({dim: 0}, drop=True), code.isel({dim: 0}, drop=True)
        else:
            raise IngestError(f"dimension {dim!r} has {n} entries; select one (e.g. one ensemble member) first")
    return frac, code


def read_sea_ice(
    input: str | os.PathLike | Sequence,
    variable: str | None = None,
    date: Any = None,
    *,
    layout: str | None = None,
    data_dir: str | os.PathLike | None = None,
    chunks: dict | None = None,
    region: Sequence[float] | None = None,
) -> xr.Dataset:
    """Read and normalise a sea-ice concentration field (see the module docstring).

    ``input`` is a path, glob or list; ``variable`` and ``layout`` are
    auto-detected when None; ``date`` is a day, a month or a range (mean).
    A file with several times and no ``date`` is averaged over all of them
    (recorded in ``time_reduction``). ``region`` (lat_min, lat_max, lon_min, lon_max),
    when given, must hold at least one valid cell. Implausible files (units against
    the value range, latitude outside [-90, 90] or swapped with longitude, a zero
    scale factor, an empty time axis, a time step selected twice, :func:`check_unique_times`)
    raise :class:`IngestError` too, as do a
    ``layout`` the file does not fit (:func:`check_layout`), a projected grid whose
    grid mapping defines no CRS, and files of a multi-file input that lack the
    variable or lie on other coordinates (:func:`check_files_agree`).
    """
    paths = resolve_inputs(input, data_dir)
    source = paths[0].name if len(paths) == 1 else f"{len(paths)} files ({paths[0].name} ..)"
    if len(paths) > 1:
        variable = check_files_agree(paths, variable)
    ds = open_inputs(paths, chunks)
    try:
        lay = layout or detect_layout(ds)
        var = select_variable(ds, variable)
        ydim, xdim = check_layout(ds, lay, var, source)
        raw = ds[var]
        tdim = _time_dim(ds) if _time_dim(ds) in raw.dims else None
        idx, label = _select_times(ds, tdim, date, source)
        if idx is not None:
            check_unique_times(ds, tdim, idx, paths, source)
            raw = raw.isel({tdim: idx})
        land_code = MASK_MEANINGS.index("land")
        fill_code = land_code if lay in ("era5", "cmip6") else MASK_MEANINGS.index("missing")
        stats: dict = {}
        frac, code = decode_concentration(raw, nan_code=land_code, fill_code=fill_code, stats=stats)
        out_coords: dict = {}
        attrs: dict = {}
        if lay == "nsidc":
            xn, yn = _xy_names(ds)
            crs = _grid_crs(ds, var, source)
            import pyproj

            x, y = _metres(ds[xn]), _metres(ds[yn])
            inv = pyproj.Transformer.from_crs(crs, "EPSG:4326", always_xy=True)
            xx, yy = np.meshgrid(x, y)
            lon, lat = inv.transform(xx, yy)
            out_coords = {"x": ("x", x, {"units": "m", "standard_name": "projection_x_coordinate"}),
                          "y": ("y", y, {"units": "m", "standard_name": "projection_y_coordinate"})}
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)
                attrs["crs"] = crs.to_proj4()
            valid_ll = np.ones(lat.shape, bool)
        else:
            latn, lonn = _lat_lon_names(ds)
            _check_coordinates(ds, latn, lonn, source)
            if lay == "era5":
                lon, lat = np.meshgrid(np.asarray(ds[lonn].values, float), np.asarray(ds[latn].values, float))
            else:
                lat = np.asarray(ds[latn].values, float)
                lon = np.asarray(ds[lonn].values, float)
            valid_ll = np.isfinite(lat) & np.isfinite(lon) & (np.abs(lat) <= 90) & (np.abs(lon) <= 720)
            lat = np.where(valid_ll, lat, np.nan)
            lon = np.where(valid_ll, lon, np.nan)
            attrs["crs"] = "EPSG:4326"
        lon = (np.asarray(lon) + 180.0) % 360.0 - 180.0
        frac, code = _drop_extra_dims(frac, code, {ydim, xdim} | ({tdim} if idx is not None else set()))
        if idx is not None and len(idx) > 1:
            mean = frac.mean(tdim, skipna=True)
            code = xr.where(mean.notnull(), np.int8(0), code.max(tdim)).astype(np.int8)
            frac = mean.astype(np.float32)
            reduction = f"mean over {len(idx)} times"
        else:
            if idx is not None:
                frac, code = frac.isel({tdim: 0}, drop=True), code.isel({tdim: 0}, drop=True)
            reduction = "single time" if idx is not None else "no time axis"
        if date is None and idx is not None and len(idx) > 1:
            reduction += " (no date given: all times in the input)"
        frac = frac.transpose(ydim, xdim)
        code = code.transpose(ydim, xdim)
        import dask

        with dask.config.set(scheduler="threads", num_workers=2):
            lazy = {k: v.data for k, v in stats.items() if isinstance(v, xr.DataArray)}
            fv, cv, got = dask.compute(frac.data, code.data, lazy)
        stats.update({k: np.asarray(v).item() for k, v in got.items()})
        check_plausible(stats, var, source)
        fv, cv = np.asarray(fv, np.float32), np.asarray(cv, np.int8)
        cv = np.where(valid_ll, cv, np.int8(MASK_MEANINGS.index("missing")))
        fv = np.where(cv == 0, fv, np.nan).astype(np.float32)
        if not np.any(cv == 0):
            raise IngestError(f"every cell of {var!r} in {source} is masked for date {label or 'n/a'}")
        if region is not None:
            check_region(np.asarray(lat, float), (np.asarray(lon, float) + 180.0) % 360.0 - 180.0, cv == 0,
                         region, source)
        n_times = int(len(idx)) if idx is not None else 0
    finally:
        ds.close()
    out = xr.Dataset(
        {
            "sic": (("y", "x"), fv, {"units": "1", "long_name": "sea-ice concentration",
                                     "standard_name": "sea_ice_area_fraction"}),
            "mask": (("y", "x"), cv, {"long_name": "reason a cell is masked",
                                      "flag_values": np.arange(len(MASK_MEANINGS), dtype=np.int8),
                                      "flag_meanings": " ".join(MASK_MEANINGS)}),
        },
        coords={
            "lat": (("y", "x"), np.asarray(lat, float), {"units": "degrees_north", "standard_name": "latitude"}),
            "lon": (("y", "x"), np.asarray(lon, float), {"units": "degrees_east", "standard_name": "longitude"}),
            **out_coords,
        },
        attrs={
            "layout": lay, "variable": var, "source": ", ".join(p.name for p in paths),
            "date": label, "n_times": n_times, "time_reduction": reduction, **attrs,
        },
    )
    return out


# --------------------------------------------------------------------------- writing

def write_field(ds: xr.Dataset, out: str | os.PathLike) -> None:
    """Write a normalised field to netCDF atomically (compressed, float32 NaN fill)."""
    from ..core.io import write_netcdf

    write_netcdf(ds, out, {"sic": {"zlib": True, "_FillValue": np.float32(np.nan)}, "mask": {"zlib": True}})


def open_field(path: str | os.PathLike) -> xr.Dataset:
    """Load a normalised field written by :func:`write_field` into memory."""
    p = Path(path)
    if not p.is_file():
        raise IngestError(f"normalised field not found: {p}")
    with xr.open_dataset(p) as ds:
        return ds.load()


def ingest_file(
    input: str | os.PathLike | Sequence,
    variable: str | None = None,
    date: Any = None,
    out: str | os.PathLike | None = None,
    *,
    layout: str | None = None,
    data_dir: str | os.PathLike | None = None,
    region: Sequence[float] | None = None,
) -> xr.Dataset:
    """Read ``input`` with :func:`read_sea_ice` and, when ``out`` is given, write it."""
    ds = read_sea_ice(input, variable, date, layout=layout,
                      data_dir=resolve_data_dir(data_dir), region=region)
    if out is not None:
        write_field(ds, out)
    return ds


def ingest_command(input, variable=None, date=None, out=None) -> None:
    """CLI entry: ``python -m pipeline ingest --input PATH [--variable V] [--date D] --out OUT.nc``.

    Prints a one-line summary; raises :class:`IngestError` on bad input.
    """
    if out is None:
        raise IngestError("--out is required")
    try:
        ds = ingest_file(input, variable, date, out)
    except DateSpecError as exc:                  # name the option the value came from
        raise DateSpecError(f"--date {date!r}: {exc}") from None
    valid = int((ds["mask"].values == 0).sum())
    print(
        f"ingest: {ds.attrs['source']} [{ds.attrs['layout']}:{ds.attrs['variable']}] date {ds.attrs['date']} "
        f"({ds.attrs['time_reduction']}) -> {out}: {ds.sizes['y']}x{ds.sizes['x']} cells, {valid} valid, "
        f"mean {float(np.nanmean(ds['sic'].values)):.3f}"
    )
