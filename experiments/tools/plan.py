"""``ncgrasp plan``: plan grasps on a shipped object or any watertight mesh file.

    ncgrasp plan --object bottle --planner nc --grasps 100 --seed 0 --out bottle_nc.json

Prints the number of grasps found, the wall time and grasps/s (generation and
evaluation separately), and writes a grasp database (``ncgrasp.planning.grasp.database``).
A bad mesh (missing, unreadable, not watertight, NaN, empty, degenerate, or
a size the hand cannot grasp: largest extent outside 5 mm to 0.5 m) exits
with status 2 and one line on stderr; ``--scale 0.001`` reads a mesh written
in millimetres.
"""
from __future__ import annotations

import argparse
import math

from ncgrasp.experiments.errors import UsageError, check_output_file
from ncgrasp.experiments.options import MAX_GRASPS, count_option, path_option, seed_option
from ncgrasp.planning.grasp.database import GraspDatabase
from ncgrasp.planning.grasp.database_cache import make_planner, resolve_object
from ncgrasp.planning.grasp.mesh_checks import MeshError
from ncgrasp.planning.grasp.nc_planner import NCParams
from ncgrasp.planning.grasp.sampler import PlanStatus, PlannerParams


def add_arguments(parser: argparse.ArgumentParser) -> None:
    path_option(parser, "--object", role="input", node="file", holds="mesh", objects=True, required=True,
                help="shipped object name or path of a mesh file")
    parser.add_argument("--planner", required=True, choices=["nc", "random", "random_topk"])
    count_option(parser, "--grasps", low=1, high=MAX_GRASPS, default=100, help="valid grasps to find (default 100)")
    seed_option(parser, "--seed", default=0, help="random seed (default 0)")
    parser.add_argument("--time-budget", type=float, default=120.0, help="stop after this many seconds")
    parser.add_argument("--scale", type=float, default=1.0,
                        help="multiply a mesh file's coordinates by this (0.001 for millimetres; default 1)")
    parser.add_argument("--selection", choices=["best", "first"], default=None,
                        help="NC planner: best-of-K (default) or the first admissible configuration per point")
    path_option(parser, "--out", role="output", node="file", holds="grasp-db", required=True,
                help="output grasp database (.json)")


def run(args: argparse.Namespace) -> int:
    if args.grasps < 1:
        raise UsageError(f"--grasps must be >= 1, got {args.grasps}")
    if not 0 < args.time_budget <= 86400:
        raise UsageError(f"--time-budget must be in (0, 86400] seconds, got {args.time_budget}")
    check_scale(args.scale)
    check_output_file(args.out, "--out")
    try:
        obj = resolve_object(args.object, scale=args.scale)
    except MeshError as exc:
        raise UsageError(str(exc)) from None
    if args.selection is not None and args.planner != "nc":
        raise UsageError("--selection is an option of the NC planner (--planner nc)")
    nc = None
    if args.selection is not None:
        nc = NCParams(selection=args.selection)
    sampler = make_planner(args.planner, obj, PlannerParams(time_budget_s=args.time_budget), nc=nc)
    result = sampler.plan(args.grasps, args.seed)
    db = GraspDatabase.from_plan(result, sampler, args.seed, obj.name, sampler.obj.sha256)
    try:
        db.save(args.out)
    except OSError as exc:
        raise UsageError(f"cannot write {args.out}: {exc}") from None
    gen = len(result.grasps) / result.time_generate_s if result.time_generate_s > 0 else 0.0
    print(f"{obj.name} / {args.planner}: {len(result.grasps)} of {args.grasps} grasps "
          f"({result.status.value}) from {result.n_candidates} candidates in {result.time_s:.3f} s "
          f"= {result.grasps_per_s:.1f} grasps/s "
          f"[generation {result.time_generate_s:.3f} s = {gen:.1f} grasps/s; "
          f"kappa + metrics {result.time_evaluate_s:.3f} s] -> {args.out}")
    if result.status is PlanStatus.NO_CONCAVE_REGION:
        print(result.message)
    return 0


def check_scale(scale: float) -> float:
    """``--scale`` must be a finite number > 0."""
    if not (math.isfinite(scale) and scale > 0):
        raise UsageError(f"--scale must be a finite number > 0, got {scale}")
    return scale
