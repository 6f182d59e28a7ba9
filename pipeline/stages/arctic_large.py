"""Stage ``arctic_large``: the whole Northwest Passage, Baffin Bay to the Beaufort Sea, on the
Natural Earth 10m coastline, planned ``hierarchical`` and verified against the true 10m land.

On by default (about 40 s on 2 cores); ``arctic_large.enabled: false`` writes a metrics file
saying so and how to enable it again. Enabled, it builds its own frame, convex land pieces, roadmap (at least
``roadmap.n_vertices`` vertices), GP fit (on the ingested sea-ice field), importance-drawn
test points and scenario (underway sampling every ``measurement_spacing_km``) with the
library functions of :mod:`pipeline.arctic`, plans with each of ``arctic_large.methods`` in
turn, and records each plan's wall and CPU time, peak memory, J against graph-only and the
check against the true land, against the targets.
"""
from __future__ import annotations

import os
import resource
import sys
import time

import numpy as np
import shapely

from ..arctic import coastline as _coast
from ..arctic import ingest as _ingest
from ..arctic.assembly import build_scenario
from ..arctic.fields import build_gp_fit, build_importance, draw_test_points
from ..arctic.frame import build_frame
from ..arctic.roadmap import build_arctic_roadmap, land_union, reachable_water
from ..core.evaluation import verify_route
from ..core.io import write_json
from ..core.paths import project_path as _path
from ..core.routes import write_route
from ..core.scenario import save_scenario
from ..experiments.scaling import PeakSampler
from .params import Params, data_dir

__all__ = ["run_arctic_large", "build_large_scenario"]


def build_large_scenario(params: Params):
    """The large Arctic scenario and a record of how it was built: ``(scenario, info)``."""
    cfg = params.arctic_large
    t0 = time.perf_counter()
    frame = build_frame(cfg.frame)
    cdir = _path(cfg.obstacles.cartopy_dir) if cfg.obstacles.cartopy_dir else data_dir(params) / "cartopy"
    land = _coast.load_natural_earth_land(cdir, cfg.obstacles.resolution)
    pieces, report, _ = _coast.build_obstacles(frame, land, cfg.obstacles)
    true_land = _coast.project_land(land, frame.to_plan, frame.rect, frame.lonlat_window())
    t_obs = time.perf_counter()
    rm, rm_metrics = build_arctic_roadmap(frame, pieces, cfg.roadmap, cfg.seed, true_land)
    t_rm = time.perf_counter()
    field = _ingest.open_field(_path(cfg.field))
    gp = build_gp_fit(field, frame, pieces, cfg.gp.n_points, cfg.gp.n_restarts, cfg.seed)
    reach = reachable_water(frame, land_union(pieces), rm.vertices[0], rm.vertices[1])
    xs, ys = frame.grid()
    gx, gy = np.meshgrid(xs, ys)
    imp = build_importance(frame, shapely.contains_xy(reach, gx, gy), cfg.importance, None)
    pts = draw_test_points(imp["density"], xs, ys, frame.grid_spacing, reach, cfg.importance.n_test_points, cfg.seed)
    out = _path(cfg.out_dir)
    land_file = out / "land.geojson"
    write_json(land_file, {"type": "FeatureCollection", "features": [{
        "type": "Feature", "geometry": shapely.geometry.mapping(true_land),
        "properties": {"source": f"Natural Earth {cfg.obstacles.resolution} land", "units": "planning"}}]})
    meta = {"land_geojson": str(cfg.out_dir + "/land.geojson"), "land_geojson_units": "planning",
            "gp_prior_mean": float(gp["field_mean"]), "start_latlon": list(cfg.roadmap.start),
            "goal_latlon": list(cfg.roadmap.goal), "field_source": gp.get("source", ""),
            "region": {k: getattr(cfg.frame, k) for k in ("lat_min", "lat_max", "lon_min", "lon_max")}}
    rm_dict = {"vertices": rm.vertices.tolist(), "edges": rm.edges.tolist()}
    spacing = cfg.measurement_spacing_km * 1e3 / frame.scale
    sc = build_scenario(frame, pieces, rm_dict, gp, pts, cfg.scenario, meta,
                        sampling={"measurement_spacing": spacing}, name=cfg.scenario.name)
    info = {"n_pieces": len(pieces), "n_land_polygons": report.get("n_land_polygons"),
            "decomposition_ok": report.get("ok", report.get("covers_true_land")),
            "n_vertices": int(len(rm.vertices)), "n_edges": int(len(rm.edges)),
            "n_test_points": int(len(sc.test_points)), "n_measurements_at_budget": int(sc.n_measurements),
            "measurement_spacing": spacing, "budget": float(sc.budget), "budget_km": float(sc.budget * frame.scale / 1e3),
            "kernel": sc.kernel.as_dict(), "obstacles_s": round(t_obs - t0, 2), "roadmap_s": round(t_rm - t_obs, 2),
            "fields_s": round(time.perf_counter() - t_rm, 2), "roadmap": rm_metrics}
    return sc, info


def _disabled(cfg) -> dict:
    out = {"enabled": False,
           "message": "the large Arctic case (Baffin Bay to the Beaufort Sea, Natural Earth 10m) is switched "
                      "off (arctic_large.enabled: false); enable it with: dvc exp run -S arctic_large.enabled=true"}
    write_json(_path(cfg.out_dir) / "disabled.json", out)
    write_json(_path(cfg.metrics), out)
    print(f"arctic_large: disabled ({out['message'].split('; ')[1]})", file=sys.stderr)
    return out


def _plan_measured(sc, method: str, planner) -> tuple[dict, dict]:
    """Plan ``sc`` with ``method`` in this process; the route and its wall time, CPU time (this
    process and its workers) and peak RSS over the plan."""
    from ..planning.registry import plan
    from .resources import shutdown_workers

    c0 = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    with PeakSampler() as mem:
        p0 = time.perf_counter()
        route = plan(sc, method, planner)
        p1 = time.perf_counter()
        shutdown_workers()
    c1 = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = sum(b.ru_utime + b.ru_stime - a.ru_utime - a.ru_stime for a, b in zip(c0, c1))
    rss_self, _ = mem.window(p0, p1)
    rss_children = c1[1].ru_maxrss / 1024.0
    return route, {"plan_wall_s": p1 - p0, "plan_cpu_s": cpu, "peak_rss_mb": max(rss_self, rss_children),
                   "peak_rss_self_mb": rss_self, "peak_rss_workers_mb": rss_children}


def _method_record(sc, route: dict, cost: dict) -> dict:
    """One method's row of the metrics: cost, objective, length, verification against the true land."""
    ver = verify_route(sc, route)            # again, for the land check's numbers (the true 10m land)
    land = ver["checks"].get("land", {})
    st = route["stages"]
    j_graph = st.get("selected", {}).get("objective_graph")
    ref = st.get("refinement", {})
    return {**cost, "objective": route["objective"], "objective_graph": j_graph,
            "vs_graph": (route["objective"] / j_graph - 1.0) if j_graph else None,
            "length_km": route["length"] * sc.scale / 1e3, "n_measurements": len(route["measurements"]),
            "feasible": route["feasible"], "status": route["status"], "violations": ver["violations"],
            "land_check": land, "verification_ok": ver["ok"],
            "verified": bool(route["feasible"] and ver["ok"] and land.get("ok")),
            "refined": f"{ref.get('n_refined', 0)}/{ref.get('n_segments', 0)}",
            "graph": {k: st.get("graph", {}).get(k) for k in ("gap", "status", "runtime_s", "optimal")}}


def run_arctic_large(params: Params) -> dict:
    """Stage ``arctic_large`` (see the module docstring)."""
    cfg = params.arctic_large
    if not cfg.enabled:
        return _disabled(cfg)
    t0 = time.perf_counter()
    sc, info = build_large_scenario(params)
    out = _path(cfg.out_dir)
    save_scenario(sc, out / "scenario.yaml")
    planner = params.planner().with_overrides(cfg.overrides)
    print(f"arctic_large: {info['n_pieces']} land pieces, roadmap {info['n_vertices']} vertices / "
          f"{info['n_edges']} edges, {info['n_test_points']} test points, budget {info['budget_km']:.0f} km, "
          f"{info['n_measurements_at_budget']} measurements at the full budget; planning "
          f"{', '.join(cfg.methods)} ...", file=sys.stderr)
    methods = {}
    for m in cfg.methods:
        route, cost = _plan_measured(sc, m, planner)
        write_route(out / f"route_{m}.json", route)
        methods[m] = _method_record(sc, route, cost)
    first = methods[cfg.methods[0]]
    res = {"enabled": True, "methods_planned": list(cfg.methods), **info, "methods": methods,
           "graph": first["graph"], "objective_graph": first["objective_graph"],
           "load_average_1min": os.getloadavg()[0], "stage_wall_s": time.perf_counter() - t0}
    t = cfg.targets
    slowest = max(r["plan_wall_s"] for r in methods.values())
    peak = max(r["peak_rss_mb"] for r in methods.values())
    res["targets"] = {
        "roadmap_vertices": {"goal": f">= {t.min_vertices}", "measured": info["n_vertices"],
                             "met": info["n_vertices"] >= t.min_vertices},
        "test_points": {"goal": f">= {t.min_test_points}", "measured": info["n_test_points"],
                        "met": info["n_test_points"] >= t.min_test_points},
        "verified_against_true_land": {"goal": "every method: feasible, land check ok",
                                       "measured": all(r["verified"] for r in methods.values()),
                                       "met": all(r["verified"] for r in methods.values())},
        "plan_time_s": {"goal": f"<= {t.max_plan_s:g} (wall, slowest method)", "measured": round(slowest, 1),
                        "met": slowest <= t.max_plan_s},
        "peak_memory_mb": {"goal": f"<= {t.max_memory_mb:g}", "measured": round(peak, 0),
                           "met": peak <= t.max_memory_mb},
    }
    write_json(_path(cfg.metrics), res)
    lines = [f"{k}: {v['measured']} (goal {v['goal']}): {'met' if v['met'] else 'MISSED'}"
             for k, v in res["targets"].items()]
    lines += [f"{m}: J {r['objective']:.4g} ({100 * (r['vs_graph'] or 0):+.1f}% vs graph-only "
              f"{r['objective_graph']:.4g}), {r['refined']} segments refined, {r['status']}, "
              f"{r['plan_wall_s']:.1f} s wall" for m, r in methods.items()]
    print("arctic_large:\n  " + "\n  ".join(lines) + f"\n  load {res['load_average_1min']:.1f}", file=sys.stderr)
    return res
