"""The trial-function seam and the results-log row.

A *trial function* is any importable callable, named by a path
``"package.module:function"``, with the contract

    fn(spec: TrialSpec) -> Mapping    # a TrialOutput

where the returned mapping has

``outcome`` : str, required
    one of :data:`OUTCOMES`;
``result`` : mapping, optional
    the full JSON-serializable trial result (``TrialResult.to_dict()``);
``grasp_metrics`` : mapping, optional
    metrics of the chosen grasp, keys in :data:`METRIC_KEYS`, values float or
    ``None`` (no grasp was chosen).
``error`` : mapping, optional (only with outcome ``error``)
    ``{"kind": k, "message": str}`` with ``k`` in :data:`TRIAL_ERROR_KINDS`:
    ``"diverged"`` when the simulation itself failed (reproducible for the
    seed), ``"exception"`` when the code or its inputs raised.

The campaign's default trial function is
:func:`ncgrasp.experiments.campaign.station_adapter.run_station_trial`, which runs
``ncgrasp.station.trial.run_trial``.  Engine tests use cheap deterministic trial
functions (``tests/campaign_fakes.py``) through the same seam: they check the
engine (isolation, resume, determinism), not the physics.

:func:`execute_trial` wraps one call: it never raises; an exception or an
invalid output becomes an ``error`` row carrying the traceback.
"""
from __future__ import annotations

import enum
import importlib
import json
import math
import os
import time
import traceback
from typing import Any, Callable, Mapping

from ncgrasp.experiments.campaign.specs import TrialSpec

#: The outcome taxonomy (DESIGN.md), in Table II's row order plus ``fail_perception``
#: (counted under "Fail (motion planning)" in the paper-shaped table) and ``error``.
OUTCOMES: tuple[str, ...] = ("success", "success_sliding", "fail_sliding",
                             "fail_motion_planning", "fail_perception", "error")

#: Metrics of the chosen grasp that the campaign relates to the outcome:
#: Ferrari–Canny epsilon (L1 and L-infinity) and V_GWS, standard and NC
#: (expanded cones).
METRIC_KEYS: tuple[str, ...] = ("standard_fc", "nc_fc", "standard_fc_linf", "nc_fc_linf",
                                "standard_vgws", "nc_vgws")

#: Error kinds of an ``error`` row produced by the engine (not by the trial).
ERROR_KINDS: tuple[str, ...] = ("exception", "invalid_output", "crash", "timeout", "lost")

#: Error kinds a trial function reports for its own ``error`` outcome.
TRIAL_ERROR_KINDS: tuple[str, ...] = ("diverged", "exception")

#: Fields every results-log row has (``check_row``).
ROW_FIELDS: tuple[str, ...] = ("trial_id", "object_name", "planner", "index", "seed", "master_seed",
                               "outcome")

TrialFunction = Callable[[TrialSpec], Mapping[str, Any]]


def resolve_trial_function(path: str) -> TrialFunction:
    """Import ``"package.module:function"`` and return the callable.

    Raises
    ------
    ValueError
        If *path* is not of the form ``module:attribute`` or the attribute is
        not callable.
    ImportError, AttributeError
        If the module or attribute does not exist.
    """
    module_name, sep, attr = path.partition(":")
    if not sep or not module_name or not attr:
        raise ValueError(f"trial function must be 'module:function', got {path!r}")
    module = importlib.import_module(module_name)
    fn = module
    for part in attr.split("."):
        fn = getattr(fn, part)
    if not callable(fn):
        raise ValueError(f"{path!r} is not callable")
    return fn


def base_row(spec: TrialSpec) -> dict[str, Any]:
    """The identifying fields every row starts with."""
    return {
        "trial_id": spec.trial_id,
        "object_name": spec.object_name,
        "planner": spec.planner,
        "index": spec.index,
        "seed": spec.seed,
        "master_seed": spec.master_seed,
    }


def error_row(spec: TrialSpec, kind: str, message: str, *, detail: str = "",
              wall_time_s: float | None = None) -> dict[str, Any]:
    """An ``error`` row produced by the engine (exception, crash, timeout...)."""
    if kind not in ERROR_KINDS:
        raise ValueError(f"unknown error kind {kind!r}")
    row = base_row(spec)
    row.update(outcome="error", result=None,
               grasp_metrics={k: None for k in METRIC_KEYS},
               engine_error={"kind": kind, "message": message, "detail": detail},
               trial_error=None, wall_time_s=wall_time_s, worker_pid=os.getpid())
    return row


def _trial_error(outcome: str, raw: Any) -> dict[str, str] | None:
    if raw is None:
        return None
    if outcome != "error":
        raise ValueError(f"'error' is only allowed with outcome 'error', not {outcome!r}")
    if not isinstance(raw, Mapping) or raw.get("kind") not in TRIAL_ERROR_KINDS:
        raise ValueError(f"'error' must be {{'kind': one of {TRIAL_ERROR_KINDS}, 'message': str}}")
    return {"kind": str(raw["kind"]), "message": str(raw.get("message", ""))}


def _metrics(raw: Any) -> dict[str, float | None]:
    if raw is None:
        return {k: None for k in METRIC_KEYS}
    if not isinstance(raw, Mapping):
        raise TypeError(f"grasp_metrics must be a mapping, got {type(raw).__name__}")
    unknown = set(raw) - set(METRIC_KEYS)
    if unknown:
        raise ValueError(f"unknown grasp metric keys {sorted(unknown)}")
    out: dict[str, float | None] = {}
    for k in METRIC_KEYS:
        v = raw.get(k)
        if v is None:
            out[k] = None
        else:
            f = float(v)
            out[k] = f if math.isfinite(f) else None
    return out


def row_from_output(spec: TrialSpec, output: Any, wall_time_s: float) -> dict[str, Any]:
    """Validate a trial function's output and build its row.

    Raises
    ------
    TypeError, ValueError
        If the output breaks the contract in this module's docstring.
    """
    if not isinstance(output, Mapping):
        raise TypeError(f"trial function returned {type(output).__name__}, expected a mapping")
    outcome = output.get("outcome")
    if isinstance(outcome, enum.Enum):  # ncgrasp.station.trial.classify.Outcome is a str enum
        outcome = outcome.value
    if outcome not in OUTCOMES:
        raise ValueError(f"invalid outcome {outcome!r}; expected one of {OUTCOMES}")
    result = output.get("result")
    if result is not None and not isinstance(result, Mapping):
        raise TypeError("'result' must be a mapping or None")
    row = base_row(spec)
    row.update(outcome=str(outcome), result=dict(result) if result is not None else None,
               grasp_metrics=_metrics(output.get("grasp_metrics")),
               engine_error=None, trial_error=_trial_error(str(outcome), output.get("error")),
               wall_time_s=wall_time_s, worker_pid=os.getpid())
    json.dumps(row)  # raises TypeError/ValueError if not JSON-serializable
    return row


def execute_trial(fn: TrialFunction, spec: TrialSpec, record: str | None = None) -> dict[str, Any]:
    """Run one trial; never raises (exceptions become ``error`` rows).

    With *record* (a file path) the trial function is called as
    ``fn(spec, record=record)`` and writes the trial's replay there
    (:mod:`ncgrasp.experiments.campaign.record`); the row is the same either way.
    """
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        output = fn(spec) if record is None else fn(spec, record=record)
    except Exception as exc:  # noqa: BLE001 - isolation is the point
        row = error_row(spec, "exception", f"{type(exc).__name__}: {exc}",
                        detail=traceback.format_exc(), wall_time_s=time.perf_counter() - t0)
    else:
        wall = time.perf_counter() - t0
        try:
            row = row_from_output(spec, output, wall)
        except (TypeError, ValueError) as exc:
            row = error_row(spec, "invalid_output", f"{type(exc).__name__}: {exc}",
                            detail=traceback.format_exc(), wall_time_s=wall)
    row["cpu_time_s"] = time.process_time() - c0  # this process's CPU time for the trial
    return row


def rerun_on_resume(row: Mapping[str, Any], retry_errors: bool = False) -> bool:
    """Whether ``--resume`` runs this logged trial again (docs/reliability.md, "Retry rule").

    An ``error`` row is re-run unless the trial itself reported a reproducible
    physics divergence (``trial_error.kind == "diverged"``): errors of the
    engine (exception, invalid output, crash, timeout, lost worker) and of the
    code or configuration (the trial raised) say nothing about the trial's
    physics, so they are run again.  With ``retry_errors`` every ``error`` row
    is re-run, divergences included.  Other outcomes are never re-run.
    """
    if row.get("outcome") != "error":
        return False
    if retry_errors:
        return True
    te = row.get("trial_error")
    diverged = row.get("engine_error") is None and isinstance(te, Mapping) and te.get("kind") == "diverged"
    return not diverged


def check_row(row: Any) -> str | None:
    """Why ``row`` is not a valid results-log row (``None`` if it is one)."""
    if not isinstance(row, Mapping):
        return "not a JSON object"
    missing = [k for k in ROW_FIELDS if k not in row]
    if missing:
        return f"missing field {missing[0]!r}"
    if not isinstance(row["trial_id"], str):
        return "trial_id is not a string"
    for k in ("index", "seed", "master_seed"):
        if isinstance(row[k], bool) or not isinstance(row[k], int):
            return f"{k} is not an integer"
    if row["outcome"] not in OUTCOMES:
        return f"unknown outcome {row['outcome']!r}"
    return None


def row_key(row: Mapping[str, Any]) -> tuple:
    """What must be identical between an interrupted-and-resumed campaign and an
    uninterrupted one: id, seed, outcome, metrics and the trial's result with
    wall-clock fields removed (worker pid and wall time differ legitimately)."""
    result = row.get("result")
    if isinstance(result, Mapping):
        result = {k: v for k, v in result.items() if "wall" not in k}
    return (row["trial_id"], row["seed"], row["outcome"],
            json.dumps(row.get("grasp_metrics"), sort_keys=True),
            json.dumps(result, sort_keys=True))
