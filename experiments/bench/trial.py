"""``ncgrasp bench-trial``: wall time and real-time factor of full trials, per plant configuration.

Runs the same fixed seeds under each configuration side by side in one
process, interleaved (seed by seed, the configurations' order rotating, so all
see the same machine load; each configuration builds its diagram once, outside
the timing, as a campaign worker does) and prints, per configuration: mean wall
and CPU time per trial, mean simulated time, the real-time factor (simulated
time / wall time spent in the simulator, over the whole trial, and simulated
time / the trial's CPU time, which the load of other processes does not
change), and whether the outcomes equal those of the first configuration.

``--reference`` adds, for every configuration, its twin with the hand's
reference Python systems (``hand.systems=reference``: the per-face tactile loop
and the per-query driver of before issue 25) and prints the reference / fast
ratios of CPU per trial and of RTF.

Example
-------
ncgrasp bench-trial --object box --planner random --seeds 0,1,2 \\
    --set object.drop_orientation=upright --set selection.max_approach_z=-0.5
ncgrasp bench-trial --object duck --planner nc --seeds 2,4,5 --configs hydro_4ms --reference
"""
from __future__ import annotations

import argparse
import os
import statistics
import time

from ncgrasp.experiments.errors import UsageError, check_output_dir
from ncgrasp.experiments.results_md import markdown_table, write_results
from ncgrasp.experiments.options import list_option, path_option, seeds_option
from ncgrasp.station.scenario import ScenarioError, load_scenario
from ncgrasp.station.trial import run_trial
from ncgrasp.station.trial.rig import get_rig

#: name -> scenario overrides (the first is the reference)
CONFIGS = {
    "hydro_2ms": ["plant.time_step=0.002"],
    "hydro_4ms": ["plant.time_step=0.004"],   # the default scenario
    "hydro_5ms": ["plant.time_step=0.005"],
    "point_4ms": ["plant.time_step=0.004", "plant.contact_model=point"],
    # the default plant checking every hand pair of one finger chain (station/self_contact.py)
    "hydro_4ms_all_pairs": ["plant.time_step=0.004", "plant.hand_chain_contact=all"],
    # the perception modes at the default plant (select with --configs truth_noise,rgbd)
    "truth_noise": ["perception.mode=truth_noise"],
    "rgbd": ["perception.mode=rgbd"],
}
#: the configurations run without --configs
DEFAULT_CONFIGS = ("hydro_2ms", "hydro_4ms", "hydro_5ms", "point_4ms")
#: suffix and override of a configuration's twin with the hand's reference Python systems
REF_SUFFIX, REF_OVERRIDE = "/ref", "hand.systems=reference"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--object", default="box")
    parser.add_argument("--planner", default="random", choices=["nc", "random"])
    seeds_option(parser, "--seeds", max_items=1000, default="0,1,2", help="comma-separated trial seeds (default 0,1,2)")
    list_option(parser, "--configs", item="name", sep=",", default=",".join(DEFAULT_CONFIGS), example=DEFAULT_CONFIGS[0],
                        help=f"comma-separated subset of {', '.join(CONFIGS)}")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="scenario override applied to every configuration (repeatable)")
    parser.add_argument("--reference", action="store_true",
                        help="also run every configuration with hand.systems=reference (the pre-issue-25 "
                             "tactile sensor and driver) and print the CPU and RTF ratios")
    path_option(parser, "--out", role="output", node="dir", holds="reports", default="results/bench-trial", metavar="DIR",
                        help="output directory: bench-trial.md (default results/bench-trial)")


#: the legend of both tables
_LEGEND = ("wall s = total: database + planning + simulation; RTF = simulated s / wall s; "
           "RTF CPU = simulated s / the trial's CPU s; full = the trial executed a grasp and ran to the release")


def run(args: argparse.Namespace) -> int:
    seeds, names = list(args.seeds), list(args.configs)  # parsed (and seeds bounded) by their option kinds
    unknown = [n for n in names if n not in CONFIGS]
    if unknown or not names:
        raise UsageError(f"unknown or empty --configs {unknown or names}; choose from {', '.join(CONFIGS)}")
    out = check_output_dir(args.out)  # created when the results are written
    if args.reference:
        names = [m for n in names for m in (n, n + REF_SUFFIX)]
    load0 = os.getloadavg()[0]
    rows = _measure(names, _scenarios(args, names), seeds)
    print(f"object={args.object} planner={args.planner} seeds={seeds} overrides={args.overrides} "
          f"load average {load0:.1f} at start, {os.getloadavg()[0]:.1f} at end ({os.cpu_count()} cores)")
    print(f"{'config':<14} {'build s':>7} {'wall/trial s':>12} {'max s':>6} {'CPU/trial s':>11} {'sim s':>6} "
          f"{'RTF sim':>7} {'RTF trial':>9} {'RTF CPU':>7}  same-as-first  outcomes")
    for name, build, w, wmax, s, rtf_sim, rtf_all, outcomes, same, results, cpu in rows:
        print(f"{name:<14} {build:7.2f} {w:12.2f} {wmax:6.2f} {statistics.mean(cpu):11.2f} {s:6.2f} {rtf_sim:7.2f} "
              f"{rtf_all:9.2f} {sum(r.sim_time for r in results) / max(sum(cpu), 1e-9):7.2f}  "
              f"{str(same):<13}  {' '.join(outcomes)}")
    ratios = _reference_ratios(rows) if args.reference else []
    for line in ratios:
        print(line)
    print(f"per trial ({_LEGEND}):")
    per_trial = _per_trial(rows, seeds)
    write_results(out, "bench-trial", _markdown(args, seeds, rows, per_trial, ratios))
    return 0


def _reference_ratios(rows: list[tuple]) -> list[str]:
    """One line per configuration with a reference twin: reference / fast ratios of the CPU per
    trial and of the simulator's CPU-based RTF, and whether their outcomes agree seed by seed."""
    by_name = {r[0]: r for r in rows}
    lines = []
    for name, row in by_name.items():
        ref = by_name.get(name + REF_SUFFIX)
        if ref is None:
            continue
        cpu_f, cpu_r = sum(row[10]), sum(ref[10])
        sim_f, sim_r = (sum(r.sim_time for r in x[9]) for x in (row, ref))
        same = [a == b for a, b in zip(row[7], ref[7])]
        lines.append(f"{name}: CPU per trial reference {cpu_r / len(ref[10]):.2f} s vs fast "
                     f"{cpu_f / len(row[10]):.2f} s = {cpu_r / max(cpu_f, 1e-9):.2f}x; RTF CPU fast "
                     f"{sim_f / max(cpu_f, 1e-9):.2f} vs reference {sim_r / max(cpu_r, 1e-9):.2f}; "
                     f"outcomes equal in {sum(same)} of {len(same)} seeds")
    return lines


def _scenarios(args: argparse.Namespace, names: list[str]) -> dict:
    """name -> scenario: every configuration is validated before the first trial runs."""
    base = [f"object_name={args.object}", f"planner={args.planner}", *args.overrides]
    scenarios = {}
    for name in names:
        plain = name[:-len(REF_SUFFIX)] if name.endswith(REF_SUFFIX) else name
        extra = [REF_OVERRIDE] if plain != name else []
        try:
            scenarios[name] = load_scenario(None, base + CONFIGS[plain] + extra)
        except ScenarioError as exc:
            raise UsageError(str(exc)) from None
    return scenarios


def _measure(names: list[str], scenarios: dict, seeds: list[int]) -> list[tuple]:
    """Per configuration name: (name, build s, mean and max wall s per trial, mean simulated s, RTF of the
    simulator and of the whole trial, outcomes, outcomes equal to the first configuration's, results,
    CPU s per trial). The seeds run one by one, every configuration in turn (the order rotating)."""
    build = {}
    for name in names:
        t0 = time.perf_counter()
        get_rig(scenarios[name])
        build[name] = time.perf_counter() - t0
    results = {name: [] for name in names}
    cpu = {name: [] for name in names}
    for i, seed in enumerate(seeds):
        for name in names[i % len(names):] + names[:i % len(names)]:
            c0 = time.process_time()
            results[name].append(run_trial(scenarios[name], seed))
            cpu[name].append(time.process_time() - c0)
    rows = []
    reference = [r.outcome.value for r in results[names[0]]]
    for name in names:
        res = results[name]
        outcomes = [r.outcome.value for r in res]
        wall = [r.wall["total"] for r in res]
        sim = [r.sim_time for r in res]
        sim_wall = [r.wall.get("simulate", 0.0) for r in res]
        rows.append((name, build[name], statistics.mean(wall), max(wall), statistics.mean(sim),
                     sum(sim) / max(sum(sim_wall), 1e-9), sum(sim) / max(sum(wall), 1e-9),
                     outcomes, outcomes == reference, res, cpu[name]))
    return rows


def _per_trial(rows: list[tuple], seeds: list[int]) -> list[list]:
    """Print and return one row per configuration and seed."""
    per_trial = []
    for name, *_, results, cpu in rows:
        for seed, r, c in zip(seeds, results, cpu):
            full = r.outcome.value not in ("fail_motion_planning", "error")
            print(f"  {name:<10} seed {seed:<10d} {r.outcome.value:<21} {'full' if full else 'no plan':<7} "
                  f"sim {r.sim_time:6.2f} s  wall {r.wall['total']:6.2f} s (planning {r.wall.get('planning', 0.0):5.2f} s, "
                  f"perception {sum(r.wall.get('perception_' + k, 0.0) for k in ('render', 'noise_and_cloud', 'registration')):4.2f} s)"
                  f"  CPU {c:6.2f} s  RTF {r.sim_time / max(r.wall['total'], 1e-9):5.2f}")
            per_trial.append([name, seed, r.outcome.value, "full" if full else "no plan", f"{r.sim_time:.2f}",
                              f"{r.wall['total']:.2f}", f"{c:.2f}", f"{r.wall.get('planning', 0.0):.2f}",
                              f"{r.sim_time / max(r.wall['total'], 1e-9):.2f}"])
    return per_trial


def _markdown(args: argparse.Namespace, seeds: list[int], rows: list[tuple], per_trial: list[list],
              ratios: list[str]) -> str:
    md = (f"object {args.object}, planner {args.planner}, seeds {', '.join(map(str, seeds))}, "
          f"overrides {' '.join(args.overrides) or 'none'}\n\n")
    md += markdown_table(["config", "build s", "wall/trial s", "max s", "CPU/trial s", "sim s", "RTF sim",
                          "RTF trial", "RTF CPU", "same as first", "outcomes"],
                         [[name, f"{build:.2f}", f"{w:.2f}", f"{wmax:.2f}", f"{statistics.mean(cpu):.2f}", f"{s:.2f}",
                           f"{rtf_sim:.2f}", f"{rtf_all:.2f}",
                           f"{sum(r.sim_time for r in results) / max(sum(cpu), 1e-9):.2f}", str(same),
                           " ".join(outcomes)]
                          for name, build, w, wmax, s, rtf_sim, rtf_all, outcomes, same, results, cpu in rows],
                         align=["l"] + ["r"] * 8 + ["l", "l"])
    if ratios:
        md += "\nReference (hand.systems=reference) vs fast: " + "; ".join(ratios) + ".\n"
    md += "\nPer trial:\n\n" + markdown_table(["config", "seed", "outcome", "run", "sim s", "wall s", "CPU s",
                                                "planning s", "RTF"], per_trial,
                                               align=["l", "r", "l", "l"] + ["r"] * 5)
    md += "\n" + _LEGEND[0].upper() + _LEGEND[1:] + ".\n"
    return md
