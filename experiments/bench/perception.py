"""``ncgrasp bench-perception``: accuracy and speed of the hand camera's pose estimates.

For every object and seed, the trial's own first phase runs (the seed's drop,
the object settles while the arm moves to the look pose: the rest poses are
the trials'), the camera renders the depth image, the scenario's noise model
(seeded by the trial's stream) is applied, and the pose is estimated. The
error is measured against the true pose modulo the object's symmetry
(ncgrasp.station.perception.symmetry). With several ``--backends`` every capture is
registered by each ICP library in turn (same noisy image), side by side.

Printed per object (and backend): median and p90 position error [mm] and
rotation error [deg] (over the trusted estimates), the share of ALL seeds
estimated within 5 mm and 5 deg, the untrusted count (fail_perception), and
the median time per estimate: render, noise + cloud + crop, registration,
total.

The table goes to stdout and to ``OUT/bench-perception.md`` (with several
``--backends``: ``OUT/bench-perception-libs.md``; + sidecar), every estimate's row
to ``OUT/rows.json``.

Example
-------
ncgrasp bench-perception --objects duck bottle doralogo box cylinder --seeds 0-49
ncgrasp bench-perception --seeds 0-9 --backends small_gicp open3d --out results/bench-perception-libs
"""
from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import json
import statistics

import numpy as np
from tqdm import tqdm

from ncgrasp.experiments.errors import UsageError, check_object_names, make_output_dir
from ncgrasp.experiments.results_md import markdown_table, write_results
from ncgrasp.experiments.options import list_option, path_option, seeds_option
from ncgrasp.models.fileio import write_atomic
from ncgrasp.models.objects import names
from ncgrasp.station.scenario import ScenarioError, load_scenario, scenario_with
from ncgrasp.station.trial import settle_for_perception

#: the goal of issue 13, reported next to the table
WITHIN_MM = 5.0
WITHIN_DEG = 5.0


#: the most seeds per object (each one is a settled trial and a render: about a second)
MAX_SEEDS_PER_OBJECT = 1000
#: registration backend -> (its Python module, the ncgrasp extra that installs it; None: a core dependency)
BACKEND_EXTRAS = {"small_gicp": ("small_gicp", None), "open3d": ("open3d", "perception-compare")}


def check_backend(backend: str, where: str) -> None:
    """The backend's library must be importable (checked before any work), naming the extra."""
    module, extra = BACKEND_EXTRAS.get(backend, (backend, None))
    if importlib.util.find_spec(module) is None:
        hint = (f"; install the extra: python -m pip install 'ncgrasp[{extra}]'" if extra
                else "; reinstall ncgrasp")
        raise UsageError(f"{where} {backend}: the {module} library is not installed{hint}")


def _scenarios(args: argparse.Namespace, objects: list[str]) -> dict:
    """Every object's scenario (``--set`` checked) and every backend's library, before any work."""
    scenarios = {}
    for name in objects:
        try:
            scenarios[name] = load_scenario(None, [f"object_name={name}", "perception.mode=rgbd", *args.overrides])
        except ScenarioError as exc:
            raise UsageError(f"--set: {exc}") from None
        for backend in args.backends or [scenarios[name].perception.registration.backend]:
            check_backend(backend, "--backends" if args.backends else "perception.registration.backend")
    return scenarios


def add_arguments(parser: argparse.ArgumentParser) -> None:
    list_option(parser, "--objects", item="object", default=None, example="box", help="default: every shipped object")
    seeds_option(parser, "--seeds", max_items=MAX_SEEDS_PER_OBJECT, default="0-49",
                 help="trial seeds, e.g. 0-49 or 0,1,2 (default 0-49)")
    list_option(parser, "--backends", item="name", default=None, choices=list(BACKEND_EXTRAS),
                        help="ICP libraries to compare (default: the scenario's)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="scenario override (repeatable)")
    path_option(parser, "--out", role="output", node="dir", holds="reports", default="results/bench-perception",
                metavar="DIR",
                        help="output directory: bench-perception.md and rows.json (every estimate)")


def _pct(values, q):
    if not values:
        return float("nan")
    v = sorted(values)
    k = (len(v) - 1) * q
    lo, hi = int(k), min(int(k) + 1, len(v) - 1)
    return v[lo] + (v[hi] - v[lo]) * (k - lo)


def summarize(rows: list[dict]) -> dict:
    """Statistics of one object's (and backend's) rows (see the module docstring)."""
    ok = [r for r in rows if r["status"] == "ok"]
    pos = [1000 * r["position_error"] for r in ok]
    rot = [r["rotation_error_deg"] for r in ok]
    within = sum(1 for r in ok if 1000 * r["position_error"] <= WITHIN_MM and r["rotation_error_deg"] <= WITHIN_DEG)
    med = lambda key: statistics.median(r[key] for r in rows) if rows else float("nan")  # noqa: E731
    return {"n": len(rows), "trusted": len(ok), "median_mm": _pct(pos, 0.5), "p90_mm": _pct(pos, 0.9),
            "median_deg": _pct(rot, 0.5), "p90_deg": _pct(rot, 0.9), "within": within / max(len(rows), 1),
            "fail_perception": len(rows) - len(ok), "render_s": med("render_s"), "cloud_s": med("cloud_s"),
            "registration_s": med("registration_s"), "total_s": med("total_s"), "cpu_s": med("cpu_s"),
            "total_p90_s": _pct([r["total_s"] for r in rows], 0.9), "cpu_p90_s": _pct([r["cpu_s"] for r in rows], 0.9)}


def run(args: argparse.Namespace) -> int:
    objects = check_object_names(args.objects or names())
    seeds = list(args.seeds)  # parsed and bounded by seeds_option
    scenarios = _scenarios(args, objects)
    rows, scenario = _estimate_all(args, scenarios, seeds)
    md = _head(args, seeds, scenario) + "\n\n" + _table(args, objects, rows)
    print(md, end="")
    out = make_output_dir(args.out)  # checked while parsing; created with the first result
    write_results(out, "bench-perception" if not args.backends or len(args.backends) == 1
                  else "bench-perception-libs", md)
    write_atomic(out / "rows.json", json.dumps(rows, indent=1))
    return 0


def _estimate_all(args: argparse.Namespace, scenarios: dict, seeds: list[int]) -> tuple[list[dict], object]:
    """One row per object, seed and backend (the same capture for every backend), and the
    scenario of the last object (the page's head names its camera and noise)."""
    rows = []
    for name, scenario in scenarios.items():
        backends = args.backends or [scenario.perception.registration.backend]
        variants = {b: scenario_with(scenario, [f"perception.registration.backend={b}"]) for b in backends}
        for seed in tqdm(seeds, desc=name, leave=False):
            rig, X_true, depth_seed = settle_for_perception(scenario, seed)
            capture = rig.perceiver.capture(rig.context)
            for backend, variant in variants.items():
                seen = rig.perceiver.estimate(capture, variant.perception, np.random.default_rng(depth_seed), X_true)
                rows.append(_row(name, seed, backend, seen))
    return rows, scenario


def _row(name: str, seed: int, backend: str, seen) -> dict:
    rec = seen.record
    return {"object": name, "seed": seed, "backend": backend, "status": rec["status"],
            "reason": rec["reason"], "points": rec["points_seen"],
            "position_error": rec["position_error"], "rotation_error_deg": rec["rotation_error_deg"],
            "fitness": rec["fitness"], "inlier_rmse": rec["inlier_rmse"],
            "render_s": seen.wall["render"], "cloud_s": seen.wall["noise_and_cloud"],
            "registration_s": seen.wall["registration"],
            "total_s": seen.wall["render"] + seen.wall["noise_and_cloud"]
            + seen.wall["registration"], "cpu_s": seen.wall["cpu"]}


def _head(args: argparse.Namespace, seeds: list[int], scenario) -> str:
    return (f"Seeds {seeds[0]}-{seeds[-1]} ({len(seeds)}) per object, overrides {args.overrides}; camera "
            f"{dataclasses.asdict(scenario.perception.camera)}, noise {dataclasses.asdict(scenario.perception.noise)}. "
            "Errors modulo symmetry over the trusted estimates; *within* = share of ALL seeds estimated within "
            f"{WITHIN_MM:g} mm and {WITHIN_DEG:g} deg; times per estimate: median wall s of the render, noise + "
            "cloud + crop, registration and their total (p90), and the process's CPU s of all three (p90); "
            "registration single-threaded; measured on a shared, loaded machine.")


def _table(args: argparse.Namespace, objects: list[str], rows: list[dict]) -> str:
    """Per object (and backend with ``--backends``): the statistics of :func:`summarize`."""
    table = []
    for name in objects:
        for backend in (args.backends or [None]):
            sel = [r for r in rows if r["object"] == name and (backend is None or r["backend"] == backend)]
            st = summarize(sel)
            table.append([name, sel[0]["backend"], st["n"], f"{st['median_mm']:.2f}", f"{st['p90_mm']:.2f}",
                          f"{st['median_deg']:.2f}", f"{st['p90_deg']:.2f}", f"{100 * st['within']:.0f} %",
                          st["fail_perception"], f"{st['render_s']:.3f}", f"{st['cloud_s']:.3f}",
                          f"{st['registration_s']:.3f}", f"{st['total_s']:.2f} ({st['total_p90_s']:.2f})",
                          f"{st['cpu_s']:.2f} ({st['cpu_p90_s']:.2f})"])
    return markdown_table(
        ["object", "backend", "n", "pos median mm", "pos p90 mm", "rot median deg", "rot p90 deg",
         "within 5 mm & 5 deg", "fail_perception", "render s", "cloud s", "registration s", "total s (p90)",
         "CPU s (p90)"], table, align=["l", "l"] + ["r"] * 12)
