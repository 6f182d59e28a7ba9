"""The dependency rule: core <- planning <- experiments <- reporting / stages; arctic -> core; no circles."""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

from pipeline.core.paths import PROJECT_ROOT

PKG = PROJECT_ROOT / "pipeline"
#: subpackage -> subpackages it may import (besides itself)
ALLOWED = {
    "core": set(),
    "planning": {"core"},
    "arctic": {"core"},
    "experiments": {"core", "planning"},
    "reporting": {"core", "planning", "experiments"},
    "stages": {"core", "planning", "arctic", "experiments", "reporting"},
}


def _pipeline_imports(path: Path) -> set[str]:
    """Subpackages of ``pipeline`` imported anywhere in ``path`` (relative imports resolved)."""
    sub = path.relative_to(PKG).parts[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level == 1:
                out.add(sub)
            elif node.level == 2:
                out.add((node.module or "").split(".")[0])
            elif (node.module or "").startswith("pipeline."):
                out.add(node.module.split(".")[1])
        elif isinstance(node, ast.Import):
            out.update(a.name.split(".")[1] for a in node.names if a.name.startswith("pipeline."))
    return out


@pytest.mark.parametrize("sub", sorted(ALLOWED))
def test_subpackage_imports_follow_the_rule(sub):
    bad = {}
    for f in sorted((PKG / sub).glob("*.py")):
        extra = _pipeline_imports(f) - ALLOWED[sub] - {sub, ""}
        if extra:
            bad[f.name] = sorted(extra)
    assert not bad, f"pipeline/{sub} imports outside its rule: {bad}"


def test_every_module_lives_in_a_subpackage():
    top = sorted(p.name for p in PKG.glob("*.py"))
    assert top == ["__init__.py", "__main__.py", "cli.py"], top
    assert sorted(p.name for p in PKG.iterdir() if p.is_dir() and p.name != "__pycache__") == sorted(ALLOWED)
