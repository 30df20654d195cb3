"""``ncgrasp coverage``: do a database's grasps cover every pose the object rests in?

    ncgrasp coverage --object duck --planner nc,random --drops 20 --out DIR

Drops the object ``--drops`` times exactly as the trials of seeds ``--seed0 ..
--seed0 + drops - 1`` do (:func:`ncgrasp.station.retrieval.coverage.settled_poses`),
checks every grasp of each planner's database at each settled (true) pose with the
scenario's retrieval check (:mod:`ncgrasp.station.retrieval.executable`, ``retrieval.*``
keys), and reports per planner and database size (``--sizes``: the database's first n
grasps; default its whole size) the executable grasps retrieval can rank (score > 0) per
pose: min, p10, median, the poses with none, the same whatever the score, the best
executable grasp's score over the database's best (median, p10), the check's CPU, and what
blocks: the most frequent (refusing stage, hand body, workcell box) of the geometric refusals.
Prints one JSON line per row; with ``--out``, writes ``DIR/coverage.md``.
"""
from __future__ import annotations

import argparse
import json

from ncgrasp.experiments.errors import UsageError, check_object_names, make_output_dir
from ncgrasp.experiments.options import count_option, list_option, path_option, seed_option
from ncgrasp.experiments.results_md import markdown_table, write_results
from ncgrasp.station.retrieval.coverage import check_poses, coverage_of, settled_poses
from ncgrasp.station.scenario import KNOWN_PLANNERS, ScenarioError, load_scenario

#: largest --drops (each drop simulates the trial's settle, about a second of CPU)
MAX_DROPS = 1000

COLUMNS = ("object", "planner", "grasps", "poses", "in force closure: min", "p10", "median", "poses with none",
           "all executable: min / p10 / median", "executable and liftable: min / p10 / median",
           "best / database best: median (p10)", "check CPU median (s)")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--object", required=True, help="a shipped object, e.g. duck")
    list_option(parser, "--planner", item="planner", sep=",", default=["nc", "random"], example="random",
                item_type=_planner, help=f"comma-separated subset of {','.join(KNOWN_PLANNERS)} (default nc,random)")
    count_option(parser, "--drops", low=1, high=MAX_DROPS, required=True, help="settled poses")
    seed_option(parser, "--seed0", default=0, help="first trial seed (default 0); seeds seed0 .. seed0 + drops - 1")
    list_option(parser, "--sizes", item="size", sep=",", default=[], example="10", item_type=_size,
                help="comma-separated database prefixes to report (default: all)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    path_option(parser, "--out", role="output", node="dir", holds="reports", metavar="DIR",
                help="output directory: coverage.md")


def _planner(text: str) -> str:
    if text not in KNOWN_PLANNERS:
        raise argparse.ArgumentTypeError(f"unknown planner {text!r} (choose from {', '.join(KNOWN_PLANNERS)})")
    return text


def _size(text: str) -> int:
    try:
        n = int(text, 10)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"a database size must be an integer >= 1, got {text!r}")
    return n


def _parse(args: argparse.Namespace) -> tuple:
    """Validated (object, planners, sizes); raises UsageError."""
    obj = check_object_names([args.object])[0]
    if args.seed0 + args.drops > 2 ** 32:
        raise UsageError(f"--seed0 must be in [0, 2^32 - drops], got {args.seed0}")
    for key in (item.partition("=")[0].strip() for item in args.set):
        if key in ("object_name", "planner", "seed"):
            raise UsageError(f"--set {key}=...: use --object, --planner or --seed0")
    try:
        for p in args.planner:
            load_scenario(None, [f"object_name={obj}", f"planner={p}", *args.set])
    except ScenarioError as exc:
        raise UsageError(f"--set: {exc}") from None
    return obj, list(args.planner), list(args.sizes)


def run(args: argparse.Namespace) -> int:
    obj, planners, sizes = _parse(args)  # --out: checked while parsing
    poses = settled_poses(obj, args.drops, args.seed0, tuple(args.set))
    rows, blocked = [], []
    for planner in planners:
        checks = check_poses(obj, planner, poses, overrides=tuple(args.set))
        for n in sizes or [None]:
            cov = coverage_of(obj, planner, checks, n)
            s = cov.summary()
            blocked += [[obj, planner, s["grasps"], *r] for r in cov.top_blockers()]
            print(json.dumps(s), flush=True)
            rows.append([obj, planner, s["grasps"], s["poses"], s["min"], f"{s['p10']:.1f}", f"{s['median']:.1f}",
                         s["poses_with_none"],
                         f"{s['any_score_min']} / {s['any_score_p10']:.1f} / {s['any_score_median']:.1f}",
                         (f"{s['liftable_min']} / {s['liftable_p10']:.1f} / {s['liftable_median']:.1f}"
                          if "liftable_min" in s else "–"),
                         f"{s['best_ratio_median']:.2f} ({s['best_ratio_p10']:.2f})",
                         f"{s['check_cpu_median_s']:.3f}"])
    if args.out:
        md = markdown_table(list(COLUMNS), rows, align=["l", "l"] + ["r"] * (len(COLUMNS) - 2))
        md += ("\n\nExecutable grasps per settled pose: those in force closure (ranked first, by "
               "the metric) and all of them (what retrieval tries with "
               "`selection.non_force_closure: last`); and the executable ones, whatever their score, "
               "whose planned contacts can hold the object's nominal weight at the pose within the "
               "squeeze's torque bound and friction (the lift capacity: station/closing/lift_capacity.py).")
        md += ("\n\nWhat blocks: the most frequent geometric refusals over all poses (the hand body and "
               "workcell box of the refusing stage's deepest overlap)\n\n"
               + markdown_table(["object", "planner", "grasps", "refusals", "status", "hand body", "workcell box"],
                                blocked, align=["l", "l", "r", "r", "l", "l", "l"]))
        write_results(make_output_dir(args.out), "coverage", md)
    return 0
