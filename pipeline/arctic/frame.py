"""The Arctic planning frame: a projected CRS, a scale (metres per planning unit), the
domain rectangle and the planning grid; converts lon/lat <-> planning units (pure)."""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import shapely

from .params import ArcticError, FrameParams

__all__ = ["PlanningFrame", "build_frame", "grid_dataset"]


@dataclass(frozen=True)
class PlanningFrame:
    """Planning coordinates: ``crs`` (pyproj input string), ``scale`` m/unit, domain rectangle.

    ``rect`` is (xmin, ymin, xmax, ymax) in planning units, snapped outward to
    multiples of ``grid_spacing``; ``bbox`` is the lat/lon region
    (lat_min, lat_max, lon_min, lon_max) the rectangle covers.
    """

    crs: str
    scale: float
    rect: tuple
    grid_spacing: float
    bbox: tuple

    def _tf(self, inverse: bool):
        import pyproj

        if inverse:
            return pyproj.Transformer.from_crs(self.crs, "EPSG:4326", always_xy=True)
        return pyproj.Transformer.from_crs("EPSG:4326", self.crs, always_xy=True)

    def to_plan(self, lon, lat) -> tuple[np.ndarray, np.ndarray]:
        """Degrees (n,) -> planning units (n,)."""
        x, y = self._tf(False).transform(np.asarray(lon, float), np.asarray(lat, float))
        return np.asarray(x) / self.scale, np.asarray(y) / self.scale

    def to_lonlat(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """Planning units (n,) -> (lon, lat) degrees (n,)."""
        lon, lat = self._tf(True).transform(np.asarray(x, float) * self.scale, np.asarray(y, float) * self.scale)
        return np.asarray(lon), np.asarray(lat)

    def proj4(self) -> str:
        """The planning CRS as a proj string (what the scenario stores)."""
        import pyproj

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            return pyproj.CRS.from_user_input(self.crs).to_proj4()

    def grid(self) -> tuple[np.ndarray, np.ndarray]:
        """Cell-centre coordinates ``(xs (nx,), ys (ny,))`` of the planning grid."""
        h = self.grid_spacing
        x0, y0, x1, y1 = self.rect
        nx, ny = int(round((x1 - x0) / h)), int(round((y1 - y0) / h))
        return x0 + h * (np.arange(nx) + 0.5), y0 + h * (np.arange(ny) + 0.5)

    def region_polygon(self, n: int = 200) -> shapely.Polygon:
        """The lat/lon region boundary, densified with ``n`` points a side, in planning units."""
        s, nn, w, e = self.bbox
        lon = np.concatenate([np.linspace(w, e, n), np.full(n, e), np.linspace(e, w, n), np.full(n, w)])
        lat = np.concatenate([np.full(n, s), np.linspace(s, nn, n), np.full(n, nn), np.linspace(nn, s, n)])
        x, y = self.to_plan(lon, lat)
        return shapely.make_valid(shapely.Polygon(np.column_stack([x, y])))

    def lonlat_window(self, margin: float = 1.0) -> tuple[float, float, float, float]:
        """(W, S, E, N) degrees covering the rectangle, with ``margin`` degrees."""
        x0, y0, x1, y1 = self.rect
        gx, gy = np.meshgrid(np.linspace(x0, x1, 60), np.linspace(y0, y1, 60))
        lon, lat = self.to_lonlat(gx.ravel(), gy.ravel())
        if np.ptp(lon) > 300:
            raise ArcticError("the planning rectangle straddles the antimeridian or the pole; not supported")
        return (float(lon.min() - margin), float(max(lat.min() - margin, -89.9)),
                float(lon.max() + margin), float(min(lat.max() + margin, 89.9)))

    def as_dict(self) -> dict:
        return {"crs": self.crs, "proj4": self.proj4(), "scale": float(self.scale),
                "rect": [float(v) for v in self.rect], "grid_spacing": float(self.grid_spacing),
                "bbox": {"lat_min": self.bbox[0], "lat_max": self.bbox[1],
                         "lon_min": self.bbox[2], "lon_max": self.bbox[3]}}

    @classmethod
    def from_dict(cls, d: dict) -> "PlanningFrame":
        b = d["bbox"]
        return cls(d["crs"], float(d["scale"]), tuple(d["rect"]), float(d["grid_spacing"]),
                   (b["lat_min"], b["lat_max"], b["lon_min"], b["lon_max"]))


#: Largest planning grid (cells) a frame may have: a field of floats is 8 bytes a cell and the
#: truth, GP and report stages hold several (the default frame has about 8,000).
MAX_GRID_CELLS = 1_000_000


#: Largest deviation of the CRS's scale from 1 over the region: planning distances (budgets,
#: route lengths in km) are projected metres, so a CRS that stretches them misstates every
#: length (Web Mercator is off by a factor of 3 to 6 at 67-80 N; EPSG:3413 by 2.3%).
MAX_SCALE_DISTORTION = 0.1


def _check_scale_distortion(crs, fp: FrameParams) -> None:
    """:class:`~pipeline.arctic.params.ArcticError` when the projection's meridional or parallel scale over the region (a
    5 x 5 lat/lon grid) deviates from 1 by more than :data:`MAX_SCALE_DISTORTION`."""
    import pyproj

    lat, lon = np.meshgrid(np.linspace(fp.lat_min, fp.lat_max, 5), np.linspace(fp.lon_min, fp.lon_max, 5))
    f = pyproj.Proj(crs).get_factors(lon.ravel(), lat.ravel())
    dev = float(np.nanmax(np.abs(np.concatenate([f.meridional_scale, f.parallel_scale]) - 1.0)))
    if not dev <= MAX_SCALE_DISTORTION:
        raise ArcticError(f"arctic.frame.crs {fp.crs!r} stretches distances by up to {100 * dev:.0f}% over the "
                          f"region, so budgets and route lengths in km would be wrong; the rule is a scale within "
                          f"{100 * MAX_SCALE_DISTORTION:.0f}% of true (e.g. polar stereographic EPSG:3413 or "
                          f"Lambert azimuthal equal-area EPSG:3573)")


def build_frame(fp: FrameParams) -> PlanningFrame:
    """Planning frame from ``arctic.frame`` params (validated).

    The rectangle is the bounding box, in the planning CRS, of the densified
    lat/lon region boundary, snapped outward to the grid spacing.
    """
    import pyproj

    s, n, w, e = fp.lat_min, fp.lat_max, fp.lon_min, fp.lon_max
    scale, h = fp.scale, fp.grid_spacing
    try:
        crs = pyproj.CRS.from_user_input(fp.crs)
    except pyproj.exceptions.CRSError as exc:
        raise ArcticError(f"arctic.frame.crs {fp.crs!r} is not a CRS: {exc}") from None
    if not crs.is_projected:
        raise ArcticError(f"arctic.frame.crs {fp.crs!r} must be a projected (metric) CRS")
    _check_scale_distortion(crs, fp)
    tmp = PlanningFrame(fp.crs, scale, (0, 0, 1, 1), h, (s, n, w, e))
    poly = tmp.region_polygon()
    x0, y0, x1, y1 = poly.bounds
    rect = (np.floor(x0 / h) * h, np.floor(y0 / h) * h, np.ceil(x1 / h) * h, np.ceil(y1 / h) * h)
    cells = round((rect[2] - rect[0]) / h) * round((rect[3] - rect[1]) / h)
    if cells > MAX_GRID_CELLS:
        raise ArcticError(f"arctic.frame.grid_spacing {h:g} gives a planning grid of {cells:,} cells over the "
                          f"region; the rule is at most {MAX_GRID_CELLS:,} (every field and stage holds the grid "
                          f"in memory): a larger spacing or a smaller region")
    return PlanningFrame(fp.crs, scale, tuple(float(v) for v in rect), h, (s, n, w, e))


def grid_dataset(frame: PlanningFrame, xs: np.ndarray, ys: np.ndarray, data: dict, attrs: dict):
    """An :class:`xarray.Dataset` of fields on the planning grid ``xs`` (nx,), ``ys`` (ny,).

    ``data`` maps a variable name to ``(values (ny, nx), attributes)``. Coordinates:
    ``x``, ``y`` (planning units) and the cell centres' ``lat``, ``lon`` (degrees,
    (ny, nx)); dataset attributes: the planning CRS (``crs``, proj string), ``scale``
    (m per planning unit) and ``attrs``.
    """
    import xarray as xr

    gx, gy = np.meshgrid(xs, ys)
    lon, lat = frame.to_lonlat(gx.ravel(), gy.ravel())
    return xr.Dataset(
        {k: (("y", "x"), v, a) for k, (v, a) in data.items()},
        coords={"x": ("x", xs, {"units": f"planning units ({frame.scale:g} m)"}),
                "y": ("y", ys, {"units": f"planning units ({frame.scale:g} m)"}),
                "lat": (("y", "x"), lat.reshape(gx.shape), {"units": "degrees_north"}),
                "lon": (("y", "x"), lon.reshape(gx.shape), {"units": "degrees_east"})},
        attrs={"crs": frame.proj4(), "scale": frame.scale, **attrs},
    )
