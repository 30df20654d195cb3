"""``--resume``: an existing results log checked against this campaign, and the rows kept.

The log's rows must carry this campaign's fingerprint (:func:`check_fingerprints`,
which names what differs, from ``campaign.json`` beside the log); a torn or
unreadable log is repaired first, and rows of engine or configuration errors
(``--retry-errors``: every error) are moved aside to be run again.
"""
from __future__ import annotations

import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

from ncgrasp.experiments.campaign.config import CampaignConfig
from ncgrasp.experiments.campaign.fingerprint import FINGERPRINT_FILE, cell_mismatch, describe_differences
from ncgrasp.experiments.campaign.inputs import CampaignInputs
from ncgrasp.experiments.campaign.results_log import read_rows, remove_rows, repair
from ncgrasp.experiments.campaign.rows import check_row, rerun_on_resume
from ncgrasp.experiments.campaign.specs import TrialSpec
from ncgrasp.experiments.errors import UsageError
from ncgrasp.models.fileio import write_atomic


@dataclass
class PreviousRows:
    """What ``--resume`` found in the log: rows kept, trial ids to run again."""

    done: dict[str, dict]
    rerun: list[str]


def load_previous(cfg: CampaignConfig, specs: Sequence[TrialSpec], log_path: Path,
                   inputs: CampaignInputs) -> PreviousRows:
    """Check an existing log against this campaign and pick the rows to keep.

    Raises
    ------
    UsageError
        A log without ``--resume``, or one of another fingerprint (the message
        names what differs).
    """
    if not log_path.exists() or log_path.stat().st_size == 0:
        return PreviousRows({}, [])
    if not cfg.resume:
        raise UsageError(f"{log_path} already holds results; pass --resume to continue that "
                         "campaign or choose another --out")
    rep = repair(log_path, check=check_row)
    if rep.changed:
        moved = (f"moved {len(rep.dropped_lines)} unreadable line(s) "
                 f"({line_list(rep.dropped_lines)}) to {rep.rejected_path}" if rep.dropped_lines else "")
        torn = f"dropped a torn last line of {rep.torn_tail_bytes} bytes" if rep.torn_tail_bytes else ""
        print(f"ncgrasp table2: repaired {log_path}: " + "; ".join(x for x in (torn, moved) if x)
              + f"; {rep.kept} rows kept", file=sys.stderr)
    rows = read_rows(log_path)
    check_fingerprints(rows, log_path, inputs)
    by_id = {s.trial_id: s for s in specs}
    done = {r["trial_id"]: r for r in rows if r["trial_id"] in by_id}
    rerun = [tid for tid, r in done.items() if rerun_on_resume(r, cfg.retry_errors)]
    if rerun:
        remove_rows(log_path, rerun)
        for tid in rerun:
            del done[tid]
        print(f"ncgrasp table2: --resume runs {len(rerun)} error trial(s) again "
              f"({'--retry-errors' if cfg.retry_errors else 'engine or configuration errors'}); "
              f"their old rows moved to {log_path.with_name('trials.retried.jsonl')}", file=sys.stderr)
    return PreviousRows(done, rerun)


def line_list(lines: Sequence[int], limit: int = 8) -> str:
    text = ", ".join(str(n) for n in lines[:limit])
    return f"line{'s' if len(lines) > 1 else ''} {text}" + (" ..." if len(lines) > limit else "")


def check_fingerprints(rows: Sequence[dict], log_path: Path, inputs: CampaignInputs,
                        parts: Sequence[str] | None = None) -> None:
    """Every row must carry this campaign's fingerprint (``parts``: compare only these)."""
    seen = {}
    for r in rows:
        seen.setdefault(r.get("fingerprint"), r["trial_id"])
    if None in seen and parts is not None and len(seen) == 1:
        return  # --report-only of a log written before fingerprints existed
    if None in seen:
        raise UsageError(f"{log_path}: trial {seen[None]} carries no campaign fingerprint (a log of an older "
                         "ncgrasp); resume is refused, use another --out")
    if len(seen) > 1:
        raise UsageError(f"{log_path} mixes campaigns (fingerprints {', '.join(sorted(seen))}); "
                         "use another --out")
    if not seen:
        return
    logged = next(iter(seen))
    stored = _stored_fingerprint(log_path)
    if parts is None and logged == inputs.digest:
        return
    if stored is None or stored[0] != logged:
        if parts is None:
            raise UsageError(f"{log_path}: its campaign (fingerprint {logged}) differs from this one "
                             f"({inputs.digest}); {_why_unnamed(log_path, stored)}, so what differs cannot be "
                             "named; use another --out")
        return
    diff = describe_differences(stored[1], inputs.fingerprint, parts=parts)
    if parts is not None and diff.startswith("nothing"):
        return
    cells = cell_mismatch(stored[1], inputs.fingerprint) if parts is None else None
    if cells is not None:
        raise UsageError(f"{log_path} holds another campaign: {cells}, or use another --out")
    raise UsageError(f"{log_path} holds another campaign: it differs in {diff}; use another --out "
                     "(or the same settings)")


def _why_unnamed(log_path: Path, stored: tuple[str, dict] | None) -> str:
    """Why ``campaign.json`` cannot name the differences: missing, unreadable, or another campaign's."""
    p = log_path.with_name(FINGERPRINT_FILE)
    if stored is not None:
        return f"{p} holds another fingerprint ({stored[0]}) than the log's rows"
    if not p.exists():
        return f"{p} is missing"
    return f"{p} is unreadable (not a campaign fingerprint)"


def stored_digest(out: Path) -> str | None:
    """The digest ``OUT/campaign.json`` holds, or None (absent or unreadable)."""
    stored = _stored_fingerprint(Path(out) / "trials.jsonl")
    return None if stored is None else stored[0]


def _stored_fingerprint(log_path: Path) -> tuple[str, dict] | None:
    """(digest, fingerprint) from ``campaign.json`` beside the log, or None."""
    p = log_path.with_name(FINGERPRINT_FILE)
    try:
        d = json.loads(p.read_text(encoding="utf-8"))
        return str(d["digest"]), dict(d["fingerprint"])
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return None


def write_fingerprint(out: Path, inputs: CampaignInputs) -> None:
    write_atomic(out / FINGERPRINT_FILE, json.dumps({"digest": inputs.digest, "fingerprint": inputs.fingerprint},
                                                    indent=1, sort_keys=True) + "\n", durable=True)
