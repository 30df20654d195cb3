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
from ncgrasp.station.ik_diagnosis import diagnose, kind

KINDS = ("solved", "hand_blocked_at_contact", "hand_blocked_preshape_only", "hand_free_arm_fails", "unreached")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--objects", required=True, help="comma-separated, e.g. duck,bottle")
    parser.add_argument("--planners", default="nc,random", help="comma-separated subset of nc,random")
    parser.add_argument("--seeds", required=True, help="comma-separated trial seeds")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--quiet", action="store_true", help="summary lines only")
    parser.add_argument("--out", required=True, metavar="DIR", help="output directory: diagnose-ik.md")


def _split(text: str, what: str) -> list[str]:
    items = [x for x in text.split(",") if x]
    if not items:
        raise UsageError(f"--{what} is empty")
    return items


def run(args: argparse.Namespace) -> int:
    objects = check_object_names(_split(args.objects, "objects"))
    planners = _split(args.planners, "planners")
    bad = [p for p in planners if p not in ("nc", "random")]
    if bad:
        raise UsageError(f"unknown planner(s) {', '.join(bad)} (choose from nc, random)")
    try:
        seeds = [int(x) for x in _split(args.seeds, "seeds")]
    except ValueError:
        raise UsageError(f"--seeds must be comma-separated integers, got {args.seeds!r}") from None
    out = make_output_dir(args.out)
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
    write_results(out, "diagnose-ik", md)
    return 0
