"""``ncgrasp bench-profile``: where a trial's (or a hold-test grasp's) CPU goes, ranked.

Runs one full trial (``--trial``) or one hold-test grasp's full protocol
(``--hold``) with light exclusive timers (``time.process_time``, so the load of
other processes does not enter; two clock reads per call, unlike cProfile,
which inflates every Python call) on the station's parts:

- ``drake stepping``: Drake's own ``Simulator.AdvanceTo`` (plant, SAP, geometry,
  the contact results the sensor reads), without the Python systems it calls back;
- ``tactile sensor``, ``closing driver``, ``command source`` (the timeline and
  the settle damper), ``push`` (the hold lab's load): each Python system's own
  time, without what it reads from another part;
- ``planning (IK, trajectories)``, ``perception (render, cloud, ICP)``,
  ``squeeze LP`` (the closing's grasp-force optimisation); within planning, the
  ``retrieval check`` (every grasp's executability) and the ``IK solves`` (each
  SNOPT solve with its verification, and the distance queries that decide whether a
  solve is repaired with the distance constraint) are their own parts;
- ``other python``: the rest of the trial (draws, resets, monitors, checks).

``--trial`` also splits Drake's stepping by the trial's phases (simulated s, CPU s and CPU per
simulated s of each: drop and settle, approach, closing, lift, base turn, transport, hold,
release). ``--step-split K`` then runs the trial again, saving its context every
:data:`SNAPSHOT_DT` simulated s, replays up to K saved states per phase and splits one step of each into the
contact-surface query (SceneGraph's hydroelastic surfaces and fallback points, timed alone on the
saved state) and the rest of Drake's step (the plant and the contact solver); the Python
systems are not in either. ``--cprofile N`` also prints cProfile's N functions of largest own
time (a second run).

    ncgrasp bench-profile --trial --object duck --planner nc --seed 2
    ncgrasp bench-profile --trial --object duck --planner random --seed 2 --step-split 3
    ncgrasp bench-profile --hold --object duck --planner nc --grasp-index 0
"""
from __future__ import annotations

import argparse
import cProfile
import importlib
import os
import pstats
import time

from ncgrasp.experiments.errors import UsageError
from ncgrasp.experiments.options import count_option, seed_option
from ncgrasp.station.scenario import ScenarioError, load_scenario

#: part -> (module, class or None, attribute names) timed as that part; the
#: order matters only for readability (every wrapper subtracts its callees)
PARTS = (
    ("drake stepping", "pydrake.systems.analysis", "Simulator", ("AdvanceTo",)),
    ("drake stepping", "ncgrasp.station.sensors", "TactileSensor", ("_calc_forces",)),
    ("tactile sensor", "ncgrasp.station.sensors", None, ("flange_forces", "reference_flange_forces")),
    ("tactile sensor", "ncgrasp.station.sensors", "TactileSensor", ("_calc_normal", "_calc_tangential")),
    ("closing driver", "ncgrasp.station.closing.driver", "GuardedHandDriver",
     ("_update", "_update_logic", "_calc_torque", "_calc_status")),
    ("command source", "ncgrasp.station.timeline", "CommandSource",
     ("_lifter", "_ur5", "_base", "_hand", "_closing", "_limit", "_damping")),
    ("command source", "ncgrasp.station.timeline", "SettleDamper", ("_calc",)),
    ("push", "ncgrasp.station.hold.push", "ObjectPush", ("_calc",)),
    ("planning (IK, trajectories)", "ncgrasp.station.trial.run", None, ("_plan_pick",)),
    ("retrieval check", "ncgrasp.station.retrieval.executable", "ExecutableCheck", ("check",)),
    ("IK solves", "ncgrasp.planning.motion.ik", "ArmIk", ("_solve_once", "min_distance")),
    ("perception (render, cloud, ICP)", "ncgrasp.station.trial.run", None, ("_perceive",)),
    ("squeeze LP", "ncgrasp.station.closing.command", None, ("planned_squeeze",)),
)


class ExclusiveTimers:
    """Per part, CPU seconds spent in its wrapped functions minus their wrapped callees."""

    def __init__(self):
        self.seconds: dict[str, float] = {}
        self.calls: dict[str, int] = {}
        #: one (simulated start s, simulated end s, exclusive CPU s) per Simulator.AdvanceTo call
        self.advances: list[tuple[float, float, float]] = []
        #: when not None: (simulated s, a clone of the simulator's context) after an AdvanceTo call,
        #: at most one per ``snapshot_dt`` simulated s (for :func:`step_split`)
        self.snapshots: list | None = None
        self.snapshot_dt = SNAPSHOT_DT
        self._stack: list[float] = []   # per open call: CPU of its wrapped callees

    def wrap(self, part: str, fn, advance: bool = False):
        def timed(*args, **kwargs):
            self._stack.append(0.0)
            t_sim = args[0].get_context().get_time() if advance else 0.0
            t0 = time.process_time()
            try:
                return fn(*args, **kwargs)
            finally:
                dt = time.process_time() - t0
                inner = self._stack.pop()
                self.seconds[part] = self.seconds.get(part, 0.0) + dt - inner
                self.calls[part] = self.calls.get(part, 0) + 1
                if advance:
                    self.advances.append((t_sim, args[0].get_context().get_time(), dt - inner))
                    self._snapshot(args[0].get_context())
                if self._stack:
                    self._stack[-1] += dt
        return timed

    def _snapshot(self, context) -> None:
        if self.snapshots is None:
            return
        t = context.get_time()
        if not self.snapshots or t - self.snapshots[-1][0] >= self.snapshot_dt - 1e-9:
            self.snapshots.append((t, context.Clone()))

    def install(self) -> None:
        """Wrap every :data:`PARTS` entry (before the systems are built: they keep bound methods)."""
        for part, module, cls, names in PARTS:
            owner = importlib.import_module(module)
            owner = getattr(owner, cls) if cls else owner
            for name in names:
                setattr(owner, name, self.wrap(part, getattr(owner, name), advance=name == "AdvanceTo"))


#: a trial's phases in timeline order: (label, the ``TrialResult.phases`` key it starts at, or
#: None for t = 0)
TRIAL_PHASES = (("drop, settle, look", None), ("to pregrasp, approach", "settled"), ("closing", "close"),
                ("lift", "closed"), ("base turn", "lifted"), ("transport", "turned"), ("hold", "arrive"),
                ("open, release", "open"))


#: s, simulated time between the saved states of ``--step-split``
SNAPSHOT_DT = 0.25


def phase_of(t: float, phases: dict) -> str:
    """The :data:`TRIAL_PHASES` label of simulated time ``t`` (s) given a trial's phase start
    times ``phases`` (the last phase that has started; the first one before any)."""
    starts = [(label, 0.0 if key is None else phases.get(key)) for label, key in TRIAL_PHASES]
    started = [(label, t0) for label, t0 in starts if t0 is not None and t0 <= t + 1e-9]
    return max(started, key=lambda s: s[1])[0] if started else TRIAL_PHASES[0][0]


def pick_snapshots(snapshots, phases: dict, per_phase: int) -> list[tuple[str, float, object]]:
    """Up to ``per_phase`` of ``snapshots`` [(t, context)] per trial phase, spread evenly over
    each phase's saved states -> [(label, t, context)] in time order."""
    by_phase: dict[str, list] = {}
    for t, ctx in snapshots:
        by_phase.setdefault(phase_of(t, phases), []).append((t, ctx))
    out = []
    for label, items in by_phase.items():
        k = min(per_phase, len(items))
        idx = sorted({int(round(i * (len(items) - 1) / max(k - 1, 1))) for i in range(k)}) if k > 1 else [0]
        out += [(label, items[i][0], items[i][1]) for i in idx]
    return sorted(out, key=lambda r: r[1])


def step_split(rig, timers: ExclusiveTimers, picks, steps: int = 25, queries: int = 10,
               warmup: int = 5) -> list[dict]:
    """Replay each saved state of ``picks`` [(label, t, context)] in ``rig``'s simulator: Drake's
    own CPU per step over ``steps`` steps after ``warmup`` untimed ones (the Python systems' time
    excluded by ``timers``) and the CPU of one contact-surface query on the state reached then
    (mean of ``queries`` after one untimed) -> one dict per state (phase, t, surfaces, faces,
    points, step_ms, query_ms)."""
    from pydrake.geometry import HydroelasticContactRepresentation  # noqa: heavy

    sim, sg = rig.simulator, rig.scene_graph
    dt = rig.plant.time_step()
    rows = []
    for label, t, ctx in picks:
        sim.get_mutable_context().SetTimeStateAndParametersFrom(ctx)
        sim.Initialize()
        sim.AdvanceTo(t + warmup * dt)
        query = sg.get_query_output_port().Eval(sg.GetMyContextFromRoot(rig.context))
        surfaces, points = query.ComputeContactSurfacesWithFallback(HydroelasticContactRepresentation.kPolygon)
        c0 = time.process_time()
        for _ in range(queries):
            query.ComputeContactSurfacesWithFallback(HydroelasticContactRepresentation.kPolygon)
        query_s = (time.process_time() - c0) / queries
        n0 = len(timers.advances)
        sim.AdvanceTo(t + (warmup + steps) * dt)
        own = sum(c for *_, c in timers.advances[n0:])
        rows.append({"phase": label, "t": t, "surfaces": len(surfaces), "faces": sum(s.num_faces() for s in surfaces),
                     "points": len(points), "step_ms": 1e3 * own / steps, "query_ms": 1e3 * query_s})
    return rows


def stepping_by_phase(advances, phases: dict) -> list[tuple[str, float, float]]:
    """Drake's stepping per trial phase: ``advances`` [(sim start, sim end, CPU s)] of the
    AdvanceTo calls, ``phases`` a trial's phase start times (s) -> [(label, simulated s, CPU s)]
    in timeline order; a call is counted in the phase it starts in (calls are 20-100 ms)."""
    starts = [(label, 0.0 if key is None else phases.get(key)) for label, key in TRIAL_PHASES]
    starts = [(label, t) for label, t in starts if t is not None]
    out = {label: [0.0, 0.0] for label, _ in starts}
    for t0, t1, cpu in advances:
        label = phase_of(t0, phases)
        out[label][0] += t1 - t0
        out[label][1] += cpu
    return [(label, *out[label]) for label, _ in starts]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    mode = parser.add_mutually_exclusive_group(required=True)
    mode.add_argument("--trial", action="store_true", help="profile one full trial")
    mode.add_argument("--hold", action="store_true", help="profile one hold-test grasp's protocol")
    parser.add_argument("--object", default="duck")
    parser.add_argument("--planner", default="nc", choices=("nc", "random"))
    seed_option(parser, "--seed", default=2, help="trial seed (--trial; default 2)")
    count_option(parser, "--grasp-index", low=0, high=1, default=0,
                 help="--hold: which of the lab's selected grasps (top 1 + 1 random; default 0)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    count_option(parser, "--step-split", low=0, high=20, default=0, metavar="K",
                 help="--trial: also replay up to K saved states per phase and split a step into the "
                      "contact-surface query and the rest of Drake's step (default 0: off)")
    count_option(parser, "--cprofile", low=0, high=1000, default=0, metavar="N",
                        help="also print cProfile's N functions of largest own time (a second run)")


def run(args: argparse.Namespace) -> int:
    if args.step_split and not args.trial:
        raise UsageError("--step-split needs --trial")
    timers = ExclusiveTimers()
    timers.install()
    work, label = _trial_work(args) if args.trial else _hold_work(args)
    t0 = time.process_time()
    work()
    total = time.process_time() - t0
    shares = dict(timers.seconds)
    shares["other python"] = total - sum(shares.values())
    print(f"{label}: CPU {total:.2f} s (load average {os.getloadavg()[0]:.1f})")
    print(f"{'part':<34} {'CPU s':>7} {'share':>6} {'calls':>7}")
    for name, sec in sorted(shares.items(), key=lambda kv: -kv[1]):
        print(f"{name:<34} {sec:7.2f} {100 * sec / max(total, 1e-9):5.1f}% {timers.calls.get(name, ''):>7}")
    if args.trial and work.result is not None:
        rows = stepping_by_phase(timers.advances, work.result.phases)
        step_cpu = sum(r[2] for r in rows)
        print(f"\n{'drake stepping by phase':<34} {'sim s':>7} {'CPU s':>7} {'share':>6} {'CPU/sim':>8}")
        for label, sim, cpu in rows:
            print(f"{label:<34} {sim:7.2f} {cpu:7.2f} {100 * cpu / max(step_cpu, 1e-9):5.1f}% "
                  f"{cpu / sim if sim > 0 else float('nan'):8.2f}")
    if args.step_split:
        _print_step_split(args, timers)
    if args.cprofile:
        profiler = cProfile.Profile(time.process_time)
        work2, _ = _trial_work(args) if args.trial else _hold_work(args)
        profiler.runcall(work2)
        pstats.Stats(profiler).sort_stats("tottime").print_stats(args.cprofile)
    return 0


def _print_step_split(args, timers: ExclusiveTimers) -> None:
    """``--step-split``: a second run of the trial that saves its states (cloning the context is
    costly, so the profile above runs without it), then :func:`step_split` on them."""
    from ncgrasp.station.trial.rig import get_rig  # noqa: heavy

    work, _ = _trial_work(args)
    timers.snapshots = []
    work()
    picks = pick_snapshots(timers.snapshots, work.result.phases, args.step_split)
    timers.snapshots = None
    rows = step_split(get_rig(_scenario(args)), timers, picks)
    print(f"\n{'one step, replayed (CPU ms)':<24} {'t s':>6} {'surfaces':>8} {'faces':>6} {'points':>6} "
          f"{'step':>7} {'query':>7} {'query share':>11}")
    for r in rows:
        print(f"{r['phase']:<24} {r['t']:6.2f} {r['surfaces']:8d} {r['faces']:6d} {r['points']:6d} "
              f"{r['step_ms']:7.2f} {r['query_ms']:7.2f} {100 * r['query_ms'] / max(r['step_ms'], 1e-9):10.0f}%")


def _trial_work(args):
    from ncgrasp.station.trial import run_trial  # noqa: the station is heavy; imported once chosen
    from ncgrasp.station.trial.rig import get_rig

    scenario = _scenario(args)
    get_rig(scenario)  # the campaign worker's cached rig: built outside the profile
    holder = {}

    def work():
        holder["result"] = work.result = run_trial(scenario, args.seed)
    work.result = None

    def label():
        r = holder.get("result")
        return f"trial {args.object}/{args.planner} seed {args.seed}: {r.outcome.value}, sim {r.sim_time:.2f} s"

    return work, _Lazy(label)


def _hold_work(args):
    from ncgrasp.experiments.labs.cells import cell_database  # noqa: heavy, imported once chosen
    from ncgrasp.experiments.labs.hold_test import get_lab
    from ncgrasp.station.hold.protocol import measure_grasp
    from ncgrasp.station.hold.setup import select_grasps

    scenario = _scenario(args)
    db = cell_database(scenario)
    picks = list(select_grasps(db, scenario, 1, 0))
    if not 0 <= args.grasp_index < len(picks):
        raise UsageError(f"--grasp-index must be in [0, {len(picks)})")
    rec = picks[args.grasp_index][2]
    lab = get_lab(scenario)

    def work():
        measure_grasp(lab, rec)
    work.result = None

    return work, f"hold-test grasp {args.object}/{args.planner} id {int(rec.id)}"


class _Lazy:
    """A label computed when printed (after the work ran)."""

    def __init__(self, fn):
        self._fn = fn

    def __format__(self, spec):
        return format(self._fn(), spec)


def _scenario(args):
    try:
        return load_scenario(None, [f"object_name={args.object}", f"planner={args.planner}", *args.overrides])
    except ScenarioError as exc:
        raise UsageError(str(exc)) from None
