"""The error a stage raises when its inputs are missing or unusable."""
from __future__ import annotations

from ..core.errors import PipelineError

__all__ = ["StageError"]


class StageError(PipelineError, RuntimeError):
    """A stage cannot run with the given inputs."""
