"""File output shared by every package: THE writer of output files and THE conversion of
results to plain JSON.

The one writer (docs/reliability.md, "One writer"):

* every output file is a **regular file**, written **atomically**: a temporary file in the
  destination's own directory, then ``os.replace`` (:func:`replace_atomic`,
  :func:`write_atomic`, :func:`write_json`, :func:`savefig_atomic`; a finished file is moved
  into place by :func:`move_into_place`), so nothing half-written is ever left behind;
* it **refuses to replace anything but a regular file**: a device (``/dev/null``), a
  symbolic link or a directory at the destination raises :class:`NotRegularFileError`
  (the CLI prints it as one line, exit status 2) and the destination is left untouched;
* logs that grow row by row (a campaign's ``trials.jsonl``, partial rows) are opened by
  :func:`open_append`, which refuses the same non-regular files (``O_NOFOLLOW`` + ``fstat``).

``models`` is the bottom of the package graph (models → planning → station →
experiments), so these helpers live here and everyone imports them.
"""
from __future__ import annotations

import enum
import json
import math
import os
import stat
import tempfile
from pathlib import Path
from typing import IO, Any, Callable

import numpy as np

__all__ = ["NotRegularFileError", "check_replaceable", "replace_atomic", "write_atomic", "write_json",
           "savefig_atomic", "move_into_place", "open_append", "json_plain"]


class NotRegularFileError(ValueError):
    """An output path holds something the writer must not replace (device, symlink, directory)."""


def _what(mode: int) -> str:
    if stat.S_ISLNK(mode):
        return "a symbolic link"
    if stat.S_ISDIR(mode):
        return "a directory"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISFIFO(mode):
        return "a named pipe"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def check_replaceable(path: str | os.PathLike) -> Path:
    """``path`` if it is absent or a regular file (not a symlink), else :class:`NotRegularFileError`."""
    path = Path(path)
    try:
        mode = os.lstat(path).st_mode
    except FileNotFoundError:
        return path
    except NotADirectoryError:
        raise NotRegularFileError(f"{path}: a parent of it is not a directory") from None
    if not stat.S_ISREG(mode):
        raise NotRegularFileError(f"{path} is {_what(mode)}, not a regular file: refusing to replace it")
    return path


def replace_atomic(path: str | os.PathLike, write: Callable[[str], None], *, mode: int = 0o644) -> Path:
    """Call ``write(tmp_path)`` on a temporary file beside ``path``, then rename it onto ``path``.

    Parameters
    ----------
    path : the final file (absent or a regular file); its directory is created if missing.
    write : callable writing the complete content to the temporary path it is given
        (e.g. ``lambda p: fig.savefig(p)``; the temporary name ends in ``path``'s suffix).
    mode : permission bits of the final file (``mkstemp`` would leave 0600).

    Returns
    -------
    Path
        ``path``. On any exception the temporary file is removed and the exception re-raised;
        an existing ``path`` is left untouched.

    Raises
    ------
    NotRegularFileError
        ``path`` is a device, a symbolic link or a directory (checked before and after writing).
    """
    path = check_replaceable(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp" + path.suffix, dir=path.parent)
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, mode)
        check_replaceable(path)  # it may have appeared while writing
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def write_atomic(path: str | os.PathLike, data: str | bytes, *, durable: bool = False,
                 mode: int = 0o644) -> Path:
    """Write ``data`` (str as UTF-8, or bytes) to ``path`` atomically (:func:`replace_atomic`).

    ``durable=True`` also fsyncs the file before the rename (use it for data that must
    survive a crash, e.g. grasp databases and campaign logs).
    """
    payload = data.encode("utf-8") if isinstance(data, str) else bytes(data)

    def write(tmp: str) -> None:
        with open(tmp, "wb") as f:
            f.write(payload)
            if durable:
                f.flush()
                os.fsync(f.fileno())

    return replace_atomic(path, write, mode=mode)


def savefig_atomic(fig: Any, path: str | os.PathLike, **savefig_kw: Any) -> Path:
    """``fig.savefig`` to a temporary file beside ``path``, renamed onto it (:func:`replace_atomic`)."""
    return replace_atomic(path, lambda tmp: fig.savefig(tmp, **savefig_kw))


def move_into_place(src: str | os.PathLike, dst: str | os.PathLike) -> Path:
    """Rename the finished regular file ``src`` onto ``dst`` (same file system), refusing a
    non-regular ``dst`` like :func:`replace_atomic`; ``dst``'s directory is created if missing."""
    dst = check_replaceable(dst)
    check_replaceable(src)
    dst.parent.mkdir(parents=True, exist_ok=True)
    os.replace(src, dst)
    return dst


def open_append(path: str | os.PathLike, *, truncate: bool = False, read: bool = False) -> IO[bytes]:
    """Open a log for appending (binary), created if absent: never through a symbolic link,
    never a device or directory (:class:`NotRegularFileError`).

    ``truncate``: start it empty; ``read``: also readable (``a+b``).
    """
    path = Path(path)
    flags = (os.O_RDWR if read else os.O_WRONLY) | os.O_CREAT | os.O_APPEND | getattr(os, "O_NOFOLLOW", 0)
    flags |= os.O_TRUNC if truncate else 0
    check_replaceable(path)
    try:
        fd = os.open(path, flags, 0o644)
    except OSError as exc:
        if Path(path).is_symlink():
            raise NotRegularFileError(f"{path} is a symbolic link, not a regular file: refusing to write "
                                      "through it") from None
        raise exc
    st_mode = os.fstat(fd).st_mode
    if not stat.S_ISREG(st_mode):
        os.close(fd)
        raise NotRegularFileError(f"{path} is {_what(st_mode)}, not a regular file: refusing to write to it")
    return os.fdopen(fd, "a+b" if read else "ab")


def json_plain(x: Any) -> Any:
    """``x`` as plain JSON values: dicts (keys as str), lists (from lists, tuples and numpy
    arrays), numpy scalars as Python numbers, enums as their values, and non-finite
    floats (NaN, ±inf) as None.  Other values are returned as they are."""
    if isinstance(x, dict):
        return {str(k): json_plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [json_plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return [json_plain(v) for v in x.tolist()]
    if isinstance(x, enum.Enum):
        return x.value
    if isinstance(x, np.generic):     # numpy scalar -> Python number / bool
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def write_json(path: str | os.PathLike, obj: Any, *, indent: int | None = 2, durable: bool = True) -> Path:
    """Write :func:`json_plain` of ``obj`` to ``path`` atomically (one trailing newline)."""
    return write_atomic(path, json.dumps(json_plain(obj), indent=indent) + "\n", durable=durable)
