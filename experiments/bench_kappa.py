"""``ncgrasp bench-kappa``: mesh_kappa's fast path vs its reference path, side by side.

On seeded random surface points of each object (8 pyramid-edge directions per
point, h = the planners' step), the two paths of
:func:`planning.mesh_section.section_kappa` run interleaved point by point in
one process; printed are the mean milliseconds per contact of each, their
ratio, and the largest difference of the values (they must agree).

    ncgrasp bench-kappa --points 60 [--objects duck bottle doralogo] [--seed 0]
"""
from __future__ import annotations

import argparse
import os
import time

import numpy as np

from experiments.errors import UsageError, check_object_names


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--points", type=int, default=60, help="surface points per object")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--objects", nargs="+", default=["duck", "bottle", "doralogo"])


def run(args: argparse.Namespace) -> int:
    import trimesh

    from planning.curvature import DEFAULT_H
    from planning.grasp_cache import resolve_object
    from planning.mesh_geometry import closest_points
    from planning.mesh_section import section_kappa
    from planning.sampler import contact_directions

    if args.points < 1:
        raise UsageError("--points must be >= 1")
    check_object_names(args.objects)
    print(f"load average at start: {os.getloadavg()[0]:.2f} (cores: {os.cpu_count()})")
    print(f"{'object':9s} {'ref ms':>8s} {'fast ms':>8s} {'ratio':>6s} {'max |diff|':>11s}")
    for name in args.objects:
        mesh = resolve_object(name).mesh
        P, _ = trimesh.sample.sample_surface(mesh, args.points, seed=args.seed)
        cp, _, _, nrm = closest_points(mesh, P)
        section_kappa(mesh, cp[0], nrm[0], contact_directions(nrm[0], 8)[1], DEFAULT_H, None)  # warm caches
        t = {False: 0.0, True: 0.0}
        worst = 0.0
        for p, n in zip(cp, nrm):
            dirs = contact_directions(n, 8)[1]
            out = {}
            for fast in (False, True):
                t0 = time.perf_counter()
                out[fast] = section_kappa(mesh, p, n, dirs, DEFAULT_H, None, fast=fast)
                t[fast] += time.perf_counter() - t0
            worst = max(worst, float(np.abs(out[True] - out[False]).max()))
        k = len(cp)
        print(f"{name:9s} {1e3 * t[False] / k:8.2f} {1e3 * t[True] / k:8.2f} {t[False] / t[True]:6.2f} {worst:11.2e}")
    print(f"load average at end: {os.getloadavg()[0]:.2f}; ms per contact (8 directions), {args.points} points "
          f"per object (seed {args.seed}); ratio = reference / fast")
    return 0
