"""dvc.yaml is always right: every module a stage can import is one of its deps,
and every params key a stage declares (and so may read) is listed for it."""
from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest
import yaml

from pipeline.core.paths import PROJECT_ROOT
from pipeline.stages import STAGES
from pipeline.stages.params import ParamsError, params_from_dict, restrict

_RAW = yaml.safe_load((PROJECT_ROOT / "dvc.yaml").read_text())["stages"]
_PARAMS = yaml.safe_load((PROJECT_ROOT / "params.yaml").read_text())


def _lookup(dotted: str):
    v = _PARAMS
    for k in dotted.split("."):
        v = v[k]
    return v


def _expand(obj, key: str | None):
    """``obj`` with DVC's ``${key}`` (the foreach key) and ``${a.b}`` (params.yaml) filled in."""
    if isinstance(obj, str):
        if key is not None:
            obj = obj.replace("${key}", key)
        return re.sub(r"\$\{([\w.]+)\}", lambda m: str(_lookup(m.group(1))), obj)
    if isinstance(obj, list):
        return [_expand(x, key) for x in obj]
    if isinstance(obj, dict):
        return {_expand(k, key): _expand(v, key) for k, v in obj.items()}
    return obj


def _stage_defs() -> dict:
    """Stage name -> its definition, a ``foreach`` stage by its first item (every item has the same shape)."""
    out = {}
    for name, st in _RAW.items():
        if "foreach" in st:
            fe = st["foreach"]
            m = re.fullmatch(r"\$\{([\w.]+)\}", fe) if isinstance(fe, str) else None
            items = _lookup(m.group(1)) if m else fe
            assert isinstance(items, dict) and items, f"foreach of {name} must be a non-empty mapping"
            out[name] = _expand(st["do"], next(iter(items)))
            out[name]["foreach_keys"] = list(items)
        else:
            out[name] = _expand(st, None)
    return out


DVC = _stage_defs()
PKG = PROJECT_ROOT / "pipeline"
#: Modules every ``python -m pipeline stage NAME`` runs through; only their
#: module-level imports count (their functions serve other commands).
ENTRY = ["pipeline", "pipeline.__main__", "pipeline.cli", "pipeline.stages", "pipeline.stages.params"]
#: "package.module:function" strings in a registry are lazy imports.
_LAZY = re.compile(r"^(pipeline(?:\.\w+)+):\w+$")


def _module_file(mod: str) -> Path | None:
    rel = Path(*mod.split("."))
    for cand in (PROJECT_ROOT / rel.with_suffix(".py"), PROJECT_ROOT / rel / "__init__.py"):
        if cand.is_file():
            return cand
    return None


def _resolve(mod: str, node: ast.ImportFrom) -> list[str]:
    """Absolute module names an ``ImportFrom`` in module ``mod`` may load."""
    if node.level:
        is_pkg = _module_file(mod).name == "__init__.py"
        parts = mod.split(".") if is_pkg else mod.split(".")[:-1]
        parts = parts[: len(parts) - (node.level - 1)]
        base = ".".join(parts + ([node.module] if node.module else []))
    else:
        base = node.module or ""
    out = [base]
    out += [f"{base}.{a.name}" for a in node.names]          # "from pkg import module"
    return [m for m in out if m.startswith("pipeline") and _module_file(m)]


def _imports(mod: str, module_level_only: bool) -> set[str]:
    tree = ast.parse(_module_file(mod).read_text())
    nodes = tree.body if module_level_only else list(ast.walk(tree))
    found: set[str] = set()
    for node in nodes:
        if isinstance(node, ast.ImportFrom):
            found.update(_resolve(mod, node))
        elif isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name.startswith("pipeline") and _module_file(a.name))
        elif (not module_level_only and isinstance(node, ast.Constant) and isinstance(node.value, str)
              and mod != "pipeline.stages"):
            m = _LAZY.match(node.value)
            if m and _module_file(m.group(1)):
                found.add(m.group(1))
    # importing a.b.c runs a/__init__ and a/b/__init__ too
    for m in list(found):
        parts = m.split(".")
        found.update(".".join(parts[:k]) for k in range(1, len(parts)))
    return found


def closure(stage: str) -> set[Path]:
    """Files of every pipeline module stage ``stage`` may execute."""
    target = STAGES[stage][0].split(":")[0]
    seen: set[str] = set()
    todo = [(m, True) for m in ENTRY] + [(target, False)]
    while todo:
        mod, top = todo.pop()
        key = f"{mod}|{top}"
        if key in seen:
            continue
        seen.add(key)
        for m in _imports(mod, top):
            todo.append((m, top and m in ENTRY))
    return {_module_file(k.split("|")[0]).resolve() for k in seen}


def test_entry_modules_import_nothing_heavy_at_module_level():
    # the CLI imports each command's modules inside the command, so a stage's
    # closure holds only what that stage runs
    for mod in ENTRY:
        heavy = {m for m in _imports(mod, True) if m.startswith(("pipeline.planning.", "pipeline.reporting."))}
        assert heavy <= {"pipeline.planning.params"}, (mod, heavy)


def _covered(path: Path, deps: list[str]) -> bool:
    for d in deps:
        p = (PROJECT_ROOT / d).resolve()
        if path == p or p in path.parents:
            return True
    return False


@pytest.mark.parametrize("stage", sorted(STAGES))
def test_every_imported_module_is_a_dependency(stage):
    assert stage in DVC, f"stage {stage} is not in dvc.yaml"
    deps = DVC[stage]["deps"]
    missing = sorted(str(p.relative_to(PROJECT_ROOT)) for p in closure(stage) if not _covered(p, deps))
    assert not missing, f"dvc.yaml stage {stage} imports modules it does not depend on: {missing}"


@pytest.mark.parametrize("stage", sorted(STAGES))
def test_every_declared_params_key_is_listed(stage):
    from pipeline.stages import stage_keys

    listed = [p if isinstance(p, str) else next(iter(p)) for p in DVC[stage].get("params", [])]
    case = DVC[stage].get("foreach_keys", [None])[0]
    for key in stage_keys(stage, case):
        assert any(key == k or key.startswith(k + ".") for k in listed), \
            f"dvc.yaml stage {stage} reads params key {key!r} but does not list it"


def test_dvc_stages_are_the_registry():
    from pipeline.stages import CASE_STAGES

    assert set(DVC) == set(STAGES)
    for name, (target, _) in STAGES.items():
        if name in CASE_STAGES:
            case = DVC[name]["foreach_keys"][0]
            assert DVC[name]["cmd"] == f"python -m pipeline stage {name}@{case}"
            assert DVC[name]["foreach_keys"] == list(_PARAMS["arctic"]["cases"])
        else:
            assert "foreach_keys" not in DVC[name], name
            assert DVC[name]["cmd"] == f"python -m pipeline stage {name}"


def test_closure_sees_lazy_imports():
    files = {str(p.relative_to(PROJECT_ROOT)) for p in closure("benchmark_synthetic")}
    # the method registry loads planners lazily from "module:function" strings
    assert "pipeline/planning/baselines.py" in files and "pipeline/planning/refinement.py" in files
    assert "pipeline/arctic/ingest.py" not in files
    assert "pipeline/planning/registry.py" not in {str(p.relative_to(PROJECT_ROOT)) for p in closure("arctic_frame")}


def test_a_stage_cannot_read_an_undeclared_key():
    view = restrict(params_from_dict({}), ("arctic.frame", "arctic.out_dir"), "arctic_frame")
    assert view.arctic.frame.crs == "EPSG:3413" and view.arctic.out_dir
    with pytest.raises(ParamsError, match="stage 'arctic_frame' reads params key 'arctic.roadmap'"):
        view.arctic.roadmap
    with pytest.raises(ParamsError, match="'graph'"):
        view.graph


def test_method_names_are_the_registry():
    from typing import get_args

    from pipeline.planning.params import MethodName
    from pipeline.planning.registry import METHODS

    assert set(get_args(MethodName)) == set(METHODS)
