"""``ncgrasp bench-quality``: throughput of ``ncgrasp quality`` vs a straightforward scipy loop.

Both sides evaluate the same N random 3-contact, 8-edge spatial grasps (fixed
seed; some in force closure, some not), all metrics, standard and expanded
cone, in one run:

* baseline: a per-grasp Python loop that builds the edge wrenches and calls
  ``scipy.spatial.ConvexHull`` on every point set -- the 24-point union (L1
  epsilon and V_GWS) and the full 9^3 = 729-point Minkowski sum of the
  per-contact sets {0} U {edge wrenches} (L-infinity epsilon) -- for both
  cones;
* ``ncgrasp quality``: the real command line run as a user runs it
  (``python -m ncgrasp.experiments.cli quality --input FILE --output FILE``, a fresh
  interpreter, start-up and imports included).

It prints both throughputs, their ratio, and the largest relative difference
of every value (tolerance 1e-9); exit status 1 if any value or status differs.
With ``--baseline-n B`` the baseline runs on the first B of the N grasps only
(its throughput is measured on those, values are compared on those), which
lets a large N exercise ``--workers`` without hours of baseline.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from ncgrasp.experiments.errors import UsageError, check_output_dir
from ncgrasp.experiments.results_md import markdown_table, write_results
from ncgrasp.experiments.tools.quality import check_workers
from ncgrasp.experiments.options import MAX_WORKERS, count_option, path_option, seed_option
from ncgrasp.planning.metric import friction
from ncgrasp.models.fileio import write_atomic

REL_TOL = 1e-9
N_CONTACTS = 3
N_EDGES = 8
_ROOT = Path(__file__).resolve().parents[1]


def random_grasps(n: int, seed: int) -> list[dict]:
    """N random 3-contact grasps on a sphere-like object (JSON-ready dicts).

    Contact points are random directions on a 4 cm sphere with 2 mm of noise,
    normals are the (unit) directions, curvature per edge ~ N(0, 20) 1/m; the
    centre of mass is 2 mm from the centre.
    """
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        contacts = []
        for _ in range(N_CONTACTS):
            nrm = rng.normal(size=3)
            nrm /= np.linalg.norm(nrm)
            p = 0.04 * nrm + 0.002 * rng.normal(size=3)
            contacts.append({"point": p.tolist(), "normal": nrm.tolist(),
                             "curvature": (20.0 * rng.normal(size=N_EDGES)).tolist()})
        out.append({"contacts": contacts, "com": (0.002 * rng.normal(size=3)).tolist()})
    return out


def _hull_eps(points: np.ndarray, scale: float):
    """(status, epsilon, volume) of one hull, the straightforward way."""
    try:
        hull = ConvexHull(points)
    except QhullError:
        return "degenerate", 0.0, 0.0
    e = float(np.min(-hull.equations[:, -1]))
    if e > 1e-9 * scale:
        return "force_closure", e, float(hull.volume)
    return "not_force_closure", 0.0, float(hull.volume)


def baseline_one(grasp: dict, mu: float, k: float) -> dict:
    """All metrics of one grasp with plain ConvexHull calls (no pruning, no early exit)."""
    com = np.asarray(grasp["com"], dtype=float)
    res = {}
    for name, expanded in (("standard", False), ("expanded", True)):
        sets = []
        for c in grasp["contacts"]:
            t, u, w = friction.contact_frame(c["normal"])
            z = friction.zeta(c["curvature"], k) if expanded else np.zeros(N_EDGES)
            f = friction.edge_directions(t, u, w, mu, z)
            r = np.asarray(c["point"]) - com
            sets.append(np.hstack([f, np.cross(r, f)]))
        union = np.vstack(sets)
        scale = float(np.max(np.linalg.norm(union, axis=1)))
        st, e1, vol = _hull_eps(union, scale)
        mink = np.zeros((1, 6))
        for s in sets:
            with_zero = np.vstack([np.zeros(6), s])
            mink = (mink[:, None, :] + with_zero[None, :, :]).reshape(-1, 6)
        _, einf, _ = _hull_eps(mink, scale)
        if st != "force_closure":
            einf = 0.0  # same rule as the metric: L-inf epsilon is 0 unless the grasp is in force closure
        res[name] = {"ferrari_canny_l1": e1, "ferrari_canny_linf": einf, "gws_volume": vol,
                     "force_closure": st == "force_closure", "status": st}
    return res


def compare(a: list[dict], b: list[dict]) -> tuple[dict, list[str]]:
    """Largest relative difference per value and a list of mismatches."""
    worst = {"ferrari_canny_l1": 0.0, "ferrari_canny_linf": 0.0, "gws_volume": 0.0}
    bad = []
    for i, (x, y) in enumerate(zip(a, b)):
        for cone in ("standard", "expanded"):
            if x[cone]["status"] != y[cone]["status"]:
                bad.append(f"grasp {i} {cone}: status {x[cone]['status']} != {y[cone]['status']}")
            for key in worst:
                u, v = x[cone][key], y[cone][key]
                rel = abs(u - v) / max(abs(u), abs(v)) if max(abs(u), abs(v)) > 0 else 0.0
                worst[key] = max(worst[key], rel)
                if rel > REL_TOL:
                    bad.append(f"grasp {i} {cone}: {key} {u!r} vs {v!r}")
    if len(a) != len(b):
        bad.append(f"{len(a)} results vs {len(b)}")
    return worst, bad


def add_arguments(parser) -> None:
    count_option(parser, "--n", low=1, high=100_000, default=40, help="number of grasps (default 40)")
    seed_option(parser, "--seed", default=0, help="seed of the random grasps (default 0)")
    count_option(parser, "--baseline-n", low=1, high=100_000, default=None,
                        help="run the (slow) baseline on the first B grasps only: its throughput is measured "
                             "on those and values are compared on those (default: all N)")
    count_option(parser, "--workers", low=1, high=MAX_WORKERS, words=("auto",), default="auto",
                 help="passed to `ncgrasp quality --workers` (default auto)")
    parser.add_argument("--mu", type=float, default=0.5, help="friction coefficient, both sides (default 0.5)")
    parser.add_argument("--k", type=float, default=0.005, help="expansion gain k, both sides (default 0.005)")
    path_option(parser, "--out", role="output", node="dir", holds="reports", default="results/bench-quality",
                metavar="DIR",
                        help="output directory: bench-quality.md (default results/bench-quality)")


def run(args) -> int:
    if args.n < 1:
        raise UsageError(f"--n must be >= 1, got {args.n}")
    nb = args.n if args.baseline_n is None else args.baseline_n
    if not 1 <= nb <= args.n:
        raise UsageError(f"--baseline-n must be between 1 and --n ({args.n}), got {nb}")

    check_workers(args.workers)
    out_dir = check_output_dir(args.out)  # created when the results are written
    grasps = random_grasps(args.n, args.seed)
    with tempfile.TemporaryDirectory(prefix="ncgrasp-bench-") as tmp:
        inp = Path(tmp) / "grasps.jsonl"
        out = Path(tmp) / "quality.jsonl"
        write_atomic(inp, "".join(json.dumps(g) + "\n" for g in grasps))
        cmd = [sys.executable, "-m", "ncgrasp.experiments.cli", "quality", "--input", str(inp), "--output", str(out),
               "--mu", repr(args.mu), "--k", repr(args.k), "--edges", str(N_EDGES), "--workers", str(args.workers)]
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, cwd=_ROOT, capture_output=True, text=True)
        t_cli = time.perf_counter() - t0
        if proc.returncode != 0:
            print(proc.stderr, file=sys.stderr, end="")
            raise UsageError(f"`ncgrasp quality` failed with status {proc.returncode}")
        fast = [json.loads(line) for line in out.read_text().splitlines()]
    t0 = time.perf_counter()
    slow = [baseline_one(g, args.mu, args.k) for g in grasps[:nb]]
    t_base = time.perf_counter() - t0
    if len(fast) != args.n:
        raise UsageError(f"`ncgrasp quality` returned {len(fast)} results for {args.n} grasps")
    worst, bad = compare(fast[:nb], slow)
    n_fc = {c: sum(r[c]["force_closure"] for r in fast) for c in ("standard", "expanded")}
    setup = (f"grasps: {args.n} ({N_CONTACTS} contacts x {N_EDGES} edges, seed {args.seed}, mu {args.mu}, "
             f"k {args.k}); force closure: standard {n_fc['standard']}, expanded {n_fc['expanded']}")
    check = (f"max relative difference on the {nb} compared grasps: "
             + ", ".join(f"{k} {v:.1e}" for k, v in worst.items())
             + f" (tolerance {REL_TOL:g}): " + ("OK" if not bad else f"{len(bad)} MISMATCHES"))
    print(setup)
    print(f"baseline (per-grasp scipy ConvexHull loop, full 729-point Minkowski sum, first {nb} grasps): "
          f"{nb / t_base:.3f} grasps/s ({t_base:.2f} s)")
    print(f"ncgrasp quality (fresh process, --workers {args.workers}, start-up included): "
          f"{args.n / t_cli:.3f} grasps/s ({t_cli:.2f} s)")
    print(f"throughput ratio (ncgrasp quality / baseline): {(args.n / t_cli) / (nb / t_base):.2f}x")
    print(check)
    for line in bad[:10]:
        print("  " + line)
    md = setup[0].upper() + setup[1:] + ".\n\n" + markdown_table(["method", "grasps", "time s", "grasps/s"], [
        ["baseline: per-grasp scipy ConvexHull loop, full 729-point Minkowski sum", nb, f"{t_base:.2f}",
         f"{nb / t_base:.3f}"],
        [f"ncgrasp quality (fresh process, --workers {args.workers}, start-up included)", args.n, f"{t_cli:.2f}",
         f"{args.n / t_cli:.3f}"]], align=["l", "r", "r", "r"])
    md += (f"\nThroughput ratio (ncgrasp quality / baseline): {(args.n / t_cli) / (nb / t_base):.2f}x. "
           + check[0].upper() + check[1:] + ".\n")
    write_results(out_dir, "bench-quality", md)
    return 0 if not bad else 1


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="bench_quality", description=__doc__.splitlines()[0])
    add_arguments(parser)
    try:
        return run(parser.parse_args(argv))
    except UsageError as exc:
        print(f"bench_quality: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
