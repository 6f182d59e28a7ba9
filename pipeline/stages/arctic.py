"""DVC stages of the Arctic chain: ingest -> frame -> obstacles -> roadmap -> truth -> GP ->
importance -> scenario. Each ``run_<stage>(params)`` reads its files, calls the pure
``build_<stage>`` of :mod:`pipeline.arctic` and writes its outputs atomically.

Files (``out_dir`` = ``data/processed/arctic`` by default):

=====================  ============================================================
``seaice.nc``          normalised sea-ice field on the source grid (ingest)
``frame.json``         CRS, scale, domain rectangle, planning grid, region
``obstacles.json``     convex pieces (planning units) + decomposition report
``obstacles.geojson``  the same pieces in lon/lat
``roadmap.json``       roadmap vertices / edges (start = 0, goal = 1)
``truth.nc``           truth sea-ice field on the planning grid (NaN on land)
``importance.nc``      importance field I and its density over free space
``test_points.json``   m test points drawn from the density
``scenario.yaml``      the Arctic scenario (:mod:`pipeline.core.scenario` schema)
``metrics/*.json``     ``obstacles.json``, ``roadmap.json``, ``gp.json`` (in ``metrics_dir``)
=====================  ============================================================
"""
from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
import shapely

from ..arctic import coastline as _obs
from ..arctic import ingest as _ingest
from ..arctic.assembly import build_scenario
from ..arctic.coastline import build_obstacles
from ..arctic.fields import build_gp_fit, build_importance, build_truth, draw_test_points
from ..arctic.frame import PlanningFrame, build_frame, grid_dataset
from ..arctic.params import ArcticError, ArcticParams
from ..arctic.roadmap import build_arctic_roadmap, land_union, reachable_water
from ..core.io import read_json, write_json, write_netcdf
from ..core.paths import project_path as _path
from .params import Params, data_dir

__all__ = ["output_path", "metrics_path", "load_frame", "load_pieces", "run_era5", "run_ingest", "run_frame", "run_obstacles", "run_roadmap", "run_truth", "run_gp",
           "run_importance", "run_scenario", "run_all"]


def output_path(ap: ArcticParams, name: str) -> Path:
    """The Arctic output file ``name`` (e.g. ``"frame.json"``): ``<arctic.out_dir>/name``."""
    return _path(ap.out_dir) / name


def metrics_path(ap: ArcticParams, name: str) -> Path:
    """The Arctic metrics file ``name`` (e.g. ``"gp.json"``): ``<arctic.metrics_dir>/name``."""
    return _path(ap.metrics_dir) / name


def load_frame(ap: ArcticParams) -> PlanningFrame:
    """The planning frame of the frame stage (``frame.json``); :class:`~pipeline.arctic.params.ArcticError` when missing."""
    p = output_path(ap, "frame.json")
    if not p.is_file():
        raise ArcticError(f"{p} not found; run the arctic frame stage first")
    return PlanningFrame.from_dict(read_json(p))


def load_pieces(ap: ArcticParams) -> list[np.ndarray]:
    """The convex land pieces of the obstacles stage (``obstacles.json``), each a (k, 2)
    vertex array in planning units; :class:`~pipeline.arctic.params.ArcticError` when missing."""
    p = output_path(ap, "obstacles.json")
    if not p.is_file():
        raise ArcticError(f"{p} not found; run the arctic obstacles stage first")
    return [np.asarray(v, float) for v in read_json(p)["pieces"]]


def _ingest_spec(ap: ArcticParams) -> dict:
    ip = ap.ingest
    src = ip.source
    if src == "preset":
        spec = dict(_ingest.PRESETS[ip.preset])
        for k in ("input", "variable", "date"):
            if getattr(ip, k) is not None:
                spec[k] = getattr(ip, k)
    elif src == "file":
        spec = {"input": ip.input, "variable": ip.variable, "date": ip.date}
    elif src == "era5":
        ep = ap.era5
        spec = {"input": str(_path(ep.download_dir) / "era5_siconc_*.nc"),
                "variable": ip.variable or "siconc", "date": ip.date or list(ep.dates)}
    spec["layout"] = ip.layout
    return spec


def run_era5(params: Params) -> None:
    """Stage era5: the CDS requests for the frame's region, downloaded when selected.

    Always writes ``<download_dir>/requests.json`` (the requests that ERA5 input
    needs, and whether they were retrieved), so the stage has an output whatever
    the source; downloads with cdsapi only when ``ingest.source`` is ``era5``
    (a clear error without credentials).
    """
    from ..arctic import era5

    ap = params.arctic
    f = ap.frame
    ep = ap.era5
    reqs = era5.build_requests(ep.dates, era5.era5_area(f.lat_min, f.lat_max, f.lon_min, f.lon_max),
                               dataset=ep.dataset, times=ep.times)
    selected = ap.ingest.source == "era5"
    paths = era5.download(reqs, _path(ep.download_dir)) if selected else []
    write_json(_path(ep.download_dir) / "requests.json", {
        "selected": selected, "requests": [{"dataset": d, "request": r, "file": n} for d, r, n in reqs],
        "downloaded": [p.name for p in paths]})
    if selected:
        print(f"era5: {len(paths)} file(s) in {_path(ep.download_dir)}")
    else:
        print(f"era5: arctic.ingest.source is not 'era5'; wrote {len(reqs)} request(s), downloaded nothing")


def run_ingest(params: Params) -> None:
    """Stage ingest: normalised sea-ice field -> ``<out_dir>/seaice.nc``."""
    ap = params.arctic
    spec = _ingest_spec(ap)
    out = output_path(ap, "seaice.nc")
    ds = _ingest.ingest_file(spec["input"], spec["variable"], spec["date"], out,
                             layout=spec["layout"], data_dir=data_dir(params))
    print(f"ingest: {ds.attrs['source']} {ds.attrs['variable']} {ds.attrs['date']} -> {out}")


def run_frame(params: Params) -> None:
    """Stage frame: planning CRS, scale and domain rectangle -> ``frame.json``."""
    ap = params.arctic
    frame = build_frame(ap.frame)
    write_json(output_path(ap, "frame.json"), frame.as_dict())
    print(f"frame: {frame.crs} scale {frame.scale:g}, rect {np.round(frame.rect, 3).tolist()}")


def _cartopy_dir(params) -> Path:
    c = params.arctic.obstacles.cartopy_dir
    return _path(c) if c else data_dir(params) / "cartopy"


def run_obstacles(params: Params) -> None:
    """Stage obstacles: convex land pieces -> ``obstacles.json``, ``obstacles.geojson``, metrics."""
    ap = params.arctic
    frame = load_frame(ap)
    op = ap.obstacles
    try:
        land = _obs.load_natural_earth_land(_cartopy_dir(params), op.resolution)
        pieces, report, geojson = build_obstacles(frame, land, op)
    except _obs.ObstacleError as exc:
        raise ArcticError(str(exc)) from None
    write_json(output_path(ap, "obstacles.json"), {"pieces": [p.tolist() for p in pieces], "report": report})
    write_json(output_path(ap, "obstacles.geojson"), geojson)
    write_json(output_path(ap, "land.geojson"), _true_land_geojson(frame, land, op))
    write_json(metrics_path(ap, "obstacles.json"), report)
    print(f"obstacles: {report['piece_count']} convex pieces (paper: 90) in {report['seconds']} s")


def _true_land_geojson(frame, land, op) -> dict:
    """The unsimplified Natural Earth land in planning units (the verifier's coastline check)."""
    import shapely

    true_land = _obs.project_land(land, frame.to_plan, frame.rect, frame.lonlat_window())
    return {"type": "FeatureCollection", "features": [{
        "type": "Feature", "geometry": shapely.geometry.mapping(true_land),
        "properties": {"source": f"Natural Earth {op.resolution} land", "units": "planning",
                       "crs": frame.crs, "scale": frame.scale}}]}


def run_roadmap(params: Params) -> None:
    """Stage roadmap: graph over the water -> ``roadmap.json``, ``metrics/roadmap.json``."""
    ap = params.arctic
    frame = load_frame(ap)
    pieces = load_pieces(ap)
    true_land = None
    try:
        land = _obs.load_natural_earth_land(_cartopy_dir(params), ap.obstacles.resolution)
        true_land = _obs.project_land(land, frame.to_plan, frame.rect, frame.lonlat_window())
    except _obs.ObstacleError:
        pass
    rm, metrics = build_arctic_roadmap(frame, pieces, ap.roadmap, ap.seed, true_land)
    write_json(output_path(ap, "roadmap.json"), {"vertices": rm.vertices.tolist(), "edges": rm.edges.tolist(),
                                          "start_index": 0, "goal_index": 1, "info": rm.info})
    write_json(metrics_path(ap, "roadmap.json"), metrics)
    print(f"roadmap: {metrics['n_vertices']} vertices, {metrics['n_edges']} edges, "
          f"shortest start-goal path {metrics['shortest_path_length']:.3f} units")


def _reachable(ap: ArcticParams, frame: PlanningFrame, pieces) -> Any:
    rmp = output_path(ap, "roadmap.json")
    if not rmp.is_file():
        raise ArcticError(f"{rmp} not found; run the arctic roadmap stage first")
    v = np.asarray(read_json(rmp)["vertices"], float)
    return reachable_water(frame, land_union(pieces), v[0], v[1])


def run_truth(params: Params) -> None:
    """Stage truth: the sea-ice field on the planning grid -> ``truth.nc``."""
    ap = params.arctic
    frame, pieces = load_frame(ap), load_pieces(ap)
    field = _ingest.open_field(output_path(ap, "seaice.nc"))
    t = build_truth(field, frame, pieces, _reachable(ap, frame, pieces))
    ds = grid_dataset(frame, t["xs"], t["ys"], {
        "sic": (t["sic"].astype(np.float32), {"units": "1", "long_name": "sea-ice concentration (truth)"}),
        "water": (t["water"].astype(np.int8), {"long_name": "1 where the cell centre is outside the land pieces"}),
        "reachable": (t["reachable"].astype(np.int8), {"long_name": "1 where in water connected to the start"}),
    }, {"source": field.attrs.get("source", ""), "variable": field.attrs.get("variable", ""),
        "date": field.attrs.get("date", ""), **{k: v for k, v in t["info"].items()}})
    write_netcdf(ds, output_path(ap, "truth.nc"))
    print(f"truth: {t['sic'].shape[1]}x{t['sic'].shape[0]} grid, {t['info']['n_water_cells']} water cells, "
          f"mean {t['info']['mean']:.3f}")


def run_gp(params: Params) -> None:
    """Stage gp: fit l, s2, noise by marginal likelihood -> ``metrics/gp.json``."""
    ap = params.arctic
    frame, pieces = load_frame(ap), load_pieces(ap)
    field = _ingest.open_field(output_path(ap, "seaice.nc"))
    g = ap.gp
    res = build_gp_fit(field, frame, pieces, g.n_points, g.n_restarts, ap.seed)
    res["source"] = field.attrs.get("source", "")
    res["date"] = field.attrs.get("date", "")
    write_json(metrics_path(ap, "gp.json"), res)
    print(f"gp: l={res['lengthscale']:.3f} ({res['lengthscale_km']:.0f} km), s2={res['variance']:.4f}, "
          f"noise={res['noise_variance']:.2e} on {res['n_points']} cells in {res['fit_seconds']} s "
          f"(paper: l~1.8, s2~0.1, noise~0.01)")


def run_importance(params: Params) -> None:
    """Stage importance: I and its density -> ``importance.nc``; test points -> ``test_points.json``."""
    import xarray as xr

    ap = params.arctic
    frame, pieces = load_frame(ap), load_pieces(ap)
    reach = _reachable(ap, frame, pieces)
    ip = ap.importance
    xs, ys = frame.grid()
    gx, gy = np.meshgrid(xs, ys)
    free = shapely.contains_xy(reach, gx, gy)
    raster = None
    if ip.raster:
        rp = _path(ip.raster) if Path(ip.raster).is_absolute() or _path(ip.raster).is_file() \
            else data_dir(params) / ip.raster
        if not rp.is_file():
            raise ArcticError(f"importance raster not found: {ip.raster}")
        with xr.open_dataset(rp) as r:
            raster = r.load()
    res = build_importance(frame, free, ip, raster)
    m = ip.n_test_points
    pts = draw_test_points(res["density"], xs, ys, frame.grid_spacing, reach, m, ap.seed)
    ds = grid_dataset(frame, xs, ys, {
        "importance": (res["importance"].astype(np.float32), {"long_name": "importance I (relative)"}),
        "density": (res["density"].astype(np.float32), {"long_name": "I normalised over free space",
                                                         "units": "1 / planning unit^2"}),
    }, {"importance_source": res["source"]})
    write_netcdf(ds, output_path(ap, "importance.nc"))
    lon, lat = frame.to_lonlat(pts[:, 0], pts[:, 1])
    write_json(output_path(ap, "test_points.json"), {"points": pts.tolist(),
                                              "latlon": np.column_stack([lat, lon]).tolist(), "seed": ap.seed})
    print(f"importance: {res['source']}, {m} test points in free space")


def run_scenario(params: Params) -> None:
    """Stage scenario: assemble ``scenario.yaml`` from the previous stages' files."""
    from ..core.scenario import save_scenario

    ap = params.arctic
    frame, pieces = load_frame(ap), load_pieces(ap)
    paths = {k: output_path(ap, f) for k, f in (("roadmap", "roadmap.json"), ("test_points", "test_points.json"))}
    paths["gp"] = metrics_path(ap, "gp.json")
    for k, p in paths.items():
        if not p.is_file():
            raise ArcticError(f"{p} not found; run the arctic {k} stage first")
    rm, gp, tp = read_json(paths["roadmap"]), read_json(paths["gp"]), read_json(paths["test_points"])
    rel = lambda name: str(Path(ap.out_dir) / name)
    meta = {
        "truth_field": rel("truth.nc"), "importance_field": rel("importance.nc"),
        "obstacles_geojson": rel("obstacles.geojson"), "land_geojson": rel("land.geojson"),
        "land_geojson_units": "planning", "field_source": gp.get("source", ""),
        "field_date": gp.get("date", ""), "gp_prior_mean": float(gp["field_mean"]),
        "region": {k: getattr(ap.frame, k) for k in ("lat_min", "lat_max", "lon_min", "lon_max")},
        "crs_input": frame.crs, "start_latlon": list(ap.roadmap.start),
        "goal_latlon": list(ap.roadmap.goal), "paper_piece_count": 90,
    }
    sc = build_scenario(frame, pieces, rm, gp, np.asarray(tp["points"], float), ap.scenario, meta)
    save_scenario(sc, output_path(ap, "scenario.yaml"))
    print(f"scenario: {output_path(ap, 'scenario.yaml')} ({len(sc.obstacles)} obstacles, "
          f"{len(sc.graph.vertices)} vertices, budget {sc.budget:.3f})")


STAGES = ("ingest", "frame", "obstacles", "roadmap", "truth", "gp", "importance", "scenario")


def run_all(params: Params) -> dict:
    """Run every stage in order (ERA5 download first when selected); returns seconds per stage."""
    times = {}
    fns = {"era5": run_era5, **{s: globals()[f"run_{s}"] for s in STAGES}}
    order = (("era5",) if params.arctic.ingest.source == "era5" else ()) + STAGES
    for s in order:
        t0 = time.perf_counter()
        fns[s](params)
        times[s] = round(time.perf_counter() - t0, 2)
    return times
