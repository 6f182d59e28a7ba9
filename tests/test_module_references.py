"""Every ``pipeline.x.y`` name and ``pipeline/x.py`` path written in code, tests, docs and
params names a module or object that exists (a rename leaves no stale reference behind).

The API reference build (``.ci/run``) catches stale Sphinx roles; this also catches names in
plain text, comments, YAML and Markdown, and runs with the tests."""
from __future__ import annotations

import importlib
import re

import pytest

from pipeline.core.paths import PROJECT_ROOT

#: Where references are written (generated docs and build output excluded).
SOURCES = (["README.md", "params.yaml", "dvc.yaml", "pyproject.toml"]
           + [p for d in ("pipeline", "tests", "benchmarks", "docs", "notebooks")
              for p in sorted((PROJECT_ROOT / d).rglob("*"))
              if p.suffix in (".py", ".md", ".rst", ".yaml", ".ipynb", ".txt")
              and not {"_build", "_autosummary", "__pycache__"} & set(p.parts)
              and p.name != "test_module_references.py"])      # this file names missing ones on purpose
_DOTTED = re.compile(r"(?<![\w.])pipeline(?:\.[A-Za-z_]\w*)+")
_PATH = re.compile(r"(?<![\w/])pipeline(?:/\w+)+\.py")


def _exists(dotted: str) -> bool:
    parts = dotted.split(".")
    for k in range(len(parts), 0, -1):
        rel = PROJECT_ROOT.joinpath(*parts[:k])
        if rel.with_suffix(".py").is_file() or (rel / "__init__.py").is_file():
            if k == len(parts):             # a module: its file is enough (never run __main__)
                return True
            obj = importlib.import_module(".".join(parts[:k]))
            for name in parts[k:]:
                if not hasattr(obj, name):
                    return False
                obj = getattr(obj, name)
            return True
    return False


def _references():
    for p in SOURCES:
        path = PROJECT_ROOT / p
        if not path.is_file():
            continue
        text = path.read_text(encoding="utf-8", errors="replace")
        rel = path.relative_to(PROJECT_ROOT)
        for i, line in enumerate(text.splitlines(), 1):
            for m in _DOTTED.finditer(line):
                yield str(rel), i, m.group(0).rstrip(".")
            for m in _PATH.finditer(line):
                yield str(rel), i, m.group(0)


def test_the_scan_finds_references():
    refs = list(_references())
    assert len(refs) > 100 and any(r[2] == "pipeline.core.evaluation" for r in refs)


def test_no_stale_module_names():
    stale = []
    for where, line, ref in _references():
        ok = (PROJECT_ROOT / ref).is_file() if ref.endswith(".py") else _exists(ref)
        if not ok:
            stale.append(f"{where}:{line}: {ref}")
    assert not stale, "references to modules or objects that do not exist:\n" + "\n".join(stale)


@pytest.mark.parametrize("ref, ok", [("pipeline.core.evaluation.verify_route", True),
                                     ("pipeline.core.evaluation.no_such_name", False),
                                     ("pipeline.no_such_module", False)])
def test_the_check_tells_names_that_exist(ref, ok):
    assert _exists(ref) == ok
