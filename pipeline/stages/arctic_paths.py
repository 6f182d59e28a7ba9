"""Where the Arctic stages read and write: one rule per file, shared by every Arctic stage.

Shared outputs (frame, land, roadmap, importance, test points, objective
nodes) live in ``arctic.out_dir``; each case's in ``<out_dir>/cases/<case>``
(its field, truth and, in ``scenarios/``, one scenario per setting), its metrics in
``<arctic.metrics_dir>/<kind>/<case>.json``.
"""
from __future__ import annotations

from pathlib import Path

from ..core.paths import project_path

__all__ = ["shared_path", "shared_metrics", "case_dir", "case_metrics", "scenario_path"]


def shared_path(ap, name: str) -> Path:
    """A file of the chain's shared part: ``<arctic.out_dir>/<name>``."""
    return project_path(ap.out_dir) / name


def shared_metrics(ap, name: str) -> Path:
    """A shared metrics file: ``<arctic.metrics_dir>/<name>``."""
    return project_path(ap.metrics_dir) / name


def case_dir(ap, case: str) -> Path:
    """Where the outputs of ``case`` go: ``<arctic.out_dir>/cases/<case>``."""
    return project_path(ap.out_dir) / "cases" / case


def case_metrics(ap, case: str, kind: str) -> Path:
    """The ``kind`` metrics of ``case`` (``gp``, ``scenarios``): ``<arctic.metrics_dir>/<kind>/<case>.json``
    (one folder per kind, so a stage over all cases depends on the folder)."""
    return project_path(ap.metrics_dir) / kind / f"{case}.json"


def scenario_path(ap, case: str, setting: str) -> Path:
    """The scenario of ``case`` planned with ``setting``: ``<case_dir>/scenarios/<setting>.yaml``."""
    return case_dir(ap, case) / "scenarios" / f"{setting}.yaml"
