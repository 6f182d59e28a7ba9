"""Interrupts always win: SIGINT / SIGTERM during an IPOPT solve end the command with exit 130
and no output; the solver's "failed" solve never becomes a fallback route (it did: exit 0 with
status ``unpolished`` or a graph fallback in 3 of 4 tries, and replan ignored both signals)."""
from __future__ import annotations

import copy
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from tests.conftest import BASE, make_tiny_arctic

ROOT = Path(__file__).resolve().parents[1]

#: Params that make every IPOPT solve long (deterministically: iteration counts and tolerances,
#: not the machine's speed), so the signal lands while a solve runs.
SLOW = {"polish": {"max_iter": 100000, "tol": 1e-12, "rounds": 20, "rel_tol": 0.0, "n_samples": 300},
        "refinement": {"max_iter": 100000, "tol": 1e-12},
        "allocation": {"max_iter": 100000}}


def _in_ipopt(pid: int) -> bool:
    """CasADi loads its IPOPT plugin at the first IPOPT solver it builds."""
    try:
        return "ipopt" in Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return False


def _interrupt(cmd: list[str], sig: int, settle_s: float = 3.0) -> tuple[int, str, str]:
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    deadline = time.monotonic() + 300
    try:
        while not _in_ipopt(proc.pid):
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "IPOPT never started"
            time.sleep(0.05)
        time.sleep(settle_s)                  # inside a solve: allocation, refinement and polish all use IPOPT
        assert proc.poll() is None, "finished before the signal: the solve must be longer"
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=180)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    return proc.returncode, out, err


def _no_outputs(d: Path, names) -> None:
    left = sorted(p.name for p in d.rglob("*") if p.name in names or p.name.startswith("."))
    assert not left, left


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_plan_polish_interrupted_during_ipopt_exits_130_without_output(tmp_path, sig):
    d = copy.deepcopy(BASE)
    d["n_measurements"] = 300
    scen = tmp_path / "s.yaml"
    scen.write_text(yaml.safe_dump(d))
    params = tmp_path / "p.yaml"
    params.write_text(yaml.safe_dump(SLOW))
    out = tmp_path / "r.json"
    code, stdout, err = _interrupt([sys.executable, "-m", "pipeline", "plan", "--scenario", str(scen), "--method",
                                    "hierarchical_polish", "--params", str(params), "--out", str(out)], sig)
    assert code == 130, err
    assert err.strip().splitlines()[-1] == "error: interrupted"
    assert stdout == "" and not out.exists()
    _no_outputs(tmp_path, {"r.json"})


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_replan_interrupted_during_ipopt_exits_130_without_output(tmp_path, sig):
    scen = make_tiny_arctic(tmp_path)
    if scen.is_dir():                                   # the case's directory of scenarios
        scen = scen / "paper.yaml" if (scen / "paper.yaml").is_file() else sorted(scen.glob("*.yaml"))[0]
    # the polish samples at most the route's measurements: as many as SLOW's samples keep it slow
    d = yaml.safe_load(scen.read_text())
    d["n_measurements"] = SLOW["polish"]["n_samples"]
    scen.write_text(yaml.safe_dump(d))
    params = tmp_path / "p.yaml"
    params.write_text(yaml.safe_dump({**SLOW, "data_dir": str(tmp_path / "no_data")}))
    out = tmp_path / "replan_out"
    code, stdout, err = _interrupt([sys.executable, "-m", "pipeline", "replan", "--scenario", str(scen),
                                    "--out-dir", str(out), "--method", "hierarchical_polish",
                                    "--params", str(params)], sig)
    assert code == 130, err
    assert err.strip().splitlines()[-1] == "error: interrupted"
    assert not (out / "replan.json").exists()
    _no_outputs(tmp_path, {"replan.json"})


def test_registry_never_falls_back_on_an_interrupt(scenario, monkeypatch):
    """A solver that swallowed the signal (returned or raised as a failure) still ends in
    KeyboardInterrupt before any fallback is tried."""
    from pipeline.core import interrupts
    from pipeline.planning import registry
    from pipeline.planning.params import PlannerParams

    def swallowed(*a, **k):
        interrupts._received = signal.SIGINT          # what the handler records
        raise RuntimeError("Error in Function::call for 'solver' [IpoptInterface] User_Requested_Stop")

    fallback = registry._fallback_route
    monkeypatch.setattr(registry, "_method", lambda name: swallowed)
    monkeypatch.setattr(registry, "_fallback_route", lambda *a, **k: pytest.fail("fell back on an interrupt"))
    try:
        with pytest.raises(KeyboardInterrupt):
            registry.plan(scenario, "hierarchical", PlannerParams())
    finally:
        interrupts.reset()
    # the same failure without a signal is a fault the registry degrades from
    monkeypatch.setattr(registry, "_fallback_route", fallback)
    monkeypatch.setattr(registry, "_method", lambda name: lambda *a, **k: (_ for _ in ()).throw(RuntimeError("x")))
    assert registry.plan(scenario, "hierarchical", PlannerParams())["status"] == "fallback_graph"


def test_atomic_write_after_an_interrupt_leaves_nothing(tmp_path):
    from pipeline.core import interrupts
    from pipeline.core.io import write_json

    interrupts._received = signal.SIGTERM
    try:
        with pytest.raises(KeyboardInterrupt):
            write_json(tmp_path / "x.json", {"a": 1})
    finally:
        interrupts.reset()
    assert list(tmp_path.iterdir()) == []
