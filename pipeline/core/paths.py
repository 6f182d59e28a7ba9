"""Where the project and its data live: the one rule for relative paths and the data directory."""
from __future__ import annotations

import os
from pathlib import Path

__all__ = ["PROJECT_ROOT", "DATA_DIR_ENV", "project_path", "resolve_data_dir"]

#: The repository root (the directory holding ``params.yaml`` and ``dvc.yaml``).
PROJECT_ROOT = Path(__file__).resolve().parents[2]

#: Environment variable naming the shared data directory.
DATA_DIR_ENV = "PIPELINE_DATA_DIR"


def project_path(p: str | Path) -> Path:
    """``p`` as an absolute path; relative paths are taken from the project root."""
    p = Path(p)
    return p if p.is_absolute() else PROJECT_ROOT / p


def resolve_data_dir(explicit: str | os.PathLike | None = None) -> Path:
    """The shared data directory.

    Precedence: ``explicit`` (from params) > environment variable
    ``PIPELINE_DATA_DIR`` > ``<project root>/../shared/data``. Relative paths
    are taken relative to the project root.
    """
    raw = explicit if explicit not in (None, "") else os.environ.get(DATA_DIR_ENV) or None
    p = Path(raw) if raw is not None else PROJECT_ROOT.parent / "shared" / "data"
    if not p.is_absolute():
        p = PROJECT_ROOT / p
    return p
