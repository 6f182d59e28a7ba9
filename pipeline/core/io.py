"""Small file helpers shared by every stage: atomic writes, JSON."""
from __future__ import annotations

import errno
import json
import os
import tempfile
from contextlib import contextmanager
from pathlib import Path

__all__ = ["atomic_write_text", "atomic_path", "write_json", "read_json", "write_netcdf", "umask_mode",
           "check_output_path"]


def umask_mode() -> int:
    """The mode a new file gets from ``open()``: ``0o666 & ~umask``.

    ``tempfile.mkstemp`` creates files with mode 0600 whatever the umask; the
    atomic writes below restore the ordinary mode before renaming.
    """
    old = os.umask(0o022)
    os.umask(old)
    return 0o666 & ~old


def _refuse_special(path: Path) -> None:
    """A device, FIFO or socket is never replaced by a regular file (``--out /dev/full``)."""
    import stat as _stat

    try:
        mode = os.stat(path).st_mode
    except OSError:
        return
    if not _stat.S_ISREG(mode) and not _stat.S_ISDIR(mode):
        raise FileExistsError(errno.EEXIST, "output path exists and is not a regular file", str(path))


@contextmanager
def atomic_path(path: str | Path):
    """Yield a temporary path beside ``path``; rename it onto ``path`` on success.

    On an exception the temporary file is removed, so no half-written output
    is ever left where a reader expects a finished one.
    """
    path = Path(path)
    if path.is_dir():
        raise IsADirectoryError(errno.EISDIR, "output path is a directory", str(path))
    _refuse_special(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=path.suffix or ".tmp", dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        if os.path.exists(tmp):
            os.chmod(tmp, umask_mode())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def atomic_write_text(path: str | Path, text: str) -> None:
    with atomic_path(path) as tmp:
        Path(tmp).write_text(text, encoding="utf-8")


def write_json(path: str | Path, obj) -> None:
    atomic_write_text(path, json.dumps(obj, indent=2, sort_keys=False) + "\n")


def read_json(path: str | Path):
    return json.loads(Path(path).read_text(encoding="utf-8"))


def write_netcdf(ds, path: str | Path, encoding: dict | None = None) -> None:
    """Write the :class:`xarray.Dataset` ``ds`` to netCDF-4 at ``path`` atomically
    (``encoding``: per-variable netCDF encoding, as :meth:`xarray.Dataset.to_netcdf` takes)."""
    with atomic_path(path) as tmp:
        ds.to_netcdf(tmp, encoding=encoding, engine="netcdf4")


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def check_output_path(out: str | Path, inputs=(), flag: str = "--out") -> None:
    """Cheap checks before any work: ``out`` can be created and is none of ``inputs``.

    Raises :class:`IsADirectoryError`, :class:`PermissionError` or
    :class:`FileExistsError` (OS errors: exit code 1 at the command line)
    naming the path. ``inputs`` may hold glob patterns.
    """
    import glob as _glob

    if str(out).strip() == "":
        raise FileNotFoundError(errno.ENOENT, f"{flag} is empty", "''")
    out = Path(out)
    if out.is_dir():
        raise IsADirectoryError(errno.EISDIR, f"{flag} is a directory", str(out))
    _refuse_special(out)
    for i in inputs:
        cands = [Path(h) for h in _glob.glob(str(i))] if _glob.has_magic(str(i)) else [Path(i)]
        for c in cands:
            if _same_file(out, c) or out.resolve() == c.resolve():
                raise FileExistsError(errno.EEXIST, f"{flag} would overwrite the input {c}", str(out))
    if out.exists() and not os.access(out, os.W_OK):
        raise PermissionError(errno.EACCES, f"{flag} is not writable", str(out))
    parent = out.resolve().parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise NotADirectoryError(errno.ENOTDIR, f"{flag} lies below a file, not a directory", str(parent))
    if not os.access(parent, os.W_OK | os.X_OK):
        raise PermissionError(errno.EACCES, f"cannot create {flag} in this directory", str(parent))
