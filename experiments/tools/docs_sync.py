"""``ncgrasp docs-sync``: copy results Markdown files into a docs page, between markers.

    ncgrasp docs-sync --page docs/results/planners.md OUT/table1.md OUT2/bench-planners.md

Each results file ``X.md`` (written by a results command under its ``--out``,
:mod:`ncgrasp.experiments.results_md`) goes verbatim into the page between

    <!-- BEGIN ncgrasp:<name> | command: <command line> | commit: <sha> | date: <YYYY-MM-DD> -->
    ...the file's content...
    <!-- END ncgrasp:<name> -->

with ``name``, ``command``, ``commit`` and ``date`` from the file's sidecar
``X.md.json``.  Where the page already has the markers of that name, exactly the
region from its BEGIN line to its END line is replaced; everything else of the
page stays byte for byte.  A name without markers is appended at the end of the
page (``--no-append``: an error instead).  The page is written atomically; a
missing file, a bad sidecar or unbalanced markers exit with status 2.
"""
from __future__ import annotations

import argparse
import re
from pathlib import Path

from ncgrasp.experiments.errors import UsageError
from ncgrasp.experiments.results_md import read_sidecar
from ncgrasp.experiments.options import path_option
from ncgrasp.models.fileio import write_atomic

__all__ = ["begin_marker", "end_marker", "sync_text", "sync_page"]


def begin_marker(meta: dict) -> str:
    """The BEGIN line of a region (no newline)."""
    return (f"<!-- BEGIN ncgrasp:{meta['name']} | command: {meta['command']} | "
            f"commit: {meta['commit']} | date: {meta['date']} -->")


def end_marker(name: str) -> str:
    return f"<!-- END ncgrasp:{name} -->"


def _region(page: str, name: str) -> tuple[int, int] | None:
    """(start, end) character offsets of the region of ``name`` (its BEGIN line through
    its END line, without the END line's newline), or None if absent."""
    begins = [m for m in re.finditer(r"^<!-- BEGIN ncgrasp:" + re.escape(name) + r" [^\n]*-->[ \t]*$", page, re.M)]
    ends = [m for m in re.finditer(r"^" + re.escape(end_marker(name)) + r"[ \t]*$", page, re.M)]
    if not begins and not ends:
        return None
    if len(begins) != 1 or len(ends) != 1 or ends[0].start() < begins[0].end():
        raise ValueError(f"the page's markers of ncgrasp:{name} are unbalanced "
                         f"({len(begins)} BEGIN, {len(ends)} END lines)")
    return begins[0].start(), ends[0].end()


def sync_text(page: str, content: str, meta: dict, append: bool = True) -> str:
    """``page`` with the region of ``meta['name']`` holding ``content`` (verbatim)."""
    name = meta["name"]
    block = begin_marker(meta) + "\n" + content.rstrip("\n") + "\n" + end_marker(name)
    where = _region(page, name)
    if where is None:
        if not append:
            raise ValueError(f"the page has no markers of ncgrasp:{name} (and --no-append)")
        sep = "" if page == "" else ("\n" if page.endswith("\n") else "\n\n")
        return page + sep + block + "\n"
    a, b = where
    return page[:a] + block + page[b:]


def _read_text(path: Path) -> str:
    """A UTF-8 text file; ValueError naming it otherwise."""
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: not UTF-8 text (byte {exc.start}); a docs page or results file is Markdown") from None
    except OSError as exc:
        raise ValueError(f"{path}: cannot read it ({exc.strerror or exc})") from None


def sync_page(page_path: str | Path, results: list[str | Path], append: bool = True) -> list[str]:
    """Sync every results file into the page; -> the names synced (in order).

    Every file is read and every region built before the page is written (atomically, by
    the one writer: a page that is not a regular file is refused).  Raises ValueError
    naming the file for an unreadable page, results file or sidecar."""
    page_path = Path(page_path)
    page = _read_text(page_path) if page_path.exists() else ""
    names = []
    for md in map(Path, results):
        meta = read_sidecar(md)
        page = sync_text(page, _read_text(md), meta, append=append)
        names.append(meta["name"])
    write_atomic(page_path, page)
    return names


def add_arguments(parser: argparse.ArgumentParser) -> None:
    path_option(parser, "results", role="input", node="file", holds="results-md", nargs="+", metavar="RESULT.md",
                help="results files (each with its .md.json)")
    path_option(parser, "--page", role="update", node="file", holds="markdown", required=True,
                help="the docs page, e.g. docs/results/planners.md")
    parser.add_argument("--no-append", action="store_true", help="a name without markers in the page is an error")


def run(args: argparse.Namespace) -> int:
    # the results files (regular, readable) and the page (absent or a regular file in a
    # writable directory) were checked while parsing
    if not Path(args.page).parent.is_dir():
        raise UsageError(f"--page {args.page}: its directory {Path(args.page).parent} does not exist")
    try:
        names = sync_page(args.page, args.results, append=not args.no_append)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    print(f"docs-sync: {args.page}: {', '.join(names)}")
    return 0
