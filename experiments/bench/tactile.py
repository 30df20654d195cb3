"""Benchmark: the tactile sensor's vectorised pass vs its reference per-face loop, side by side.

In one process, on the hold-test lab's grasps of one cell (``select_grasps``: the top
N by the ranking plus N seeded random ones, as ``ncgrasp hold-test`` picks them):

* ``replay``: the contact states (cloned ContactResults) of every grasp's closing and,
  separately, of 1 s of its first load direction, recorded every step, evaluated by
  :func:`~ncgrasp.station.sensors.reference_flange_forces` and
  :func:`~ncgrasp.station.sensors.flange_forces` in alternating blocks: microseconds of
  CPU per evaluation each, their ratio, and the largest relative deviation;
* ``protocol`` (unless ``--replay-only``): each grasp's full hold protocol
  (``measure_grasp``) in a lab with the reference sensor and in one with the new
  sensor, alternating which runs first: CPU seconds per grasp each, and whether the
  rows are identical (timing fields aside).

    python -m ncgrasp.experiments.bench.tactile [--object duck] [--planner nc] [--grasps 1] [--seed 0] [--repeat 1]
"""
from __future__ import annotations

import argparse
import functools
import os
import statistics
import sys
import time
from contextlib import contextmanager

import numpy as np

from ncgrasp.experiments.errors import UsageError
from ncgrasp.station.hold.setup import HoldLab
from ncgrasp.station.closing.command import run_closing
from ncgrasp.station.hold.protocol import DIRECTIONS_H, CAP, HOLD_TIME, RAMP_RATE
from ncgrasp.station.hold.push import PushProfile
from ncgrasp.station.sensors import flange_forces, reference_flange_forces
from ncgrasp.station.hold.protocol import measure_grasp
from ncgrasp.experiments.labs.cells import cell_database, cell_scenario
from ncgrasp.experiments.options import MAX_REPEATS, count_option, seed_option
from ncgrasp.station.hold.setup import select_grasps

#: row fields that measure time, not the simulation
TIMING_FIELDS = ("cpu_s", "wall_s", "wall_close_s")
#: evaluations per timed block of the replay
BLOCK = 50


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--object", default="duck")
    parser.add_argument("--planner", default="nc", choices=("nc", "random"))
    count_option(parser, "--grasps", low=1, high=100, default=1, help="N: the top N plus N random grasps (default 1)")
    seed_option(parser, "--seed", default=0)
    count_option(parser, "--repeat", low=1, high=MAX_REPEATS, default=1, help="full hold protocols per grasp and sensor (default 1);"
                        " the fastest is kept")
    parser.add_argument("--replay-only", action="store_true", help="skip the full hold protocols")


@contextmanager
def _reference_sensor():
    """While active, labs are built with ``TactileSensor(..., reference=True)``."""
    import ncgrasp.station.build as build

    original = build.TactileSensor
    build.TactileSensor = functools.partial(original, reference=True)
    try:
        yield
    finally:
        build.TactileSensor = original


def _labs(scenario):
    """(reference lab, new lab): two HoldLabs of ``scenario``."""

    with _reference_sensor():
        ref = HoldLab(scenario)
    return ref, HoldLab(scenario)


def _record(lab, rec) -> tuple[list, list]:
    """Cloned ContactResults of every step of ``rec``'s closing, and of 1 s of its first load."""

    port = lab.plant.get_contact_results_output_port()
    dt = lab.scenario.plant.time_step
    states = []

    def advance(t):
        while lab.context.get_time() < t - 1e-9:
            lab.simulator.AdvanceTo(min(t, lab.context.get_time() + dt))
            states.append(port.EvalAbstract(lab.plant_context).Clone())

    closing = lab.reset(rec)
    lab.simulator.Initialize()
    run_closing(closing, advance, lab.context.get_time, lab.closing_done, 0.01)
    n_closing = len(states)
    d_W = lab.R_WH() @ DIRECTIONS_H[0]
    lab.set_push(PushProfile(tuple(d_W.tolist()), lab.physics.weight, t_start=lab.context.get_time(),
                             hold_time=HOLD_TIME, ramp_rate=RAMP_RATE, cap=CAP))
    advance(lab.context.get_time() + 1.0)
    return states[:n_closing], states[n_closing:]


def _replay(lab, states) -> dict:
    """Time both implementations on the recorded ``states`` in alternating blocks."""

    maps = lab.tactile._maps
    results = [s.get_value() for s in states]
    cpu = {"reference": 0.0, "vectorised": 0.0}
    fns = {"reference": reference_flange_forces, "vectorised": flange_forces}
    worst = 0.0
    for b, start in enumerate(range(0, len(results), BLOCK)):
        block = results[start:start + BLOCK]
        order = ("reference", "vectorised") if b % 2 == 0 else ("vectorised", "reference")
        out = {}
        for name in order:
            t0 = time.process_time()
            out[name] = [fns[name](r, maps) for r in block]
            cpu[name] += time.process_time() - t0
        for a, w in zip(out["vectorised"], out["reference"]):
            for x, y in ((a.normal, w.normal), (a.tangential, w.tangential)):
                nz = y != 0.0
                if np.any(x[~nz] != 0.0):
                    worst = float("inf")
                elif nz.any():
                    worst = max(worst, float(np.max(np.abs(x[nz] - y[nz]) / np.abs(y[nz]))))
    faces = sum(r.hydroelastic_contact_info(i).contact_surface().num_faces()
                for r in results for i in range(r.num_hydroelastic_contacts()))
    surfaces = sum(r.num_hydroelastic_contacts() for r in results)
    n = len(results)
    return {"states": n, "surfaces_per_state": surfaces / n, "faces_per_state": faces / n,
            "us_reference": 1e6 * cpu["reference"] / n, "us_vectorised": 1e6 * cpu["vectorised"] / n,
            "max_rel_dev": worst}


def _protocol(labs, recs, repeat: int) -> dict:
    """CPU seconds of each grasp's full hold protocol per sensor (the fastest of ``repeat``
    runs), alternating the order."""

    cpu = {"reference": [], "vectorised": []}
    identical = True
    for i, rec in enumerate(recs):
        rows, best = {}, {"reference": float("inf"), "vectorised": float("inf")}
        for r in range(repeat):
            order = ("reference", "vectorised") if (i + r) % 2 == 0 else ("vectorised", "reference")
            for name in order:
                t0 = time.process_time()
                rows[name] = measure_grasp(labs[name], rec)
                best[name] = min(best[name], time.process_time() - t0)
        for name in cpu:
            cpu[name].append(best[name])
        a, b = ({k: v for k, v in rows[n].items() if k not in TIMING_FIELDS} for n in ("reference", "vectorised"))
        identical &= repr(a) == repr(b)
        print(f"  grasp {int(rec.id)}: reference {cpu['reference'][-1]:.2f} s, vectorised {cpu['vectorised'][-1]:.2f} s"
              f" CPU, rows identical: {repr(a) == repr(b)}", flush=True)
    return {"cpu_reference": cpu["reference"], "cpu_vectorised": cpu["vectorised"], "identical": identical}


def run(args: argparse.Namespace) -> int:

    if args.grasps < 1 or args.repeat < 1:
        raise UsageError("--grasps and --repeat must be >= 1")
    scenario = cell_scenario(args.object, args.planner, [])
    recs = [rec for _, _, rec in select_grasps(cell_database(scenario), scenario, args.grasps, args.seed)]
    ref_lab, new_lab = _labs(scenario)
    print(f"load average at start: {os.getloadavg()[0]:.2f} (cores: {os.cpu_count()}); "
          f"{args.object}/{args.planner}, grasps {[int(r.id) for r in recs]}", flush=True)
    recorded = [_record(new_lab, rec) for rec in recs]
    for phase, k in (("closing", 0), ("load", 1)):
        r = _replay(new_lab, [s for pair in recorded for s in pair[k]])
        print(f"replay {phase}: {r['states']} contact states ({r['surfaces_per_state']:.1f} hydroelastic surfaces, "
              f"{r['faces_per_state']:.0f} faces per state): reference {r['us_reference']:.0f} us, vectorised "
              f"{r['us_vectorised']:.0f} us CPU per evaluation, ratio {r['us_reference'] / r['us_vectorised']:.2f}; "
              f"largest relative deviation {r['max_rel_dev']:.1e}", flush=True)
    if not args.replay_only:
        p = _protocol({"reference": ref_lab, "vectorised": new_lab}, recs, args.repeat)
        mr, mv = statistics.median(p["cpu_reference"]), statistics.median(p["cpu_vectorised"])
        print(f"protocol: median CPU per grasp reference {mr:.2f} s, vectorised {mv:.2f} s, ratio {mr / mv:.2f}; "
              f"total {sum(p['cpu_reference']):.1f} vs {sum(p['cpu_vectorised']):.1f} s; "
              f"rows identical (timing aside): {p['identical']}")
    print(f"load average at end: {os.getloadavg()[0]:.2f}")
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m ncgrasp.experiments.bench.tactile", description=__doc__.split("\n")[0])
    add_arguments(parser)
    try:
        return run(parser.parse_args(argv))
    except UsageError as exc:
        print(f"{parser.prog}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
