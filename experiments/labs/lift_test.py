"""``ncgrasp lift-test``: replay a campaign's executed grasps on the lift rig (issue 11).

    ncgrasp lift-test --from results/table2_n100 --limit 20 --workers 2 --out results/lift/default
    ncgrasp lift-test --from results/table2_n100 --objects duck --planners nc --limit 5 \\
        --set hand.guarded.squeeze_hold_kp=1 --out /tmp/lift
    ncgrasp lift-test --compare results/lift/default results/lift/kp0 --out results/lift/compare   # no simulation

For every trial of the campaign in ``--from`` that executed a grasp (it has a
closing and a perceived pose), in trial-id order, at most ``--limit`` per
object × planner: the lift rig (:mod:`ncgrasp.station.hold.lift`) closes on
the object where the trial found it at rest in the bin, with the palm where
the trial put it and the trial's drawn physics, then lifts as the station's
lifter does. The scenario is the default one with ``--set`` overrides (not the
campaign's), so the same trials can be replayed under another closing.  The
trial's *drawn* values stay the trial's unless an override fixes them:
``--set hand.finger_torque_limit.low=X --set hand.finger_torque_limit.high=X``
(or ``object.friction`` the same way) replays every trial with that one value;
an override that leaves a range (low != high), or one of ``object.mass_scale``,
is refused (:func:`drawn_overrides`).

Writes to ``--out``: ``lift.jsonl`` (one row per replayed trial: the source
trial id and outcome, the rig's status, realisation at the end of closing,
slip in the palm during the lift) and ``lift.md`` (per cell: held, held
with sliding, lost, and how often the rig's held/lost agrees with the
trial's), with a sidecar for ``ncgrasp docs-sync`` (``--name``, default
``lift``). ``--workers W`` runs the replays in the campaign engine's process
pool (:mod:`ncgrasp.experiments.campaign.pool`); each worker receives its source trial row
with its job (the spec's ``payload``).

``--compare DIR...`` (no simulation) puts earlier runs of the same trials side by
side, one row per run labelled by its ``--set`` overrides, into ``OUT/NAME.md``
(``--name``, default ``lift-compare``).
"""
from __future__ import annotations

import argparse
import dataclasses
import functools
import json
import shlex
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from ncgrasp.experiments.campaign.fingerprint import database_part
from ncgrasp.experiments.campaign.pool import run_pool
from ncgrasp.experiments.campaign.specs import TrialSpec
from ncgrasp.experiments.campaign.results_log import checked_rows
from ncgrasp.experiments.campaign.resume import stored_digest
from ncgrasp.experiments.errors import (UsageError, check_object_names, check_output_names, make_output_dir,
                                        read_jsonl_rows)
from ncgrasp.experiments.labs.cells import cell_database, cell_scenario
from ncgrasp.experiments.results_md import NAME_RE, publish_results, read_sidecar, sidecar_path, write_results
from ncgrasp.experiments.options import count_option, list_option, path_option
from ncgrasp.models.fileio import write_atomic
from ncgrasp.station.hold.lift import LiftSetup, lift_grasp
from ncgrasp.station.hold.setup import get_lab
from ncgrasp.station.scenario import ScenarioError, load_scenario

#: the trial-function path the process pool runs (see :func:`run_lift_spec`)
LIFT_FN = "ncgrasp.experiments.labs.lift_test:run_lift_spec"
#: station outcomes whose object stayed in the hand through the lift
_STATION_HELD = {"success", "success_sliding"}
STATUSES = ("held", "held_sliding", "lost", "error")
MAX_WORKERS = 256
#: the largest --limit (executed trials replayed per object x planner)
MAX_LIMIT = 100_000
#: what a lift.jsonl row must hold (--compare)
ROW_KEYS = ("trial_id", "object", "planner", "status")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    path_option(parser, "--from", dest="source", role="input", node="dir", holds="campaign", metavar="RUN_DIR",
                help="a campaign's output directory (its trials.jsonl)")
    path_option(parser, "--compare", role="input", node="dir", holds="lift-run", nargs="+", metavar="DIR",
                        help="no simulation: put earlier lift-test runs (their lift.jsonl) side by side")
    list_option(parser, "--objects", item="object", metavar="NAME", example="box",
                help="only these objects (default: all in the run)")
    list_option(parser, "--planners", item="planner", choices=["nc", "random", "random_topk"],
                        help="only these planners (default: all in the run)")
    count_option(parser, "--limit", low=1, high=MAX_LIMIT, default=20,
                        help="at most this many executed trials per object x planner (default 20)")
    path_option(parser, "--out", role="output", node="dir", holds="lift-run", required=True, help="output directory")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override a scenario value, e.g. --set hand.guarded.squeeze_hold_kp=1 (repeatable)")
    count_option(parser, "--workers", low=1, high=MAX_WORKERS, default=1, help="worker processes (default 1: in-process)")
    parser.add_argument("--name", help="results file name OUT/NAME.md (default lift, or lift-compare)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def _trials_path(source) -> Path:
    path = Path(source) / "trials.jsonl"
    if not path.is_file():
        raise UsageError(f"--from {source}: no trials.jsonl there (give a `ncgrasp table2 --out` directory)")
    return path


def read_executed(path: Path) -> dict[str, dict]:
    """trial_id -> row of every trial in ``path`` that executed a grasp (closing done and
    a perceived pose), in the file's order.

    Raises UsageError for unreadable lines, a log without a readable row, or rows of several
    campaigns (fingerprints), or of another campaign than ``campaign.json`` beside it names."""
    rows = {}
    logged = checked_rows(path, "--from")
    _check_one_campaign(path, logged)
    for row in logged:
        res = row.get("result") if isinstance(row.get("result"), dict) else {}
        perception = res.get("perception") if isinstance(res.get("perception"), dict) else {}
        if ("closed" in (res.get("phases") or {}) and perception.get("estimated_pose")
                and perception.get("true_pose") and res.get("grasp_id") is not None):
            rows[row["trial_id"]] = row
    return rows


def _check_one_campaign(path: Path, rows: list[dict]) -> None:
    """As ``table2 --report-only``: one fingerprint in the log, and campaign.json's if it has one."""
    prints = sorted({str(r.get("fingerprint")) for r in rows})
    if len(prints) > 1:
        raise UsageError(f"--from {path.parent}: {path} mixes campaigns (fingerprints {', '.join(prints)}); "
                         "replay one campaign's directory")
    held = stored_digest(path.parent)
    if held is not None and prints[0] not in (held, "None"):
        raise UsageError(f"--from {path.parent}: the log's rows carry fingerprint {prints[0]} but campaign.json "
                         f"holds {held} (another campaign's)")


#: scenario ranges a trial drew from -> the LabPhysics field its draw sets on the lift rig
_DRAWN_FIELDS = {"hand.finger_torque_limit": "torque_limit", "object.friction": "friction"}


def drawn_overrides(overrides) -> dict[str, float]:
    """:func:`_drawn_overrides` of ``overrides`` (a sequence of ``KEY=VALUE``), parsed once per
    process and override list: every replay asks, so the scenario is not re-read per trial."""
    return dict(_drawn_overrides(tuple(overrides)))


@functools.lru_cache(maxsize=8)
def _drawn_overrides(overrides: tuple[str, ...]) -> tuple[tuple[str, float], ...]:
    """The LabPhysics fields (``torque_limit``, ``friction``) that ``--set`` overrides fix for
    every replay, ``{field: value}``; empty without such overrides.

    Raises UsageError for an override that leaves a range (low != high: the replay has no
    draw of its own) and for ``object.mass_scale`` (the trial's drawn mass stays)."""
    keys = {item.split("=", 1)[0].strip() for item in overrides}
    if any(k == "object.mass_scale" or k.startswith("object.mass_scale.") for k in keys):
        raise UsageError("--set object.mass_scale: the lift rig replays each trial's drawn mass; "
                         "it cannot be overridden")
    sc = load_scenario(None, list(overrides))
    fixed = {}
    for prefix, field_name in _DRAWN_FIELDS.items():
        if not any(k == prefix or k.startswith(prefix + ".") for k in keys):
            continue
        section, name = prefix.split(".")
        rng = getattr(getattr(sc, section), name)
        if rng.low != rng.high:
            raise UsageError(f"--set {prefix}: the lift rig replays one value for every trial; "
                             f"fix it with low = high (got low {rng.low:g}, high {rng.high:g})")
        fixed[field_name] = float(rng.low)
    return tuple(fixed.items())


def replay_one(row: dict, overrides) -> dict:
    """Replay one source trial row on the lift rig in this process (rig and database cached)."""
    res = row["result"]
    scenario = cell_scenario(row["object_name"], row["planner"], overrides)
    db = cell_database(scenario)
    recs = [r for r in db.grasps if int(r.id) == int(res["grasp_id"])]
    if not recs:
        raise UsageError(f"{row['trial_id']}: grasp {res['grasp_id']} is not in the {row['planner']} database "
                         f"of {row['object_name']} (another NCGRASP_CACHE_DIR than the campaign's?)")
    lab = get_lab(scenario, lift=True)
    setup = LiftSetup.from_trial(res, recs[0].X_OH, lab.gravity)
    fixed = drawn_overrides(overrides)
    if fixed:
        setup = dataclasses.replace(setup, physics=dataclasses.replace(setup.physics, **fixed))
    out = lift_grasp(lab, recs[0], setup)
    phases = res["phases"]
    loss = res.get("time_of_loss")
    return {"trial_id": row["trial_id"], "object": row["object_name"], "planner": row["planner"],
            "station_outcome": row["outcome"],
            "station_loss_after_closed": None if loss is None else float(loss - phases["closed"]), **out}


def run_lift_spec(spec) -> dict:
    """Trial-function seam of the process pool: replay the source trial row ``spec.payload``."""
    row = replay_one(spec.payload, spec.overrides)
    return {"outcome": "success" if row["status"] != "error" else "error", "result": row}


def check_databases(source, jobs: list[dict], overrides) -> None:
    """Refuse a replay whose grasp databases differ from the campaign's.

    A replay finds the trial's grasp by its id in the database the scenario loads; a
    database of another hand, planner version or cache would hold another grasp under
    that id.  The campaign's ``campaign.json`` records every database's payload sha256
    (:func:`ncgrasp.experiments.campaign.fingerprint.database_part`); a run without it
    (a hand-made directory) is not checked."""
    path = Path(source) / "campaign.json"
    if not path.is_file():
        return
    try:
        recorded = json.loads(path.read_text(encoding="utf-8"))["fingerprint"]["databases"]
    except (json.JSONDecodeError, KeyError, TypeError) as exc:
        raise UsageError(f"--from {source}: campaign.json has no database fingerprint ({exc})") from None
    for obj, planner in dict.fromkeys((j["object_name"], j["planner"]) for j in jobs):
        want = (recorded.get(f"{obj}/{planner}") or {}).get("payload_sha256")
        have = database_part(cell_database(cell_scenario(obj, planner, overrides)))["payload_sha256"]
        if want is not None and want != have:
            raise UsageError(f"--from {source}: the {obj}/{planner} grasp database here differs from the "
                             f"campaign's (payload sha256 {have[:12]} vs {want[:12]}), so a grasp id would name "
                             "another grasp; point NCGRASP_CACHE_DIR (or --set grasp_db=...) at the "
                             "campaign's databases")


def plan_jobs(args, executed: dict[str, dict]) -> list[dict]:
    """The replayed rows: per object x planner (in the run's order) the first ``--limit``."""
    if args.objects:
        check_object_names(args.objects)
    per_cell: dict[tuple[str, str], list[dict]] = {}
    for tid in sorted(executed):
        row = executed[tid]
        if args.objects and row["object_name"] not in args.objects:
            continue
        if args.planners and row["planner"] not in args.planners:
            continue
        cell = per_cell.setdefault((row["object_name"], row["planner"]), [])
        if len(cell) < args.limit:
            cell.append(row)
    jobs = [r for cell in per_cell.values() for r in cell]
    if not jobs:
        raise UsageError(f"--from {args.source}: no executed trial matches --objects/--planners")
    return jobs


def cell_summary(rows: list[dict]) -> dict[str, Any]:
    """Counts per status, agreement with the station (held vs lost) and closing figures."""
    n = len(rows)
    counts = {s: sum(r["status"] == s for r in rows) for s in STATUSES}
    judged = [r for r in rows if r["status"] != "error"]
    agree = sum((r["status"] != "lost") == (r["station_outcome"] in _STATION_HELD) for r in judged)
    station_held = sum(r["station_outcome"] in _STATION_HELD for r in rows)
    losses = [r["slip"]["time_of_loss"] for r in judged if r["slip"] and r["slip"]["time_of_loss"] is not None]
    real = [r["realisation"] for r in rows if r["realisation"]]
    errs = [f["contact_error_mm"] for x in real for f in x["fingers"] if f["contact_error_mm"] is not None]
    return {"n": n, **counts, "station_held": station_held, "agree": agree, "judged": len(judged),
            "loss_time_p50": float(np.median(losses)) if losses else None,
            "at_rest": sum(bool(x["at_rest"]) for x in real), "n_real": len(real),
            "planned_flanges": sum(bool(x["all_planned_touching"]) for x in real),
            "contact_error_p50": float(np.median(errs)) if errs else None,
            "cpu_s_p50": float(np.median([r["cpu_s"] for r in rows if r.get("cpu_s") is not None] or [0.0]))}


def summary_markdown(cells: dict, header: list[str]) -> str:
    lines = list(header) + ["", "| object | planner | replayed | held | held (sliding) | lost | error "
                            "| station held | rig agrees with station | loss after lift start p50 (s) "
                            "| at rest at closing | planned flanges | contact error p50 (mm) | CPU s p50 |",
                            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    fmt = (lambda x, d=2: "–" if x is None else f"{x:.{d}f}")
    for (o, p), s in cells.items():
        lines.append(f"| {o} | {p} | {s['n']} | {s['held']} | {s['held_sliding']} | {s['lost']} | {s['error']} "
                     f"| {s['station_held']} | {s['agree']}/{s['judged']} | {fmt(s['loss_time_p50'])} "
                     f"| {s['at_rest']}/{s['n_real']} | {s['planned_flanges']}/{s['n_real']} "
                     f"| {fmt(s['contact_error_p50'], 1)} | {fmt(s['cpu_s_p50'], 1)} |")
    tot = {k: sum(s[k] for s in cells.values()) for k in ("n", "held", "held_sliding", "lost", "error",
                                                          "station_held", "agree", "judged")}
    lines.append(f"| all | all | {tot['n']} | {tot['held']} | {tot['held_sliding']} | {tot['lost']} | {tot['error']} "
                 f"| {tot['station_held']} | {tot['agree']}/{tot['judged']} | | | | | |")
    return "\n".join(lines) + "\n"


def _header(args, jobs) -> list[str]:
    sc = load_scenario(None, list(args.overrides))
    g = sc.hand.guarded
    closing = (f"guarded (squeeze <= {g.squeeze_torque} N m, squeeze_hold_kp {g.squeeze_hold_kp} N m/rad)"
               if sc.hand.closing == "guarded" else f"pd ({sc.hand.close_time} s)")
    return [f"Lift rig replay of `{args.source}` ({len(jobs)} executed trials, at most {args.limit} per cell); "
            f"closing: {closing}; overrides: {' '.join(args.overrides) or 'none'}"
            + "".join(f"; every trial's drawn {k.replace('_', ' ')} replaced by {v:g}"
                      for k, v in drawn_overrides(args.overrides).items()) + ". "
            "held / held (sliding) / lost: the object's motion in the palm during the lift "
            f"(slip > {sc.thresholds.slip_distance * 1e3:.0f} mm or {sc.thresholds.slip_angle_deg:.0f}°: "
            f"sliding; {sc.thresholds.loss_distance * 1e3:.0f} mm: lost). \"station held\": trials whose "
            "object reached the tray (success or success with sliding)."]


def _validate(args) -> None:
    """Everything but the logs' content, before any work (counts and paths: while parsing)."""
    if (args.source is None) == (args.compare is None):
        raise UsageError("give either --from RUN_DIR (replay) or --compare DIR... (side by side)")
    if args.name is not None and not NAME_RE.match(args.name):
        raise UsageError(f"--name {args.name!r}: use lower-case letters, digits, - and _")
    if args.compare and args.name == "lift":
        raise UsageError("--name lift is a replay's own results name; --compare writes another (default "
                         "lift-compare)")
    if args.compare and (args.objects or args.planners or args.overrides):
        raise UsageError("--compare puts earlier runs side by side: drop --objects, --planners and --set")
    check_output_names(args.out, ("lift.jsonl", f"{args.name or 'lift'}.md", f"{args.name or 'lift'}.md.json")
                       if args.source else (f"{args.name or 'lift-compare'}.md",))

    try:
        load_scenario(None, list(args.overrides))
    except ScenarioError as exc:
        raise UsageError(f"--set: {exc}") from None
    drawn_overrides(args.overrides)


def _error_row(job: dict, message: str) -> dict:
    return {"trial_id": job["trial_id"], "object": job["object_name"], "planner": job["planner"],
            "station_outcome": job["outcome"], "station_loss_after_closed": None,
            "status": "error", "diagnostics": message, "realisation": None, "slip": None}


def _run(jobs, args) -> list[dict]:
    bar = tqdm(total=len(jobs), desc="lift-test", unit="trial", disable=args.no_progress, file=sys.stderr)
    rows = []
    if args.workers == 1:
        for job in jobs:
            rows.append(replay_one(job, args.overrides))
            bar.update(1)
    else:
        specs = [TrialSpec(j["trial_id"], j["object_name"], j["planner"], j["index"], j["seed"],
                           j["master_seed"], tuple(args.overrides), payload=j) for j in jobs]

        def make_row(spec, result, error):
            return result if error is None else _error_row(spec.payload, error)

        rows = run_pool(LIFT_FN, specs, args.workers, make_row, bar)
    bar.close()
    return rows


def _run_label(directory: Path) -> str:
    """A run's label: its command's ``--set`` overrides (from the sidecar), or ``default``,
    and the commit it ran at (the defaults are those of that commit)."""
    meta = {}
    if sidecar_path(directory / "lift.md").exists():
        try:
            meta = read_sidecar(directory / "lift.md")
        except ValueError as exc:
            raise UsageError(f"--compare: {exc}") from None
    words = shlex.split(meta.get("command", ""))
    sets = [words[i + 1] for i, w in enumerate(words[:-1]) if w == "--set"]
    return (" ".join(sets) or "default") + f" (at {meta.get('commit', 'unknown')})"


def read_run(directory) -> list[dict]:
    """The rows of a lift-test run's ``lift.jsonl`` (UsageError if absent, unreadable or empty)."""
    path = Path(directory) / "lift.jsonl"
    if not path.is_file():
        raise UsageError(f"--compare {directory}: no lift.jsonl there (give a `ncgrasp lift-test --out` directory)")
    rows = read_jsonl_rows(path, "--compare", ROW_KEYS)
    bad = [r["trial_id"] for r in rows if r["status"] not in STATUSES]
    if bad:
        raise UsageError(f"--compare: {path}: trial {bad[0]} has an unknown status")
    return rows


def compare_markdown(runs: list[tuple[str, list[dict]]]) -> str:
    """One row per run: per cell lifted (held + held sliding) / held without sliding /
    replayed, then all cells; and the trials lifted at rest at the end of closing."""
    cells = sorted({(r["object"], r["planner"]) for _, rows in runs for r in rows})
    ids = [sorted(r["trial_id"] for r in rows) for _, rows in runs]
    if any(x != ids[0] for x in ids):
        raise UsageError("--compare: the runs replayed different trials (use the same --from and --limit)")
    head = ("| run | " + " | ".join(f"{o} / {p}" for o, p in cells)
            + " | all: lifted | all: held without sliding | at rest at closing | rig agrees with station |")
    lines = ["Lifted (held + held with sliding) / held without sliding / replayed, per object / planner: "
             "the same executed trials of one campaign replayed on the lift rig under each run's closing "
             "(`ncgrasp lift-test`).", "", head, "|" + "---|" * (len(cells) + 5)]
    for label, rows in runs:
        parts = []
        for cell in cells:
            c = cell_summary([r for r in rows if (r["object"], r["planner"]) == cell])
            parts.append(f"{c['held'] + c['held_sliding']} / {c['held']} / {c['n']}")
        a = cell_summary(rows)
        lines.append(f"| {label} | " + " | ".join(parts)
                     + f" | {a['held'] + a['held_sliding']} / {a['n']} | {a['held']} / {a['n']} "
                     f"| {a['at_rest']} / {a['n_real']} | {a['agree']} / {a['judged']} |")
    return "\n".join(lines) + "\n"


def _compare(args) -> int:
    runs = [(_run_label(Path(d)), read_run(d)) for d in args.compare]
    return publish_results(args.out, args.name or "lift-compare", compare_markdown(runs))


def run(args: argparse.Namespace) -> int:
    _validate(args)
    if args.compare:
        return _compare(args)
    path = _trials_path(args.source)
    jobs = plan_jobs(args, read_executed(path))
    check_databases(args.source, jobs, args.overrides)
    out = make_output_dir(args.out)
    t0 = time.perf_counter()
    rows = sorted(_run(jobs, args), key=lambda r: r["trial_id"])
    cells: dict = {}
    for r in rows:
        cells.setdefault((r["object"], r["planner"]), []).append(r)
    summaries = {k: cell_summary(v) for k, v in cells.items()}
    write_atomic(out / "lift.jsonl", "".join(json.dumps(r, sort_keys=True) + "\n" for r in rows))
    text = summary_markdown(summaries, _header(args, jobs))
    write_results(out, args.name or "lift", text)
    print(text, end="")
    print(f"ncgrasp lift-test: {len(rows)} trials in {time.perf_counter() - t0:.0f} s -> {out}", file=sys.stderr)
    return 0
