"""``ncgrasp bench-kappa``: mesh_kappa's fast paths vs its reference path, side by side.

On seeded random surface points of each object (8 pyramid-edge directions per
point, h = the planners' step), in one process:

* ``ref``: the reference path (``mesh_section.section_kappa``, which
  :func:`ncgrasp.planning.metric.curvature.mesh_kappa` runs for its one contact), point by point;
* ``single``: the batched path on one contact at a time
  (``section_batch.section_kappa_one``), interleaved with the reference;
* ``batch``: all points of the object in one
  :func:`ncgrasp.planning.metric.curvature.mesh_kappa_batch` call (what the planners do with the
  contacts of the grasps they still need).

Printed are the mean milliseconds per contact, the ratios ref / single and
ref / batch, and the largest difference of the values from the reference (they
must agree).

    ncgrasp bench-kappa --points 60 [--objects duck bottle doralogo] [--seed 0]
"""
from __future__ import annotations

import argparse
import os
import time

import numpy as np
import trimesh

from ncgrasp.experiments.errors import UsageError, check_object_names, check_output_dir
from ncgrasp.experiments.results_md import markdown_table, write_results
from ncgrasp.experiments.options import count_option, list_option, path_option, seed_option
import ncgrasp.models.objects
from ncgrasp.planning.grasp.database_cache import resolve_object
from ncgrasp.planning.grasp.mesh_geometry import closest_points
from ncgrasp.planning.grasp.sampler import contact_directions
from ncgrasp.planning.metric.curvature import DEFAULT_H, mesh_kappa, mesh_kappa_batch
from ncgrasp.planning.metric.mesh_section import section_kappa
from ncgrasp.planning.metric.section_batch import section_kappa_one


def add_arguments(parser: argparse.ArgumentParser) -> None:
    count_option(parser, "--points", low=1, high=100_000, default=60, help="surface points per object")
    seed_option(parser, "--seed", default=0)
    list_option(parser, "--objects", item="object", default=ncgrasp.models.objects.paper_names())
    path_option(parser, "--out", role="output", node="dir", holds="reports", default="results/bench-kappa",
                metavar="DIR",
                        help="output directory: bench-kappa.md (default results/bench-kappa)")


def run(args: argparse.Namespace) -> int:
    if args.points < 1:
        raise UsageError("--points must be >= 1")
    check_object_names(args.objects)
    out_dir = check_output_dir(args.out)  # created when the results are written
    load0 = os.getloadavg()[0]
    table = []
    print(f"load average at start: {os.getloadavg()[0]:.2f} (cores: {os.cpu_count()})")
    print(f"{'object':9s} {'ref ms':>8s} {'single':>8s} {'batch':>8s} {'ref/single':>10s} {'ref/batch':>9s} "
          f"{'max |diff|':>11s}")
    for name in args.objects:
        mesh = resolve_object(name).mesh
        P, _ = trimesh.sample.sample_surface(mesh, args.points, seed=args.seed)
        cp, _, _, nrm = closest_points(mesh, P)
        dirs = np.array([contact_directions(n, 8)[1] for n in nrm])
        mesh_kappa(mesh, cp[0], nrm[0], dirs[0], DEFAULT_H)  # warm caches (mesh topology)
        section_kappa_one(mesh, cp[0], nrm[0], dirs[0], DEFAULT_H, None)
        t = {"ref": 0.0, "single": 0.0}
        out = {"ref": [], "single": []}
        for p, n, d in zip(cp, nrm, dirs):
            for path in ("ref", "single"):
                t0 = time.perf_counter()
                k = (section_kappa(mesh, p, n, d, DEFAULT_H, None) if path == "ref"
                     else section_kappa_one(mesh, p, n, d, DEFAULT_H, None))
                t[path] += time.perf_counter() - t0
                out[path].append(k)
        t0 = time.perf_counter()
        kb, ok = mesh_kappa_batch(mesh, cp, nrm, dirs, DEFAULT_H)
        t["batch"] = time.perf_counter() - t0
        if not ok.all():
            raise UsageError(f"{name}: {int((~ok).sum())} sampled points have no section")
        ref = np.array(out["ref"])
        worst = max(float(np.abs(np.array(out["single"]) - ref).max()), float(np.abs(kb - ref).max()))
        k = len(cp)
        print(f"{name:9s} {1e3 * t['ref'] / k:8.2f} {1e3 * t['single'] / k:8.2f} {1e3 * t['batch'] / k:8.2f} "
              f"{t['ref'] / t['single']:10.2f} {t['ref'] / t['batch']:9.2f} {worst:11.2e}")
        table.append([name, f"{1e3 * t['ref'] / k:.2f}", f"{1e3 * t['single'] / k:.2f}", f"{1e3 * t['batch'] / k:.2f}",
                      f"{t['ref'] / t['single']:.2f}", f"{t['ref'] / t['batch']:.2f}", f"{worst:.2e}"])
    legend = (f"ms per contact (8 directions), {args.points} points "
              f"per object (seed {args.seed}); batch = all points in one mesh_kappa_batch call")
    load1 = os.getloadavg()[0]
    print(f"load average at end: {load1:.2f}; " + legend)
    md = markdown_table(["object", "ref ms", "single ms", "batch ms", "ref/single", "ref/batch", "max abs diff"], table)
    md += (f"\n{legend}. Load average {load0:.2f} at start, {load1:.2f} at end "
           f"({os.cpu_count()} cores).\n")
    write_results(out_dir, "bench-kappa", md)
    return 0
