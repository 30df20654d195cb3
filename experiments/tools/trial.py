"""``ncgrasp trial``: run one bin-picking trial in the Drake station, print its result as JSON.

Examples
--------
ncgrasp trial --object bottle --planner nc --seed 3
ncgrasp trial --object box --planner random --seed 0 --set object.drop_orientation=upright
ncgrasp trial --object duck --planner nc --seed 1 --record duck.html
ncgrasp trial --object duck --planner nc --seed 1 --meshcat      # serve on localhost until Ctrl-C

The seed defaults to the scenario's ``seed``. ``--record`` writes a standalone
Meshcat HTML replay (written to a temporary file, then renamed). Meshcat
listens on localhost only.

Before anything is simulated, the scenario (every key in its plausible range,
docs/reliability.md), the grasp database and the ``--record`` path are
checked: a bad one is one line on stderr and exit status 2.  A trial whose
simulation itself breaks prints its JSON with ``"outcome": "error"``, the
reason on stderr, and exits with status 1.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from pydrake.geometry import Meshcat, MeshcatParams

from ncgrasp.experiments.errors import UsageError
from ncgrasp.experiments.options import count_option, path_option, seed_option
from ncgrasp.planning.grasp.database import DatabaseError
from ncgrasp.planning.grasp.mesh_checks import MeshError
from ncgrasp.station import trial as station_trial
from ncgrasp.station.replay import write_replay
from ncgrasp.station.scenario import ScenarioError, load_scenario


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--object", help="object name (duck, bottle, doralogo, box, cylinder)")
    parser.add_argument("--planner", choices=["nc", "random"], help="whose grasp database to use")
    seed_option(parser, "--seed", help="trial seed (default: the scenario's seed)")
    path_option(parser, "--scenario", role="input", node="file", holds="scenario",
                help="a scenario YAML file (partial; merged over the defaults)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override a scenario value, e.g. --set plant.time_step=0.003 (repeatable)")
    parser.add_argument("--meshcat", action="store_true", help="visualize in Meshcat (localhost) and keep serving")
    path_option(parser, "--record", role="output", node="file", holds="html", metavar="OUT.html",
                help="write a standalone Meshcat HTML replay of the trial")
    count_option(parser, "--indent", low=0, high=16, default=1, help="JSON indentation (default 1)")


#: scenario keys an explicit option sets (``--set`` must not: it would silently win)
_OPTION_KEYS = {"object_name": "--object", "planner": "--planner", "seed": "--seed"}


def _scenario(args):
    for item in args.overrides:
        key = item.partition("=")[0].strip()
        if key in _OPTION_KEYS:
            raise UsageError(f"--set {key}=...: use {_OPTION_KEYS[key]} (as table2 does)")
    overrides = []
    if args.object:
        overrides.append(f"object_name={args.object}")
    if args.planner:
        overrides.append(f"planner={args.planner}")
    overrides.extend(args.overrides)
    try:
        return load_scenario(args.scenario, overrides)
    except ScenarioError as exc:
        raise UsageError(str(exc)) from None


def _database(scenario, station_trial):
    """Load the trial's grasp database before simulating (a bad file is the user's input)."""
    try:
        return station_trial.load_database(scenario)
    except (DatabaseError, MeshError, ValueError) as exc:
        what = "grasp_db" if scenario.grasp_db is not None else "grasp database"
        raise UsageError(f"{what}: {exc}".splitlines()[0]) from None


def run(args: argparse.Namespace) -> int:
    scenario = _scenario(args)
    seed = scenario.seed if args.seed is None else args.seed
    record = args.record  # --record, --seed, --indent: checked while parsing

    _database(scenario, station_trial)

    meshcat = None
    rig = None
    if args.meshcat or record is not None:
        meshcat = Meshcat(MeshcatParams(host="localhost"))
        if args.meshcat:
            print(f"ncgrasp trial: Meshcat at {meshcat.web_url()}", file=sys.stderr)
        rig = station_trial.TrialRig(scenario, meshcat=meshcat)
    result = station_trial.run_trial(scenario, seed, rig=rig, record=meshcat is not None)
    print(json.dumps(result.to_dict(), indent=args.indent))
    if record is not None:
        write_recording(rig, meshcat, record)
        print(f"ncgrasp trial: wrote {record}", file=sys.stderr)
    status = 0
    if result.error_kind is not None:
        print(f"ncgrasp trial: trial error ({result.error_kind}): {result.diagnostics}", file=sys.stderr)
        status = 1
    if args.meshcat:
        print("ncgrasp trial: serving Meshcat; press Ctrl-C to stop", file=sys.stderr)
        try:
            while True:
                time.sleep(1.0)
        except KeyboardInterrupt:
            return status
    return status


def write_recording(rig, meshcat, path: Path) -> None:
    """Publish the trial's recorded animation and write Meshcat's standalone HTML
    atomically, the camera framing the bin and the hand (ncgrasp.station.replay)."""
    assert rig.meshcat is meshcat
    write_replay(rig, path)
