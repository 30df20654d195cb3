"""A campaign's inputs validated before any trial starts, and their fingerprint.

:func:`prepare_inputs` loads the trial function, the scenario with every
override (for every cell) and the grasp databases, and combines them into the
campaign's fingerprint (:mod:`ncgrasp.experiments.campaign.fingerprint`); a bad
input is one :class:`~ncgrasp.experiments.errors.UsageError` line.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ncgrasp.experiments.campaign import fingerprint as fpm
from ncgrasp.experiments.campaign.config import DEFAULT_TRIAL_FN, CampaignConfig, campaign_specs, grasp_db_path
from ncgrasp.experiments.campaign.fingerprint import database_part, scenario_part
from ncgrasp.experiments.campaign.rows import resolve_trial_function
from ncgrasp.experiments.errors import UsageError
from ncgrasp.planning.grasp.database import DatabaseError, GraspDatabase
from ncgrasp.station.scenario import ScenarioError, load_scenario


@dataclass(frozen=True)
class CampaignInputs:
    """The validated inputs of a campaign and their fingerprint.

    Attributes
    ----------
    fingerprint : dict — see :mod:`ncgrasp.experiments.campaign.fingerprint`.
    digest : str — its short hash, carried by every row.
    """

    fingerprint: dict
    digest: str


def prepare_inputs(cfg: CampaignConfig, with_databases: bool = True,
                   with_code: bool = True) -> CampaignInputs:
    """Validate the trial function, the scenario and the databases; fingerprint them.

    Nothing is written.  ``with_databases=False`` / ``with_code=False`` leave
    those parts empty (``--report-only`` compares only the rest).

    Raises
    ------
    UsageError
        One line naming the trial function, the scenario key or the database.
    """
    fn = _resolve_trial_fn(cfg.trial_fn)
    scenario, grasp_db = _resolved_scenario(cfg)
    databases = _database_parts(cfg, grasp_db) if with_databases else {}
    code = fpm.code_part() if with_code else {}
    fp = fpm.make_fingerprint(scenario, fpm.trial_function_part(cfg.trial_fn, fn), databases, code,
                              cfg.master_seed)
    return CampaignInputs(fp, fpm.digest(fp))


def _resolve_trial_fn(path: str):
    try:
        return resolve_trial_function(path)
    except Exception as exc:  # noqa: BLE001 - any failure to import it is the user's input
        raise UsageError(f"--trial-fn {path!r}: cannot load it ({type(exc).__name__}: "
                         f"{exc})".splitlines()[0]) from None


def _resolved_scenario(cfg: CampaignConfig) -> tuple[dict, str | None]:
    """The scenario with the overrides (checked for every cell with the station
    trial function) and its ``grasp_db`` (a ``--set grasp_db=FILE``, or None)."""
    try:
        tree = scenario_part(cfg.overrides)
        grasp_db = load_scenario(None, list(cfg.overrides)).grasp_db
        if cfg.trial_fn == DEFAULT_TRIAL_FN:
            for spec in campaign_specs(cfg)[: len(cfg.objects) * len(cfg.planners)]:
                load_scenario(None, [f"object_name={spec.object_name}", f"planner={spec.planner}",
                                     *spec.overrides])
    except ScenarioError as exc:
        raise UsageError(f"--set: {exc}") from None
    return tree, grasp_db


def _database_parts(cfg: CampaignConfig, grasp_db: str | None) -> dict:
    """``"object/planner"`` -> identity of its grasp database (loaded, so validated)."""
    if cfg.grasp_db_dir is not None:
        return {f"{obj}/{pl}": database_part(_load_pinned(grasp_db_path(cfg.grasp_db_dir, obj, pl), obj, pl,
                                                          "--grasp-db-dir"))
                for obj in cfg.objects for pl in cfg.planners}
    if grasp_db is not None:
        return {f"{obj}/{pl}": database_part(_load_pinned(Path(grasp_db), obj, pl, "--set grasp_db"))
                for obj in cfg.objects for pl in cfg.planners}
    if cfg.trial_fn != DEFAULT_TRIAL_FN:
        return {}  # a custom trial function finds its own data
    # the default trial function's adapter imports Drake: the engine runs any trial function without it
    from ncgrasp.experiments.campaign.station_adapter import prepare_campaign

    try:
        dbs = prepare_campaign(cfg.objects, cfg.planners, cfg.overrides)
    except RuntimeError as exc:
        raise UsageError(str(exc)) from None
    return {cell: database_part(db) for cell, db in dbs.items()}


def check_pinned_databases(cfg: CampaignConfig) -> None:
    """Load (so validate) the databases that ``--grasp-db-dir`` pins, before any work.

    Raises
    ------
    UsageError
        A pinned file is missing, unreadable, or holds another object's or planner's grasps.
    """
    if cfg.grasp_db_dir is not None:
        for obj in cfg.objects:
            for pl in cfg.planners:
                _load_pinned(grasp_db_path(cfg.grasp_db_dir, obj, pl), obj, pl, "--grasp-db-dir")


def _load_pinned(path: Path, obj: str, planner: str, what: str):
    try:
        db = GraspDatabase.load(path)
    except DatabaseError as exc:
        raise UsageError(f"{what}: {exc}") from None
    if db.header.object != obj:
        raise UsageError(f"{what}: {path} holds grasps of {db.header.object!r}, not {obj!r}")
    if what == "--grasp-db-dir" and db.header.planner != planner:
        raise UsageError(f"{what}: {path} was planned by {db.header.planner!r}, not {planner!r}")
    return db
