"""Stage ``arctic_replan`` (and command ``replan``): the cruise simulated leg by leg with
replanning from the ship's position as measurements come in.

Measurements, maps and errors come from the one reconstruction
(:mod:`pipeline.core.reconstruction`): the truth sampled at the stations plus the
noise draws of seed ``replan.seed``, in the order the stations are taken. After each
leg the table compares the importance-weighted RMSE of the GP map over the water
cells of the replanned cruise with the non-adaptive plan's after the same number of
stations (both with the same noise draws).

Outputs: ``<out_dir>/plans/plan_NN.json`` (every plan in force; plan_00 is the
non-adaptive plan) with ``scenario_NN.yaml``, the problem it solved (start at the
ship's position, the budget left, the roadmap with the position joined), so that
``pipeline verify`` re-checks it, ``<out_dir>/executed.json`` (the executed track, verified
against the scenario), ``<report_dir>/replan_rmse.{csv,md,tex}``,
``replan_rmse.{pdf,png}``, ``replan_map.{pdf,png}`` and the metrics file.
"""
from __future__ import annotations

import re
import time
from pathlib import Path

import numpy as np

from ..core.io import write_json
from ..core.paths import project_path as _path
from .errors import StageError
from .params import Params

__all__ = ["run_arctic_replan", "run_replan"]


def run_arctic_replan(params: Params) -> dict:
    cfg = params.replan
    return run_replan(params.planner(), cfg, _path(cfg.scenario), _path(cfg.out_dir), _path(cfg.report_dir),
                      _path(cfg.metrics), speed_knots=params.vessel.speed_knots)


def run_replan(planner, cfg, scenario_path: Path, out_dir: Path, report_dir: Path, metrics: Path | None,
               speed_knots: float) -> dict:
    from ..core.evaluation import polyline_length, verify_route
    from ..core.gp import SEKernel, fit_hyperparameters
    from ..core.reconstruction import bilinear_water, cruise_noise, reconstruct
    from ..core.routes import PlanResult, finish_route, write_route
    from ..core.scenario import load_scenario
    from ..planning.replan import replan_cruise
    from ..reporting import tables
    from ..reporting.routefiles.geo import NM_M
    from ..reporting.replan_figures import replan_curve, replan_map
    from .arctic_plan import load_map_setup

    t_start = time.perf_counter()
    if not scenario_path.is_file():
        raise StageError(f"{scenario_path} not found; run the arctic stages first (dvc repro arctic_ice)")
    sc = load_scenario(scenario_path)
    for key in ("truth_field", "importance_field"):
        if key not in sc.meta:
            raise StageError(f"scenario {scenario_path} has no meta.{key}; replanning needs the Arctic fields")
    setup, _ = load_map_setup(sc)
    # the noise of the i-th station taken; the count at the full budget bounds any cruise's count
    noise = cruise_noise(sc.n_measurements + 1, sc.kernel.noise_variance, cfg.seed)
    count = {"i": 0}

    def measure(p):
        k = len(p)
        out = bilinear_water(setup.truth, p) + noise[count["i"]:count["i"] + k]
        count["i"] += k
        return out

    def progress(leg):
        print(f"replan: leg {leg.index + 1}: {leg.n_stations_total} stations, sailed "
              f"{leg.executed_length * sc.scale / 1e3:.0f} km, {leg.remaining_budget * sc.scale / 1e3:.0f} km left; "
              f"kept {leg.chosen} ({leg.plan_runtime_s:.1f} s)", flush=True)

    res = replan_cruise(sc, planner, measure, method=cfg.method, stations_per_leg=cfg.stations_per_leg,
                        connect_max_length=cfg.connect_max_length, refit=cfg.refit,
                        refit_min_points=cfg.refit_min_points, seed=cfg.seed, progress=progress)
    # the executed track as one route file, verified against the original scenario
    track_route = finish_route(sc, f"replanned_{cfg.method}", PlanResult(
        path=res.track, status="executed", stages={"legs": [vars(l) for l in res.legs]}), 0.0)
    from ..core.evaluation import objective

    track_route["stations"] = res.stations.tolist()
    track_route["station_values"] = res.values.tolist()
    track_route["objective_stations"] = objective(sc, res.stations)
    track_route["plan_runtime_s"] = float(sum(l.plan_runtime_s for l in res.legs))
    # ETAs at the cruising speed: hours from departure to each station along the executed track
    seg = np.linalg.norm(np.diff(res.track, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    a, d = res.track[:-1], np.diff(res.track, axis=0)
    along = []
    for s in res.stations:                      # arc length of each station's projection onto the track
        t = np.clip(np.einsum("ij,ij->i", s - a, d) / np.maximum(np.einsum("ij,ij->i", d, d), 1e-300), 0, 1)
        dist = np.linalg.norm(a + t[:, None] * d - s, axis=1)
        k = int(np.argmin(dist))
        along.append(cum[k] + t[k] * seg[k])
    km_h = speed_knots * NM_M / 1e3            # one knot = one nautical mile (1852 m) per hour
    track_route["speed_knots"] = float(speed_knots)
    track_route["stations_eta_h"] = [float(x * sc.scale / 1e3 / km_h) for x in along]
    rep = verify_route(sc, track_route)
    from ..core.scenario import save_scenario

    # this run's plans replace an earlier run's: its leftover legs (plan_NN / scenario_NN beyond
    # this run's count) would read as part of this cruise
    plans_dir = out_dir / "plans"
    if plans_dir.is_dir():
        for f in plans_dir.iterdir():
            m = re.fullmatch(r"(?:plan_(\d{2,})\.json|scenario_(\d{2,})\.yaml)", f.name)
            if m and int(m.group(1) or m.group(2)) >= len(res.plans) and f.is_file():
                f.unlink()
    for i, (p, s) in enumerate(zip(res.plans, res.scenarios)):
        write_route(out_dir / "plans" / f"plan_{i:02d}.json", p)
        save_scenario(s, out_dir / "plans" / f"scenario_{i:02d}.yaml")   # from the ship's position
    write_route(out_dir / "executed.json", track_route)
    if not rep["ok"]:
        raise StageError(f"the executed track does not verify: {', '.join(rep['violations'])}")
    # weighted RMSE after each leg, replanned vs non-adaptive (same noise draws, same kernel rule)
    base = np.asarray(res.initial["measurements"], float)
    base_y = bilinear_water(setup.truth, base) + noise[:len(base)]
    rows = []
    for leg, kd in zip(res.legs, res.kernels):
        m = leg.n_stations_total
        k_ad = SEKernel(**kd)
        k_na = sc.kernel
        if cfg.refit and m >= cfg.refit_min_points:
            k_na, _ = fit_hyperparameters(base[:m], base_y[:m], n_restarts=1, seed=cfg.seed)
        rows.append({
            "leg": leg.index + 1, "stations": m,
            "sailed_km": leg.executed_length * sc.scale / 1e3,
            "wrmse_replanned": reconstruct(setup, k_ad, res.stations[:m], res.values[:m]).metrics["weighted_rmse"],
            "wrmse_nonadaptive": reconstruct(setup, k_na, base[:m], base_y[:m]).metrics["weighted_rmse"],
            "J_replanned": objective(sc, res.stations[:m]),
            "J_nonadaptive": objective(sc, base[:m]),
            "plan_kept": leg.chosen,
        })
    tables.write_table(rows, report_dir / "replan_rmse",
                       caption=f"Replanning at sea ({cfg.method}, {cfg.stations_per_leg} stations per leg, "
                               f"refit={cfg.refit}): importance-weighted RMSE of the GP mean over the water cells "
                               f"and posterior trace J at the test points after each leg, vs the non-adaptive plan.")
    replan_curve(rows, report_dir / "replan_rmse", title=f"{sc.name}: {cfg.stations_per_leg} stations per leg")
    replan_map(sc, res.plans, res.track, res.stations, res.initial, report_dir / "replan_map",
               title=f"{sc.name}: plans in force and executed track")
    km = sc.scale / 1e3
    result = {
        "scenario": sc.name, "method": cfg.method, "stations_per_leg": cfg.stations_per_leg, "refit": cfg.refit,
        "n_plans": len(res.plans), "executed_length_km": polyline_length(res.track) * km,
        "budget_km": sc.budget * km, "within_budget": bool(rep["checks"]["budget"]["ok"]),
        "executed_verified": rep["ok"], "nonadaptive_length_km": res.initial["length"] * km,
        "J_stations_replanned": track_route["objective_stations"],
        "J_nonadaptive": res.initial["objective"],
        "final_wrmse_replanned": rows[-1]["wrmse_replanned"], "final_wrmse_nonadaptive": rows[-1]["wrmse_nonadaptive"],
        "rows": rows, "seconds": round(time.perf_counter() - t_start, 2),
    }
    if metrics is not None:
        write_json(metrics, result)
    print(f"replan: executed {result['executed_length_km']:.0f} km of {result['budget_km']:.0f} km, verified "
          f"{rep['ok']}; weighted RMSE {rows[-1]['wrmse_replanned']:.4f} replanned vs "
          f"{rows[-1]['wrmse_nonadaptive']:.4f} non-adaptive; {result['seconds']} s")
    return result
