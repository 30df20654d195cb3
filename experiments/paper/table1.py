"""``ncgrasp table1 --grasps N --repeats R --out DIR``: the paper's Table I.

Time for each planner to produce the same number N of valid three-finger
grasps on duck, bottle and doralogo (and the two control objects box and
cylinder), mean and standard deviation over R repeats (seeds S..S+R-1), run
one after the other in one process under identical parameters.  Two times are
reported: *generation* (pose sampling + closing + contacts: what a planner
needs to find the grasps) and *total* (generation + κ at every contact + the
standard and NC metrics).  The one-off per-mesh set-up (signed-distance grid,
concave edges) is timed apart.  Writes ``table1.md``, ``table1.csv`` and
``table1.json`` into DIR.
"""
from __future__ import annotations

import argparse
import csv
import io
import time

import numpy as np

from ncgrasp.experiments.errors import SEED_LIMIT, UsageError, check_object_names, check_output_dir, make_output_dir
from ncgrasp.experiments.results_md import write_results
from ncgrasp.experiments.options import MAX_GRASPS, MAX_REPEATS, count_option, list_option, path_option, seed_option
from ncgrasp.models.fileio import write_atomic, write_json
import ncgrasp.models.objects
from ncgrasp.planning.grasp.database_cache import make_planner, resolve_object
from ncgrasp.planning.grasp.nc_planner import NCParams
from ncgrasp.planning.grasp.sampler import PlanStatus

#: the paper's Table I: average time (s) to generate grasps in simulation
PAPER_TABLE1 = {"doralogo": {"nc": 4.974, "random": 8.735},
                "bottle": {"nc": 0.832, "random": 5.523},
                "duck": {"nc": 2.535, "random": 13.715}}
DEFAULT_OBJECTS = ncgrasp.models.objects.names()
#: the timed planners: the NC planner with best-of-K selection (its default), the NC planner with the
#: first admissible configuration per point, and the random planner -- (key, NCParams kwargs or None)
VARIANTS = (("nc", {"selection": "best"}), ("nc_first", {"selection": "first"}), ("random", None))


def add_arguments(parser: argparse.ArgumentParser) -> None:
    count_option(parser, "--grasps", low=1, high=MAX_GRASPS, default=100, help="valid grasps per run (default 100)")
    count_option(parser, "--repeats", low=1, high=MAX_REPEATS, default=3,
                 help="repeats per planner and object (default 3)")
    seed_option(parser, "--seed", default=0, help="first seed (default 0)")
    list_option(parser, "--objects", item="object", default=DEFAULT_OBJECTS)
    path_option(parser, "--out", role="output", node="dir", holds="reports", required=True, help="output directory")


def _ms(x) -> str:
    x = np.asarray(x, float)
    return f"{x.mean():.3f} ± {x.std(ddof=1) if len(x) > 1 else 0.0:.3f}"


def measure(objects, n_grasps: int, repeats: int, seed: int) -> dict:
    """Run every (object, planner, repeat); returns a JSON-able dict of the timings."""
    out = {}
    for name in objects:
        obj = resolve_object(name)
        row = {}
        for planner, nc in VARIANTS:
            t0 = time.perf_counter()
            sampler = make_planner("random" if planner == "random" else "nc", obj, nc=None if nc is None else NCParams(**nc))
            setup = time.perf_counter() - t0
            runs = []
            for r in range(repeats):
                res = sampler.plan(n_grasps, seed + r)
                runs.append({"seed": seed + r, "status": res.status.value, "n_grasps": len(res.grasps),
                             "n_candidates": res.n_candidates, "n_evaluated": res.n_evaluated, "time_s": res.time_s,
                             "time_generate_s": res.time_generate_s, "time_propose_s": res.time_propose_s,
                             "time_evaluate_s": res.time_evaluate_s,
                             "message": res.message})
                if res.status is PlanStatus.NO_CONCAVE_REGION:
                    break
            row[planner] = {"setup_s": setup, "runs": runs}
        out[name] = row
    return out


def _complete(runs):
    return [r for r in runs if r["status"] == "complete"]


def markdown(data: dict, n_grasps: int, repeats: int, seed: int) -> str:
    lines = [f"Time (s) to produce N = {n_grasps} valid three-finger grasps, mean ± sd over {repeats} repeats "
             f"(seeds {seed}..{seed + repeats - 1}); generation = sampling + closing + contacts, "
             "total = generation + κ + standard and NC metrics.", "",
             "NC = best-of-K selection (the default), NC first = the first admissible configuration per point.", "",
             "| object | NC generation | NC total | NC first generation | NC first total | random generation | "
             "random total | random/NC (generation) | random/NC (total) | paper NC | paper random | paper random/NC |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, row in data.items():
        nc, rd = _complete(row["nc"]["runs"]), _complete(row["random"]["runs"])
        first = _complete(row.get("nc_first", {"runs": []})["runs"])
        paper = PAPER_TABLE1.get(name)
        pcols = ([f"{paper['nc']:.3f}", f"{paper['random']:.3f}", f"{paper['random'] / paper['nc']:.1f}×"]
                 if paper else ["—", "—", "—"])
        fcols = ([_ms([r["time_generate_s"] for r in first]), _ms([r["time_s"] for r in first])] if first
                 else ["n/a", "n/a"])
        if nc and rd:
            ng, nt = [r["time_generate_s"] for r in nc], [r["time_s"] for r in nc]
            rg, rt = [r["time_generate_s"] for r in rd], [r["time_s"] for r in rd]
            cols = [_ms(ng), _ms(nt)] + fcols + [_ms(rg), _ms(rt), f"{np.mean(rg) / np.mean(ng):.2f}×",
                                                 f"{np.mean(rt) / np.mean(nt):.2f}×"]
        else:
            why = row["nc"]["runs"][0]["status"] if row["nc"]["runs"] else "no run"
            rcols = ([_ms([r["time_generate_s"] for r in rd]), _ms([r["time_s"] for r in rd])] if rd else ["—", "—"])
            cols = [f"n/a ({why})", "n/a"] + fcols + rcols + ["—", "—"]
        lines.append(f"| {name} | " + " | ".join(cols + pcols) + " |")
    scored = ["%s %.2f" % (name, np.mean([r["n_evaluated"] / max(r["n_grasps"], 1) for r in _complete(row["nc"]["runs"])]))
              for name, row in data.items() if _complete(row["nc"]["runs"])]
    if scored:
        lines += ["", "NC best-of-K: configurations scored per stored grasp (mean): " + "; ".join(scored)]
    lines += ["", "Candidates per valid grasp (mean): " + "; ".join(
        f"{name} NC {np.mean([r['n_candidates'] / max(r['n_grasps'], 1) for r in _complete(row['nc']['runs'])]):.1f}, "
        f"random {np.mean([r['n_candidates'] / max(r['n_grasps'], 1) for r in _complete(row['random']['runs'])]):.1f}"
        if _complete(row["nc"]["runs"]) else
        f"{name} random {np.mean([r['n_candidates'] / max(r['n_grasps'], 1) for r in _complete(row['random']['runs'])]):.1f}"
        for name, row in data.items()),
        "One-off set-up per mesh (s, signed-distance grid + concave edges; cached per process): " + "; ".join(
        f"{name} {row['nc']['setup_s']:.2f}" for name, row in data.items())]
    bounds = []
    for name, row in data.items():
        nc, rd = _complete(row["nc"]["runs"]), _complete(row["random"]["runs"])
        if nc and rd:
            closing = np.mean([r["time_generate_s"] - r["time_propose_s"] for r in nc])
            bounds.append(f"{name} NC closing {closing:.3f} s → random/NC (generation) ≤ "
                          f"{np.mean([r['time_generate_s'] for r in rd]) / closing:.2f}×")
    if bounds:
        lines += ["", "Ceiling of the generation ratio: NC's generation minus its proposal step (closing fingers "
                  "2 and 3 + contacts, the part no proposal rule can remove) against random's whole generation: "
                  + "; ".join(bounds)]
    notes = [row["nc"]["runs"][0]["message"] for row in data.values()
             if row["nc"]["runs"] and row["nc"]["runs"][0]["status"] == "no_concave_region"]
    if notes:
        lines += ["", "NC on the control objects: " + notes[0]]
    return "\n".join(lines) + "\n"


def run(args: argparse.Namespace) -> int:
    if args.grasps < 1 or args.repeats < 1:
        raise UsageError("--grasps and --repeats must be >= 1")
    if args.seed + args.repeats > SEED_LIMIT:
        raise UsageError(f"--seed {args.seed} + --repeats {args.repeats} runs past the largest seed 2^32 - 1")
    check_object_names(args.objects)
    check_output_dir(args.out)
    data = measure(args.objects, args.grasps, args.repeats, args.seed)
    md = markdown(data, args.grasps, args.repeats, args.seed)
    out = make_output_dir(args.out)
    write_results(out, "table1", md)
    write_json(out / "table1.json", {"grasps": args.grasps, "repeats": args.repeats, "seed": args.seed,
                                     "results": data}, indent=1, durable=False)
    buf = io.StringIO(newline="")
    w = csv.writer(buf)
    w.writerow(["object", "planner", "seed", "status", "n_grasps", "n_candidates", "time_s",
                "time_generate_s", "time_propose_s", "time_evaluate_s"])
    for name, row in data.items():
        for planner, d in row.items():
            for r in d["runs"]:
                w.writerow([name, planner, r["seed"], r["status"], r["n_grasps"], r["n_candidates"],
                            f"{r['time_s']:.4f}", f"{r['time_generate_s']:.4f}", f"{r['time_propose_s']:.4f}",
                            f"{r['time_evaluate_s']:.4f}"])
    write_atomic(out / "table1.csv", buf.getvalue())
    print(md)
    print(f"wrote {out / 'table1.md'}, {out / 'table1.csv'}, {out / 'table1.json'}")
    return 0

