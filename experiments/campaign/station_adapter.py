"""The campaign's default trial function: one Drake station trial.

``run_station_trial(spec)`` builds (once per worker process and cell) the
station scenario for the spec's object and planner —
``ncgrasp.station.scenario.load_scenario(None, ["object_name=...", "planner=...",
*spec.overrides])`` — and calls ``ncgrasp.station.trial.run_trial(scenario,
spec.seed)``.  Both planners get the identical scenario apart from
``planner`` (which selects the grasp database only) and, at the same index,
the identical seed.

The worker process is long-lived, so everything cached at module level here
or inside the station (scenarios, Drake diagrams, grasp databases) is reused
across the trials a worker runs.

``run_station_trial(spec, record=PATH)`` runs the same trial on a second
rig, built (once per worker and cell) with a Meshcat visualizer (its own
server on a free localhost port), and writes the replay to ``PATH``
(ncgrasp.station.replay); the time spent publishing and writing it is
``result["wall"]["record"]`` (s).
"""
from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any, Mapping, Sequence

from pydrake.geometry import Meshcat, MeshcatParams

from ncgrasp.experiments.campaign.specs import TrialSpec
from ncgrasp.station.replay import write_replay
from ncgrasp.station.scenario import load_scenario
from ncgrasp.station.trial import run_trial
from ncgrasp.station.trial.database_loading import load_database
from ncgrasp.station.trial.rig import TrialRig, rig_key as _rig_key

_SCENARIOS: dict[tuple[str, str, tuple[str, ...]], Any] = {}
_RECORDING_RIGS: dict[str, Any] = {}


def scenario_for(object_name: str, planner: str, overrides: Sequence[str] = ()):
    """The (cached) :class:`ncgrasp.station.scenario.Scenario` of one cell."""
    key = (object_name, planner, tuple(overrides))
    if key not in _SCENARIOS:
        _SCENARIOS[key] = load_scenario(None, [f"object_name={object_name}", f"planner={planner}",
                                               *overrides])
    return _SCENARIOS[key]


def run_station_trial(spec: TrialSpec, record: str | None = None) -> dict[str, Any]:
    """Trial function (see :mod:`ncgrasp.experiments.campaign.rows`) running the station;
    with *record*, also writes the trial's Meshcat replay to that path."""
    scenario = scenario_for(spec.object_name, spec.planner, spec.overrides)
    if record is None:
        result = run_trial(scenario, spec.seed)
    else:
        rig = recording_rig(scenario)
        result = run_trial(scenario, spec.seed, rig=rig, record=True)
        wrote = _write_replay(rig, Path(record))
        if wrote is not None:
            result.wall["record"] = wrote
    d = result.to_dict()
    out = {"outcome": result.outcome, "result": d, "grasp_metrics": grasp_metrics_from_result(d)}
    if result.error_kind is not None:
        out["error"] = {"kind": result.error_kind, "message": result.diagnostics or ""}
    return out


def recording_rig(scenario):
    """The worker's (cached) rig with a Meshcat visualizer for this scenario."""
    key = _rig_key(scenario)
    rig = _RECORDING_RIGS.get(key)
    if rig is None:
        rig = TrialRig(scenario, meshcat=Meshcat(MeshcatParams(host="localhost", port=0)))
        _RECORDING_RIGS[key] = rig
    return rig


def _write_replay(rig, path: Path) -> float | None:
    """Write the replay; returns the seconds it took, or None if it failed.

    A failure (disk full, ...) is reported on the worker's stderr and does not
    touch the trial's result: a replay never changes a row; the campaign
    reports the chosen trials left without one.
    """
    t0 = time.perf_counter()
    try:
        write_replay(rig, path)
    except Exception as exc:  # noqa: BLE001 - the trial's row must not depend on its replay
        print(f"ncgrasp worker: warning: replay {path} not written: {type(exc).__name__}: {exc}",
              file=sys.stderr)
        return None
    return time.perf_counter() - t0


def grasp_metrics_from_result(result: Mapping[str, Any]) -> dict[str, float | None] | None:
    """Metrics of the executed grasp from ``TrialResult.to_dict()``.

    ``result["grasp_metrics"]`` is ``{"standard": q, "expanded": q}`` with
    ``q`` a ``ncgrasp.planning.metric.quality.QualityResult`` as a dict (ncgrasp.station.task); it
    is ``None`` when no grasp was executed (fail_motion_planning, error).
    """
    gm = result.get("grasp_metrics")
    if gm is None:
        return None
    std, nc = gm["standard"], gm["expanded"]
    return {"standard_fc": std["ferrari_canny_l1"], "nc_fc": nc["ferrari_canny_l1"],
            "standard_fc_linf": std["ferrari_canny_linf"], "nc_fc_linf": nc["ferrari_canny_linf"],
            "standard_vgws": std["gws_volume"], "nc_vgws": nc["gws_volume"]}


def prepare_campaign(objects: Sequence[str], planners: Sequence[str],
                     overrides: Sequence[str] = ()) -> dict[str, Any]:
    """Load (building on first use, into the user cache) every cell's grasp
    database once in the campaign's process, before the workers start, so
    that workers only read cached databases and never plan grasps
    concurrently.

    Returns
    -------
    dict
        ``"object/planner"`` -> its :class:`ncgrasp.planning.grasp.database.GraspDatabase`.

    Raises
    ------
    RuntimeError
        One line naming the cell, if a database cannot be loaded or built
        (the campaign refuses to start rather than log a cell of errors).
    """
    out = {}
    for obj in objects:
        for planner in planners:
            try:
                out[f"{obj}/{planner}"] = load_database(scenario_for(obj, planner, overrides))
            except Exception as exc:  # noqa: BLE001 - reported as one line by the caller
                raise RuntimeError(f"grasp database for {obj}/{planner}: {type(exc).__name__}: "
                                   f"{exc}".splitlines()[0]) from None
    return out
