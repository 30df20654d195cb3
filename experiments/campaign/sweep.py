"""The sweep engine: one ordinary Table II campaign per point of a grid (``ncgrasp sweep``).

Each point of the grid (:mod:`ncgrasp.experiments.campaign.sweep_grid`) is the
campaign ``ncgrasp table2`` runs with the point's overrides added to ``--set``,
through the same function (:func:`ncgrasp.experiments.paper.table2.run_campaign`),
in ``OUT/<key>=<value>[,<key2>=<value2>]/`` with its own log, fingerprint and
reports; the points run one after another on the same executor settings.
Every point has the campaign's master seed, so a trial's seed (a function of
the master seed, the object and the index only) is the same at every point:
common random numbers, the points differ only by the varied keys.

``OUT/sweep.json`` holds the grid and the couplings applied; ``--resume``
requires the same grid and resumes every point (a finished point is only
re-reported; a started one continues from its log; a missing one starts).
After the last point, :mod:`ncgrasp.experiments.campaign.sweep_report` writes
``OUT/sweep.md``, ``OUT/sweep.html`` and the plots.
"""
from __future__ import annotations

import json
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Sequence

from ncgrasp.experiments.campaign.config import DEFAULT_TRIAL_FN, CampaignConfig, validate_config
from ncgrasp.experiments.campaign.inputs import check_pinned_databases
from ncgrasp.experiments.campaign.results_log import LOG_NAME
from ncgrasp.experiments.campaign.sweep_grid import SweepPlan, check_points, plan_sweep
from ncgrasp.experiments.campaign.sweep_report import write_sweep_report
from ncgrasp.experiments.errors import UsageError, make_output_dir
from ncgrasp.experiments.paper import table2
from ncgrasp.models.fileio import write_json

#: the sweep's manifest in OUT
MANIFEST = "sweep.json"
MANIFEST_VERSION = 1
#: manifest fields that must match for --resume / --report-only
_IDENTITY = ("version", "axes", "couplings", "points", "base_overrides", "master_seed", "trial_fn")


@dataclass(frozen=True)
class SweepConfig:
    """A sweep: the grid (``vary``: the ``--vary`` texts) over a base campaign.

    ``base.out`` is the sweep's ``OUT``; ``base.resume`` and ``base.report_only``
    apply to the whole sweep; every other field is each point's campaign's.
    """

    base: CampaignConfig
    vary: tuple[str, ...]


@dataclass
class SweepRun:
    """What :func:`run_sweep` produced: the plan, each point's campaign (None: not run) and the report."""

    plan: SweepPlan
    runs: list[Any]
    outputs: dict[str, Path]
    wall_time_s: float


def point_config(cfg: SweepConfig, plan: SweepPlan, i: int) -> CampaignConfig:
    """The campaign of point ``i``: the base campaign with the point's overrides, in its directory."""
    p = plan.points[i]
    return replace(cfg.base, out=cfg.base.out / p.name, overrides=cfg.base.overrides + p.overrides)


def manifest(cfg: SweepConfig, plan: SweepPlan) -> dict[str, Any]:
    b = cfg.base
    return {"version": MANIFEST_VERSION, **plan.to_dict(), "base_overrides": list(b.overrides),
            "master_seed": b.master_seed, "trial_fn": b.trial_fn, "objects": list(b.objects),
            "planners": list(b.planners), "n_trials": b.n_trials,
            "seed_pairing": "every point has the same master seed, hence the same per-trial seeds; NC and the "
                            "baseline at the same object and index share one seed"}


def prepare_sweep(cfg: SweepConfig) -> tuple[SweepPlan, list[CampaignConfig]]:
    """Plan and validate the whole sweep; nothing is created.

    Raises
    ------
    UsageError
        A bad grid or point, a point its scenario refuses, an ``OUT`` holding
        another sweep (or results without ``--resume``), an unreachable scheduler.
    """
    b = cfg.base
    plan = plan_sweep(cfg.vary, b.overrides)
    cells = [(o, p) for o in b.objects for p in b.planners] if b.trial_fn == DEFAULT_TRIAL_FN else []
    configs = [point_config(cfg, plan, i) for i in range(len(plan.points))]
    for c in configs:
        validate_config(c)
    check_points(plan, b.overrides, cells)
    check_pinned_databases(b)
    _check_out(cfg, plan, configs)
    if b.executor == "dask" and not b.report_only:
        table2._make_executor(configs[0]).close()  # the scheduler answers before anything is written
    return plan, configs


def _check_out(cfg: SweepConfig, plan: SweepPlan, configs: Sequence[CampaignConfig]) -> None:
    out, b = cfg.base.out, cfg.base
    path = out / MANIFEST
    if path.exists():
        if not (b.resume or b.report_only):
            raise UsageError(f"{path} already holds a sweep; pass --resume to continue it or choose another --out")
        try:
            old = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise UsageError(f"{path}: unreadable ({exc}); choose another --out") from None
        new = manifest(cfg, plan)
        diff = [k for k in _IDENTITY if old.get(k) != new.get(k)] if isinstance(old, dict) else ["all"]
        if diff:
            raise UsageError(f"{path} holds another sweep: it differs in {', '.join(diff)}; use another --out "
                             "(or the same --vary, --set, --seed and --trial-fn)")
    elif b.report_only:
        raise UsageError(f"--report-only: no {path}")
    elif not b.resume:
        logged = [c.out for c in configs if (c.out / LOG_NAME).exists()]
        if logged:
            raise UsageError(f"{logged[0] / LOG_NAME} already holds results; pass --resume or choose another --out")


def run_sweep(cfg: SweepConfig, progress: bool = True,
              prepared: tuple[SweepPlan, list[CampaignConfig]] | None = None) -> SweepRun:
    """Run (or resume, or only report) every point's campaign, then the sweep report.

    ``prepared``: what :func:`prepare_sweep` returned for ``cfg`` (else it is called here)."""
    t0 = time.perf_counter()
    plan, configs = prepared if prepared is not None else prepare_sweep(cfg)
    if not cfg.base.report_only:
        make_output_dir(cfg.base.out)
        write_json(cfg.base.out / MANIFEST, manifest(cfg, plan))
    runs = []
    for i, c in enumerate(configs):
        if progress:
            print(f"sweep: point {i + 1}/{len(configs)}: {plan.points[i].name}", file=sys.stderr)
        if cfg.base.report_only and not (c.out / LOG_NAME).exists():
            runs.append(None)
            continue
        runs.append(table2.run_campaign(c, progress=progress))
    outputs = write_sweep_report(cfg.base.out, plan, cfg.base, [None if r is None else r.rows for r in runs])
    return SweepRun(plan, runs, outputs, time.perf_counter() - t0)
