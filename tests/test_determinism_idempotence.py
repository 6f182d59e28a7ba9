"""Same params and seeds: byte-identical route files, results and metrics (runtime fields aside);
an interrupted stage leaves no temporary or half-written file and the next run completes."""
import csv
import json
import re

import pytest
import yaml

from pipeline.cli import main

RUNTIME_KEY = re.compile(r"(_s$|time$|runtime|speedup|seconds)")


def _strip(obj):
    """Drop wall-clock fields (timings, runtimes and speed-ups derived from them) at any depth."""
    if isinstance(obj, dict):
        return {k: _strip(v) for k, v in obj.items() if not RUNTIME_KEY.search(str(k))}
    if isinstance(obj, list):
        return [_strip(v) for v in obj]
    return obj


@pytest.mark.parametrize("method", ["graph", "hierarchical", "cmaes"])
def test_plan_twice_identical(tmp_path, scenario_dict, method):
    scen = tmp_path / "s.yaml"
    scen.write_text(yaml.safe_dump(scenario_dict))
    params = tmp_path / "p.yaml"
    params.write_text("cmaes: {max_iter: 15}\n")
    texts = []
    for k in range(2):
        out = tmp_path / f"r{k}.json"
        assert main(["plan", "--scenario", str(scen), "--method", method, "--out", str(out),
                     "--params", str(params)]) in (0, 3)
        texts.append(json.dumps(_strip(json.loads(out.read_text())), sort_keys=True))
    assert texts[0] == texts[1]


def _bench_params(tmp_path):
    p = tmp_path / "params.yaml"
    p.write_text(yaml.safe_dump({"benchmark_synthetic": {
        "n_instances": 1, "n_jobs": 1, "methods": ["hierarchical", "graph"],
        "out_dir": str(tmp_path / "out"), "report_dir": str(tmp_path / "rep"),
        "metrics": str(tmp_path / "metrics.json"), "speedup_targets": {},
    }}))
    return p


def _outputs(tmp_path):
    return sorted(p for d in ("out", "rep") for p in (tmp_path / d).rglob("*") if p.is_file()) + \
        ([tmp_path / "metrics.json"] if (tmp_path / "metrics.json").exists() else [])


def _hidden_temporaries(tmp_path):
    return [p for p in tmp_path.rglob(".*")]


def test_stage_interrupted_then_rerun_is_complete_and_deterministic(tmp_path, monkeypatch, capsys):
    params = _bench_params(tmp_path)
    from pipeline.reporting import figures

    real = figures.boxplots

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(figures, "boxplots", interrupted)
    assert main(["stage", "benchmark_synthetic", "--params", str(params)]) == 130
    assert "error: interrupted" in capsys.readouterr().err
    assert not _hidden_temporaries(tmp_path)
    assert not (tmp_path / "metrics.json").exists()         # the stage's last output was never written
    with open(tmp_path / "out" / "results.csv") as f:        # what was written is complete
        assert len(list(csv.DictReader(f))) == 2

    monkeypatch.setattr(figures, "boxplots", real)
    runs = []
    for _ in range(2):
        assert main(["stage", "benchmark_synthetic", "--params", str(params)]) == 0
        assert not _hidden_temporaries(tmp_path)
        with open(tmp_path / "out" / "results.csv") as f:
            rows = [{k: v for k, v in r.items() if k not in ("runtime_s", "build_s")} for r in csv.DictReader(f)]
        routes = {p.name: json.dumps(_strip(json.loads(p.read_text())), sort_keys=True)
                  for p in sorted((tmp_path / "out" / "routes").glob("*.json"))}
        metrics = _strip(json.loads((tmp_path / "metrics.json").read_text()))
        scen = {p.name: p.read_bytes() for p in (tmp_path / "out" / "scenarios").glob("*.yaml")}
        tables = {}
        for t in sorted((tmp_path / "rep").glob("*.csv")):
            with open(t) as f:
                tables[t.name] = [_strip(r) for r in csv.DictReader(f)]
        runs.append((rows, routes, metrics, scen, tables))
    assert runs[0] == runs[1]
    assert all(p.stat().st_size > 0 for p in _outputs(tmp_path))


def test_stage_exception_mid_write_leaves_previous_file(tmp_path, monkeypatch):
    """A crash while a file is being written keeps the old complete file, with no temporary beside it."""
    from pipeline.core import io

    target = tmp_path / "metrics.json"
    io.write_json(target, {"v": 1})

    def crash(self, *a, **k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(type(target), "write_text", crash)
    with pytest.raises(OSError):
        io.write_json(target, {"v": 2})
    monkeypatch.undo()
    assert json.loads(target.read_text()) == {"v": 1} and not _hidden_temporaries(tmp_path)
