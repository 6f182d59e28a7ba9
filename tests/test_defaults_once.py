"""Defaults once: the params models hold every default; no function signature repeats one.

A keyword default in ``pipeline/`` mirrors a param when its name is the name of a params field
and its value is that field's default (``level=0.95`` beside ``statistics.level: 0.95``): the two
drift apart silently, and a caller that forgets the keyword gets the copy instead of params.yaml.
"""
from __future__ import annotations

import ast

from pydantic import BaseModel

from pipeline.core.paths import PROJECT_ROOT
from pipeline.stages.params import Params

#: (module path, function, keyword): same name and value as a param, different meaning.
ALLOWED = {
    ("pipeline/core/evaluation.py", "land_crossing", "tol"),   # a length on the map, not a solver tolerance
}


def _param_defaults() -> dict[str, list]:
    """Field name -> the defaults of every params field of that name (all sections, nested models)."""
    out: dict[str, list] = {}

    def walk(model):
        for name, f in model.model_fields.items():
            if isinstance(f.default, BaseModel):
                walk(type(f.default))
            else:
                out.setdefault(name, []).append(f.default)
    walk(Params)
    return out


def _keyword_defaults(tree):
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            a = node.args
            pos = a.posonlyargs + a.args
            defaults = [None] * (len(pos) - len(a.defaults)) + list(a.defaults)
            for arg, d in list(zip(pos, defaults)) + list(zip(a.kwonlyargs, a.kw_defaults)):
                if d is None:
                    continue
                try:
                    yield node.name, arg.arg, ast.literal_eval(d)
                except ValueError:
                    continue


def mirrored_defaults(package=PROJECT_ROOT / "pipeline") -> list[str]:
    """``path:function(keyword=value)`` of every signature default in ``package`` that mirrors a param."""
    params = _param_defaults()
    out = []
    for path in sorted(package.rglob("*.py")):
        rel = str(path.relative_to(package.parent))
        for fn, name, value in _keyword_defaults(ast.parse(path.read_text(encoding="utf-8"))):
            if value is None or (rel, fn, name) in ALLOWED:
                continue
            same = [d for d in params.get(name, []) if type(d) is type(value) and d == value
                    or isinstance(d, (list, tuple)) and isinstance(value, (list, tuple)) and list(d) == list(value)]
            if same:
                out.append(f"{rel}:{fn}({name}={value!r})")
    return out


def test_no_signature_default_mirrors_a_param():
    found = mirrored_defaults()
    assert not found, ("signature defaults that repeat a params default (take the value from the params "
                       "section instead):\n" + "\n".join(found))


def test_the_scan_finds_a_mirrored_default(tmp_path):
    (tmp_path / "pkg").mkdir()
    (tmp_path / "pkg" / "m.py").write_text("def ci(x, *, level: float = 0.95, seed=0, other=7.5):\n    pass\n"
                                                "def ok(x, level=0.9, tol=None):\n    pass\n")
    assert mirrored_defaults(tmp_path / "pkg") == ["pkg/m.py:ci(level=0.95)", "pkg/m.py:ci(seed=0)"]
