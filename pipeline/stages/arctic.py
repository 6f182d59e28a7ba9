"""DVC stages of the Arctic chain.

Shared by every ice case: frame -> obstacles -> roadmap -> importance (the land,
the roadmap, the importance field, the test points and the objective's
quadrature nodes do not depend on the ice). Per case of ``arctic.cases`` (DVC
``foreach``; the stage name carries the case, ``arctic_gp@april``): ingest ->
truth -> gp -> scenario, one scenario per setting of ``arctic.settings``. Each
``run_<stage>(params[, case])`` reads its files, calls the pure ``build_<stage>``
of :mod:`pipeline.arctic` and writes its outputs atomically.

Files (``out_dir`` = ``data/processed/arctic``, ``metrics_dir`` = ``metrics/arctic``):

============================================  ===============================================================
``frame.json``                                CRS, scale, domain rectangle, planning grid, region
``obstacles.json``                            convex pieces (planning units) + decomposition report
``obstacles.geojson``                         the same pieces in lon/lat; ``land.geojson`` the true land
``roadmap.json``                              roadmap vertices / edges (start = 0, goal = 1)
``importance.nc``                             importance field I and its density over free space
``test_points.json``                          m test points drawn from the density (objective ``trace``)
``objective_nodes.json``                      quadrature nodes and weights (objective ``weighted_variance``)
``cases/<case>/seaice.nc``                    the case's normalised sea-ice field on the source grid
``cases/<case>/truth.nc``                     the case's truth on the planning grid (NaN on land)
``cases/<case>/scenarios/<setting>.yaml``     one scenario per setting (:mod:`pipeline.core.scenario` schema)
``<metrics_dir>/{obstacles,roadmap}.json``    the land pieces' and the roadmap's metrics
``<metrics_dir>/{gp,scenarios}/<case>.json``  the case's GP fit and scenario metrics
============================================  ===============================================================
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
from ..arctic.fields import (build_gp_fit, build_importance, build_truth, draw_test_points, objective_nodes)
from ..arctic.frame import PlanningFrame, build_frame, grid_dataset
from ..arctic.params import ArcticError, ArcticParams
from ..arctic.roadmap import build_arctic_roadmap, land_union, reachable_water
from ..core.io import read_json, write_json, write_netcdf
from ..core.paths import project_path as _path
from .arctic_paths import case_dir, case_metrics, scenario_path, shared_metrics, shared_path
from .params import Params, data_dir

__all__ = ["run_era5", "run_ingest", "run_frame", "run_obstacles", "run_roadmap", "run_truth", "run_gp",
           "run_importance", "run_scenario", "run_all", "load_frame", "load_pieces", "SHARED_STAGES", "CASE_STAGES"]


def load_frame(ap: ArcticParams) -> PlanningFrame:
    """The planning frame of the frame stage (``frame.json``); :class:`~pipeline.arctic.params.ArcticError` when missing."""
    p = shared_path(ap, "frame.json")
    if not p.is_file():
        raise ArcticError(f"{p} not found; run the arctic frame stage first")
    return PlanningFrame.from_dict(read_json(p))


def load_pieces(ap: ArcticParams) -> list[np.ndarray]:
    """The convex land pieces of the obstacles stage (``obstacles.json``), each a (k, 2)
    vertex array in planning units; :class:`~pipeline.arctic.params.ArcticError` when missing."""
    p = shared_path(ap, "obstacles.json")
    if not p.is_file():
        raise ArcticError(f"{p} not found; run the arctic obstacles stage first")
    return [np.asarray(v, float) for v in read_json(p)["pieces"]]


def _ingest_spec(ap: ArcticParams, case: str) -> dict:
    ip = ap.cases[case].ingest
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
    the source; downloads with cdsapi only when a case's ``ingest.source`` is ``era5``
    (a clear error without credentials).
    """
    from ..arctic import era5

    ap = params.arctic
    f = ap.frame
    ep = ap.era5
    reqs = era5.build_requests(ep.dates, era5.era5_area(f.lat_min, f.lat_max, f.lon_min, f.lon_max),
                               dataset=ep.dataset, times=ep.times)
    selected = any(c.ingest.source == "era5" for c in ap.cases.values())
    paths = era5.download(reqs, _path(ep.download_dir)) if selected else []
    write_json(_path(ep.download_dir) / "requests.json", {
        "selected": selected, "requests": [{"dataset": d, "request": r, "file": n} for d, r, n in reqs],
        "downloaded": [p.name for p in paths]})
    if selected:
        print(f"era5: {len(paths)} file(s) in {_path(ep.download_dir)}")
    else:
        print(f"era5: no case of arctic.cases reads ERA5; wrote {len(reqs)} request(s), downloaded nothing")


def run_ingest(params: Params, case: str) -> None:
    """Stage ingest (per case): the case's normalised sea-ice field -> ``cases/<case>/seaice.nc``."""
    ap = params.arctic
    spec = _ingest_spec(ap, case)
    out = case_dir(ap, case) / "seaice.nc"
    f = ap.frame                    # the field must have valid cells in the frame's lat/lon box
    ds = _ingest.ingest_file(spec["input"], spec["variable"], spec["date"], out,
                             layout=spec["layout"], data_dir=data_dir(params),
                             region=(f.lat_min, f.lat_max, f.lon_min, f.lon_max))
    print(f"ingest@{case}: {ds.attrs['source']} {ds.attrs['variable']} {ds.attrs['date']} -> {out}")


def run_frame(params: Params) -> None:
    """Stage frame: planning CRS, scale and domain rectangle -> ``frame.json``."""
    ap = params.arctic
    frame = build_frame(ap.frame)
    write_json(shared_path(ap, "frame.json"), frame.as_dict())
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
    write_json(shared_path(ap, "obstacles.json"), {"pieces": [p.tolist() for p in pieces], "report": report})
    write_json(shared_path(ap, "obstacles.geojson"), geojson)
    write_json(shared_path(ap, "land.geojson"), _true_land_geojson(frame, land, op))
    write_json(shared_metrics(ap, "obstacles.json"), report)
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
    write_json(shared_path(ap, "roadmap.json"), {"vertices": rm.vertices.tolist(), "edges": rm.edges.tolist(),
                                          "start_index": 0, "goal_index": 1, "info": rm.info})
    write_json(shared_metrics(ap, "roadmap.json"), metrics)
    print(f"roadmap: {metrics['n_vertices']} vertices, {metrics['n_edges']} edges, "
          f"shortest start-goal path {metrics['shortest_path_length']:.3f} units")


def _reachable(ap: ArcticParams, frame: PlanningFrame, pieces) -> Any:
    rmp = shared_path(ap, "roadmap.json")
    if not rmp.is_file():
        raise ArcticError(f"{rmp} not found; run the arctic roadmap stage first")
    v = np.asarray(read_json(rmp)["vertices"], float)
    return reachable_water(frame, land_union(pieces), v[0], v[1])


def run_truth(params: Params, case: str) -> None:
    """Stage truth (per case): the case's sea-ice field on the planning grid -> ``cases/<case>/truth.nc``."""
    ap = params.arctic
    frame, pieces = load_frame(ap), load_pieces(ap)
    cdir = case_dir(ap, case)
    field = _ingest.open_field(_need(cdir / "seaice.nc", f"arctic_ingest@{case}"))
    t = build_truth(field, frame, pieces, _reachable(ap, frame, pieces))
    ds = grid_dataset(frame, t["xs"], t["ys"], {
        "sic": (t["sic"].astype(np.float32), {"units": "1", "long_name": "sea-ice concentration (truth)"}),
        "water": (t["water"].astype(np.int8), {"long_name": "1 where the cell centre is outside the land pieces"}),
        "reachable": (t["reachable"].astype(np.int8), {"long_name": "1 where in water connected to the start"}),
    }, {"source": field.attrs.get("source", ""), "variable": field.attrs.get("variable", ""),
        "date": field.attrs.get("date", ""), "case": case, **{k: v for k, v in t["info"].items()}})
    write_netcdf(ds, cdir / "truth.nc")
    print(f"truth@{case}: {t['sic'].shape[1]}x{t['sic'].shape[0]} grid, {t['info']['n_water_cells']} water cells, "
          f"mean {t['info']['mean']:.3f}")


def _need(p: Path, stage: str) -> Path:
    if not p.is_file():
        raise ArcticError(f"{p} not found; run the {stage} stage first")
    return p


def run_gp(params: Params, case: str) -> None:
    """Stage gp (per case): fit l, s2, noise by marginal likelihood -> ``<metrics_dir>/gp/<case>.json``."""
    ap = params.arctic
    frame, pieces = load_frame(ap), load_pieces(ap)
    field = _ingest.open_field(_need(case_dir(ap, case) / "seaice.nc", f"arctic_ingest@{case}"))
    g = ap.gp
    res = build_gp_fit(field, frame, pieces, g.n_points, g.n_restarts, ap.seed)
    res["source"] = field.attrs.get("source", "")
    res["date"] = field.attrs.get("date", "")
    res["case"] = case
    write_json(case_metrics(ap, case, "gp"), res)
    print(f"gp@{case}: l={res['lengthscale']:.3f} ({res['lengthscale_km']:.0f} km), s2={res['variance']:.4f}, "
          f"noise={res['noise_variance']:.2e} on {res['n_points']} cells in {res['fit_seconds']} s "
          f"(paper: l~1.8, s2~0.1, noise~0.01)")


def run_importance(params: Params) -> None:
    """Stage importance: I and its density -> ``importance.nc``; test points -> ``test_points.json``;
    the weighted-variance objective's quadrature nodes -> ``objective_nodes.json``."""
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
    write_netcdf(ds, shared_path(ap, "importance.nc"))
    lon, lat = frame.to_lonlat(pts[:, 0], pts[:, 1])
    write_json(shared_path(ap, "test_points.json"), {"points": pts.tolist(),
                                              "latlon": np.column_stack([lat, lon]).tolist(), "seed": ap.seed})
    # the reconstruction's weights live on the water cells (outside the land pieces); the nodes too
    water = ~shapely.contains_xy(land_union(pieces), gx, gy)
    imp32 = res["importance"].astype(np.float32).astype(float)     # as the reconstruction reads it
    nodes, weights = objective_nodes(np.column_stack([gx[water], gy[water]]), imp32[water],
                                     ap.objective.n_nodes, ap.seed)
    nlon, nlat = frame.to_lonlat(nodes[:, 0], nodes[:, 1])
    write_json(shared_path(ap, "objective_nodes.json"), {
        "points": nodes.tolist(), "weights": weights.tolist(), "latlon": np.column_stack([nlat, nlon]).tolist(),
        "n_water_cells": int(water.sum()), "seed": ap.seed,
        "rule": "importance-weighted k-means of the water cells; node = member cell nearest the weighted "
                "centroid, weight = the cluster's importance share x the node count"})
    print(f"importance: {res['source']}, {m} test points in free space, {len(nodes)} objective nodes "
          f"over {int(water.sum())} water cells")


def run_scenario(params: Params, case: str) -> None:
    """Stage scenario (per case): one scenario per setting of ``arctic.settings``, from the shared
    files (frame, land, roadmap, test points / nodes) and the case's GP fit and truth."""
    from ..core.scenario import save_scenario

    ap = params.arctic
    frame, pieces = load_frame(ap), load_pieces(ap)
    rm = read_json(_need(shared_path(ap, "roadmap.json"), "arctic_roadmap"))
    tp = read_json(_need(shared_path(ap, "test_points.json"), "arctic_importance"))
    nodes = read_json(_need(shared_path(ap, "objective_nodes.json"), "arctic_importance"))
    gp = read_json(_need(case_metrics(ap, case, "gp"), f"arctic_gp@{case}"))
    cdir = case_dir(ap, case)
    _need(cdir / "truth.nc", f"arctic_truth@{case}")
    rel = lambda p: str(p.relative_to(_path("."))) if p.is_relative_to(_path(".")) else str(p)
    cp = ap.cases[case]
    built, written = {}, {}
    for setting, st in ap.settings.items():
        meta = {
            "case": case, "case_label": cp.label, "case_kind": cp.kind, "setting": setting,
            "setting_label": st.label, "objective": st.objective,
            "truth_field": rel(cdir / "truth.nc"), "importance_field": rel(shared_path(ap, "importance.nc")),
            "obstacles_geojson": rel(shared_path(ap, "obstacles.geojson")), "land_geojson": rel(shared_path(ap, "land.geojson")),
            "land_geojson_units": "planning", "field_source": gp.get("source", ""),
            "field_date": gp.get("date", ""), "gp_prior_mean": float(gp["field_mean"]),
            "region": {k: getattr(ap.frame, k) for k in ("lat_min", "lat_max", "lon_min", "lon_max")},
            "crs_input": frame.crs, "start_latlon": list(ap.roadmap.start),
            "goal_latlon": list(ap.roadmap.goal), "paper_piece_count": 90,
        }
        sampling = ({"n_measurements": st.n_measurements} if st.n_measurements is not None
                    else {"measurement_spacing": st.measurement_spacing})
        if st.objective == "trace":
            pts, weights = np.asarray(tp["points"], float), None
        else:
            pts, weights = np.asarray(nodes["points"], float), np.asarray(nodes["weights"], float)
        built[setting] = build_scenario(frame, pieces, rm, gp, pts, ap.scenario, meta, sampling=sampling,
                                        name=f"{ap.scenario.name}_{case}_{setting}", test_weights=weights)
    # every setting is built (and validated) before any file is replaced: a bad setting leaves the
    # previous run's scenarios and metrics as they were
    for setting, sc in built.items():
        st = ap.settings[setting]
        out = scenario_path(ap, case, setting)
        save_scenario(sc, out)
        written[setting] = {"file": rel(out), "n_test_points": int(len(sc.test_points)),
                            "objective": st.objective, "n_measurements_at_budget": int(sc.n_measurements),
                            "measurement_spacing": st.measurement_spacing, "budget": float(sc.budget)}
        print(f"scenario@{case}: {out} ({len(sc.obstacles)} obstacles, {len(sc.graph.vertices)} vertices, "
              f"{len(sc.test_points)} test points, objective {st.objective})")
    write_json(case_metrics(ap, case, "scenarios"), {"case": case, "settings": written})


#: Stages of the chain shared by every case, and the per-case ones, in order.
SHARED_STAGES = ("frame", "obstacles", "roadmap", "importance")
CASE_STAGES = ("ingest", "truth", "gp", "scenario")


def run_all(params: Params, cases=None) -> dict:
    """Run every stage in order (ERA5 download first when a case reads it), the per-case ones for each
    of ``cases`` (default: all of ``arctic.cases``); returns seconds per stage."""
    times = {}
    ap = params.arctic
    if any(c.ingest.source == "era5" for c in ap.cases.values()):
        t0 = time.perf_counter()
        run_era5(params)
        times["era5"] = round(time.perf_counter() - t0, 2)
    for s in SHARED_STAGES:
        t0 = time.perf_counter()
        globals()[f"run_{s}"](params)
        times[s] = round(time.perf_counter() - t0, 2)
    for case in (list(ap.cases) if cases is None else list(cases)):
        for s in CASE_STAGES:
            t0 = time.perf_counter()
            globals()[f"run_{s}"](params, case)
            times[f"{s}@{case}"] = round(time.perf_counter() - t0, 2)
    return times
