"""Interrupts always win: SIGINT / SIGTERM end the command with exit 130 and no output.

A signal can arrive while a solver runs in C++ (IPOPT through CasADi, SCIP through
cvxpy). CasADi polls Python's signal handlers during the solve; the handler's
``KeyboardInterrupt`` then ends the solve as a *failed* one (``User_Requested_Stop``
or a ``RuntimeError``), which the planners would otherwise treat like any solver
failure and fall back from. So the signal is recorded here, and:

* :func:`install` (called once by the command line) makes SIGINT and SIGTERM record
  the signal and raise :class:`KeyboardInterrupt`;
* :func:`check` re-raises :class:`KeyboardInterrupt` when a signal was recorded: it is
  called right after every solver call returns, in the method registry before any
  fallback, and by :func:`pipeline.core.io.atomic_path` before an output is renamed
  into place (so no output is ever written after an interrupt);
* :func:`interrupted` tells the command line to exit 130 even if every layer in
  between swallowed the exception.

Pure standard library; safe to import anywhere.
"""
from __future__ import annotations

import signal
import threading
import time

__all__ = ["install", "check", "guarded", "interrupted", "received", "reset", "track_temp", "untrack_temp",
           "reported", "SIGNALS", "INTERRUPT_STATUSES"]

#: The signals that interrupt a command.
SIGNALS = (signal.SIGINT, signal.SIGTERM)

_received: int | None = None
_raised = False
_reported = threading.Event()
_temps: set[str] = set()
#: Seconds a solve in C++ gets to return after a signal before the process exits 130 itself.
GRACE_S = 5.0
_relay_started = False


def _handler(signum, frame):
    global _received, _raised
    _received = _received or signum
    if not _raised:                 # a second signal during the shutdown is not raised again
        _raised = True
        raise KeyboardInterrupt(signal.Signals(signum).name)


def _relay_sigterm(fd: int) -> None:
    """Make a signal end the process even while code runs in C++.

    Python runs a signal's handler only between bytecodes, so a signal would wait
    until a long IPOPT or SCIP solve ends; and a ``KeyboardInterrupt`` raised in a
    Python function that C++ called back (CasADi's SWIG layer converting an array
    while an expression is built) is swallowed there. This thread is woken at once
    by the signal wakeup fd that Python's C-level handler writes to; it records the
    signal, turns SIGTERM into SIGINT (SCIP stops on SIGINT by itself, CasADi polls
    it in some solves), and if the process is still running :data:`GRACE_S` later
    it removes the temporary files of outputs being written (:func:`track_temp`),
    writes ``error: interrupted`` (unless the error boundary already did) and exits
    130 itself.
    """
    import os

    global _received
    while True:
        try:
            b = os.read(fd, 1)
        except OSError:
            return
        if not b:
            return
        if b[0] not in SIGNALS:
            continue
        if _received is None:
            _received = b[0]        # recorded even if a solver consumes the signal before Python sees it
        if b[0] == signal.SIGTERM:
            os.kill(os.getpid(), signal.SIGINT)
        time.sleep(GRACE_S)
        # still running (a daemon thread dies with its process): a solve in C++ that polls
        # no signal, or an interrupt some layer swallowed. Nothing finished has been written
        # after the signal (outputs are renamed into place only after interrupts.check());
        # half-written ones go now
        for tmp in list(_temps):
            try:
                os.unlink(tmp)
            except OSError:
                pass
        if not _reported.is_set():
            os.write(2, b"error: interrupted\n")
        os._exit(130)


def track_temp(path) -> None:
    """Record ``path`` as an output being written (removed if the process must exit at once)."""
    _temps.add(str(path))


def untrack_temp(path) -> None:
    """``path`` was renamed into place or removed."""
    _temps.discard(str(path))


def reported() -> None:
    """The error boundary has written the interrupt's line (the relay does not repeat it)."""
    _reported.set()


def install() -> None:
    """Record SIGINT / SIGTERM and raise :class:`KeyboardInterrupt` (main thread only);
    SIGTERM also stops a solve running in C++ (``_relay_sigterm``)."""
    import os

    if threading.current_thread() is not threading.main_thread():
        return
    global _relay_started
    for s in SIGNALS:
        signal.signal(s, _handler)
    if _relay_started:              # one relay thread per process (main() may run many times)
        return
    r, w = os.pipe()
    os.set_blocking(w, False)
    try:
        signal.set_wakeup_fd(w, warn_on_full_buffer=False)
    except ValueError:              # pragma: no cover - not the main thread
        return
    threading.Thread(target=_relay_sigterm, args=(r,), name="sigterm-relay", daemon=True).start()
    _relay_started = True


def received() -> int | None:
    """The number of the signal recorded (None: none)."""
    return _received


def interrupted() -> bool:
    """True once SIGINT or SIGTERM has been received."""
    return _received is not None


#: Solver statuses that only an interrupt produces here: SCIP catches SIGINT itself (the Python
#: handler never runs) and stops with ``userinterrupt``; CasADi consumes a SIGINT it polls
#: during IPOPT and stops with ``User_Requested_Stop`` (no iteration callback is used).
INTERRUPT_STATUSES = ("userinterrupt", "user_requested_stop")


def check(status: str | None = None) -> None:
    """Raise :class:`KeyboardInterrupt` if a signal was received, or the solver ``status``
    says it was interrupted (call after every solver call)."""
    global _received
    if _received is None and status is not None and str(status).strip().lower() in INTERRUPT_STATUSES:
        _received = signal.SIGINT
    if _received is not None:
        raise KeyboardInterrupt(signal.Signals(_received).name)


def reset() -> None:
    """Forget a recorded signal (tests; a process that handled the interrupt and goes on)."""
    global _received, _raised
    _received, _raised = None, False
    _reported.clear()


def guarded(solve, *args, **kwargs):
    """``solve(*args, **kwargs)``, then :func:`check` whether it returned or raised: the one
    wrapper for a solver call (``sol = interrupts.guarded(solver, x0=..., lbg=...)``)."""
    try:
        out = solve(*args, **kwargs)
    finally:
        check()
    stats = getattr(solve, "stats", None)        # a CasADi solver: its return status
    if callable(stats):
        try:
            st = stats()
        except Exception:                        # noqa: BLE001 - no stats is no status
            st = {}
        check(st.get("return_status") if isinstance(st, dict) else None)
    return out
