"""Stage ``arctic_ice``: no-go sea ice for the vessel, merged with land; the ice-limited
roadmap and scenario.

On the case and setting of ``arctic_ice`` (default the summer case: in winter and
April the passage is closed to any ship). Reads the case's ``truth.nc`` (its field on
the planning grid), ``seaice.nc`` (its unknown-cell flags) and its scenario of the
setting, the land pieces and the land roadmap; writes (``ice_dir`` =
``data/processed/arctic/ice``):

======================  ==========================================================
``ice_nogo.nc``         concentration, water, unknown and no-go cells (the raster
                        the verifier reads for the ice check)
``obstacles_ice.json``  the convex ice pieces (planning units) + report
``roadmap_ice.json``    the roadmap over the water left by land and ice
``scenario_ice.yaml``   the ice-limited scenario: the land scenario's test points,
                        kernel, sampling and objective, land + ice pieces, the ice
                        roadmap, the budget rule on its shortest path;
                        ``meta.ice_check`` makes the verifier read the raster
======================  ==========================================================

and ``metrics/arctic_ice.json``, ``reports/arctic_ice/ice_map.{pdf,png}``.

Start or goal in no-go ice, or no water path left, stop the stage with one line.
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from ..arctic import ingest as _ingest
from ..arctic.ice import IceError, build_ice_pieces, check_endpoints_free, filter_roadmap, nogo_mask, unknown_cells
from ..arctic.params import ArcticError
from ..arctic.roadmap import build_arctic_roadmap, latlon_point
from ..core.io import read_json, write_json, write_netcdf
from ..core.paths import project_path as _path
from ..arctic.frame import grid_dataset
from .arctic import load_frame, load_pieces
from .arctic_paths import case_dir, scenario_path, shared_path
from .params import Params

__all__ = ["run_arctic_ice"]


def run_arctic_ice(params: Params) -> dict:
    import xarray as xr

    from ..core.scenario import save_scenario
    from ..reporting.ice_map import ice_map_figure

    t0 = time.perf_counter()
    ap, vp, cfg = params.arctic, params.vessel, params.arctic_ice
    frame, land = load_frame(ap), load_pieces(ap)
    cdir, land_scenario = case_dir(ap, cfg.case), scenario_path(ap, cfg.case, cfg.setting)
    for p in (cdir / "truth.nc", cdir / "seaice.nc", land_scenario, shared_path(ap, "roadmap.json")):
        if not p.is_file():
            raise ArcticError(f"{p} not found; run the arctic stages of case {cfg.case!r} first "
                              f"(dvc repro arctic_scenario@{cfg.case})")
    ice_dir = _path(cfg.ice_dir)
    with xr.open_dataset(cdir / "truth.nc") as ds:
        xs, ys = ds["x"].values, ds["y"].values
        sic, water = ds["sic"].values.astype(float), ds["water"].values.astype(bool)
    field = _ingest.open_field(cdir / "seaice.nc")
    unknown = unknown_cells(field, frame, xs, ys) & water
    limit = vp.concentration_limit
    mask = nogo_mask(sic, water, limit, unknown, vp.unknown_is_nogo)
    h = frame.grid_spacing
    buffer = vp.buffer_km * 1e3 / frame.scale
    op = ap.obstacles
    ice, rep = build_ice_pieces(mask, xs, ys, h, buffer, op.simplify_tol, frame.rect, op.buffer_factors, land)
    km2 = (frame.scale / 1e3) ** 2
    rep.update(closed_area_km2=rep["closed_area"] * km2, n_unknown_cells=int(unknown.sum()),
               limit=limit, limit_source=vp.limit_source(), buffer_km=vp.buffer_km,
               n_water_cells=int(water.sum()), n_land_pieces=len(land), n_ice_pieces=len(ice))
    rel = lambda p: str(p.relative_to(_path("."))) if p.is_relative_to(_path(".")) else str(p)
    ds = grid_dataset(frame, xs, ys, {
        "sic": (sic.astype(np.float32), {"units": "1", "long_name": "sea-ice concentration (planning date)"}),
        "water": (water.astype(np.int8), {"long_name": "1 where the cell centre is outside the land pieces"}),
        "unknown": (unknown.astype(np.int8), {"long_name": "1 where the concentration is unknown (pole hole, missing)"}),
        "nogo": (mask.astype(np.int8), {"long_name": f"1 where the vessel may not enter (> {limit})"}),
    }, {"limit": limit, "unknown_is_nogo": int(vp.unknown_is_nogo), "limit_source": vp.limit_source()})
    write_netcdf(ds, ice_dir / "ice_nogo.nc")
    write_json(ice_dir / "obstacles_ice.json", {"pieces": [p.tolist() for p in ice], "report": rep})

    rp = ap.roadmap
    start, goal = latlon_point(frame, rp.start, "roadmap.start"), latlon_point(frame, rp.goal, "roadmap.goal")
    what = (f"no-go ice (concentration > {limit:g}, unknown cells{'' if vp.unknown_is_nogo else ' allowed'}, "
            f"or within the {vp.buffer_km:g} km buffer)")
    check_endpoints_free(ice, {"start": (start, rp.start), "goal": (goal, rp.goal)}, what)
    pieces = list(land) + list(ice)
    # the land roadmap minus what the ice closes, so that where the ice does not bite the two
    # scenarios share their graph; rebuilt on the remaining water when that disconnects
    land_rm = read_json(shared_path(ap, "roadmap.json"))
    fv, fe, connected = filter_roadmap(np.asarray(land_rm["vertices"]), np.asarray(land_rm["edges"]), ice)
    if connected:
        from ..core.graph import Graph, adjacency, path_length, shortest_path

        g = Graph(fv, fe)
        sp_len = path_length(adjacency(g), shortest_path(g, 0, 1))
        roadmap = {"vertices": fv.tolist(), "edges": fe.tolist(), "start_index": 0, "goal_index": 1,
                   "info": {"source": "land roadmap minus no-go ice"}}
        rmetrics = {"n_vertices": len(fv), "n_edges": len(fe), "shortest_path_length": sp_len,
                    "source": "land roadmap minus no-go ice",
                    "n_removed_vertices": len(land_rm["vertices"]) - len(fv),
                    "n_removed_edges": len(land_rm["edges"]) - len(fe)}
    else:
        try:
            rm, rmetrics = build_arctic_roadmap(frame, pieces, rp, ap.seed, None)
        except ArcticError as exc:
            if "not connected" in str(exc):
                raise IceError(f"no water path from start to goal remains with {what}") from None
            raise IceError(f"ice-limited roadmap: {exc}") from None
        rmetrics["source"] = "rebuilt on the water left by land and ice"
        roadmap = {"vertices": rm.vertices.tolist(), "edges": rm.edges.tolist(), "start_index": 0,
                   "goal_index": 1, "info": rm.info}
    write_json(ice_dir / "roadmap_ice.json", roadmap)
    sc = _ice_scenario(land_scenario, pieces, roadmap, rmetrics["shortest_path_length"], ap.scenario.budget_factor, {
        "land_piece_count": len(land), "ice_piece_count": len(ice),
        "ice_check": {"raster": rel(ice_dir / "ice_nogo.nc"), "variable": "sic", "water": "water",
                      "unknown": "unknown", "limit": limit, "unknown_is_nogo": bool(vp.unknown_is_nogo)},
        "vessel": {"limit": limit, "limit_source": vp.limit_source(), "buffer_km": vp.buffer_km,
                   "speed_knots": vp.speed_knots}})
    save_scenario(sc, ice_dir / "scenario_ice.yaml")
    meta = sc.meta
    rep.update(roadmap_vertices=rmetrics["n_vertices"], roadmap_edges=rmetrics["n_edges"],
               roadmap_source=rmetrics["source"],
               shortest_path_length=rmetrics["shortest_path_length"],
               shortest_path_km=rmetrics["shortest_path_length"] * frame.scale / 1e3,
               budget=sc.budget, seconds=round(time.perf_counter() - t0, 2))
    rep.update(case=cfg.case, setting=cfg.setting)
    write_json(_path(cfg.ice_metrics), rep)
    ice_map_figure(sc, land, ice, (xs, ys, sic, mask), _path(cfg.report_dir) / "ice_map",
                   title=f"No-go ice > {limit:g} + {vp.buffer_km:g} km buffer, {meta['field_date']}")
    print(f"arctic_ice: {len(land)} land + {len(ice)} ice pieces, {rep['n_nogo_cells']} no-go cells, "
          f"closed water {rep['closed_area_km2']:.0f} km^2; roadmap {rmetrics['n_vertices']} vertices, "
          f"shortest path {rep['shortest_path_km']:.0f} km ({rmetrics['source']}); {rep['seconds']} s")
    return rep


def _ice_scenario(land_scenario: Path, pieces, roadmap: dict, shortest: float, budget_factor: float, extra_meta: dict):
    """The land scenario with the ice pieces added, the ice roadmap and the budget rule on its shortest path."""
    from ..core.scenario import ScenarioError, load_scenario, scenario_from_dict, scenario_to_dict

    d = scenario_to_dict(load_scenario(land_scenario))
    d["name"] = f"{d['name']}_ice"
    d["obstacles"] = [{"type": "polygon", "vertices": np.asarray(p, float).tolist()} for p in pieces]
    v = np.asarray(roadmap["vertices"], float)
    d["graph"] = {"vertices": v.tolist(), "edges": np.asarray(roadmap["edges"], int).tolist()}
    d["start"], d["goal"] = v[0].tolist(), v[1].tolist()
    d["budget"] = float(budget_factor * shortest)
    d["meta"] = {**d.get("meta", {}), **extra_meta, "shortest_path_length": float(shortest),
                 "piece_count": len(pieces), "land_scenario": str(land_scenario.name)}
    try:
        return scenario_from_dict(d)
    except ScenarioError as exc:
        raise ArcticError(f"the ice-limited scenario is invalid: {exc}") from None
