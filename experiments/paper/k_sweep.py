"""``ncgrasp k-sweep``: the NC planner's best-of-K trade-off, quality against time, for several K.

For each object and each K (finger-1 configurations sampled per concave-edge
point) the NC planner with ``selection="best"`` plans N grasps with the same
seeds; also ``selection="first"`` (K = 16: the first admissible configuration
per point, the planner before best-of-K) as the reference row.  Reported per row (medians over the repeats, runs interleaved
so that every row sees the same machine load): time to N grasps including κ
and both metrics, configurations scored per grasp, and the NC metric's mean,
median and top-10 mean ε_L1, the force-closure fraction and the mean V_GWS
(quality values are those of the first repeat's seed; they do not depend on
the load).  Writes the table as ``OUT/k-sweep.md``.

    ncgrasp k-sweep --objects duck bottle doralogo --k 8 12 16 24 32 --grasps 100 --repeats 2 [--out DIR]
"""
from __future__ import annotations

import argparse
import os

import numpy as np

from ncgrasp.experiments.errors import UsageError, check_object_names, check_output_dir
from ncgrasp.experiments.results_md import markdown_table, write_results
from ncgrasp.experiments.options import MAX_REPEATS, count_option, list_option, path_option, seed_option
import ncgrasp.models.objects
from ncgrasp.planning.grasp.database_cache import make_planner, resolve_object
from ncgrasp.planning.grasp.nc_planner import NCParams

TOP = 10


def add_arguments(parser: argparse.ArgumentParser) -> None:
    list_option(parser, "--objects", item="object", default=ncgrasp.models.objects.paper_names())
    count_option(parser, "--k", low=8, high=1024, nargs="+", default=[8, 12, 16, 24, 32], help="values of K")
    count_option(parser, "--grasps", low=TOP, high=100_000, default=100)
    count_option(parser, "--repeats", low=1, high=MAX_REPEATS, default=2)
    seed_option(parser, "--seed", default=0)
    list_option(parser, "--touch", item="name", choices=["tip", "side"], default=None,
                        help="finger-1 touch features of the best-of-K rows (default: NCParams' default)")
    path_option(parser, "--out", role="output", node="dir", holds="reports", default="results/k-sweep", metavar="DIR",
                        help="output directory: k-sweep.md (default results/k-sweep)")


def _row(res) -> dict:
    e = np.array([g.quality.expanded.ferrari_canny_l1 for g in res.grasps])
    v = np.array([g.quality.expanded.gws_volume for g in res.grasps])
    n_eval = res.n_evaluated if res.n_evaluated else len(res.grasps)
    return {"eps_mean": float(e.mean()), "eps_median": float(np.median(e)),
            "eps_top": float(np.sort(e)[-TOP:].mean()), "fc": float((e > 0).mean()), "v_mean": float(v.mean()),
            "per_grasp": n_eval / len(res.grasps)}


def run(args: argparse.Namespace) -> int:
    check_object_names(args.objects)
    if not (TOP <= args.grasps <= 100_000 and 1 <= args.repeats <= 100 and all(8 <= k <= 1024 for k in args.k)):
        raise UsageError(f"--grasps must be in [{TOP}, 100000], --repeats in [1, 100] and every --k in [8, 1024]")
    out = check_output_dir(args.out)  # created when the results are written
    load0 = os.getloadavg()[0]
    table = []
    print(f"load average at start: {load0:.2f} (cores: {os.cpu_count()})")
    print(f"{'object':9s} {'selection':10s} {'time s':>7s} {'scored/grasp':>12s} {'eps mean':>9s} {'eps med':>8s} "
          f"{'eps top10':>9s} {'FC':>5s} {'V mean':>9s}")
    for name in args.objects:
        obj = resolve_object(name)
        touch = {} if args.touch is None else {"touch": tuple(args.touch)}
        configs = [("first K=16", NCParams(selection="first"))] + [(f"best K={k}", NCParams(placement_tries=k, **touch))
                                                                   for k in args.k]
        planners = [(label, make_planner("nc", obj, nc=nc)) for label, nc in configs]
        times = {label: [] for label, _ in planners}
        rows = {}
        for r in range(args.repeats):
            for label, planner in planners:
                res = planner.plan(args.grasps, args.seed + r)
                if len(res.grasps) < args.grasps:
                    raise UsageError(f"{name}/{label}: {res.message}")
                times[label].append(res.time_s)
                if r == 0:
                    rows[label] = _row(res)
        for label, _ in planners:
            q = rows[label]
            table.append([name, label, f"{np.median(times[label]):.2f}", f"{q['per_grasp']:.2f}", f"{q['eps_mean']:.4f}",
                          f"{q['eps_median']:.4f}", f"{q['eps_top']:.4f}", f"{q['fc']:.2f}", f"{q['v_mean']:.3g}"])
            print(f"{name:9s} {label:10s} {np.median(times[label]):7.2f} {q['per_grasp']:12.2f} {q['eps_mean']:9.4f} "
                  f"{q['eps_median']:8.4f} {q['eps_top']:9.4f} {q['fc']:5.2f} {q['v_mean']:9.3g}")
    legend = (f"time = median over {args.repeats} interleaved repeats of N = {args.grasps} grasps with κ and both "
              f"metrics (s, one process); quality columns: NC cone, seed {args.seed} (ε = Ferrari–Canny L1, top10 = "
              f"mean of the {TOP} largest, FC = fraction in force closure); scored/grasp = configurations scored per "
              f"stored grasp")
    load1 = os.getloadavg()[0]
    print(f"load average at end: {load1:.2f}; " + legend)
    md = markdown_table(["object", "selection", "time s", "scored/grasp", "ε mean", "ε median", "ε top10", "FC",
                         "V mean"], table)
    md += (f"\n{legend[0].upper() + legend[1:]}. Load average {load0:.2f} at start, {load1:.2f} at end "
           f"({os.cpu_count()} cores).\n")
    write_results(out, "k-sweep", md)
    return 0
