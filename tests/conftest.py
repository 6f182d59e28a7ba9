"""Shared fixtures: small scenarios built in code (no files from ../shared)."""
from __future__ import annotations

import copy

import numpy as np
import pytest

from pipeline.core.scenario import scenario_from_dict

BASE = {
    "name": "tiny",
    "domain": {"xmin": 0.0, "xmax": 4.0, "ymin": 0.0, "ymax": 4.0},
    "obstacles": [
        {"type": "polygon", "vertices": [[1.5, 1.5], [2.5, 1.5], [2.5, 2.5], [1.5, 2.5]]},
        {"type": "circle", "center": [3.2, 0.8], "radius": 0.3},
    ],
    "graph": {
        "vertices": [[0.5, 0.5], [2.0, 0.5], [3.5, 2.0], [2.0, 3.5], [0.5, 2.0], [3.5, 3.5]],
        "edges": [[0, 1], [1, 2], [2, 5], [0, 4], [4, 3], [3, 5], [2, 3]],
    },
    "kernel": {"lengthscale": 0.5, "variance": 1.0, "noise_variance": 0.1},
    "test_points": [[1.0, 1.0], [3.0, 3.0], [1.0, 3.0], [3.0, 1.5]],
    "start": [0.5, 0.5],
    "goal": [3.5, 3.5],
    "budget": 8.0,
    "n_measurements": 12,
}


@pytest.fixture
def scenario_dict():
    return copy.deepcopy(BASE)


@pytest.fixture
def scenario(scenario_dict):
    return scenario_from_dict(scenario_dict)


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


@pytest.fixture
def uncreatable_dir(tmp_path, monkeypatch):
    """A directory in which no file can be created while ``os.access`` says one can (as ``/proc`` for root).

    Immutable (``chattr +i``, which stops root too) when run as root, else mode 0500;
    ``os.access`` is patched to say yes, so only an actual create finds out.
    """
    import os
    import shutil
    import subprocess

    d = tmp_path / "locked"
    d.mkdir()
    root = os.geteuid() == 0
    if root:
        if not shutil.which("chattr") or subprocess.run(["chattr", "+i", str(d)], capture_output=True).returncode:
            pytest.skip("running as root without chattr +i: no directory refuses a new file")
    else:
        d.chmod(0o500)
    monkeypatch.setattr(os, "access", lambda *a, **k: True)
    try:
        yield d
    finally:
        if root:
            subprocess.run(["chattr", "-i", str(d)], check=True)
        else:
            d.chmod(0o700)

# --------------------------------------------------------------------------- a tiny Arctic-like project

EPSG3413 = "+proj=stere +lat_0=90 +lat_ts=70 +lon_0=-45 +x_0=0 +y_0=0 +datum=WGS84 +units=m +no_defs +type=crs"

#: The tiny project's settings: a fixed count with the trace, underway sampling with the weighted variance.
TINY_SETTINGS = {
    "paper": {"n_measurements": 12, "objective": "trace", "label": "12 measurements, trace"},
    "underway": {"measurement_spacing": 0.5, "objective": "weighted_variance", "label": "every 50 km, map"},
}


def make_tiny_arctic(root, case: str = "tiny"):
    """A small georeferenced project (EPSG:3413, 100 km units) laid out under ``root`` as the Arctic
    stages write it: shared files in ``data/processed/arctic`` (importance, test points, land, objective
    nodes), the case's truth and one scenario per setting of :data:`TINY_SETTINGS` in
    ``cases/<case>/``, and the shared metrics. Returns the path of the ``paper`` setting's scenario."""
    import json

    import xarray as xr

    from pipeline.core.scenario import save_scenario, scenario_from_dict

    arc = root / "data" / "processed" / "arctic"
    cdir = arc / "cases" / case
    cdir.mkdir(parents=True, exist_ok=True)
    x = np.arange(-12.0 + 0.125, -8.0, 0.25)
    y = np.arange(-15.0 + 0.125, -11.0, 0.25)
    gx, gy = np.meshgrid(x, y)
    sic = np.clip(0.5 + 0.4 * np.sin(gx) * np.cos(0.7 * gy), 0.0, 1.0)
    island = (np.abs(gx + 10.0) < 0.5) & (np.abs(gy + 13.0) < 0.5)
    water = (~island).astype("int8")
    sic = np.where(island, np.nan, sic)
    imp = 0.05 + np.exp(-((gx + 9.0) ** 2 + (gy + 12.0) ** 2) / 0.5)
    xr.Dataset({"sic": (("y", "x"), sic), "water": (("y", "x"), water)}, coords={"x": x, "y": y},
               attrs={"source": "TINY_TEST_FIELD", "date": "2024-08-20"}).to_netcdf(cdir / "truth.nc")
    xr.Dataset({"importance": (("y", "x"), imp)}, coords={"x": x, "y": y}).to_netcdf(arc / "importance.nc")
    sq = [[-10.5, -13.5], [-9.5, -13.5], [-9.5, -12.5], [-10.5, -12.5]]
    (arc / "land.geojson").write_text(json.dumps({"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {}, "geometry": {"type": "Polygon", "coordinates": [sq + [sq[0]]]}}]}))
    tp = [[-11.0, -12.0], [-9.0, -14.0], [-8.8, -12.0], [-11.2, -14.0]]
    (arc / "test_points.json").write_text(json.dumps({"points": tp}))
    from pipeline.arctic.fields import objective_nodes

    nodes, weights = objective_nodes(np.column_stack([gx[water == 1], gy[water == 1]]), imp[water == 1], 12, 0)
    (arc / "objective_nodes.json").write_text(json.dumps({"points": nodes.tolist(), "weights": weights.tolist()}))
    for setting, st in TINY_SETTINGS.items():
        sampling = {k: st[k] for k in ("n_measurements", "measurement_spacing") if k in st}
        pts, w = (tp, None) if st["objective"] == "trace" else (nodes.tolist(), weights.tolist())
        d = {
            "name": f"tiny_arctic_{case}_{setting}",
            "domain": {"xmin": -12.0, "xmax": -8.0, "ymin": -15.0, "ymax": -11.0},
            "obstacles": [{"type": "polygon", "vertices": sq}],
            "graph": {"vertices": [[-11.5, -14.5], [-8.5, -11.5], [-8.5, -14.5], [-11.5, -11.5], [-9.0, -13.0]],
                      "edges": [[0, 2], [2, 4], [4, 1], [0, 3], [3, 1], [2, 1]]},
            "kernel": {"lengthscale": 0.7, "variance": 0.05, "noise_variance": 1e-3},
            "test_points": pts, **({} if w is None else {"test_weights": w}),
            "start": [-11.5, -14.5], "goal": [-8.5, -11.5], "budget": 8.0, **sampling,
            "crs": EPSG3413, "scale": 1e5,
            "meta": {"truth_field": str(cdir / "truth.nc"), "importance_field": str(arc / "importance.nc"),
                     "land_geojson": str(arc / "land.geojson"), "field_source": "TINY_TEST_FIELD",
                     "field_date": "2024-08-20", "gp_prior_mean": 0.5, "case": case, "setting": setting,
                     "setting_label": st["label"], "objective": st["objective"], "start_latlon": [0, 0],
                     "goal_latlon": [0, 0], "region": {"lat_min": 60, "lat_max": 80, "lon_min": -130, "lon_max": -60},
                     "paper_piece_count": 90},
        }
        save_scenario(scenario_from_dict(d), cdir / "scenarios" / f"{setting}.yaml")
    met = root / "metrics" / "arctic"
    (met / "gp").mkdir(parents=True, exist_ok=True)
    (met / "gp" / f"{case}.json").write_text(json.dumps({
        "lengthscale": 0.7, "variance": 0.05, "noise_variance": 1e-3, "field_mean": 0.5, "n_points": 80,
        "paper": {"lengthscale": 1.8, "variance": 0.1, "noise_variance": 0.01}}))
    (met / "obstacles.json").write_text(json.dumps({"piece_count": 1, "paper_piece_count": 90,
                                                    "resolution": "50m", "simplify_tol": 0.075}))
    (met / "roadmap.json").write_text(json.dumps({"n_vertices": 5, "n_edges": 6}))
    return cdir / "scenarios" / "paper.yaml"


@pytest.fixture
def tiny_arctic(tmp_path):
    return make_tiny_arctic(tmp_path)


def tiny_params(root, **plan):
    """Params for the arctic_plan / arctic_summary / arctic_sweep / report stages on
    :func:`make_tiny_arctic`'s project (one case, ``tiny``; both settings)."""
    from pipeline.stages.params import params_from_dict

    r = str(root)
    p = {
        "data_dir": f"{r}/no_data",             # no cartopy dir: maps without Natural Earth (fast)
        "arctic": {"out_dir": f"{r}/data/processed/arctic", "metrics_dir": f"{r}/metrics/arctic",
                   "cases": {"tiny": {"label": "tiny: TINY_TEST_FIELD", "kind": "observations"}},
                   "settings": TINY_SETTINGS},
        "arctic_plan": {"methods": ["hierarchical", "graph"], "baselines": [], "baseline_case": "tiny",
                        "baseline_setting": "paper", "budgets": [6.5, 9.0, 2.0], "n_cruises": 5, "n_boot": 200,
                        "n_jobs": 1, "out_dir": f"{r}/data/processed/arctic/plans",
                        "report_dir": f"{r}/reports/arctic", "metrics_dir": f"{r}/metrics/arctic/plans", **plan},
        "arctic_summary": {"report_dir": f"{r}/reports/arctic/summary", "metrics": f"{r}/metrics/arctic/summary.json",
                           "target_case": "tiny"},
        "arctic_sweep": {"case": "tiny", "setting": "paper", "methods": ["graph"], "budgets": [6.5, 7.5, 8.5],
                         "n_jobs": 1, "out_dir": f"{r}/data/processed/arctic/sweep",
                         "report_dir": f"{r}/reports/arctic_sweep", "metrics": f"{r}/metrics/arctic_sweep.json"},
        "arctic_ice": {"case": "tiny", "report_dir": f"{r}/reports/arctic_ice", "metrics": f"{r}/metrics/ice_plan.json",
                       "ice_metrics": f"{r}/metrics/ice.json", "ice_dir": f"{r}/data/processed/arctic/ice"},
        "replan": {"report_dir": f"{r}/reports/replan", "metrics": f"{r}/metrics/replan.json"},
        "benchmark_synthetic": {"metrics": f"{r}/metrics/benchmark_synthetic.json", "report_dir": f"{r}/reports/synthetic"},
        "benchmark_random": {"metrics": f"{r}/metrics/benchmark_random.json", "report_dir": f"{r}/reports/random"},
        "benchmark_scaling": {"metrics": f"{r}/metrics/benchmark_scaling.json", "report_dir": f"{r}/reports/scaling"},
        "arctic_large": {"metrics": f"{r}/metrics/arctic_large.json"},
        "report": {"out_md": f"{r}/reports/report.md", "out_html": f"{r}/reports/report.html",
                   "results_md": f"{r}/docs/results.md", "metrics": f"{r}/metrics/report.json",
                   "long_benchmark_metrics": f"{r}/metrics/benchmark_random_long.json",
                   "long_benchmark_report_dir": f"{r}/reports/random_long",
                   "full_scaling_metrics": f"{r}/metrics/benchmark_scaling_full.json"},
    }
    return params_from_dict(p)


@pytest.fixture(scope="session")
def tiny_outputs(tmp_path_factory):
    """arctic_plan@tiny, arctic_summary and arctic_sweep run once on the tiny project;
    returns (root, params, plan metrics)."""
    from pipeline.stages.arctic_plan import run_arctic_plan
    from pipeline.stages.arctic_summary import run_arctic_summary
    from pipeline.stages.arctic_sweep import run_arctic_sweep

    root = tmp_path_factory.mktemp("tiny_project")
    make_tiny_arctic(root)
    params = tiny_params(root)
    res = run_arctic_plan(params, "tiny")
    run_arctic_summary(params)
    run_arctic_sweep(params)
    return root, params, res
