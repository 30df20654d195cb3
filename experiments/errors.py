"""Validation at the command line's boundary: the one exception type that the
CLI turns into one line ``ncgrasp <cmd>: error: ...`` and exit status 2, and
the checks every subcommand shares (seeds, object names, output paths).

Rules (docs/reliability.md):

* a seed is an integer in ``[0, 2**32)`` — one validator, :func:`check_seed`
  (and its argparse form :func:`seed_arg`), used by every subcommand;
* every output path is checked *before* the work starts
  (:func:`check_output_file`, :func:`check_output_dir`) and nothing is created
  by the check; output directories are created only when the first result is
  written, and files are written atomically (``ncgrasp.models.fileio``).
"""
from __future__ import annotations

import argparse
import json
import os
import tempfile
from pathlib import Path

import ncgrasp.models.objects as mo

#: seeds are integers in [0, SEED_LIMIT) (numpy's SeedSequence takes any
#: non-negative integer; 32 bits is what the campaign's per-trial seeds use)
SEED_LIMIT = 2 ** 32


class UsageError(Exception):
    """Bad user input (file, argument, config): reported as one line, exit status 2."""


# ---------------------------------------------------------------- seeds

def check_seed(value, what: str = "--seed") -> int:
    """Return ``value`` as an int if it is a valid seed, else raise :class:`UsageError`.

    Parameters
    ----------
    value : int or str
        The seed (a string is parsed as a decimal integer).
    what : str
        How to name the input in the message (``"--seed"``).
    """
    if isinstance(value, bool):
        raise UsageError(f"{what} must be an integer in [0, 2^32), got {value!r}")
    if isinstance(value, str):
        try:
            value = int(value.strip(), 10)
        except ValueError:
            raise UsageError(f"{what} must be an integer in [0, 2^32), got {value!r}") from None
    if not isinstance(value, int) or not 0 <= value < SEED_LIMIT:
        raise UsageError(f"{what} must be an integer in [0, 2^32), got {value!r}")
    return value


def seed_arg(text: str) -> int:
    """argparse ``type=`` for a seed (argparse names the option in its message)."""
    try:
        return check_seed(text, "a seed")
    except UsageError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def seed_list(text: str, what: str = "--seeds") -> list[int]:
    """A comma-separated list of seeds (``"0,1,2"``), each checked by :func:`check_seed`."""
    items = [t for t in str(text).split(",") if t.strip()]
    if not items:
        raise UsageError(f"{what} must list at least one seed, got {text!r}")
    return [check_seed(t, f"{what} entry") for t in items]


# ---------------------------------------------------------------- objects

def check_object_names(names):
    """Return ``list(names)`` if every name is a shipped object, else raise :class:`UsageError`.

    Imports :mod:`ncgrasp.models.objects` lazily (the CLI's start-up stays light).
    """
    known = mo.names()
    unknown = [n for n in names if n not in known]
    if unknown:
        raise UsageError(f"unknown object(s) {', '.join(unknown)} (choose from {', '.join(known)})")
    return list(names)


# ---------------------------------------------------------------- outputs

def _nearest_existing(path: Path) -> Path:
    p = path
    while not p.exists() and not p.is_symlink() and p != p.parent:
        p = p.parent
    return p


def _probe_writable(directory: Path, what: str, target: Path) -> None:
    """Create and remove a temporary file in ``directory`` (the only reliable test)."""
    try:
        fd, probe = tempfile.mkstemp(prefix=".ncgrasp-write-probe-", dir=directory)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise UsageError(f"{what} {target}: cannot write in {directory} "
                         f"({exc.strerror or exc})") from None


def _check_ancestors(directory: Path, what: str, target: Path) -> None:
    """The nearest existing ancestor of ``directory`` must be a writable directory."""
    anchor = _nearest_existing(directory)
    if not anchor.is_dir():
        raise UsageError(f"{what} {target}: {anchor} is not a directory")
    _probe_writable(anchor, what, target)


def check_output_file(path, what: str = "--out") -> Path:
    """Check that ``path`` can be written, without creating anything.

    ``path`` must not be a directory; its directory must exist and be
    writable, or be creatable (its nearest existing ancestor is a writable
    directory; the missing directories are created when the file is written).

    Raises
    ------
    UsageError
        One line naming ``what`` and the path.
    """
    path = Path(path)
    if str(path) == "" or path.name in ("", ".", ".."):
        raise UsageError(f"{what} {str(path)!r} is not a file name")
    if path.is_symlink():
        raise UsageError(f"{what} {path} is a symbolic link: the writer replaces only regular files")
    if path.is_dir():
        raise UsageError(f"{what} {path} is a directory, not a file")
    if path.exists() and not path.is_file():
        raise UsageError(f"{what} {path} exists and is not a regular file (a device?)")
    _check_ancestors(path.parent, what, path)
    return path


def check_output_dir(path, what: str = "--out") -> Path:
    """Check that ``path`` is (or can become) a writable directory, without creating it."""
    path = Path(path)
    if str(path) == "":
        raise UsageError(f"{what}: an empty path")
    if path.is_symlink() and not path.exists():
        raise UsageError(f"{what} {path} is a broken symbolic link")
    if path.exists() and not path.is_dir():
        raise UsageError(f"{what} {path} exists and is not a directory")
    _check_ancestors(path, what, path)
    return path


def check_output_names(directory, files=(), dirs=(), what: str = "--out") -> None:
    """Files (``files``) and directories (``dirs``) a command writes inside ``directory``:
    each must be absent or of the right type (a regular file, not a symbolic link; a
    directory), checked before the work; raises :class:`UsageError` naming the first bad one."""
    d = Path(directory)
    for name in files:
        p = d / name
        if p.is_symlink() or (p.exists() and not p.is_file()):
            kind = "a symbolic link" if p.is_symlink() else "a directory" if p.is_dir() else "not a regular file"
            raise UsageError(f"{what} {d}: {p} is {kind}; the command writes a regular file there")
    for name in dirs:
        p = d / name
        if p.exists() and not p.is_dir() or p.is_symlink() and not p.exists():
            raise UsageError(f"{what} {d}: {p} exists and is not a directory; the command writes "
                             "files inside it")


def make_output_dir(path, what: str = "--out") -> Path:
    """Create the output directory ``path`` (with parents); a failure is a :class:`UsageError`.

    Call it only when the first result is about to be written (after
    :func:`check_output_dir` before the work).
    """
    out = Path(path)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"{what}: cannot create {out}: {exc.strerror or exc}") from None
    return out


# ---------------------------------------------------------------- inputs

def read_jsonl_rows(path, what: str, keys=(), limit: int = 5) -> list[dict]:
    """The rows of a JSON Lines file of JSON objects, each holding ``keys``; blank lines skipped.

    Raises
    ------
    UsageError
        One line naming ``what``, the file and its unreadable lines (not readable, not UTF-8,
        invalid JSON, not an object or missing a key; the first ``limit`` named), or that it
        holds no row.
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise UsageError(f"{what}: cannot read {path}: {exc.strerror or exc}") from None
    rows, bad = [], []
    for i, raw in enumerate(data.split(b"\n"), start=1):
        if not raw.strip():
            continue
        try:
            row = json.loads(raw.decode("utf-8"))
        except UnicodeDecodeError:
            bad.append((i, "not UTF-8"))
            continue
        except json.JSONDecodeError as exc:
            bad.append((i, f"invalid JSON ({exc.msg})"))
            continue
        missing = [k for k in keys if k not in row] if isinstance(row, dict) else None
        if missing is None:
            bad.append((i, "not a JSON object"))
        elif missing:
            bad.append((i, f"no {', '.join(missing)}"))
        else:
            rows.append(row)
    if bad:
        shown = "; ".join(f"line {i}: {why}" for i, why in bad[:limit]) + (" ..." if len(bad) > limit else "")
        raise UsageError(f"{what}: {path} has {len(bad)} unreadable line(s) ({shown})")
    if not rows:
        raise UsageError(f"{what}: {path} holds no rows (empty)")
    return rows
