"""A campaign's outputs: its reports written from the log's rows, and ``--report-only``.

:func:`write_outputs` writes ``table2.md/.csv/.png``, ``summary.json``,
``metric_vs_outcome.md`` and ``report.html``; :func:`report_only` writes them from
a log as it is (never modified), for example while that campaign still runs.
"""
from __future__ import annotations

import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

from ncgrasp.experiments.campaign.config import CampaignConfig
from ncgrasp.experiments.campaign.html_report import write_report_html
from ncgrasp.experiments.campaign.inputs import prepare_inputs
from ncgrasp.experiments.campaign.metric_outcome import metric_vs_outcome, metric_vs_outcome_markdown
from ncgrasp.experiments.campaign.plot import plot_table2
from ncgrasp.experiments.campaign.report import summarize, table2_csv, table2_markdown
from ncgrasp.experiments.campaign.results_log import scan
from ncgrasp.experiments.campaign.resume import check_fingerprints, line_list, stored_digest
from ncgrasp.experiments.campaign.rows import check_row
from ncgrasp.experiments.campaign.specs import TrialSpec
from ncgrasp.experiments.errors import UsageError
from ncgrasp.experiments.results_md import write_results
from ncgrasp.models.fileio import write_atomic, write_json


@dataclass
class CampaignRun:
    """What :func:`run_campaign` produced."""

    rows: list[dict[str, Any]]
    new_rows: int
    skipped: int
    wall_time_s: float
    trials_wall_s: float
    outputs: dict[str, Path]
    summary: dict[str, Any]
    rerun: int = 0


def report_only(cfg: CampaignConfig, specs: Sequence[TrialSpec], log_path: Path,
                 t0: float) -> CampaignRun:
    """Reports from the log as it is (never modified); unreadable lines are named.

    The log must hold one campaign whose scenario, trial function and master
    seed are this command's (databases and code are not compared: the
    campaign may still be running, under another checkout).
    """
    if not log_path.exists():
        raise UsageError(f"--report-only: no {log_path}")
    log = scan(log_path, check=check_row)
    bad = [b.line for b in log.bad]
    if not log.rows:
        raise UsageError(f"--report-only: {log_path} holds no readable trial row"
                         + (f" ({len(bad)} unreadable: {line_list(bad)})" if bad else ""))
    if bad:
        print(f"ncgrasp table2: --report-only: {len(bad)} unreadable line(s) of {log_path} not counted "
              f"({line_list(bad)})", file=sys.stderr)
    inputs = prepare_inputs(cfg, with_databases=False, with_code=False)
    all_rows = [r for _, r in log.rows]
    check_fingerprints(all_rows, log_path, inputs, parts=("scenario", "trial_function", "master_seed"))
    by_id = {s.trial_id: s for s in specs}
    rows = [r for r in all_rows if r["trial_id"] in by_id]
    for row in rows:
        if row.get("seed") != by_id[row["trial_id"]].seed:
            raise UsageError(f"{log_path}: trial {row['trial_id']} was run with master seed "
                             f"{row.get('master_seed')}, not {cfg.master_seed}")
    order = {s.trial_id: i for i, s in enumerate(specs)}
    rows.sort(key=lambda r: order[r["trial_id"]])
    outputs, summary = write_outputs(cfg, rows, fingerprint=all_rows[0].get("fingerprint"),
                                     unreadable_lines=bad)
    return CampaignRun(rows, 0, len(rows), time.perf_counter() - t0, 0.0, outputs, summary)


def _record_text(cfg: CampaignConfig) -> str | None:
    """The --record SPEC of this run; for --report-only, the one the log's campaign used."""
    if cfg.record is not None:
        return cfg.record.text()
    if cfg.report_only:
        try:
            return json.loads((cfg.out / "summary.json").read_text())["campaign"].get("record")
        except (OSError, ValueError, KeyError, TypeError, AttributeError):
            return None
    return None


def _fingerprint_file(out: Path, fingerprint: str | None) -> str:
    """What ``OUT/campaign.json`` says about the rows' fingerprint (the report names it)."""
    held = stored_digest(out)
    if held is None:
        return "no readable campaign.json"
    return "campaign.json" if held == fingerprint else f"campaign.json holds another fingerprint, {held}"


def write_outputs(cfg: CampaignConfig, rows: list[dict[str, Any]], fingerprint: str | None = None,
                  unreadable_lines: Sequence[int] = ()) -> tuple[dict[str, Path], dict]:
    """Write table2.md/.csv/.png, summary.json, metric_vs_outcome.md, report.html from *rows*.

    ``fingerprint`` (the campaign's digest) and ``unreadable_lines`` (log
    lines not counted, ``--report-only``) go into ``summary["campaign"]``.
    """
    campaign = {"grasp_db_dir": None if cfg.grasp_db_dir is None else str(cfg.grasp_db_dir),
                "n_trials": cfg.n_trials, "master_seed": cfg.master_seed, "trial_fn": cfg.trial_fn,
                "overrides": list(cfg.overrides), "n_rows": len(rows),
                "complete": len(rows) == cfg.n_trials * len(cfg.objects) * len(cfg.planners),
                "seed_pairing": "NC and random trials with the same index share one seed",
                "record": _record_text(cfg),
                "fingerprint": fingerprint, "fingerprint_file": _fingerprint_file(cfg.out, fingerprint),
                "unreadable_lines": list(unreadable_lines)}
    summary = summarize(rows, cfg.objects, cfg.planners, campaign)
    mvo = metric_vs_outcome(rows, cfg.planners)
    summary["metric_vs_outcome"] = mvo
    out = cfg.out
    paths = {name: out / name for name in ("table2.md", "table2.csv", "summary.json", "table2.png",
                                           "metric_vs_outcome.md", "trials.jsonl")}
    write_results(out, "table2", table2_markdown(summary))
    write_atomic(paths["table2.csv"], table2_csv(summary))
    write_json(paths["summary.json"], summary)
    write_results(out, "metric_vs_outcome", metric_vs_outcome_markdown(mvo, len(rows)))
    plot_table2(summary, paths["table2.png"])

    paths["report.html"] = write_report_html(out, summary, rows, hold_dir=cfg.hold_dir)
    if cfg.record is not None:
        paths["replays"] = out / "replays"
    return paths, summary
