"""``ncgrasp diagnose-ik``: why a trial's grasp candidates have no IK solution.

    ncgrasp diagnose-ik --objects duck --planners random --seeds 517868041 --out DIR

For every ranked candidate of each (object, planner, seed) trial, the reasons of
:func:`ncgrasp.station.ik_diagnosis.diagnose` (read-only; the same seeds and
tolerances as a trial).  Prints one row per candidate (``--quiet``: none) and a
summary line per trial; writes ``DIR/diagnose-ik.md`` (the summary table: counts
per kind of each trial and in total).
"""
from __future__ import annotations

import argparse

from ncgrasp.experiments.errors import UsageError, check_object_names, make_output_dir
from ncgrasp.experiments.results_md import markdown_table, write_results
from ncgrasp.experiments.options import list_option, path_option, seeds_option
from ncgrasp.station.ik_diagnosis import diagnose, kind
from ncgrasp.station.scenario import ScenarioError, load_scenario

PLANNERS = ("nc", "random")
KINDS = ("solved", "hand_blocked_at_contact", "hand_blocked_preshape_only", "hand_free_arm_fails", "unreached")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    list_option(parser, "--objects", item="object", sep=",", required=True, example="box",
                help="comma-separated, e.g. duck,bottle")
    list_option(parser, "--planners", item="planner", sep=",", default="nc,random", example="random",
                item_type=_planner, help="comma-separated subset of nc,random")
    seeds_option(parser, "--seeds", max_items=1000, required=True, help="comma-separated trial seeds")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--quiet", action="store_true", help="summary lines only")
    path_option(parser, "--out", role="output", node="dir", holds="reports", required=True, metavar="DIR",
                help="output directory: diagnose-ik.md")


def _planner(text: str) -> str:
    if text not in PLANNERS:
        raise argparse.ArgumentTypeError(f"unknown planner {text!r} (choose from {', '.join(PLANNERS)})")
    return text


def _check_scenarios(objects, planners, overrides) -> None:
    """Every trial's scenario with the ``--set`` overrides, before any work."""
    for item in overrides:
        key = item.partition("=")[0].strip()
        if key in ("object_name", "planner", "seed"):
            raise UsageError(f"--set {key}=...: use --objects, --planners or --seeds")
    for obj in objects:
        for planner in planners:
            try:
                load_scenario(None, [f"object_name={obj}", f"planner={planner}", *overrides])
            except ScenarioError as exc:
                raise UsageError(f"--set: {exc}") from None


def run(args: argparse.Namespace) -> int:
    objects = check_object_names(args.objects)
    planners, seeds = list(args.planners), list(args.seeds)  # parsed and checked by their option kinds
    _check_scenarios(objects, planners, args.set)
    total: dict[str, int] = {}
    table = []
    for obj in objects:
        for planner in planners:
            for seed in seeds:
                rows = diagnose([f"object_name={obj}", f"planner={planner}", *args.set], seed)
                counts: dict[str, int] = {}
                for r in rows:
                    if not args.quiet:
                        print(f"{r['rank']:3d} id={r['grasp_id']:4d} az={r['approach_z']:+.2f} ik={r['ik']:<13s} "
                              f"open: {r['hand@open']:<40s} contact: {r['hand@contact']:<40s} "
                              f"unconstrained IK: {r['arm_at_unconstrained']}")
                    k = kind(r)
                    counts[k] = counts.get(k, 0) + 1
                    total[k] = total.get(k, 0) + 1
                print("summary", obj, planner, seed, len(rows), dict(sorted(counts.items())), flush=True)
                table.append([obj, planner, seed, len(rows), *(counts.get(k, 0) for k in KINDS)])
    print("total", sum(total.values()), dict(sorted(total.items())))
    table.append(["total", "", "", sum(total.values()), *(total.get(k, 0) for k in KINDS)])
    md = markdown_table(["object", "planner", "seed", "candidates", *KINDS], table,
                        align=["l", "l", "r", "r"] + ["r"] * len(KINDS))
    write_results(make_output_dir(args.out), "diagnose-ik", md)  # --out: checked while parsing
    return 0
