"""``ncgrasp table2``: the Monte Carlo bin-picking campaign reproducing Table II.

Runs objects × planners × N trials (default: doralogo, bottle, duck × nc,
random × 10, as in the paper), every trial seeded from the master seed and
its id (:mod:`ncgrasp.experiments.campaign.specs`; NC and random share the seed of
the same index — a paired comparison), on a local process pool or a Dask
cluster (:mod:`ncgrasp.experiments.campaign.executors`), logging each finished trial durably
to ``OUT/trials.jsonl`` (:mod:`ncgrasp.experiments.campaign.results_log`).  With ``--resume``
the trials already logged are skipped, so an interrupted campaign (even
``kill -9``) continues to exactly the uninterrupted result set.

Integrity (docs/reliability.md): before any trial starts, the trial
function, the scenario with every override and the grasp databases are
validated (a bad one is one line and exit status 2) and combined into the
campaign's fingerprint (:mod:`ncgrasp.experiments.campaign.fingerprint`), stored in
``OUT/campaign.json`` and carried by every row; ``--resume`` refuses a log of
another fingerprint, naming what differs, and re-runs the rows of engine or
configuration errors (:func:`ncgrasp.experiments.campaign.rows.rerun_on_resume`;
``--retry-errors`` also re-runs physics divergences).

Outputs in ``OUT``: ``trials.jsonl``, ``campaign.json``, ``table2.md``,
``table2.csv``, ``summary.json``, ``table2.png``, ``metric_vs_outcome.md``,
``report.html`` (one self-contained page:
:mod:`ncgrasp.experiments.campaign.html_report`), with ``--record SPEC`` the
Meshcat replays of the chosen trials in ``OUT/replays/``
(:mod:`ncgrasp.experiments.campaign.record`), and the workers' stderr in
``OUT/logs/``; on resume, if needed, ``trials.rejected.jsonl`` (unreadable
lines) and ``trials.retried.jsonl`` (error rows whose trials were run again).

The steps live beside the engine: :mod:`~ncgrasp.experiments.campaign.config`
(the configuration and its validation), :mod:`~ncgrasp.experiments.campaign.inputs`
(inputs and fingerprint), :mod:`~ncgrasp.experiments.campaign.resume` (an existing
log) and :mod:`~ncgrasp.experiments.campaign.outputs` (reports, ``--report-only``).
"""
from __future__ import annotations

import argparse
import collections
import os
import sys
import time
from pathlib import Path
from typing import Sequence

from tqdm import tqdm

from ncgrasp.experiments.campaign.config import (DEFAULT_TRIAL_FN, MAX_TRIALS_PER_CELL, CampaignConfig, campaign_specs,
                                                 validate_config)
from ncgrasp.experiments.campaign.executors import DaskExecutor, LocalExecutor
from ncgrasp.experiments.campaign.inputs import prepare_inputs
from ncgrasp.experiments.campaign.outputs import CampaignRun, report_only, write_outputs
from ncgrasp.experiments.campaign.record import Recorder, parse_record_spec
from ncgrasp.experiments.campaign.results_log import LOG_NAME, ResultsLog
from ncgrasp.experiments.campaign.resume import load_previous, write_fingerprint
from ncgrasp.experiments.campaign.rows import OUTCOMES
from ncgrasp.experiments.campaign.specs import DEFAULT_OBJECTS, PLANNERS, TrialSpec
from ncgrasp.experiments.errors import UsageError, make_output_dir
from ncgrasp.experiments.options import MAX_WORKERS, count_option, list_option, path_option, seed_option

#: names importable from here (the command's entry points, and the configuration ``run_campaign`` takes)
__all__ = ["CampaignConfig", "CampaignRun", "add_arguments", "run", "run_campaign"]

_SHORT = {"success": "S", "success_sliding": "s", "fail_sliding": "F",
          "fail_motion_planning": "M", "fail_perception": "P", "error": "E"}


def _make_executor(cfg: CampaignConfig):
    if cfg.executor == "local":
        return LocalExecutor(cfg.trial_fn, cfg.workers, cfg.timeout_s, log_dir=cfg.out / "logs")
    try:
        import distributed  # noqa: F401 - optional dependency (the cluster extra)
    except ImportError:
        raise UsageError("--executor dask needs the 'cluster' extra: "
                         "python -m pip install 'ncgrasp[cluster]'") from None
    try:
        return DaskExecutor(cfg.trial_fn, cfg.scheduler, cfg.timeout_s, cfg.connect_timeout_s)
    except OSError as exc:
        raise UsageError(str(exc).splitlines()[0]) from None


def _tally_text(tally: dict[str, collections.Counter], cells: Sequence[str]) -> str:
    return " ".join(f"{c}:" + "".join(f"{_SHORT[o]}{tally[c][o]}" for o in OUTCOMES if tally[c][o])
                    for c in cells if tally[c])


def run_campaign(cfg: CampaignConfig, progress: bool = True) -> CampaignRun:
    """Run (or resume) a campaign and write all its outputs.

    Steps: validate the arguments and ``--out`` (nothing created) → validate
    and fingerprint the inputs → check an existing log (``--resume``) → run
    the missing trials, logging each row with the fingerprint → reports.

    Raises
    ------
    UsageError
        For a bad configuration or an out directory holding another campaign.
    """
    validate_config(cfg)
    t0 = time.perf_counter()
    specs = campaign_specs(cfg)
    log_path = cfg.out / LOG_NAME
    if cfg.report_only:
        return report_only(cfg, specs, log_path, t0)
    inputs = prepare_inputs(cfg)
    executor = _make_executor(cfg)  # a Dask scheduler is reached before anything is written
    try:
        make_output_dir(cfg.out)
        prev = load_previous(cfg, specs, log_path, inputs)
        write_fingerprint(cfg.out, inputs)
        done = prev.done
        todo = [s for s in specs if s.trial_id not in done]
        recorder = _make_recorder(cfg, done.values())
        t_exec = time.perf_counter()
        new_rows = _execute(executor, cfg, specs, todo, done, log_path, inputs.digest, progress, recorder)
    finally:
        executor.close()
    if recorder is not None:
        _complete_replays(cfg, recorder, specs, progress)
    trials_wall = time.perf_counter() - t_exec
    rows = [done[s.trial_id] for s in specs if s.trial_id in done]
    outputs, summary = write_outputs(cfg, rows, fingerprint=inputs.digest)
    return CampaignRun(rows, new_rows, len(specs) - len(todo), time.perf_counter() - t0,
                       trials_wall, outputs, summary, rerun=len(prev.rerun))


def _execute(executor, cfg: CampaignConfig, specs: Sequence[TrialSpec], todo: Sequence[TrialSpec],
             done: dict[str, dict], log_path: Path, digest: str, progress: bool, recorder=None) -> int:
    """Run ``todo``, appending each row (with the fingerprint) to the log and to ``done``;
    ``recorder`` (``--record``) chooses and checks the replays."""
    cells = [f"{o}/{p}" for o in cfg.objects for p in cfg.planners]
    tally: dict[str, collections.Counter] = {c: collections.Counter() for c in cells}
    for row in done.values():
        tally[f"{row['object_name']}/{row['planner']}"][row["outcome"]] += 1
    new_rows = 0
    bar = tqdm(total=len(specs), initial=len(done), desc="table2", unit="trial",
               disable=not progress, dynamic_ncols=True, file=sys.stderr)
    if not todo:
        bar.close()
        return 0
    try:
        with ResultsLog(log_path) as log:
            for row in executor.run(todo, record_for=recorder.path_for if recorder else None):
                row["fingerprint"] = digest
                log.append(row)
                if recorder is not None:
                    recorder.on_row(row)
                done[row["trial_id"]] = row
                new_rows += 1
                tally[f"{row['object_name']}/{row['planner']}"][row["outcome"]] += 1
                bar.set_postfix_str(_tally_text(tally, cells), refresh=False)
                bar.update(1)
    finally:
        bar.close()
    return new_rows


def _make_recorder(cfg: CampaignConfig, done_rows):
    if cfg.record is None:
        return None

    return Recorder(cfg.record, cfg.out, done_rows)


def _complete_replays(cfg: CampaignConfig, recorder, specs: Sequence[TrialSpec], progress: bool) -> None:
    """Record the chosen trials that have no replay yet (e.g. logged by an
    interrupted run) by running them again, then keep exactly the chosen set."""
    missing = recorder.missing(specs)
    if missing:
        executor = _make_executor(cfg)
        try:
            for row in tqdm(executor.run(missing, record_for=recorder.path_for), total=len(missing),
                            desc="replays", unit="trial", disable=not progress, file=sys.stderr):
                recorder.check_rerun(row)
        finally:
            executor.close()
    kept = recorder.finalize()
    lost = sorted(recorder.picked() - kept)
    if lost:
        print(f"ncgrasp table2: warning: {len(lost)} chosen trial(s) have no replay (worker died or the "
              f"replay could not be written; see OUT/logs): {', '.join(lost[:10])}"
              + (" …" if len(lost) > 10 else ""), file=sys.stderr)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    cpu = os.cpu_count() or 1
    list_option(parser, "--objects", item="object", default=list(DEFAULT_OBJECTS), metavar="OBJ",
                help="objects (default: %(default)s)")
    list_option(parser, "--planners", item="planner", default=list(PLANNERS), metavar="PLANNER",
                example="random", help="planners (default: %(default)s)")
    count_option(parser, "--trials", low=1, high=MAX_TRIALS_PER_CELL, default=10, metavar="N",
                 help="trials per object × planner (default: 10, as in the paper)")
    seed_option(parser, "--seed", default=0, metavar="S", help="master seed (default: 0)")
    count_option(parser, "--workers", low=1, high=MAX_WORKERS, default=min(cpu, MAX_WORKERS), metavar="W",
                 help=f"local worker processes (default: all cores = {cpu})")
    parser.add_argument("--executor", choices=("local", "dask"), default="local")
    parser.add_argument("--scheduler", default=None, metavar="ADDRESS",
                        help="Dask scheduler address for --executor dask")
    parser.add_argument("--connect-timeout", type=float, default=10.0, metavar="SECONDS",
                        help="how long to wait for the Dask scheduler (default: 10)")
    parser.add_argument("--resume", action="store_true",
                        help="skip trials already in OUT/trials.jsonl")
    path_option(parser, "--out", role="output", node="dir", holds="campaign", default=Path("results/table2"),
                metavar="DIR", help="output directory (its trials.jsonl is read by --resume and --report-only)")
    parser.add_argument("--timeout", type=float, default=900.0, metavar="SECONDS",
                        help="per-trial wall-time limit; a trial over it is an error (default: 900)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="scenario override applied to every trial of both planners")
    path_option(parser, "--grasp-db-dir", role="input", node="dir", holds="grasp-db-dir", default=None, metavar="DIR",
                        help="use DIR/{object}-{planner}.json as grasp databases instead of the user cache")
    parser.add_argument("--trial-fn", default=DEFAULT_TRIAL_FN, metavar="MODULE:FUNCTION",
                        help="trial function (default: the Drake station); the engine's seam")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--report-only", action="store_true",
                        help="run no trial: write the reports from OUT/trials.jsonl as it is")
    parser.add_argument("--record", default=None, metavar="SPEC",
                        help="write Meshcat replays OUT/replays/<trial_id>.html of chosen trials, per cell: "
                             "comma-separated WHAT:K, WHAT 'first' or an outcome, K a count or 'all' "
                             "(e.g. first:2,fail_sliding:3,error:all)")
    path_option(parser, "--hold", dest="hold_dir", role="input", node="dir", holds="hold-run", default=None,
                metavar="DIR",
                        help="show the hold test in DIR (ncgrasp hold-test: summary.md, hold.jsonl) in report.html")
    parser.add_argument("--retry-errors", action="store_true",
                        help="with --resume: also re-run error rows of physics divergences (engine and "
                             "configuration errors are always re-run)")


def campaign_config(args: argparse.Namespace) -> CampaignConfig:
    """The campaign configuration of the parsed table2 options (also each sweep point's base).

    Raises
    ------
    UsageError
        A malformed ``--record`` spec.
    """
    record = None
    if args.record is not None:
        try:
            record = parse_record_spec(args.record)
        except ValueError as exc:
            raise UsageError(str(exc)) from None
    return CampaignConfig(objects=tuple(args.objects), planners=tuple(args.planners),
                          n_trials=args.trials, master_seed=args.seed, out=args.out,
                          workers=args.workers, executor=args.executor, scheduler=args.scheduler,
                          resume=args.resume, timeout_s=args.timeout, trial_fn=args.trial_fn,
                          overrides=tuple(args.overrides), connect_timeout_s=args.connect_timeout,
                          grasp_db_dir=args.grasp_db_dir, report_only=args.report_only,
                          record=record, hold_dir=args.hold_dir, retry_errors=args.retry_errors)


def run(args: argparse.Namespace) -> int:
    cfg = campaign_config(args)
    res = run_campaign(cfg, progress=not args.no_progress)
    n_err = sum(r["outcome"] == "error" for r in res.rows)
    names = ", ".join(str(p) for p in res.outputs.values())
    print(f"table2: {len(res.rows)} trials ({res.new_rows} run, {res.skipped} resumed, "
          f"{res.rerun} re-run, {n_err} errors) in {res.wall_time_s:.1f} s -> {names}")
    return 0
