"""Sphinx configuration of the API reference (``python -m sphinx -W --keep-going -n -b html docs/api
docs/_build/api``): autodoc + autosummary over the whole ``pipeline`` package, numpydoc docstrings,
nitpicky references, so a reference to a module or object that does not exist fails the build."""
from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

project = "ipp-pipeline"
author = "ipp-pipeline developers"
extensions = ["sphinx.ext.autodoc", "sphinx.ext.autosummary", "numpydoc"]
templates_path = ["_templates"]
exclude_patterns = ["_build", "_autosummary/*.rst.tmp"]
root_doc = "index"

# one page per module, generated from the package tree on every build (new modules included)
autosummary_generate = True
autosummary_imported_members = False
autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "none"
autodoc_preserve_defaults = True
# pydantic models: their fields are documented by their own "#:" comments
autodoc_pydantic_model_show_json = False

numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
numpydoc_validation_checks: set = set()

nitpicky = True
# No internet: intersphinx cannot fetch the inventories of third-party projects, so their
# names cannot resolve. Only third-party names are ignored here; every pipeline.* reference
# must resolve.
_THIRD_PARTY = r"(np|numpy|scipy|casadi|ca|shapely|pydantic|xr|xarray|pathlib|typing|collections|abc|os|json|" \
               r"datetime|argparse|matplotlib|plt|cartopy|pyproj|joblib|dask|distributed|cma|cvxpy|gpflow|" \
               r"tensorflow|tf|sgptools|yaml|contextlib|dataclasses|enum|functools|io|re|sys|time|" \
               r"threadpoolctl|tqdm|gpxpy|netCDF4|sklearn|networkx|pyscipopt|highspy|concurrent|multiprocessing)"
nitpick_ignore_regex = [
    (r"py:.*", _THIRD_PARTY + r"(\..*)?"),
    # builtins and typing forms that autodoc writes out as references
    (r"py:.*", r"(int|float|str|bool|bytes|dict|list|tuple|set|frozenset|object|type|None|callable|Callable|"
               r"Any|Optional|Union|Literal|Sequence|Iterable|Iterator|Mapping|Annotated|Path|ndarray|"
               r"Exception|BaseException|ValueError|RuntimeError|KeyError|MemoryError|OSError|TypeError|"
               r"FileNotFoundError|ArithmeticError|ContextManager|Generator|os\.PathLike|PathLike)"),
    # a private helper (leading underscore) has no page by design: a public docstring may still
    # name it with :func: as a pointer for readers of the source
    (r"py:func", r"_[a-z][A-Za-z0-9_]*"),
]



def _public_bases(app, name, obj, options, bases):
    """List only documented (public) base classes: a private base such as a mixin has no page to
    link to."""
    bases[:] = [b for b in bases if not getattr(b, "__name__", "").startswith("_")]


def setup(app):
    app.connect("autodoc-process-bases", _public_bases)


html_theme = "alabaster"
html_static_path: list = []
