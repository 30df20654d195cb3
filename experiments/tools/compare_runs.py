"""``ncgrasp compare-runs A B``: are two campaigns' trials the same, field by field?

Two runs of the same campaign (local pool against Dask, 1 worker against 2,
recorded against unrecorded, before and after a refactor) must give the same
trials. This command reads both ``trials.jsonl`` logs and compares every trial
present in both, field by field, leaving aside only what measures the machine
rather than the simulation (:data:`MACHINE_FIELDS`: wall and CPU times, the
worker's pid, the trial's own wall-clock split ``result.wall``). It prints one
line per differing trial with the first differing fields, a summary line, and
exits with status 0 when both logs hold the same trial ids and every common
trial is identical, 1 otherwise.
"""
from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any, Iterator, Mapping

from ncgrasp.experiments.campaign.results_log import checked_rows
from ncgrasp.experiments.errors import UsageError
from ncgrasp.experiments.results_md import write_results
from ncgrasp.experiments.options import path_option

#: top-level row fields that describe the machine, not the trial
MACHINE_FIELDS = ("wall_time_s", "cpu_time_s", "worker_pid")
#: fields of ``result`` that describe the machine
RESULT_MACHINE_FIELDS = ("wall",)
#: differing field paths printed per trial
MAX_FIELDS_SHOWN = 4


def add_arguments(p: argparse.ArgumentParser) -> None:
    path_option(p, "run_a", role="input", node="any", holds="campaign", metavar="A",
                help="a campaign directory (with trials.jsonl) or a trials.jsonl file")
    path_option(p, "run_b", role="input", node="any", holds="campaign", metavar="B",
                help="the other campaign directory or trials.jsonl file")
    p.add_argument("--ignore", action="append", default=[], metavar="FIELD",
                   help="also leave aside this top-level or result.* field (repeatable), e.g. --ignore fingerprint")
    path_option(p, "--out", role="output", node="dir", holds="reports", metavar="DIR",
                help="also write the summary to DIR/compare-runs.md (with its sidecar)")


def _log_path(arg) -> Path:
    path = Path(arg)
    if path.is_dir():
        path = path / "trials.jsonl"
    if not path.is_file():
        raise UsageError(f"no trials log at {path}" + (" (not a regular file)" if path.exists() else ""))
    return path


def _rows_by_id(path: Path, what: str) -> dict[str, dict[str, Any]]:
    """The log's rows by trial id; unreadable lines or no readable row are a :class:`UsageError`."""
    return {row["trial_id"]: row for row in checked_rows(path, what)}


def comparable_row(row: Mapping[str, Any], ignore: tuple[str, ...] = ()) -> dict[str, Any]:
    """The row without its machine fields (and the ``ignore`` ones: top-level names or
    ``result.NAME``)."""
    top = {k: v for k, v in row.items() if k not in MACHINE_FIELDS and k not in ignore}
    if isinstance(top.get("result"), Mapping):
        drop = set(RESULT_MACHINE_FIELDS) | {f[len("result."):] for f in ignore if f.startswith("result.")}
        top["result"] = {k: v for k, v in top["result"].items() if k not in drop}
    return top


def differing_fields(a: Any, b: Any, path: str = "") -> Iterator[str]:
    """Dotted paths at which two JSON values differ (dicts by key, lists by index)."""
    if isinstance(a, Mapping) and isinstance(b, Mapping):
        for key in sorted(set(a) | set(b)):
            sub = f"{path}.{key}" if path else str(key)
            if key not in a or key not in b:
                yield sub
            else:
                yield from differing_fields(a[key], b[key], sub)
    elif isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for i, (x, y) in enumerate(zip(a, b)):
            yield from differing_fields(x, y, f"{path}[{i}]")
    elif a != b:
        yield path or "(row)"


def compare(rows_a: Mapping[str, dict], rows_b: Mapping[str, dict],
            ignore: tuple[str, ...] = ()) -> dict[str, Any]:
    """``{"common", "identical", "only_a", "only_b", "differing": {trial_id: [paths]}}``."""
    common = sorted(set(rows_a) & set(rows_b))
    differing = {}
    for tid in common:
        paths = list(differing_fields(comparable_row(rows_a[tid], ignore), comparable_row(rows_b[tid], ignore)))
        if paths:
            differing[tid] = paths
    return {"common": len(common), "identical": len(common) - len(differing),
            "only_a": sorted(set(rows_a) - set(rows_b)), "only_b": sorted(set(rows_b) - set(rows_a)),
            "differing": differing}


def run(args: argparse.Namespace) -> int:
    path_a, path_b = _log_path(args.run_a), _log_path(args.run_b)  # --out: checked while parsing
    report = compare(_rows_by_id(path_a, "A"), _rows_by_id(path_b, "B"), tuple(args.ignore))
    lines = []
    for tid, paths in report["differing"].items():
        more = f" (+{len(paths) - MAX_FIELDS_SHOWN} more)" if len(paths) > MAX_FIELDS_SHOWN else ""
        lines.append(f"- `{tid}` differs in {', '.join(paths[:MAX_FIELDS_SHOWN])}{more}")
    for side, key, path in (("A", "only_a", path_a), ("B", "only_b", path_b)):
        if report[key]:
            lines.append(f"- only in {side} ({path}): {len(report[key])} trials, e.g. `{report[key][0]}`")
    same = not report["differing"] and not report["only_a"] and not report["only_b"]
    aside = ", ".join([*MACHINE_FIELDS, *(f"result.{f}" for f in RESULT_MACHINE_FIELDS), *args.ignore])
    summary = (f"{report['common']} common trials, {report['identical']} identical field by field "
               f"({aside} aside), {len(report['differing'])} differing, {len(report['only_a'])} only in A, "
               f"{len(report['only_b'])} only in B: {'the same' if same else 'NOT the same'}")
    text = "\n".join([*lines, summary])
    print(text)
    if args.out:
        md = f"Compared `{path_a}` (A) with `{path_b}` (B).\n\n" + text + "\n"
        write_results(args.out, "compare-runs", md)
    return 0 if same else 1
