"""`dvc exp run -S 'arctic_plan.budgets=[30,50]'` reaches the typed params (a small preset:
a throw-away DVC project whose one stage reads the budgets through :func:`load_params`)."""
from __future__ import annotations

import shutil
import subprocess
import sys

import pytest
import yaml

from pipeline.core.paths import PROJECT_ROOT

pytestmark = pytest.mark.skipif(shutil.which("dvc") is None or shutil.which("git") is None,
                                reason="dvc and git are needed")


def _run(args, cwd):
    return subprocess.run(args, cwd=cwd, capture_output=True, text=True, timeout=300)


def test_exp_run_set_param_reaches_the_stage(tmp_path):
    params = yaml.safe_load((PROJECT_ROOT / "params.yaml").read_text())
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    code = ("from pipeline.stages.params import load_params; import json; "
            "json.dump(load_params('params.yaml').arctic_plan.budgets, open('budgets.json', 'w'))")
    (tmp_path / "dvc.yaml").write_text(yaml.safe_dump({"stages": {"budgets": {
        "cmd": f'{sys.executable} -c "{code}"', "params": ["arctic_plan.budgets"], "outs": ["budgets.json"]}}}))
    for cmd in (["git", "init", "-q"], ["git", "config", "user.email", "t@example.org"],
                ["git", "config", "user.name", "t"], ["dvc", "init", "-q"],
                ["git", "add", "-A"], ["git", "commit", "-qm", "init"]):
        assert _run(cmd, tmp_path).returncode == 0, cmd
    res = _run(["dvc", "exp", "run", "-S", "arctic_plan.budgets=[30,50]"], tmp_path)
    assert res.returncode == 0, res.stderr
    assert yaml.safe_load((tmp_path / "budgets.json").read_text()) == [30.0, 50.0]
    # a value the params model refuses fails the experiment with the one-line message
    res = _run(["dvc", "exp", "run", "-S", "arctic_plan.budgets=[-5]"], tmp_path)
    assert res.returncode != 0 and "arctic_plan.budgets.0 must be > 0" in res.stderr + res.stdout
