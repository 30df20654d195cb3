"""``ncgrasp sweep``: the Table II campaign at several values of one or two scenario keys.

    ncgrasp sweep --vary hand.finger_torque_limit=0.3,0.6,0.9,1.2 --trials 50 --out results/sweep-grip
    ncgrasp sweep --vary hand.finger_torque_limit=0.3,0.6,0.9 --vary object.friction=0.4,0.7,1.0 \\
        --objects duck --trials 50 --out results/sweep-duck-2d

Every point is an ordinary ``ncgrasp table2`` campaign (same options: ``--objects``,
``--planners``, ``--trials``, ``--seed``, ``--workers``, ``--executor dask --scheduler``,
``--set``, ``--resume``, ...) in ``OUT/<key>=<value>[,<key2>=<value2>]/``; a drawn key is
pinned (low = high = value), a key with a coupled key moves it as the coupling table
says (:data:`ncgrasp.experiments.campaign.sweep_grid.COUPLING_RULES`), stated at the
start and in the report.  Engine: :mod:`ncgrasp.experiments.campaign.sweep`; report
``OUT/sweep.md``, ``OUT/sweep.html`` and PNG plots:
:mod:`ncgrasp.experiments.campaign.sweep_report`.
"""
from __future__ import annotations

import argparse
from pathlib import Path

from ncgrasp.experiments.campaign.sweep import SweepConfig, prepare_sweep, run_sweep
from ncgrasp.experiments.paper import table2


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--vary", action="append", default=[], metavar="KEY=V1,V2,...",
                        help="a scenario key and its values (once: a 1-D sweep, twice: a 2-D grid); a drawn key "
                             "(range) is pinned at each value, a coupled key moves with it")
    table2.add_arguments(parser)  # every table2 option, meaning the same for each point's campaign
    parser.set_defaults(out=Path("results/sweep"))


def run(args: argparse.Namespace) -> int:
    cfg = SweepConfig(table2.campaign_config(args), tuple(args.vary))
    prepared = prepare_sweep(cfg)  # every refusal before anything is created or printed
    plan = prepared[0]
    print(f"sweep: {len(plan.points)} point(s): " + "; ".join(p.name for p in plan.points))
    for c in plan.couplings:
        print(f"sweep: coupled: {c.statement()}")
    if not plan.couplings:
        print("sweep: coupled: none (no varied key has a coupled key)")
    res = run_sweep(cfg, progress=not args.no_progress, prepared=prepared)
    n = sum(len(r.rows) for r in res.runs if r is not None)
    new = sum(r.new_rows for r in res.runs if r is not None)
    names = ", ".join(str(res.outputs[k]) for k in ("sweep.md", "sweep.html") if k in res.outputs)
    print(f"sweep: {len(plan.points)} points, {n} trials ({new} run) in {res.wall_time_s:.1f} s -> {names}")
    return 0
