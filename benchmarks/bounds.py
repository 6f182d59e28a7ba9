"""The documented input bounds, run at their maxima (``python benchmarks/bounds.py``).

Each case writes a scenario at one bound of :data:`pipeline.core.scenario.LIMITS`
(or a file at the size limit of :mod:`pipeline.core.io`) and runs, in a fresh
process, what a user would: ``load`` (parse + validate), ``verify`` of a route,
``plan --method graph`` where a graph is given, or the evaluator for the
measurement/test-point bounds. Prints wall time and peak RSS per case; the
numbers of the last run are in docs/validation.md ("Bounds") with the load.

Options: ``--cases polygon_vertices obstacles ...`` (default: all), ``--quick``
(a tenth of every bound, to check the script itself).
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

from pipeline.core.io import MAX_TEXT_BYTES
from pipeline.core.scenario import LIMITS
from pipeline.core.schema import MAX_YAML_BYTES


def _base(n_test=20, n_meas=20) -> dict:
    rng = np.random.default_rng(0)
    return {"name": "bound", "domain": {"xmin": 0.0, "xmax": 100.0, "ymin": 0.0, "ymax": 100.0},
            "obstacles": [], "kernel": {"lengthscale": 5.0, "variance": 1.0, "noise_variance": 0.1},
            "test_points": rng.uniform(1, 99, (n_test, 2)).tolist(), "start": [0.5, 0.5], "goal": [99.5, 99.5],
            "budget": 400.0, "n_measurements": n_meas}


def _grid_graph(n_side: int, lo=0.5, hi=99.5, diagonals=False) -> dict:
    xs = np.linspace(lo, hi, n_side)
    v = [[float(x), float(y)] for x in xs for y in xs]
    e = []
    for i in range(n_side):
        for j in range(n_side):
            k = n_side * i + j
            if i + 1 < n_side:
                e.append([k, k + n_side])
            if j + 1 < n_side:
                e.append([k, k + 1])
            if diagonals and i + 1 < n_side and j + 1 < n_side:
                e.append([k, k + n_side + 1])
                e.append([k + 1, k + n_side])
    return {"vertices": v, "edges": e}


def _ngon(cx, cy, r, k) -> dict:
    a = np.linspace(0, 2 * np.pi, k, endpoint=False)
    return {"type": "polygon", "vertices": np.c_[cx + r * np.cos(a), cy + r * np.sin(a)].tolist()}


def case(name: str, f: float) -> tuple[dict, list[str]]:
    """(scenario mapping, steps) of one case at fraction ``f`` of its bound."""
    L = LIMITS
    if name == "polygon_vertices":            # one polygon at the vertex bound, a graph around it
        d = _base()
        d["obstacles"] = [_ngon(50, 50, 20, max(3, int(f * L["polygon_vertices"])))]
        g = _grid_graph(8)
        keep = [i for i, (x, y) in enumerate(g["vertices"]) if np.hypot(x - 50, y - 50) > 21]
        idx = {k: i for i, k in enumerate(keep)}
        d["graph"] = {"vertices": [g["vertices"][k] for k in keep],
                      "edges": [[idx[a], idx[b]] for a, b in g["edges"] if a in idx and b in idx]}
        return d, ["load", "plan_graph", "verify"]
    if name == "total_polygon_vertices":      # 100 polygons of 1000 vertices
        d = _base()
        n = max(1, int(f * L["total_polygon_vertices"] / L["polygon_vertices"]))
        c = np.linspace(5, 95, int(np.ceil(np.sqrt(n))))
        d["obstacles"] = [_ngon(x, y, 2.0, L["polygon_vertices"]) for x in map(float, c) for y in map(float, c)][:n]
        d["start"], d["goal"] = [0.5, 0.5], [99.5, 0.5]
        return d, ["load", "verify"]
    if name == "obstacles":                   # one small square in every cell of a 70 x 70 grid graph
        d = _base()
        side = min(70, int(np.sqrt(f * L["graph_vertices"])))
        g = _grid_graph(side, 1e-3, 100.0 - 1e-3)
        xs = np.linspace(1e-3, 100.0 - 1e-3, side)
        c = (xs[:-1] + xs[1:]) / 2
        h = float(0.2 * (xs[1] - xs[0]))
        d["obstacles"] = [{"type": "polygon", "vertices": [[x - h, y - h], [x + h, y - h], [x + h, y + h], [x - h, y + h]]}
                          for x in map(float, c) for y in map(float, c)][:L["obstacles"]]
        d["graph"] = g
        d["start"], d["goal"] = list(g["vertices"][0]), list(g["vertices"][-1])
        d["budget"] = 250.0
        return d, ["load", "plan_graph", "verify"]
    if name == "graph":                       # 5000 vertices, ~50000 edges (grid with diagonals: ~4 per vertex)
        d = _base()
        side = int(np.sqrt(f * L["graph_vertices"]))
        g = _grid_graph(side, diagonals=True)
        d["graph"] = g
        d["start"], d["goal"] = list(g["vertices"][0]), list(g["vertices"][-1])
        d["budget"] = 150.0
        return d, ["load", "plan_graph", "verify"]
    if name == "measurements_test_points":    # the evaluator at 2000 measurements x 10000 test points
        d = _base(n_test=max(1, int(f * L["test_points"])), n_meas=max(2, int(f * L["n_measurements"])))
        return d, ["load", "evaluate"]
    raise SystemExit(f"unknown case {name}")


def _child(path: str, steps: list[str]) -> dict:
    """Run ``steps`` on the scenario file ``path`` in this process; timings in seconds."""
    from pipeline.core.evaluation import evaluate_path, polyline_length, verify_route
    from pipeline.core.scenario import load_scenario, scenario_hash
    from pipeline.planning.params import PlannerParams
    from pipeline.planning.registry import plan

    out = {}
    t = time.perf_counter()
    sc = load_scenario(path)
    out["load_s"] = time.perf_counter() - t
    path_pts = np.vstack([sc.start, sc.goal])
    route = None
    if "plan_graph" in steps:
        t = time.perf_counter()
        route = plan(sc, "graph", PlannerParams(), fallback=False)
        out["plan_graph_s"] = time.perf_counter() - t
        out["plan_status"] = route["status"]
    if "evaluate" in steps:
        t = time.perf_counter()
        evaluate_path(sc, path_pts)
        out["evaluate_s"] = time.perf_counter() - t
    if "verify" in steps:
        if route is None:
            j, meas = evaluate_path(sc, path_pts)
            route = {"scenario_sha256": scenario_hash(sc), "path": path_pts.tolist(), "measurements": meas.tolist(),
                     "length": polyline_length(path_pts), "objective": j}
        t = time.perf_counter()
        verify_route(sc, route)
        out["verify_s"] = time.perf_counter() - t
    out["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return out


def _file_size_case(tmp: Path) -> dict:
    """Parse time of a YAML file at the YAML size limit and a JSON route at the JSON limit."""
    out = {}
    n = MAX_YAML_BYTES // 22
    (tmp / "big.yaml").write_text("v:\n" + "".join(f"- [{i % 97}.25, 1.5]\n" for i in range(n))[:MAX_YAML_BYTES - 3])
    t = time.perf_counter()
    r = subprocess.run([sys.executable, "-c", "import sys; from pipeline.core.schema import load_yaml; "
                        "load_yaml(sys.argv[1])", str(tmp / "big.yaml")], capture_output=True, text=True)
    out["yaml_limit_mib"] = MAX_YAML_BYTES / 2**20
    out["yaml_parse_s"] = time.perf_counter() - t
    out["yaml_ok"] = r.returncode == 0 or r.stderr[-200:]
    k = MAX_TEXT_BYTES // 40
    (tmp / "big.json").write_text(json.dumps({"path": [[1.234567891, 2.345678912]] * k})[:MAX_TEXT_BYTES - 2] + "]}")
    t = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import sys; from pipeline.core.io import read_json; "
                    "read_json(sys.argv[1])", str(tmp / "big.json")], capture_output=True)
    out["json_limit_mib"] = MAX_TEXT_BYTES / 2**20
    out["json_parse_s"] = time.perf_counter() - t
    return out


CASES = ("polygon_vertices", "total_polygon_vertices", "obstacles", "graph", "measurements_test_points", "file_size")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=CASES)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--child", nargs=2, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.child:
        print(json.dumps(_child(a.child[0], a.child[1].split(","))))
        return
    f = 0.1 if a.quick else 1.0
    print(f"load average {os.getloadavg()[0]:.2f} (2 cores); fraction of each bound: {f:g}", flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for name in a.cases:
            if name == "file_size":
                print(json.dumps({"case": name, **_file_size_case(tmp)}), flush=True)
                continue
            d, steps = case(name, f)
            p = tmp / f"{name}.yaml"
            p.write_text(yaml.safe_dump(d))
            t = time.perf_counter()
            r = subprocess.run([sys.executable, __file__, "--child", str(p), ",".join(steps)],
                               capture_output=True, text=True)
            res = json.loads(r.stdout) if r.returncode == 0 else {"error": r.stderr.strip().splitlines()[-1:]}
            print(json.dumps({"case": name, "file_mib": round(p.stat().st_size / 2**20, 2),
                              "total_s": round(time.perf_counter() - t, 1),
                              **{k: (round(v, 2) if isinstance(v, float) else v) for k, v in res.items()}}),
                  flush=True)


if __name__ == "__main__":
    main()
