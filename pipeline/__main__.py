"""``python -m pipeline``: see :mod:`pipeline.cli`."""
# One BLAS/OpenMP thread per process, set before numpy loads: 2 cores, and
# solvers parallelise with processes.
from .core.threads import set_thread_env

set_thread_env()

from .cli import main  # noqa: E402

raise SystemExit(main())
