"""Small file helpers shared by every stage: atomic writes, strict JSON, safe input reads.

* :func:`check_input_file` / :func:`read_input_bytes`: an input must be a regular
  file (a FIFO, device, socket or directory is refused *before* it is opened, so a
  read never blocks) of at most a given size (checked before parsing);
* :func:`write_json` / :func:`read_json`: the project writes strict JSON (RFC 8259) only:
  ``NaN`` and ``Infinity`` are never written (they become ``null``); reading refuses them
  only when asked (``strict=True``).
"""
from __future__ import annotations

import errno
import json
import os
import tempfile
from contextlib import contextmanager
from pathlib import Path

from . import interrupts
from .errors import PipelineError

__all__ = ["atomic_write_text", "atomic_path", "write_json", "read_json", "write_netcdf", "umask_mode",
           "check_output_path", "InputFileError", "check_input_file", "read_input_bytes", "strict_json",
           "MAX_TEXT_BYTES", "check_output_dir", "OutputWriteError"]

#: Largest text input (scenario / params YAML, route / land JSON) read, in bytes: parsing
#: a file of this size takes seconds (docs/validation.md, "Bounds").
MAX_TEXT_BYTES = 64 * 2**20


class InputFileError(PipelineError, ValueError):
    """An input path that is missing, not a regular file, unreadable or too large."""


class OutputWriteError(OSError):
    """An output that could not be written, named by the caller's path (never the temporary file's).

    ``reason`` is the operating system's (``No space left on device``); the
    command line restates the error with its option (``cannot write --out (...)``).
    """

    def __init__(self, errno_: int | None, reason: str, path: str | Path, what: str = "the output"):
        super().__init__(errno_, f"cannot write {what} ({reason})", str(path))
        self.reason = reason


def _kind(mode: int) -> str:
    import stat as _stat

    for test, name in ((_stat.S_ISDIR, "a directory"), (_stat.S_ISFIFO, "a FIFO (named pipe)"),
                       (_stat.S_ISCHR, "a character device"), (_stat.S_ISBLK, "a block device"),
                       (_stat.S_ISSOCK, "a socket")):
        if test(mode):
            return name
    return "not a regular file"


def check_input_file(path: str | Path, what: str = "file", max_bytes: int | None = MAX_TEXT_BYTES) -> int:
    """Size in bytes of the regular file ``path``; :class:`InputFileError` naming it otherwise.

    Refused without opening: a missing path, a broken symlink or a symlink loop,
    a directory, FIFO, device or socket, and (when ``max_bytes`` is given) a
    file larger than ``max_bytes``.
    """
    import stat as _stat

    try:
        st = os.stat(path)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise InputFileError(f"{what} {path}: symlink loop (too many levels of symbolic links)") from None
        if exc.errno in (errno.ENOENT, errno.ENOTDIR):
            raise InputFileError(f"{what} not found: {path}") from None
        raise InputFileError(f"{what} {path} cannot be read: {exc.strerror}") from None
    if not _stat.S_ISREG(st.st_mode):
        raise InputFileError(f"{what} {path} is {_kind(st.st_mode)}, not a regular file")
    if max_bytes is not None and st.st_size > max_bytes:
        raise InputFileError(f"{what} {path} has {st.st_size} bytes; at most {max_bytes} "
                             f"({max_bytes / 2**20:g} MiB) are read")
    return int(st.st_size)


def read_input_bytes(path: str | Path, what: str = "file", max_bytes: int = MAX_TEXT_BYTES) -> bytes:
    """The bytes of the regular file ``path`` (:func:`check_input_file` first).

    Opened non-blocking and checked again on the open descriptor, so a path
    swapped for a FIFO after the first check still cannot block the read; at
    most ``max_bytes + 1`` bytes are ever read.
    """
    import stat as _stat

    check_input_file(path, what, max_bytes)
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except OSError as exc:
        raise InputFileError(f"{what} {path} cannot be read: {exc.strerror}") from None
    with os.fdopen(fd, "rb") as f:
        if not _stat.S_ISREG(os.fstat(f.fileno()).st_mode):
            raise InputFileError(f"{what} {path} is {_kind(os.fstat(f.fileno()).st_mode)}, not a regular file")
        data = f.read(max_bytes + 1)
    if len(data) > max_bytes:
        raise InputFileError(f"{what} {path} has more than {max_bytes} bytes; at most {max_bytes} are read")
    return data


def umask_mode() -> int:
    """The mode a new file gets from ``open()``: ``0o666 & ~umask``.

    ``tempfile.mkstemp`` creates files with mode 0600 whatever the umask; the
    atomic writes below restore the ordinary mode before renaming.
    """
    old = os.umask(0o022)
    os.umask(old)
    return 0o666 & ~old


def _refuse_special(path: Path, what: str = "output path") -> None:
    """A device, FIFO or socket is never replaced by a regular file (``--out /dev/full``).

    ``os.stat`` follows symlinks, so a link to one (``/dev/stdout`` when stdout
    is a pipe or a terminal) is refused the same way; ``what`` names the path
    in the message (the option, at the command line).
    """
    import stat as _stat

    try:
        mode = os.stat(path).st_mode
    except OSError:
        return
    if not _stat.S_ISREG(mode) and not _stat.S_ISDIR(mode):
        raise FileExistsError(errno.EEXIST, f"{what} exists and is {_kind(mode)}, not a regular file "
                                            f"(it is never replaced)", str(path))


def _write_target(path: Path, what: str = "output path") -> Path:
    """The file an output at ``path`` is written to: ``path`` itself, or the target of the symlink ``path``.

    A symlink is written through (the temporary file goes beside its target and
    is renamed onto it), so the link stays a link. Its target must be a regular
    file or a new name in an existing directory; a dangling link whose
    directory is missing and a symlink loop are refused (:class:`OSError`
    naming ``path``).
    """
    if not path.is_symlink():
        return path
    target = Path(os.path.realpath(path))
    if target.is_symlink():                  # realpath stops at a loop
        raise OSError(errno.ELOOP, f"{what} is a symlink loop", str(path))
    if not target.exists() and not target.parent.is_dir():
        raise FileNotFoundError(errno.ENOENT, f"{what} is a symlink to {target}, whose directory does not exist "
                                              f"(a symlink is written through to its target)", str(path))
    return target


def _temp_affixes(target: Path) -> tuple[str, str]:
    """Prefix and suffix of the temporary file beside ``target``.

    The suffix is the target's (a writer may pick its format from it); the
    prefix keeps at most 64 characters of the name, so the temporary name stays
    within the 255 bytes a file name may have even when the target's is long.
    """
    suffix = target.suffix if 0 < len(target.suffix) <= 32 else ".tmp"
    return f".{target.name[:64]}.", suffix


def _about_temp(exc: OSError, tmp: str) -> bool:
    """``exc`` names the temporary file ``tmp`` (or no file at all: a failed ``write``)."""
    names = [os.fsdecode(n) for n in (exc.filename, exc.filename2) if n is not None]
    return not names or tmp in names


@contextmanager
def atomic_path(path: str | Path):
    """Yield a temporary path beside ``path``; rename it onto ``path`` on success.

    On an exception the temporary file is removed, so no half-written output
    is ever left where a reader expects a finished one; after SIGINT / SIGTERM
    (:mod:`pipeline.core.interrupts`) nothing is renamed into place. A symlink
    ``path`` is written through to its target (:func:`_write_target`): the
    rename replaces the target, never the link. An OS error on the temporary
    file (it cannot be created, a full disk, the rename) becomes an
    :class:`OutputWriteError` naming ``path``.
    """
    path = Path(path)
    if path.is_dir():
        raise IsADirectoryError(errno.EISDIR, "output path is a directory", str(path))
    _refuse_special(path)
    target = _write_target(path)
    prefix, suffix = _temp_affixes(target)
    try:
        if target == path:
            path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=prefix, suffix=suffix, dir=target.parent)
    except OSError as exc:
        raise OutputWriteError(exc.errno, exc.strerror or str(exc), path) from None
    os.close(fd)
    interrupts.track_temp(tmp)          # removed by the interrupt relay if the process must exit at once
    try:
        yield Path(tmp)
        interrupts.check()              # nothing is renamed into place after SIGINT / SIGTERM
        if os.path.exists(tmp):
            os.chmod(tmp, umask_mode())
        os.replace(tmp, target)
    except BaseException as exc:
        if os.path.exists(tmp):
            os.unlink(tmp)
        if isinstance(exc, OSError) and not isinstance(exc, OutputWriteError) and _about_temp(exc, tmp):
            raise OutputWriteError(exc.errno, exc.strerror or str(exc), path) from None
        raise
    finally:
        interrupts.untrack_temp(tmp)


def atomic_write_text(path: str | Path, text: str) -> None:
    with atomic_path(path) as tmp:
        Path(tmp).write_text(text, encoding="utf-8")


def strict_json(obj):
    """``obj`` with every non-finite float (NaN, +-Infinity, numpy ones too) replaced by None.

    Strict JSON has no NaN or Infinity; ``null`` is the one way to say "no value".
    """
    import math

    if isinstance(obj, dict):
        return {k: strict_json(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [strict_json(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if type(obj).__module__ == "numpy":
        import numpy as np

        if isinstance(obj, np.ndarray):
            return strict_json(obj.tolist())
        if isinstance(obj, np.generic):
            return strict_json(obj.item())
    return obj


def write_json(path: str | Path, obj) -> None:
    """Write ``obj`` as strict JSON atomically (non-finite floats as ``null``, :func:`strict_json`)."""
    atomic_write_text(path, json.dumps(strict_json(obj), indent=2, sort_keys=False, allow_nan=False) + "\n")


def _no_constant(name: str):
    raise ValueError(f"{name} is not valid JSON (strict JSON has no NaN or Infinity)")


def read_json(path: str | Path, what: str = "file", max_bytes: int = MAX_TEXT_BYTES, *, strict: bool = False):
    """Parse the JSON file ``path``, read with :func:`read_input_bytes` (regular file, at most
    ``max_bytes``). ``strict=True`` refuses ``NaN`` / ``Infinity`` (:class:`ValueError`); by
    default they are read as floats, so a file with non-finite claims can still be verified
    (the verifier's checks fail on them) and exported (export recomputes what it certifies).
    """
    text = read_input_bytes(path, what, max_bytes).decode("utf-8")
    try:
        return json.loads(text, parse_constant=_no_constant) if strict else json.loads(text)
    except RecursionError:
        raise ValueError(f"{what} {path} nests arrays or objects too deeply to read") from None


def write_netcdf(ds, path: str | Path, encoding: dict | None = None) -> None:
    """Write the :class:`xarray.Dataset` ``ds`` to netCDF-4 at ``path`` atomically
    (``encoding``: per-variable netCDF encoding, as :meth:`xarray.Dataset.to_netcdf` takes)."""
    with atomic_path(path) as tmp:
        ds.to_netcdf(tmp, encoding=encoding, engine="netcdf4")


def _same_file(a: Path, b: Path) -> bool:
    """``a`` and ``b`` are (or would resolve to) the same file; False for a symlink loop."""
    try:
        if a.exists() and b.exists() and os.path.samefile(a, b):
            return True
        return a.resolve() == b.resolve()
    except (OSError, RuntimeError):         # RuntimeError: a symlink loop (Python < 3.13)
        return False


def check_output_path(out: str | Path, inputs=(), flag: str = "--out") -> None:
    """Cheap checks before any work: ``out`` can be created and is none of ``inputs``.

    Raises :class:`IsADirectoryError`, :class:`PermissionError` or
    :class:`FileExistsError` (OS errors: exit code 1 at the command line)
    naming the path. ``inputs`` may hold glob patterns. A symlink ``out`` is
    checked as the file it will be written through to (:func:`_write_target`).
    """
    import glob as _glob

    if str(out).strip() == "":
        raise FileNotFoundError(errno.ENOENT, f"{flag} is empty", "''")
    out = Path(out)
    if out.is_dir():
        raise IsADirectoryError(errno.EISDIR, f"{flag} is a directory", str(out))
    _refuse_special(out, flag)
    for i in inputs:
        cands = [Path(h) for h in _glob.glob(str(i))] if _glob.has_magic(str(i)) else [Path(i)]
        for c in cands:
            if _same_file(out, c):
                raise FileExistsError(errno.EEXIST, f"{flag} would overwrite the input {c}", str(out))
    if out.exists() and not os.access(out, os.W_OK):
        raise PermissionError(errno.EACCES, f"{flag} is not writable", str(out))
    try:
        parent = out.resolve().parent
    except RuntimeError:                     # a symlink loop (Python < 3.13)
        raise OSError(errno.ELOOP, f"{flag} is a symlink loop", str(out)) from None
    target = _write_target(out, flag)
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise NotADirectoryError(errno.ENOTDIR, f"{flag} lies below a file, not a directory", str(parent))
    if not os.access(parent, os.W_OK | os.X_OK):
        raise PermissionError(errno.EACCES, f"cannot create {flag} in this directory", str(parent))
    _probe_create(parent, target, out, flag)


def _probe_create(d: Path, target: Path, out: Path, flag: str) -> None:
    """Create and remove, in the existing directory ``d``, a file named as the write's temporary file will be.

    ``os.access`` can say yes where no file can be created (``/proc``, a
    read-only or immutable directory for root), so the write itself is tried.
    """
    prefix, suffix = _temp_affixes(target)
    try:
        fd, probe = tempfile.mkstemp(prefix=prefix, suffix=suffix, dir=d)
    except OSError as exc:
        raise OSError(exc.errno, f"{flag}: no file can be created in {d} ({exc.strerror or exc}); "
                                 f"the output's directory must be creatable and writable", str(out)) from None
    os.close(fd)
    os.unlink(probe)


def check_output_dir(d: str | Path, flag: str = "--out-dir") -> None:
    """Cheap checks before any work: directory ``d`` exists or can be created, and is writable.

    An empty ``d`` is refused (it would mean the working directory); so are a
    path below a file and a directory without write permission.
    """
    if str(d).strip() == "":
        raise FileNotFoundError(errno.ENOENT, f"{flag} is empty (give a directory)", "''")
    d = Path(d)
    if d.exists() and not d.is_dir():
        raise NotADirectoryError(errno.ENOTDIR, f"{flag} exists and is not a directory", str(d))
    try:
        probe = d.resolve()
    except RuntimeError:                     # a symlink loop (Python < 3.13)
        raise OSError(errno.ELOOP, f"{flag} is a symlink loop", str(d)) from None
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        raise NotADirectoryError(errno.ENOTDIR, f"{flag} lies below a file, not a directory", str(probe))
    if not os.access(probe, os.W_OK | os.X_OK):
        raise PermissionError(errno.EACCES, f"{flag} is not writable", str(probe))
