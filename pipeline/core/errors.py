"""The one base class of errors that mean "bad input or an unanswerable problem".

Every module's own error (``ScenarioError``, ``IngestError``, ``GraphError``,
...) derives from :class:`PipelineError`; the command line reports any of
them as a single ``error: ...`` line with exit code 1.
"""
from __future__ import annotations

__all__ = ["PipelineError", "USER_ERRORS"]


class PipelineError(Exception):
    """Base of all user-facing pipeline errors."""


#: What the CLI turns into one line and exit code 1.
USER_ERRORS = (PipelineError, FileNotFoundError)
