"""``ncgrasp compare-tables RUN...``: Table II campaigns side by side, from their summaries.

    ncgrasp compare-tables results/table2_n100 results/table2_n100_final --out results/compare-tables

Where ``ncgrasp compare-runs`` asks whether two runs gave the *same* trials, this
command asks how *different* runs (another pipeline, another setting) came out:
it reads each run's ``summary.json`` (written by ``ncgrasp table2``) and its
``campaign.json`` (the code commit) and writes ``OUT/NAME.md`` (``--name``,
default ``table2-compare``; with a sidecar for ``ncgrasp docs-sync``):

- per object × planner, one column per run: total success, fail (sliding) and
  fail (motion planning incl. perception), each ``k / n``;
- pooled over objects: total success per planner with the two-sided Fisher p of
  planner vs baseline (``–`` for a run of one planner); the sliding share of successes; trials with a ``pinned``
  finger among the closed grasps; the ROC AUC of the standard and NC
  Ferrari–Canny ε for total success over all executed grasps.

Runs label as ``DIR (commit, overrides)``. Cells missing from a run show ``–``.
"""
from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

from ncgrasp.experiments.errors import UsageError, check_output_names
from ncgrasp.experiments.results_md import NAME_RE, publish_results
from ncgrasp.experiments.options import path_option

__all__ = ["read_summary", "compare_markdown"]

#: the results files a table2 run writes (compare-tables must not replace them in a compared run)
_RUN_RESULTS = ("table2", "metric_vs_outcome")


def add_arguments(p: argparse.ArgumentParser) -> None:
    path_option(p, "runs", role="input", node="dir", holds="campaign-summary", nargs="+", metavar="RUN",
                help="campaign directories (ncgrasp table2 --out)")
    path_option(p, "--out", role="output", node="dir", holds="reports", required=True, metavar="DIR",
                help="output directory")
    p.add_argument("--name", default="table2-compare", help="results file name OUT/NAME.md (default table2-compare)")


def _read_json(path: Path):
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError:
        raise UsageError(f"{path}: not UTF-8 text (binary?)") from None
    except OSError as exc:
        raise UsageError(f"{path}: cannot read it ({exc.strerror or exc})") from None
    except json.JSONDecodeError as exc:
        raise UsageError(f"{path}: not JSON ({exc})") from None


def _count(entry) -> bool:
    return isinstance(entry, dict) and all(isinstance(entry.get(k), int) for k in ("k", "n"))


def check_summary(summary, path: Path) -> dict:
    """``summary`` if it has the shape this command reads (a table2 summary.json), else UsageError."""
    if not isinstance(summary, dict):
        raise UsageError(f"{path}: not a table2 summary (a JSON object), got {type(summary).__name__}")
    missing = [k for k, t in (("cells", dict), ("grip", dict), ("campaign", dict)) if not isinstance(summary.get(k), t)]
    if missing or not summary["cells"]:
        raise UsageError(f"{path}: not a table2 summary (no {', '.join(missing) or 'cells'})")
    for cell, c in summary["cells"].items():
        outcomes = c.get("outcomes") if isinstance(c, dict) else None
        if not (isinstance(outcomes, dict) and _count(c.get("total_success"))
                and _count(c.get("fail_motion_planning_incl_perception"))
                and all(_count(outcomes.get(k)) for k in ("fail_sliding", "success_sliding"))):
            raise UsageError(f"{path}: cell {cell!r} lacks its outcome counts (not a table2 summary?)")
    if not all(isinstance(g, dict) for g in summary["grip"].values()):
        raise UsageError(f"{path}: its grip block is not a table2 summary's")
    return summary


def _commit(camp: Path) -> str:
    """The short commit (and source hash) campaign.json records, or ``unknown``."""
    if not camp.is_file():
        return "unknown"
    fp = _read_json(camp)
    code = (fp.get("fingerprint") or {}).get("code") if isinstance(fp, dict) else None
    if not isinstance(code, dict):
        raise UsageError(f"{camp}: not a campaign fingerprint (no fingerprint.code)")
    commit = str(code.get("git_commit") or "unknown")[:7]
    source = code.get("source_sha256")
    return commit + (f", source {str(source)[:8]}" if source else "-dirty" if code.get("uncommitted_sha256") else "")


def read_summary(run) -> tuple[str, dict]:
    """(label, summary.json) of a campaign directory (UsageError for a missing or bad file)."""
    d = Path(run)
    path = d / "summary.json"
    if not path.is_file():
        raise UsageError(f"{run}: no summary.json there (give a `ncgrasp table2 --out` directory)")
    summary = check_summary(_read_json(path), path)
    commit = _commit(d / "campaign.json")
    overrides = summary["campaign"].get("overrides") or []
    label = f"`{run}` ({commit}" + (f"; {' '.join(map(str, overrides))}" if overrides else "") + ")"
    return label, summary


def _k(entry) -> str:
    return "–" if not entry else f"{entry['k']} / {entry['n']}"


def _cell_rows(runs) -> list[str]:
    cells = list(dict.fromkeys(c for _, s in runs for c in s["cells"]))
    lines = ["| cell | " + " | ".join(f"run {i + 1}: total success / fail (sliding) / fail (motion planning)"
                                      for i in range(len(runs))) + " |",
             "|---|" + "---|" * len(runs)]
    for cell in cells:
        parts = []
        for _, s in runs:
            c = s["cells"].get(cell)
            if c is None:
                parts.append("–")
                continue
            parts.append(f"{_k(c['total_success'])} · {_k(c['outcomes']['fail_sliding'])} · "
                         f"{_k(c['fail_motion_planning_incl_perception'])}")
        lines.append(f"| {cell.replace('/', ' / ')} | " + " | ".join(parts) + " |")
    return lines


def _planner_cells(s) -> dict:
    """planner -> pooled cell (``total_success``, ``outcomes``), summed over the run's objects
    when the summary has no pooled block (a run of one planner)."""
    if s.get("pooled"):
        return s["pooled"]["cells"]
    by_planner: dict = {}
    for key, c in s["cells"].items():
        by_planner.setdefault(key.split("/")[1], []).append(c)
    return {planner: {"total_success": _summed(c["total_success"] for c in cells),
                      "outcomes": {"success_sliding": _summed(c["outcomes"]["success_sliding"] for c in cells)}}
            for planner, cells in by_planner.items()}


def _summed(entries) -> dict:
    """``{k, n}`` summed over count entries."""
    entries = list(entries)
    return {"k": sum(e["k"] for e in entries), "n": sum(e["n"] for e in entries)}


def _pooled(s) -> dict:
    cells = _planner_cells(s)
    out = {p: _k(c["total_success"]) for p, c in cells.items()}
    p_value = (s.get("pooled") or {}).get("campaign", {}).get("total_success", {}).get("p_value")
    out["p"] = "–" if p_value is None else f"{p_value:.2g}"
    succ = sum(c["total_success"]["k"] for c in cells.values())
    slid = sum(c["outcomes"]["success_sliding"]["k"] for c in cells.values())
    out["slid"] = f"{slid} / {succ}" + (f" ({100 * slid / succ:.0f} %)" if succ else "")
    closed = sum(g.get("closed_grasps", 0) for g in s["grip"].values())
    pinned = sum(g.get("closed_pinned", 0) for g in s["grip"].values())
    out["pinned"] = f"{pinned} / {closed}"
    recorded = sum(g.get("closed_recorded", 0) for g in s["grip"].values())
    on_bin = sum(g.get("closed_finger_on_bin", 0) for g in s["grip"].values())
    out["on_bin"] = f"{on_bin} / {recorded}" if recorded else "–"
    grip = s["grip"].values()
    executed = sum(g.get("executed_with_standard", 0) for g in grip)
    in_fc = sum(g.get("executed_force_closure", 0) for g in grip)
    out["fc"] = f"{in_fc} / {executed}" if executed else "–"
    with_capacity = sum(g.get("executed_with_capacity", 0) for g in grip)
    liftable = sum(g.get("executed_liftable", 0) for g in grip)
    out["liftable"] = f"{liftable} / {with_capacity}" if with_capacity else "–"
    mvo = s.get("metric_vs_outcome", {}).get("all", {})

    def auc(key):
        a = mvo.get(key) or {}
        return "–" if a.get("auc") is None else f"{a['auc']:.2f}"
    out["auc"] = f"{auc('standard_fc')} / {auc('nc_fc')}"
    return out


def compare_markdown(runs: list[tuple[str, dict]]) -> str:
    """The page's Markdown for ``runs`` = [(label, summary.json)]."""
    planners = list(dict.fromkeys(p for _, s in runs for p in _planner_cells(s)))
    lines = ["Runs:", ""] + [f"{i + 1}. {label}" for i, (label, _) in enumerate(runs)] + [""]
    lines += _cell_rows(runs) + [""]
    head = ("| run | " + " | ".join(f"pooled total success: {p}" for p in planners)
            + " | Fisher p (total success, planner vs baseline) | successes that slid | pinned / closed grasps "
            "| finger on bin at closing / recorded grasps | executed grasps in force closure "
            "| planned lift capacity ≥ weight / executed | AUC std ε / NC ε (all executed grasps) |")
    lines += [head, "|---|" + "---|" * (len(planners) + 7)]
    for i, (_, s) in enumerate(runs):
        p = _pooled(s)
        lines.append(f"| run {i + 1} | " + " | ".join(p.get(pl, "–") for pl in planners)
                     + f" | {p['p']} | {p['slid']} | {p['pinned']} | {p['on_bin']} | {p['fc']} | {p['liftable']} "
                     f"| {p['auc']} |")
    return "\n".join(lines) + "\n"


def run(args: argparse.Namespace) -> int:
    if not NAME_RE.match(args.name):
        raise UsageError(f"--name {args.name!r}: use lower-case letters, digits, - and _")
    check_output_names(args.out, (f"{args.name}.md", f"{args.name}.md.json"))  # --out: checked while parsing
    if args.name in _RUN_RESULTS and os.path.realpath(args.out) in {os.path.realpath(r) for r in args.runs}:
        raise UsageError(f"--name {args.name} --out {args.out}: that would replace the run's own {args.name}.md; "
                         "choose another --name or --out")
    runs = [read_summary(r) for r in args.runs]
    return publish_results(args.out, args.name, compare_markdown(runs))
