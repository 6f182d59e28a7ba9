"""Worker processes never outlive the process that runs the benchmark."""
import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux-only")

SCRIPT = textwrap.dedent('''
    import sys
    from pathlib import Path
    from pipeline.core.scenario import load_scenario
    from pipeline.experiments.runner import run_pairs
    from pipeline.planning.params import PlannerParams

    if __name__ == "__main__":
        s = load_scenario(sys.argv[1])
        # every job runs for its whole 60 s cap, far longer than the test waits
        slow = PlannerParams().with_overrides({"cmaes": {"max_iter": 10**7, "time_limit_s": 60.0}})
        run_pairs([s] * 6, ["cmaes"], slow, Path(sys.argv[2]), n_jobs=2, backend="processes")
''')


def _workers(pid: int) -> list[int]:
    try:
        kids = open(f"/proc/{pid}/task/{pid}/children").read().split()
    except OSError:
        return []
    out = []
    for k in kids:
        try:
            if b"spawn_main" in open(f"/proc/{k}/cmdline", "rb").read():
                out.append(int(k))
        except OSError:
            pass
    return out


def _alive(pid: int) -> bool:
    try:
        state = [ln for ln in open(f"/proc/{pid}/status") if ln.startswith("State:")][0]
    except (OSError, IndexError):
        return False
    return "Z" not in state.split()[1]


def _start(tmp_path, scenario_dict):
    from pipeline.core.scenario import save_scenario, scenario_from_dict

    path = tmp_path / "s.yaml"
    save_scenario(scenario_from_dict(scenario_dict), path)
    script = tmp_path / "run.py"
    script.write_text(SCRIPT)
    proc = subprocess.Popen([sys.executable, str(script), str(path), str(tmp_path / "out")],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    kids: list[int] = []
    while time.time() < deadline and len(kids) < 2:
        time.sleep(0.2)
        kids = _workers(proc.pid)
    assert len(kids) == 2, "the pool did not start its two workers"
    time.sleep(3.0)                       # let the workers pass their initializer
    return proc, kids


def _wait_gone(kids, seconds=30.0) -> list[int]:
    deadline = time.time() + seconds
    while time.time() < deadline and any(_alive(k) for k in kids):
        time.sleep(0.2)
    return [k for k in kids if _alive(k)]


def test_workers_die_when_their_parent_is_killed(tmp_path, scenario_dict):
    proc, kids = _start(tmp_path, scenario_dict)
    proc.kill()                           # SIGKILL: no handler in the parent can run
    proc.wait()
    left = _wait_gone(kids, 10.0)
    for k in left:
        os.kill(k, signal.SIGKILL)
    assert not left, f"workers {left} outlived their killed parent"


def test_interrupt_stops_the_workers(tmp_path, scenario_dict):
    proc, kids = _start(tmp_path, scenario_dict)
    proc.send_signal(signal.SIGINT)      # KeyboardInterrupt in the parent: stop_workers
    proc.wait(timeout=60)
    left = _wait_gone(kids, 10.0)
    for k in left:
        os.kill(k, signal.SIGKILL)
    assert not left


def test_slow_pairs_are_submitted_first_and_rows_keep_their_order(tmp_path, scenario_dict):
    """Longest-processing-time order: baselines, then the coupled variants, then the rest, the
    larger budget first within a rank; the rows still come back in (scenario, method) order, and
    each group of plan_budgets gets its own rows."""
    import dataclasses

    from pipeline.core.scenario import scenario_from_dict
    from pipeline.experiments.budgets import plan_budgets
    from pipeline.experiments.runner import submission_order
    from pipeline.planning.params import PlannerParams

    sc = scenario_from_dict(scenario_dict)
    lo = dataclasses.replace(sc, name="lo", budget=sc.budget)
    hi = dataclasses.replace(sc, name="hi", budget=sc.budget * 1.5)
    pairs = [(lo, "graph"), (lo, "hierarchical"), (lo, "cmaes_warm"), (hi, "hierarchical"), (hi, "graph"),
             (hi, "hierarchical_coupled")]
    order = submission_order(pairs)
    assert [pairs[i][1] for i in order] == ["cmaes_warm", "hierarchical_coupled", "hierarchical", "hierarchical",
                                            "graph", "graph"]
    assert [pairs[i][0].name for i in order][2:] == ["hi", "lo", "hi", "lo"]
    a, b = plan_budgets([([lo, hi], ["graph"]), ([hi, lo], ["graph"])], PlannerParams(), tmp_path / "p",
                        n_jobs=1, backend="processes")
    assert [(r["instance"], r["method"], r["budget_label"]) for r in a] == [
        (0, "graph", f"{lo.budget:g}"), (1, "graph", f"{hi.budget:g}")]
    assert [(r["instance"], r["budget_label"]) for r in b] == [(0, f"{hi.budget:g}"), (1, f"{lo.budget:g}")]
