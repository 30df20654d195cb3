"""A Table II campaign's configuration (:class:`CampaignConfig`), its validation and its trial specs.

:func:`validate_config` checks the arguments and ``--out`` (nothing is created);
:func:`campaign_specs` lists the trials, with the per-cell database of
``--grasp-db-dir`` pinned.  Used by ``ncgrasp table2`` (:mod:`ncgrasp.experiments.paper.table2`).
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from ncgrasp.experiments.campaign.html_report import check_hold_dir
from ncgrasp.experiments.campaign.record import REPLAY_DIR, trial_fn_can_record
from ncgrasp.experiments.campaign.specs import DEFAULT_OBJECTS, KNOWN_PLANNERS, PLANNERS, TrialSpec, make_specs
from ncgrasp.experiments.errors import UsageError, check_output_dir, check_output_names, check_seed
from ncgrasp.models.objects import names

#: The trial function of a real campaign (see ncgrasp.experiments.campaign.rows).
DEFAULT_TRIAL_FN = "ncgrasp.experiments.campaign.station_adapter:run_station_trial"


def known_objects() -> tuple[str, ...]:
    """The shipped objects (:func:`ncgrasp.models.objects.names`)."""
    return tuple(names())


@dataclass(frozen=True)
class CampaignConfig:
    """A campaign, validated by :func:`validate_config`.

    Attributes
    ----------
    objects, planners : cells of the campaign.
    n_trials : trials per cell (> 0).
    master_seed : >= 0.
    out : output directory.
    workers : local worker processes (>= 1).
    executor : ``"local"`` or ``"dask"``; ``scheduler`` is the Dask address.
    resume : skip trial ids already in ``trials.jsonl``.
    timeout_s : per-trial wall-time limit (s).
    trial_fn : ``"module:function"`` trial function (the seam).
    overrides : scenario overrides applied to every trial.
    grasp_db_dir : if given, cell (object, planner) uses the database file
        ``grasp_db_dir/{object}-{planner}.json`` (override ``grasp_db=...``)
        instead of the user cache — pins the databases (regression trials).
    report_only : run nothing; write the reports from the trials already in
        ``trials.jsonl`` (read-only, so also while that campaign still runs).
    record : which trials get a Meshcat replay (``--record SPEC``), or None.
    hold_dir : a ``ncgrasp hold-test`` output directory shown in report.html.
    retry_errors : with ``resume``, re-run every ``error`` row, physics
        divergences included (default: only engine/configuration errors).
    """

    objects: tuple[str, ...] = DEFAULT_OBJECTS
    planners: tuple[str, ...] = PLANNERS
    n_trials: int = 10
    master_seed: int = 0
    out: Path = Path("results/table2")
    workers: int = 1
    executor: str = "local"
    scheduler: str | None = None
    resume: bool = False
    timeout_s: float = 900.0
    trial_fn: str = DEFAULT_TRIAL_FN
    overrides: tuple[str, ...] = field(default_factory=tuple)
    connect_timeout_s: float = 10.0
    grasp_db_dir: Path | None = None
    report_only: bool = False
    record: Any = None  # ncgrasp.experiments.campaign.record.RecordSpec
    hold_dir: Path | None = None
    retry_errors: bool = False


#: largest accepted --trials (per cell) and --workers (a campaign is a list of specs
#: in memory; every worker is a process holding a Drake diagram)
MAX_TRIALS_PER_CELL = 100_000
MAX_WORKERS = 256

#: what a campaign writes in its --out directory (each checked before any work: absent, or a
#: regular file / a directory)
OUTPUT_FILES = ("trials.jsonl", "campaign.json", "table2.md", "table2.md.json", "table2.csv", "summary.json",
                "table2.png", "metric_vs_outcome.md", "metric_vs_outcome.md.json", "report.html",
                "trials.rejected.jsonl", "trials.retried.jsonl")
OUTPUT_DIRS = ("logs",)

#: scenario keys a campaign sets itself (``--set`` must not)
_CAMPAIGN_KEYS = {"object_name": "--objects", "planner": "--planners", "seed": "--seed"}


def validate_config(cfg: CampaignConfig) -> None:
    """Raise :class:`UsageError` (one line) for a bad campaign."""
    if cfg.trial_fn == DEFAULT_TRIAL_FN:
        known = known_objects()
        for o in cfg.objects:
            if o not in known:
                raise UsageError(f"unknown object {o!r}; choose from {', '.join(known)}")
    for p in cfg.planners:
        if p not in KNOWN_PLANNERS:
            raise UsageError(f"unknown planner {p!r}; choose from {', '.join(KNOWN_PLANNERS)}")
    if len(set(cfg.objects)) != len(cfg.objects) or len(set(cfg.planners)) != len(cfg.planners):
        raise UsageError("objects and planners must not repeat")
    for o in cfg.objects:
        if not re.fullmatch(r"[A-Za-z0-9_\-]+", o):
            raise UsageError(f"--objects: malformed object name {o!r} (letters, digits, _ and - only)")
    if cfg.n_trials <= 0:
        raise UsageError(f"--trials must be a positive integer, got {cfg.n_trials}")
    if cfg.n_trials > MAX_TRIALS_PER_CELL:
        raise UsageError(f"--trials must be at most {MAX_TRIALS_PER_CELL} per cell, got {cfg.n_trials}")
    check_seed(cfg.master_seed, "--seed")
    if not 1 <= cfg.workers <= MAX_WORKERS:
        raise UsageError(f"--workers must be in [1, {MAX_WORKERS}], got {cfg.workers}")
    if not 0 < cfg.timeout_s <= 1e6:
        raise UsageError(f"--timeout must be in (0, 1e6] seconds, got {cfg.timeout_s}")
    if cfg.executor not in ("local", "dask"):
        raise UsageError(f"unknown executor {cfg.executor!r}; choose local or dask")
    if cfg.executor == "dask" and not cfg.scheduler:
        raise UsageError("--executor dask needs --scheduler ADDRESS (e.g. tcp://host:8786)")
    if cfg.executor == "local" and cfg.scheduler:
        raise UsageError("--scheduler is only used with --executor dask")
    if not 0 < cfg.connect_timeout_s <= 3600:
        raise UsageError(f"--connect-timeout must be in (0, 3600] seconds, got {cfg.connect_timeout_s}")
    if cfg.retry_errors and not cfg.resume:
        raise UsageError("--retry-errors re-runs error rows of a log: it needs --resume")
    for o in cfg.overrides:
        if "=" not in o:
            raise UsageError(f"override {o!r} is not key=value")
        key = o.partition("=")[0].strip()
        if key in _CAMPAIGN_KEYS:
            raise UsageError(f"--set {key}=...: a campaign sets {key} per trial; use {_CAMPAIGN_KEYS[key]}")
        if cfg.grasp_db_dir is not None and key == "grasp_db":
            raise UsageError("--grasp-db-dir and --set grasp_db=... exclude each other")
    if cfg.grasp_db_dir is not None:
        for obj in cfg.objects:
            for pl in cfg.planners:
                p = grasp_db_path(cfg.grasp_db_dir, obj, pl)
                if not p.is_file():
                    raise UsageError(f"--grasp-db-dir: missing grasp database {p}")
    _validate_record_and_hold(cfg)
    _check_writable(cfg.out)
    check_output_names(cfg.out, files=OUTPUT_FILES, dirs=OUTPUT_DIRS + ((REPLAY_DIR,) if cfg.record else ()))


def _validate_record_and_hold(cfg: CampaignConfig) -> None:
    if cfg.record is not None:
        if cfg.report_only:
            raise UsageError("--record and --report-only exclude each other (--report-only runs nothing)")
        reason = trial_fn_can_record(cfg.trial_fn)
        if reason:
            raise UsageError(f"--record: {reason}")
    if cfg.hold_dir is not None:
        check_hold_dir(cfg.hold_dir)


def grasp_db_path(directory: Path, object_name: str, planner: str) -> Path:
    """Where ``--grasp-db-dir`` expects the database of one cell."""
    return Path(directory).resolve() / f"{object_name}-{planner}.json"


def campaign_specs(cfg: CampaignConfig) -> list[TrialSpec]:
    """The campaign's trial specs, with the per-cell database override if pinned."""
    specs = make_specs(cfg.objects, cfg.planners, cfg.n_trials, cfg.master_seed, cfg.overrides)
    if cfg.grasp_db_dir is None:
        return specs
    return [replace(s, overrides=s.overrides + (
        f"grasp_db={grasp_db_path(cfg.grasp_db_dir, s.object_name, s.planner)}",)) for s in specs]


def _check_writable(out: Path) -> None:
    """``--out`` must be (or be creatable as) a writable directory; nothing is created here."""
    try:
        check_output_dir(out, "--out")
    except UsageError as exc:
        raise UsageError(f"output directory {str(out)!r} is not writable: {exc}") from None
