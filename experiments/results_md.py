"""The Markdown results file every results command writes under its ``--out``.

A results command (``ncgrasp table1``, ``fig8``, ``bench-kappa``, ...) prints its
table(s) on stdout as before and also writes them, as Markdown, to
``OUT/<name>.md``, with a sidecar ``OUT/<name>.md.json``::

    {"name": "table1", "command": "ncgrasp table1 --grasps 100 --out X",
     "commit": "abc1234", "date": "2026-12-16"}

``ncgrasp docs-sync`` (:mod:`ncgrasp.experiments.tools.docs_sync`) copies the file
verbatim into a ``docs/results/<area>.md`` page between markers built from the
sidecar.  ``commit`` is the source tree's ``git rev-parse --short HEAD`` (with
``-dirty`` when it has uncommitted changes; ``unknown`` outside a checkout).
"""
from __future__ import annotations

import datetime
import json
import re
import shlex
import subprocess
import sys
from pathlib import Path
from typing import Sequence

from ncgrasp.experiments.errors import make_output_dir
from ncgrasp.models.fileio import write_atomic

__all__ = ["markdown_table", "write_results", "read_sidecar", "sidecar_path", "command_line", "set_command_line",
           "source_commit", "NAME_RE"]

#: a results file's name: what its markers are called (``ncgrasp:<name>``)
NAME_RE = re.compile(r"^[a-z0-9][a-z0-9_-]*$")


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[object]],
                   align: Sequence[str] | None = None) -> str:
    """A GitHub-flavoured Markdown table (``align``: ``"l"`` / ``"r"`` per column,
    default: first column left, the others right).  Cells are ``str()``-ed; a ``|``
    inside a cell is escaped."""
    align = list(align) if align is not None else ["l"] + ["r"] * (len(header) - 1)
    if len(align) != len(header) or any(len(r) != len(header) for r in rows):
        raise ValueError("every row and the alignment must have one entry per column")
    cell = lambda x: str(x).replace("|", "\\|")  # noqa: E731
    rule = {"l": ":---", "r": "---:", "c": ":---:"}
    lines = ["| " + " | ".join(cell(h) for h in header) + " |",
             "|" + "|".join(rule[a] for a in align) + "|"]
    lines += ["| " + " | ".join(cell(x) for x in r) + " |" for r in rows]
    return "\n".join(lines) + "\n"


_command: list[str] | None = None


def set_command_line(argv: Sequence[str]) -> None:
    """Record the arguments after ``ncgrasp`` of this process's command (the CLI calls it)."""
    global _command
    _command = list(argv)


def command_line(argv: Sequence[str] | None = None) -> str:
    """The ``ncgrasp ...`` command line: ``argv``, else the one the CLI recorded
    (:func:`set_command_line`), else ``sys.argv[1:]``."""
    args = list(argv if argv is not None else _command if _command is not None else sys.argv[1:])
    return " ".join(["ncgrasp", *(shlex.quote(a) for a in args)])


def source_commit() -> str:
    """Short commit of the source tree this package runs from (``-dirty`` if modified)."""
    root = Path(__file__).resolve().parent.parent
    try:
        sha = subprocess.run(["git", "-C", str(root), "rev-parse", "--short", "HEAD"], capture_output=True,
                             text=True, timeout=10)
        if sha.returncode != 0:
            return "unknown"
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=10)
        return sha.stdout.strip() + ("-dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def write_results(out_dir: str | Path, name: str, markdown: str, argv: Sequence[str] | None = None) -> Path:
    """Write ``out_dir/<name>.md`` (``markdown``, ending in one newline) and its sidecar.

    Parameters
    ----------
    out_dir : the command's ``--out`` directory (created if missing)
    name : the results' name (:data:`NAME_RE`), e.g. ``"table1"``
    markdown : the table(s), exactly as the docs page will show them
    argv : the command's arguments after ``ncgrasp`` (default: :func:`command_line`'s)

    Returns
    -------
    Path of the Markdown file.
    """
    if not NAME_RE.match(name):
        raise ValueError(f"results name {name!r} must match {NAME_RE.pattern}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    md = out / f"{name}.md"
    meta = {"name": name, "command": command_line(argv), "commit": source_commit(),
            "date": datetime.datetime.now(datetime.timezone.utc).date().isoformat()}
    write_atomic(md, markdown.rstrip("\n") + "\n")
    write_atomic(sidecar_path(md), json.dumps(meta, indent=1) + "\n")
    return md


def sidecar_path(md: str | Path) -> Path:
    """``X.md`` -> ``X.md.json``."""
    md = Path(md)
    return md.with_name(md.name + ".json")


def read_sidecar(md: str | Path) -> dict:
    """The sidecar of a results file, checked (raises ValueError naming the problem)."""
    path = sidecar_path(md)
    try:
        meta = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ValueError(f"{md}: no sidecar {path.name} (was it written by an ncgrasp results command?)") from None
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not UTF-8 text (binary?)") from None
    except OSError as exc:
        raise ValueError(f"{path}: cannot read it ({exc.strerror or exc})") from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not JSON ({exc})") from None
    if not isinstance(meta, dict):
        raise ValueError(f"{path}: not a JSON object (a results sidecar holds name, command, commit, date)")
    missing = [k for k in ("name", "command", "commit", "date") if not isinstance(meta.get(k), str)]
    if missing:
        raise ValueError(f"{path}: missing or non-string {', '.join(missing)}")
    if not NAME_RE.match(meta["name"]):
        raise ValueError(f"{path}: bad name {meta['name']!r}")
    return meta


def publish_results(out_dir: str | Path, name: str, markdown: str) -> int:
    """Write ``out_dir/<name>.md`` with its sidecar (:func:`write_results`, ``out_dir``
    created if missing), print the Markdown to stdout, return exit status 0: the end of
    a command whose output is one results table (the ``--compare`` modes)."""
    write_results(make_output_dir(out_dir), name, markdown)
    print(markdown, end="")
    return 0
