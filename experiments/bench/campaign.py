"""Benchmark: campaign throughput with 1 and 2 local workers, side by side.

Runs the *same* trials (same master seed, objects, planners, N) once with
``--workers 1`` and once with ``--workers 2`` in one invocation, each into a
fresh temporary directory, and prints trials per minute for both and the
parallel efficiency ``(rate_2 / rate_1) / 2`` (goal >= 0.85).  Wall times
include worker start-up (interpreter, Drake import, first diagram build), as
a user experiences them (report writing afterwards is excluded); the mean per-trial wall time inside the workers is
printed too, with the worker CPU time per trial and the machine's load
average (on a shared machine, other processes take cores and lower the
efficiency; the CPU time shows whether the trials themselves got slower).
Both runs must give identical outcomes (checked and printed).

With ``--record SPEC`` every worker count runs with recording on (Meshcat
replays, :mod:`ncgrasp.experiments.campaign.record`), and one more run at the
first worker count without recording gives the recording overhead side by
side: the ratio of the two runs' wall times and of their mean per-trial
worker CPU times (the CPU ratio is the robust one on a shared machine), the
mean time spent writing one replay (publish + ``StaticHtml`` + write) and the
replays' size.  ``--record first:all`` records every trial (the worst case).

Usage::

    python -m ncgrasp.experiments.bench.campaign [--objects duck bottle doralogo]
        [--trials 2] [--seed 0] [--record SPEC] [--trial-fn MODULE:FUNCTION] [--json OUT.json]

(or ``ncgrasp bench-campaign ...``).
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

from ncgrasp.experiments.campaign.config import DEFAULT_TRIAL_FN, CampaignConfig
from ncgrasp.experiments.campaign.record import parse_record_spec
from ncgrasp.experiments.campaign.rows import row_key
from ncgrasp.experiments.campaign.specs import DEFAULT_OBJECTS, PLANNERS
from ncgrasp.experiments.campaign.station_adapter import prepare_campaign
from ncgrasp.experiments.errors import UsageError, check_output_dir, check_output_file
from ncgrasp.experiments.paper.table2 import run_campaign
from ncgrasp.experiments.results_md import markdown_table, write_results
from ncgrasp.experiments.options import MAX_WORKERS, count_option, list_option, path_option, seed_option
from ncgrasp.models.fileio import write_json


def add_arguments(parser: argparse.ArgumentParser) -> None:
    list_option(parser, "--objects", item="object", default=list(DEFAULT_OBJECTS))
    list_option(parser, "--planners", item="planner", default=list(PLANNERS))
    count_option(parser, "--trials", low=1, high=1000, default=2, help="trials per cell (default: 2)")
    seed_option(parser, "--seed", default=0)
    count_option(parser, "--workers", low=1, high=MAX_WORKERS, nargs="+", default=[1, 2],
                        help="worker counts to compare (default: 1 2)")
    parser.add_argument("--timeout", type=float, default=900.0)
    parser.add_argument("--trial-fn", default=DEFAULT_TRIAL_FN)
    parser.add_argument("--record", default=None, metavar="SPEC",
                        help="record replays in every run (e.g. first:all) and add an unrecorded run "
                             "at the first worker count for the overhead")
    path_option(parser, "--json", role="output", node="file", holds="json", default=None,
                help="also write the numbers here")
    path_option(parser, "--out", role="output", node="dir", holds="reports", default="results/bench-campaign",
                metavar="DIR",
                        help="output directory: bench-campaign.md (default results/bench-campaign)")


def _replay_stats(out: Path, rows) -> dict:
    files = list((out / "replays").rglob("*.html")) if (out / "replays").exists() else []
    writes = [r["result"]["wall"]["record"] for r in rows
              if isinstance(r.get("result"), dict) and "record" in (r["result"].get("wall") or {})]
    return {"replays_kept": len(files), "replay_mb": sum(f.stat().st_size for f in files) / 1e6,
            "recorded_trials": len(writes), "mean_replay_write_s": sum(writes) / len(writes) if writes else None}


def _record_spec(text: str | None):
    if text is None:
        return None

    try:
        return parse_record_spec(text)
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def run(args: argparse.Namespace) -> int:
    record, out = _checked_args(args)
    results = _run_campaigns(args, record)
    scaled = [r for r in results if r["record"] == (None if record is None else record.text())]
    _add_speedups(results, scaled)
    title = (f"{scaled[0]['trials']} trials ({len(args.objects)} objects x "
             f"{len(args.planners)} planners x {args.trials}), seed {args.seed}, trial fn {args.trial_fn}"
             + (f", recording {record.text()}" if record is not None else ""))
    legend = _print_results(title, results, scaled)
    overhead_line = ""
    if record is not None:
        overhead, overhead_line = _recording_overhead(off=results[0], on=results[1])
        print(overhead_line)
        results.append({"recording_overhead": overhead})
    if args.json is not None:
        write_json(args.json, results, durable=False)
    write_results(out, "bench-campaign", _markdown(title, results, legend, overhead_line))
    return 0


def _checked_args(args: argparse.Namespace):
    """(the --record spec or None, the output directory); nothing is created."""
    if sorted(set(args.workers)) != sorted(args.workers) or min(args.workers) < 1:
        raise UsageError("--workers must be distinct positive integers")
    record = _record_spec(args.record)
    out = check_output_dir(args.out)  # created when the results are written
    if args.json is not None:
        check_output_file(args.json, "--json")
    return record, out


def _run_campaigns(args: argparse.Namespace, record) -> list[dict]:
    """One campaign per worker count (recording with ``record``; first, without, when recording)."""
    plan = [(w, record) for w in args.workers]
    if record is not None:
        plan.insert(0, (args.workers[0], None))
    results = []
    keys = None
    with tempfile.TemporaryDirectory(prefix="bench-campaign-") as tmp:
        if args.trial_fn == DEFAULT_TRIAL_FN:  # build grasp databases before timing
            try:
                prepare_campaign(tuple(args.objects), tuple(args.planners), ())
            except RuntimeError as exc:
                raise UsageError(str(exc)) from None
        for w, rec in plan:
            run_out = Path(tmp) / f"w{w}{'-rec' if rec is not None else ''}"
            result, k = _one_campaign(args, w, rec, run_out, keys)
            keys = k if keys is None else keys
            results.append(result)
    return results


def _one_campaign(args: argparse.Namespace, w: int, rec, run_out: Path, first_keys):
    """(the timings of one campaign, its outcome keys); ``first_keys``: those of the first campaign."""
    cfg = CampaignConfig(objects=tuple(args.objects), planners=tuple(args.planners),
                         n_trials=args.trials, master_seed=args.seed,
                         out=run_out, workers=w, timeout_s=args.timeout,
                         trial_fn=args.trial_fn, record=rec)
    res = run_campaign(cfg, progress=False)
    wall = res.trials_wall_s  # executing the trials; reports written afterwards excluded
    n = len(res.rows)
    per_trial = [r["wall_time_s"] for r in res.rows if r.get("wall_time_s") is not None]
    cpu = [r["cpu_time_s"] for r in res.rows if r.get("cpu_time_s") is not None]
    k = {row_key(r)[:3] for r in res.rows}
    return {"workers": w, "record": None if rec is None else rec.text(),
            **(_replay_stats(run_out, res.rows) if rec is not None else {}),
            "trials": n, "wall_s": wall, "trials_per_min": 60 * n / wall,
            "mean_trial_wall_s": sum(per_trial) / max(1, len(per_trial)),
            "mean_trial_cpu_s": sum(cpu) / max(1, len(cpu)),
            "load_avg_1min_after": os.getloadavg()[0],
            "errors": sum(r["outcome"] == "error" for r in res.rows),
            "outcomes_identical_to_first": first_keys is None or k == first_keys}, k


def _add_speedups(results: list[dict], scaled: list[dict]) -> None:
    """Speed-up and efficiency of the runs with the benchmarked recording, against the first of them."""
    base = scaled[0]
    for r in results:
        r["speedup"] = r["trials_per_min"] / base["trials_per_min"] if r in scaled else None
        r["efficiency"] = r["speedup"] * base["workers"] / r["workers"] if r in scaled else None


def _print_results(title: str, results: list[dict], scaled: list[dict]) -> str:
    """Print the table of runs; return its legend."""
    print("bench-campaign: " + title)
    print(f"{'workers':>7} {'record':>7} {'wall s':>8} {'trials/min':>10} {'mean trial s':>12} {'cpu s':>6} "
          f"{'speed-up':>8} {'efficiency':>10} {'errors':>6} {'load':>5} same-outcomes")
    for r in results:
        eff = f"{r['speedup']:>8.2f} {r['efficiency']:>10.1%}" if r in scaled else f"{'–':>8} {'–':>10}"
        print(f"{r['workers']:>7} {'yes' if r['record'] else 'no':>7} {r['wall_s']:>8.1f} "
              f"{r['trials_per_min']:>10.2f} {r['mean_trial_wall_s']:>12.2f} {r['mean_trial_cpu_s']:>6.2f} {eff} "
              f"{r['errors']:>6} {r['load_avg_1min_after']:>5.2f} {r['outcomes_identical_to_first']}")
    legend = (f"machine: {os.cpu_count()} cores; 'load' = 1-min load average after each run (other "
              "processes on the machine compete for the cores); 'cpu s' = worker CPU time per trial")
    print(legend)
    return legend


def _recording_overhead(off: dict, on: dict) -> tuple[dict, str]:
    """The recording overhead (wall and CPU ratios) of run ``on`` over run ``off``, and its line."""
    overhead = {"wall_ratio": on["wall_s"] / off["wall_s"],
                "cpu_ratio": on["mean_trial_cpu_s"] / off["mean_trial_cpu_s"]}
    line = (f"recording overhead at {off['workers']} worker(s): wall x{overhead['wall_ratio']:.3f}, "
            f"worker CPU per trial x{overhead['cpu_ratio']:.3f}; {on['recorded_trials']} trials "
            f"recorded, mean replay write {on['mean_replay_write_s'] or 0:.2f} s, "
            f"{on['replays_kept']} replays kept ({on['replay_mb']:.1f} MB)")
    return overhead, line


def _markdown(title: str, results: list[dict], legend: str, overhead_line: str) -> str:
    runs = [r for r in results if "workers" in r]
    md = title[0].upper() + title[1:] + ".\n\n" + markdown_table(
        ["workers", "record", "wall s", "trials/min", "mean trial s", "cpu s", "speed-up", "efficiency", "errors",
         "load", "same outcomes"],
        [[r["workers"], "yes" if r["record"] else "no", f"{r['wall_s']:.1f}", f"{r['trials_per_min']:.2f}",
          f"{r['mean_trial_wall_s']:.2f}", f"{r['mean_trial_cpu_s']:.2f}",
          "–" if r["speedup"] is None else f"{r['speedup']:.2f}",
          "–" if r["efficiency"] is None else f"{r['efficiency']:.1%}", r["errors"],
          f"{r['load_avg_1min_after']:.2f}", r["outcomes_identical_to_first"]] for r in runs])
    md += "\n" + legend[0].upper() + legend[1:] + ".\n"
    if overhead_line:
        md += "\n" + overhead_line[0].upper() + overhead_line[1:] + ".\n"
    return md


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="bench_campaign", description=__doc__.splitlines()[0])
    add_arguments(parser)
    args = parser.parse_args(argv)
    try:
        return run(args)
    except UsageError as exc:
        print(f"bench_campaign: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
