"""The campaign's results log: ``trials.jsonl``, one JSON row per line.

Durability: every row is written with a single ``write`` of the whole line,
then flushed and ``os.fsync``-ed, so after a crash (even ``kill -9``) the file
holds every finished trial plus, at worst, one *torn* last line (a partial
write without its newline).

Repair (``--resume``, :func:`repair`): a torn last line is the one normal
crash artefact and is truncated.  Any other unreadable line — invalid JSON,
not a row, a second row of the same ``trial_id`` — can only come from an
outside edit; it is never silently deleted but moved, with its line number
and the reason, to ``trials.rejected.jsonl`` beside the log
(:data:`REJECTED_NAME`), and the log is rewritten atomically without it.
:func:`scan` and :func:`read_rows` never modify the file.
"""
from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

from ncgrasp.experiments.errors import UsageError
from ncgrasp.models.fileio import check_replaceable, open_append, write_atomic

LOG_NAME = "trials.jsonl"
#: unreadable lines moved out of the log by :func:`repair`
REJECTED_NAME = "trials.rejected.jsonl"
#: rows moved out of the log because ``--resume`` runs their trials again
RETRIED_NAME = "trials.retried.jsonl"

#: ``check(row) -> reason or None``: extra validation of a parsed row
RowCheck = Callable[[Mapping[str, Any]], "str | None"]


@dataclass(frozen=True)
class BadLine:
    """An unreadable line of a log: 1-based number, raw text, why."""

    line: int
    text: str
    reason: str


@dataclass(frozen=True)
class LogScan:
    """What :func:`scan` found.

    Attributes
    ----------
    rows : tuple of (line number, row)
        Readable rows, first row of each ``trial_id`` only, in file order.
    bad : tuple of BadLine
        Newline-terminated lines that are not readable rows (or duplicates).
    torn_tail : bytes
        An unterminated last line (empty if none).
    """

    rows: tuple = ()
    bad: tuple = ()
    torn_tail: bytes = b""


@dataclass(frozen=True)
class RepairReport:
    """What :func:`repair` did.

    Attributes
    ----------
    kept : int
        Complete rows left in the file.
    torn_tail_bytes : int
        Bytes of an unterminated last line that were truncated (0 if none).
    dropped_lines : tuple of int
        1-based numbers of the lines moved to ``rejected_path``.
    rejected_path : Path or None
        Where they went (``None`` if none were moved).
    """

    kept: int
    torn_tail_bytes: int = 0
    dropped_lines: tuple[int, ...] = field(default_factory=tuple)
    rejected_path: Path | None = None

    @property
    def changed(self) -> bool:
        return self.torn_tail_bytes > 0 or bool(self.dropped_lines)


def _parse(line: bytes, check: RowCheck | None) -> tuple[dict[str, Any] | None, str]:
    try:
        row = json.loads(line)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        return None, f"invalid JSON ({exc.msg if isinstance(exc, json.JSONDecodeError) else 'not UTF-8'})"
    if not isinstance(row, dict) or not isinstance(row.get("trial_id"), str):
        return None, "not a row (a JSON object with a string trial_id)"
    if check is not None:
        why = check(row)
        if why:
            return None, why
    return row, ""


def scan(path: Path, check: RowCheck | None = None) -> LogScan:
    """Read a log without modifying it (an absent file is an empty log)."""
    path = Path(path)
    if not path.exists():
        return LogScan()
    data = path.read_bytes()
    cut = data.rfind(b"\n") + 1  # 0 when there is no newline at all
    rows, bad, first = [], [], {}
    for i, line in enumerate(data[:cut].split(b"\n")[:-1] if cut else [], start=1):
        row, why = _parse(line, check)
        if row is None:
            bad.append(BadLine(i, line.decode("utf-8", "backslashreplace"), why))
        elif row["trial_id"] in first:
            bad.append(BadLine(i, line.decode("utf-8", "backslashreplace"),
                               f"second row of trial {row['trial_id']} (line {first[row['trial_id']]} is kept)"))
        else:
            first[row["trial_id"]] = i
            rows.append((i, row))
    return LogScan(tuple(rows), tuple(bad), data[cut:])


def checked_rows(path: Path, what: str, check: RowCheck | None = None, limit: int = 5) -> list[dict[str, Any]]:
    """The rows of a log a command reads whole (``compare-runs``, ``lift-test --from``).

    A torn last line (a campaign still writing) is left out; any other unreadable line is
    an error, as is a log without one readable row.

    Raises
    ------
    UsageError
        Naming ``what``, the log and its unreadable lines (the first ``limit``).
    """
    path = Path(path)
    try:
        log = scan(path, check)
    except OSError as exc:
        raise UsageError(f"{what}: cannot read {path}: {exc.strerror or exc}") from None
    if log.bad:
        shown = "; ".join(f"line {b.line}: {b.reason}" for b in log.bad[:limit])
        raise UsageError(f"{what}: {path} has {len(log.bad)} unreadable line(s) ({shown}"
                         + (" ..." if len(log.bad) > limit else "") + ")")
    if not log.rows:
        torn = f" (only a torn line of {len(log.torn_tail)} bytes)" if log.torn_tail else " (empty)"
        raise UsageError(f"{what}: {path} holds no readable trial row{torn}")
    return [row for _, row in log.rows]


def read_rows(path: Path, check: RowCheck | None = None) -> list[dict[str, Any]]:
    """Rows of a log (first row per ``trial_id``), skipping torn and unreadable lines.

    Does not modify the file (use :func:`repair` before appending).
    """
    return [row for _, row in scan(path, check).rows]


def _append_durable(path: Path, lines: Iterable[bytes]) -> None:
    with open_append(path) as f:
        for line in lines:
            f.write(line)
        f.flush()
        os.fsync(f.fileno())


def _rewrite(path: Path, rows: Sequence[tuple[int, Mapping[str, Any]]], raw: Mapping[int, bytes]) -> None:
    write_atomic(path, b"".join(raw[i] + b"\n" for i, _ in rows), durable=True)


def _raw_lines(path: Path) -> dict[int, bytes]:
    data = path.read_bytes()
    cut = data.rfind(b"\n") + 1
    return dict(enumerate(data[:cut].split(b"\n")[:-1] if cut else [], start=1))


def repair(path: Path, check: RowCheck | None = None, rejected_path: Path | None = None) -> RepairReport:
    """Make *path* a clean log in place (no-op if it is already clean or absent).

    A torn tail is removed by truncation.  Unreadable interior lines (which a
    crash cannot produce, only an outside edit) are first appended to
    ``rejected_path`` (default: :data:`REJECTED_NAME` beside the log) as
    ``{"line", "text", "reason", "source", "time"}`` rows, then the log is
    rewritten atomically without them.
    """
    path = Path(path)
    log = scan(path, check)
    if not path.exists():
        return RepairReport(kept=0)
    if log.bad:
        rejected_path = Path(rejected_path) if rejected_path is not None else path.with_name(REJECTED_NAME)
        stamp = time.strftime("%Y-%m-%dT%H:%M:%S%z")
        _append_durable(rejected_path, [(json.dumps({"line": b.line, "text": b.text, "reason": b.reason,
                                                     "source": path.name, "time": stamp}) + "\n").encode("utf-8")
                                        for b in log.bad])
        _rewrite(path, log.rows, _raw_lines(path))
    elif log.torn_tail:
        check_replaceable(path)
        with open(path, "r+b") as f:
            f.truncate(path.stat().st_size - len(log.torn_tail))
            f.flush()
            os.fsync(f.fileno())
    return RepairReport(kept=len(log.rows), torn_tail_bytes=len(log.torn_tail),
                        dropped_lines=tuple(b.line for b in log.bad),
                        rejected_path=rejected_path if log.bad else None)


def remove_rows(path: Path, trial_ids: Iterable[str], moved_to: Path | None = None) -> int:
    """Move the rows of ``trial_ids`` out of a clean log (call :func:`repair` first).

    They are appended to ``moved_to`` (default :data:`RETRIED_NAME` beside the
    log) before the log is rewritten atomically without them, so no row is
    ever lost.  Returns the number of rows moved.
    """
    path = Path(path)
    ids = set(trial_ids)
    log = scan(path)
    raw = _raw_lines(path)
    gone = [(i, r) for i, r in log.rows if r["trial_id"] in ids]
    if not gone:
        return 0
    moved_to = Path(moved_to) if moved_to is not None else path.with_name(RETRIED_NAME)
    _append_durable(moved_to, [raw[i] + b"\n" for i, _ in gone])
    _rewrite(path, [(i, r) for i, r in log.rows if r["trial_id"] not in ids], raw)
    return len(gone)


class ResultsLog:
    """Append-only writer of a results log (use as a context manager).

    Parameters
    ----------
    path : Path
        The ``trials.jsonl`` file; created if absent, appended to otherwise.
        Call :func:`repair` first when resuming.
    """

    def __init__(self, path: Path):
        self.path = Path(path)
        self._f = open_append(self.path)

    def append(self, row: Mapping[str, Any]) -> None:
        """Write one row durably (single write, flush, fsync)."""
        line = (json.dumps(row) + "\n").encode("utf-8")
        self._f.write(line)
        self._f.flush()
        os.fsync(self._f.fileno())

    def extend(self, rows: Iterable[Mapping[str, Any]]) -> None:
        for row in rows:
            self.append(row)

    def close(self) -> None:
        self._f.close()

    def __enter__(self) -> "ResultsLog":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
