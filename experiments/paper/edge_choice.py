"""``ncgrasp edge-choice``: the NC planner's two edge-choice rules side by side.

For each object, the NC planner runs with ``edge_weighting="length"`` (the
paper's rule: a random point on a concave edge, uniform by length) and with
``"adaptive"`` (length × the edge's learnt rate of admissible placements),
generation only, same seeds.  Printed per rule: edge points drawn per valid
grasp, the share of them without an admissible finger-1 placement, how many
distinct edges the grasps' finger 1 touches, and the generation time.  With
``--edge-rates`` it also measures, per concave edge, the share of finger-1
placement tries that are admissible (points uniform along that edge): the
reason the rules differ where they do.

    ncgrasp edge-choice [--objects duck bottle doralogo] [--grasps 100] [--seeds 3] [--edge-rates 25]
"""
from __future__ import annotations

import argparse

import numpy as np

from ncgrasp.experiments.errors import UsageError, check_object_names, make_output_dir
from ncgrasp.experiments.results_md import markdown_table, write_results
from ncgrasp.experiments.options import MAX_GRASPS, MAX_REPEATS, count_option, list_option, path_option
import ncgrasp.models.objects
from ncgrasp.planning.grasp.database_cache import resolve_object
from ncgrasp.planning.grasp.nc_planner import NCParams, NCPlanner

RULES = ("length", "adaptive")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    list_option(parser, "--objects", item="object", default=ncgrasp.models.objects.paper_names())
    count_option(parser, "--grasps", low=1, high=MAX_GRASPS, default=100, help="valid grasps per run (default 100)")
    count_option(parser, "--seeds", low=1, high=MAX_REPEATS, default=3, help="runs per rule, seeds 0..S-1 (default 3)")
    count_option(parser, "--edge-rates", low=0, high=100_000, default=0, metavar="P",
                        help="also measure each edge's admissible-try share from P points per edge (0 = skip)")
    path_option(parser, "--out", role="output", node="dir", holds="reports", default="results/edge-choice",
                metavar="DIR",
                        help="output directory: edge-choice.md (default results/edge-choice)")


def edge_of_points(edges, points: np.ndarray) -> np.ndarray:
    """Index of the concave edge nearest to each point: (n, 3) -> (n,) int."""
    a, b = edges.points[:, 0], edges.points[:, 1]
    ab = b - a
    t = np.clip(np.einsum("nej,ej->ne", points[:, None, :] - a[None], ab) / np.einsum("ej,ej->e", ab, ab), 0.0, 1.0)
    near = a[None] + t[..., None] * ab[None]
    return np.argmin(np.linalg.norm(near - points[:, None, :], axis=2), axis=1)


def edge_rates(planner, points_per_edge: int, seed: int = 0) -> np.ndarray:
    """Share of admissible finger-1 placement tries per edge, (E,) float.

    Points uniform along each edge, ``placement_tries`` tries each, drawn like
    :meth:`NCPlanner.propose` draws them.
    """
    rng = np.random.default_rng(seed)
    E = len(planner.edges)
    e_idx = np.repeat(np.arange(E), points_per_edge)
    p_OE = planner.edges.point_on(e_idx, rng.random(len(e_idx)))
    ok = planner.admissible(*planner.placement_tries(rng, p_OE, e_idx))
    return ok.reshape(E, -1).mean(axis=1)


def run(args: argparse.Namespace) -> int:
    if args.grasps < 1 or args.seeds < 1 or args.edge_rates < 0:
        raise UsageError("--grasps and --seeds must be >= 1, --edge-rates >= 0")
    check_object_names(args.objects)
    table, rate_notes = [], []
    print(f"{'object':9s} {'rule':9s} {'points/grasp':>12s} {'no placement':>12s} {'edges used':>14s} {'gen s':>7s}")
    for name in args.objects:
        obj = resolve_object(name)
        for rule in RULES:
            planner = NCPlanner(obj.mesh, com=obj.com, nc=NCParams(edge_weighting=rule))
            if planner.applicable() is not None:
                print(f"{name:9s} {rule:9s} n/a: {planner.applicable()}")
                table.append([name, rule, f"n/a: {planner.applicable()}", "", "", ""])
                break
            cand = unplaced = 0
            used, times = set(), []
            for seed in range(args.seeds):
                res = planner.plan(args.grasps, seed, evaluate_quality=False)
                if len(res.grasps) < args.grasps:
                    raise UsageError(f"{name}/{rule}: {res.message}")
                cand += res.n_candidates
                unplaced += res.n_no_placement
                times.append(res.time_generate_s)
                used.update(edge_of_points(planner.edges, np.array([g.contacts[0].p_OC for g in res.grasps])).tolist())
            print(f"{name:9s} {rule:9s} {cand / (args.seeds * args.grasps):12.2f} {unplaced / cand:12.2f} "
                  f"{len(used):6d} of {len(planner.edges):<5d} {np.median(times):7.3f}")
            table.append([name, rule, f"{cand / (args.seeds * args.grasps):.2f}", f"{unplaced / cand:.2f}",
                          f"{len(used)} of {len(planner.edges)}", f"{np.median(times):.3f}"])
        if args.edge_rates and planner.applicable() is None:
            r = edge_rates(planner, args.edge_rates)
            order = np.argsort(-r)
            top = ", ".join(f"{r[i]:.3f}" for i in order[:5])
            note = (f"admissible share of tries per edge ({args.edge_rates} points x "
                    f"{planner.nc.placement_tries} tries each): highest {top}; median {np.median(r):.3f}; "
                    f"edges above 5 %: {int(np.sum(r > 0.05))} of {len(r)}")
            print(f"{name:9s} " + note)
            rate_notes.append(f"- {name}: {note}")
    legend = (f"points/grasp = edge points drawn per valid grasp, no placement = share of those points without an "
              f"admissible finger-1 placement, edges used = distinct edges touched by finger 1 over {args.seeds} "
              f"seeds x {args.grasps} grasps, gen s = median generation time")
    print(legend)
    md = markdown_table(["object", "rule", "points/grasp", "no placement", "edges used", "gen s"], table,
                        align=["l", "l", "r", "r", "r", "r"])
    md += "\n" + legend[0].upper() + legend[1:] + ".\n"
    if rate_notes:
        md += "\n" + "\n".join(rate_notes) + "\n"
    write_results(make_output_dir(args.out), "edge-choice", md)  # --out: checked while parsing
    return 0
