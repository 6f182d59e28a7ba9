"""Stage ``arctic_plan@CASE``: every method on each setting's scenario of the case at every budget.

For each setting of ``arctic.settings`` (a sampling model and an objective) and
each budget of ``arctic_plan.budgets``: the methods of ``arctic_plan.methods``
(plus the whole-route baselines on ``baseline_case`` with ``baseline_setting``),
each route verified and written (JSON and lon/lat GeoJSON), then sailed
``n_cruises`` times (:mod:`pipeline.experiments.cruises`): mean weighted RMSE
with its interval, paired changes against graph-only and from the low to the
high budget, the error within two length scales of the stations and beyond,
and the bound on what no route of the budget can see. Cruise-plan files for
every verified route, the case's tables (CSV, Markdown, LaTeX), maps, and
``<metrics_dir>/<case>.json``.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..core.io import write_json
from ..core.paths import project_path as _path
from .arctic_paths import scenario_path, shared_path
from .errors import StageError
from .params import Params

__all__ = ["run_arctic_plan", "cruise_settings", "load_budget_scenarios", "load_map_setup"]


def cruise_settings(params: Params) -> tuple[float, str]:
    """Ship speed (knots, ``vessel.speed_knots``) and departure (ISO 8601, ``arctic_plan.departure``)."""
    return params.vessel.speed_knots, params.arctic_plan.departure


def load_budget_scenarios(stage: str, scenario_file, budgets) -> tuple:
    """``(scenario, one copy per plannable budget, {budget: why skipped})`` for ``stage``;
    a :class:`~pipeline.stages.errors.StageError` when the scenario file is missing or no budget can be planned."""
    from ..core.scenario import load_scenario
    from ..experiments.budgets import budget_scenarios

    scen_path = _path(scenario_file)
    if not scen_path.is_file():
        raise StageError(f"{scen_path} not found; run the arctic stages first (dvc repro arctic_scenario)")
    scenario = load_scenario(scen_path)
    scens, skipped = budget_scenarios(scenario, list(budgets))
    for b, msg in skipped.items():
        print(f"{stage}: skipping budget {b}: {msg}")
    if not scens:
        raise StageError(f"no budget of {stage}.budgets can be planned: " + "; ".join(skipped.values()))
    return scenario, scens, skipped


def load_map_setup(scenario):
    """The scenario's :class:`~pipeline.core.reconstruction.MapSetup` (truth, importance weights,
    prior mean from ``meta``) and the truth file's attributes."""
    import xarray as xr

    from ..core.reconstruction import GridField, MapSetup

    truth_path = _path(scenario.meta.get("truth_field", ""))
    imp_path = _path(scenario.meta.get("importance_field", ""))
    for p, st in ((truth_path, "arctic_truth"), (imp_path, "arctic_importance")):
        if not p.is_file():
            raise StageError(f"{p} not found; run the {st} stage first")
    with xr.open_dataset(truth_path) as ds:
        water = ds["water"].values == 1 if "water" in ds else None
        truth = GridField.from_arrays(ds["x"].values, ds["y"].values, ds["sic"].values, water)
        attrs = dict(ds.attrs)
    with xr.open_dataset(imp_path) as ds:
        if not (np.allclose(ds["x"].values, truth.x) and np.allclose(ds["y"].values, truth.y)):
            raise StageError(f"{imp_path} is not on the grid of {truth_path}")
        importance = ds["importance"].values.astype(float)
    if "gp_prior_mean" not in scenario.meta:
        raise StageError(f"scenario {scenario.name} has no meta.gp_prior_mean (the prior-mean rule)")
    return MapSetup.from_fields(truth, importance, float(scenario.meta["gp_prior_mean"])), attrs


def _mean_interval(x: np.ndarray, seed: int, n_boot: int) -> tuple[float, float]:
    """95% percentile-bootstrap interval of the mean of ``x`` (c,)."""
    rng = np.random.default_rng(int(seed))
    boot = np.asarray(x, float)[rng.integers(0, len(x), size=(int(n_boot), len(x)))].mean(axis=1)
    return float(np.percentile(boot, 2.5)), float(np.percentile(boot, 97.5))


def _plan_rows(params: Params, case: str, out_dir: Path) -> tuple[dict, dict, list, dict]:
    """Plan every (setting, budget, method) of the case; returns the scenarios, the budget
    scenarios by key, the runner rows and the skipped budgets."""
    from ..experiments.budgets import budget_label, plan_budgets

    cfg = params.arctic_plan
    planner = params.planner().with_overrides(cfg.overrides)
    base, by_key, skipped, groups, group_setting = {}, {}, {}, [], []
    for setting in params.arctic.settings:
        sc, scens, sk = load_budget_scenarios(f"arctic_plan@{case}", scenario_path(params.arctic, case, setting),
                                              cfg.budgets)
        base[setting], skipped[setting] = sc, sk
        groups.append((scens, list(cfg.methods)))
        group_setting.append(setting)
        if case == cfg.baseline_case and setting == cfg.baseline_setting and cfg.baselines:
            extra = [m for m in cfg.baselines if m not in cfg.methods]
            if extra:
                groups.append((scens, extra))
                group_setting.append(setting)
        for s in scens:
            by_key[(setting, budget_label(s.budget))] = s
    # every setting's plans in one pool, the slowest first: no core waits for one setting's last plan
    got = plan_budgets(groups, planner, out_dir, n_jobs=cfg.n_jobs, backend=cfg.backend, desc=f"arctic_plan@{case}")
    rows = []
    for setting, group_rows in zip(group_setting, got):
        for r in group_rows:
            r["setting"] = setting
        rows += group_rows
    return base, by_key, rows, skipped


def _evaluate(params: Params, case: str, base: dict, by_key: dict, rows: list) -> tuple[dict, dict, dict, object]:
    """Route metrics, repeated cruises and comparisons, keyed ``[setting][budget][method]``."""
    from ..core.reconstruction import (NEAR_LENGTHSCALES, error_split, greedy_stations, repeated_cruises,
                                       untouchable_error_bound)
    from ..core.routes import read_route, segment_counts
    from ..experiments.cruises import comparisons, cruise_seeds, evaluate_routes

    cfg = params.arctic_plan
    first = next(iter(base.values()))
    setup, attrs = load_map_setup(first)
    seeds = cruise_seeds(cfg.noise_seed, cfg.n_cruises)
    routes, metrics = {}, {}
    for r in rows:
        key = (r["setting"], r["budget_label"], r["method"])
        sc = by_key[key[:2]]
        row = {"budget": float(sc.budget), "budget_km": sc.budget * sc.scale / 1e3, "method": r["method"],
               "objective": r["objective"], "runtime_s": r["runtime_s"],
               "length_km": r["length"] * sc.scale / 1e3 if np.isfinite(r["length"]) else math.nan,
               "feasible": bool(r["feasible"]), "status": r["status"], "violations": r.get("violations", ""),
               "worker_peak_rss_mb": r.get("worker_peak_rss_mb", math.nan), "route_file": r["route_file"]}
        if r["route_file"]:
            routes[key] = read_route(r["route_file"])
            row["segments"] = segment_counts(routes[key])
        metrics[key] = row
    tp_file = shared_path(params.arctic, "test_points.json")
    if not tp_file.is_file():
        raise StageError(f"{tp_file} not found; run the arctic_importance stage first")
    from ..core.io import read_json

    test_points = np.asarray(read_json(tp_file)["points"], float)     # the paper's test points, every setting
    errors = evaluate_routes(routes, {k: by_key[k[:2]].kernel for k in routes},
                             {k: test_points for k in routes}, setup, seeds)
    labels = sorted({k[1] for k in metrics}, key=float)
    low, high = labels[0], labels[-1]
    comp = comparisons(errors, reference="graph", low=low, high=high, seed=cfg.noise_seed, n_boot=cfg.n_boot)
    out: dict = {}
    for key, row in metrics.items():
        st, b, m = key
        if key in errors:
            e = errors[key]
            lo, hi = _mean_interval(e.weighted_rmse, cfg.noise_seed, cfg.n_boot)
            row["cruises"] = {**e.summary(), "weighted_rmse_ci_low": lo, "weighted_rmse_ci_high": hi}
            sc = by_key[key[:2]]
            row["error_split"] = error_split(e.first, np.asarray(routes[key]["measurements"]),
                                             NEAR_LENGTHSCALES * sc.kernel.lengthscale)
            w = sc.test_weights
            # the objective approximates n x the GP-expected weighted squared error (weighted_variance)
            row["objective_per_weight"] = float(row["objective"] / (np.sum(w) if w is not None else
                                                                   len(sc.test_points)))
        if key in comp["vs_reference"]:
            row["vs_graph"] = comp["vs_reference"][key]
        if key in comp["vs_prior"]:
            row["vs_prior"] = comp["vs_prior"][key]
        out.setdefault(st, {}).setdefault(b, {})[m] = row
    high_low = {}
    for (st, m), d in comp["high_vs_low"].items():
        high_low.setdefault(st, {})[m] = d
    bounds = {}
    # the reference: as many stations as the route takes at the budget, placed anywhere greedily for
    # the GP's expected weighted error, with no route joining them (candidates: every fourth water cell)
    counts = {k: int(sc.n_measurements) for k, sc in by_key.items()}
    greedy = greedy_stations(setup, first.kernel, set(counts.values()), candidates=setup.xy[::4])
    g_err = {n: repeated_cruises(setup, first.kernel, x, test_points, seeds) for n, x in greedy.items()}
    for (st, b), sc in by_key.items():
        bound = untouchable_error_bound(setup, sc.budget, NEAR_LENGTHSCALES * sc.kernel.lengthscale, sc.start, sc.goal)
        e = g_err[counts[(st, b)]]
        bound["greedy_stations"] = {"n_stations": counts[(st, b)], "weighted_rmse": float(e.weighted_rmse.mean()),
                                    "expected_weighted_rmse": e.expected_weighted_rmse}
        bounds.setdefault(st, {})[b] = bound
    return out, high_low, bounds, (setup, attrs, routes, errors, low, high)


def _write_cruise_files(routes: dict, by_key: dict, cruise_dir: Path, params: Params) -> list[str]:
    """Every verified route's cruise-plan files (:data:`pipeline.reporting.export.FORMATS`), through the one
    export path that verifies first; ``<scenario>__<method>.<suffix>`` in ``cruise_dir``."""
    from ..reporting.export import CruiseSettings, verify_for_export, write_route_files

    settings = CruiseSettings.from_vessel(params.vessel, params.arctic_plan.departure)
    files = []
    for (st, b, m), route in routes.items():
        sc = by_key[(st, b)]
        verified = verify_for_export(route, sc)
        if not verified.ok:
            continue
        for p in write_route_files(verified, settings, cruise_dir / f"{sc.name}__{m}"):
            files.append(str(p.relative_to(_path("."))) if p.is_relative_to(_path(".")) else str(p))
    return files


def _write_maps(errors: dict, by_key: dict, setup, map_dir: Path) -> list[str]:
    """The GP maps of every route's first cruise as CF-1.8 NetCDF (posterior mean, posterior standard
    deviation, importance-weighted squared error): ``<scenario>__<method>.nc`` in ``map_dir``."""
    from ..reporting.routefiles import write_map_netcdf

    truth = setup.truth
    files = []
    for (st, b, m), e in errors.items():
        sc = by_key[(st, b)]
        rec = e.first
        p = map_dir / f"{sc.name}__{m}.nc"
        write_map_netcdf(p, x=truth.x, y=truth.y, water=truth.water, crs=sc.crs, scale=sc.scale,
                         layers={"posterior_mean": rec.mean, "posterior_std": np.sqrt(rec.var),
                                 "weighted_sq_error": rec.weighted_sq_error},
                         attrs={"title": f"GP map of {m} at {sc.budget * sc.scale / 1e3:.0f} km ({sc.name})",
                                "noise_seed": int(e.seeds[0])})
        files.append(str(p.relative_to(_path("."))) if p.is_relative_to(_path(".")) else str(p))
    return files


def _figures(case: str, label: str, by_key: dict, results: dict, ctx, fig_dir: Path, cartopy_dir) -> dict:
    from ..reporting import arctic_figures as af
    from ..reporting.arctic_tables import best_variant

    setup, attrs, routes, errors, low, high = ctx
    truth = setup.truth
    x, y = truth.x, truth.y
    any_sc = next(iter(by_key.values()))
    km = any_sc.scale / 1e3
    figs = {"truth": af.truth_map(any_sc, x, y, truth.to_grid(setup.truth_values), fig_dir / "truth",
                                  cartopy_dir=cartopy_dir, title=f"Truth: {label}")}
    for st, by_b in results.items():
        panels = []
        for b in (low, high):
            plans = by_b.get(b, {})
            best = best_variant(plans)
            for m in dict.fromkeys(q for q in ("graph", best) if q):
                key = (st, b, m)
                if key not in errors:
                    continue
                e = errors[key]
                sc = by_key[(st, b)]
                figs[f"plan_{st}_B{b}_{m}"] = af.plan_map(
                    sc, routes[key], x, y, e.first.to_grid(e.first.mean), fig_dir / f"plan_{st}_B{b}_{m}",
                    cartopy_dir=cartopy_dir,
                    title=f"{m}, {st}, {sc.budget * km:.0f} km: wRMSE {e.weighted_rmse.mean():.4f}")
                panels.append((f"{m}\n{sc.budget * km:.0f} km, wRMSE {e.weighted_rmse.mean():.4f}",
                               e.first.to_grid(e.first.weighted_sq_error)))
        if panels:
            figs[f"error_maps_{st}"] = af.error_maps(any_sc, x, y, panels, fig_dir / f"error_maps_{st}",
                                                     cartopy_dir=cartopy_dir)
    base = [(f"{st}, budget {by_key[(st, b)].budget * km:.0f} km",
             {m: routes[(st, b, m)] for m in plans if not m.startswith("hierarchical") and (st, b, m) in routes})
            for st, by_b in results.items() for b, plans in by_b.items()]
    base = [(t, rs) for t, rs in base if any(m != "graph" for m in rs)]
    if base:
        figs["baselines"] = af.baselines_map(any_sc, base, fig_dir / "baselines", cartopy_dir=cartopy_dir)
    return {k: [str(p) for p in v] for k, v in figs.items()}


def run_arctic_plan(params: Params, case: str) -> dict:
    """Stage ``arctic_plan@CASE`` (see the module docstring)."""
    from ..core.scenario import save_scenario
    from ..reporting import tables as report
    from ..reporting.arctic_tables import error_rows, estimation_rows
    from ..reporting.export import route_to_geojson
    from .params import data_dir

    cfg = params.arctic_plan
    cp = params.arctic.cases[case]
    out_dir, rep_dir = _path(cfg.out_dir) / case, _path(cfg.report_dir) / case
    base, by_key, rows, skipped = _plan_rows(params, case, out_dir)
    results, high_low, bounds, ctx = _evaluate(params, case, base, by_key, rows)
    setup, attrs, routes, errors, low, high = ctx
    for (st, b), sc in by_key.items():      # each budget's scenario, so `pipeline verify/export` can re-check
        save_scenario(sc, out_dir / "scenarios" / f"{sc.name}.yaml")
    for (st, b, m), route in routes.items():
        write_json(out_dir / "routes" / f"{by_key[(st, b)].name}__{m}.geojson", route_to_geojson(route, by_key[(st, b)]))
    speed, departure = cruise_settings(params)
    cruise = _write_cruise_files(routes, by_key, rep_dir / "cruise_plans", params)
    cruise += _write_maps(errors, by_key, setup, rep_dir / "maps")
    first = next(iter(base.values()))
    result = {
        "case": case, "label": cp.label, "kind": cp.kind,
        "field_source": attrs.get("source", first.meta.get("field_source", "")),
        "field_date": attrs.get("date", first.meta.get("field_date", "")),
        "kernel": first.kernel.as_dict(), "prior_mean": setup.prior_mean,
        "prior_weighted_rmse": setup.prior_weighted_rmse, "n_water_cells": int(len(setup.xy)),
        "budget_unit_km": first.scale / 1e3, "budgets": sorted({b for (_, b) in by_key}, key=float),
        "low_budget": low, "high_budget": high, "skipped_budgets": skipped,
        "n_cruises": cfg.n_cruises, "noise_seed": cfg.noise_seed, "n_boot": cfg.n_boot,
        "ship_speed_knots": speed, "departure": departure,
        "settings": {st: {"label": base[st].meta.get("setting_label", ""), "objective": base[st].meta.get("objective"),
                          "sampling": ({"measurement_spacing": base[st].measurement_spacing}
                                       if base[st].measurement_spacing is not None
                                       else {"n_measurements": base[st].n_measurements}),
                          "n_test_points": int(len(base[st].test_points)),
                          "plans": results.get(st, {}), "high_vs_low": high_low.get(st, {}),
                          "bound": bounds.get(st, {})} for st in base},
    }
    caption = (f"Arctic estimation, {cp.label} ({cp.kind}): importance-weighted RMSE of the GP map over "
               f"{cfg.n_cruises} simulated cruises (mean, 95% bootstrap interval over noise seeds) and its paired "
               f"change against graph-only on the same seeds; prior-only map {setup.prior_weighted_rmse:.4f}. "
               f"Paper: ERA5 sea ice, April 2025, at 4,000 and 6,500 km (its method only). The fields differ "
               f"(product, season, grid), so only the trends are comparable.")
    tables = [str(p) for p in report.write_table(estimation_rows(result), rep_dir / "estimation", caption=caption)]
    tables += [str(p) for p in report.write_table(
        error_rows(result), rep_dir / "where_the_error_is",
        caption=(f"Where the error is, {cp.label}: share of the weighted squared error of the first cruise's map "
                 f"within two kernel length scales of the stations and beyond, and a bound on the share of the "
                 f"prior map's weighted squared error that no route of the budget can bring within two length "
                 f"scales (a band four length scales wide along a route of length B)."))]
    cdir = data_dir(params) / "cartopy"
    figs = _figures(case, cp.label, by_key, results, ctx, rep_dir / "figures", cdir if cdir.is_dir() else None)
    result.update({"tables": tables, "figures": figs, "cruise_plans": cruise})
    write_json(_path(cfg.metrics_dir) / f"{case}.json", result)
    for st, by_b in results.items():
        for b in sorted(by_b, key=float):
            for m, r in by_b[b].items():
                c = r.get("cruises", {})
                vs = r.get("vs_graph")
                rel = "" if not vs else f" ({100 * vs['relative']:+.1f}% vs graph)"
                print(f"arctic_plan@{case}: {st} B={b} {m:22s} J={r['objective']:.4f} "
                      f"wRMSE={c.get('weighted_rmse', math.nan):.4f}{rel} {r['runtime_s']:.1f}s "
                      f"{'verified' if r['feasible'] else 'INFEASIBLE ' + str(r['violations'])}")
    return result
