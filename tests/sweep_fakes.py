"""Cheap deterministic trial functions for the sweep engine's tests (``ncgrasp sweep``),
through the campaign's trial-function seam, like ``campaign_fakes``.

:func:`grip_trial` reads the grip budget and the friction a sweep point pins
(the spec's ``--set``-style overrides) and lets the NC planner's success
probability rise with the torque limit while the random planner's stays flat,
so that NC − random changes sign inside the swept range; one uniform draw per
(object, index) seed decides both planners' trials (common random numbers).
Its result is station-shaped (phases, time of loss) so the failure mix has
phases to classify, and it echoes the scenario values it saw.
"""
from __future__ import annotations

import os
import signal
import time

import numpy as np

from campaign_fakes import FLANGES, PHASES

DEFAULT_LIMIT, DEFAULT_SQUEEZE, DEFAULT_FRICTION = 0.3, 0.25, 0.6


def pinned_values(overrides) -> dict[str, float]:
    """The torque limit, squeeze torque and friction the overrides set (defaults otherwise)."""
    vals = {"hand.finger_torque_limit.low": DEFAULT_LIMIT, "hand.guarded.squeeze_torque": DEFAULT_SQUEEZE,
            "object.friction.low": DEFAULT_FRICTION}
    for item in overrides:
        key, _, value = item.partition("=")
        if key in vals:
            vals[key] = float(value)
    return {"limit": vals["hand.finger_torque_limit.low"], "squeeze": vals["hand.guarded.squeeze_torque"],
            "friction": vals["object.friction.low"]}


def p_success(planner: str, limit: float, friction: float) -> float:
    """NC: 0.2 at 0.3 N m rising to 0.8 at 1.2 N m (+ a friction bonus); random: 0.5 flat."""
    if planner == "nc":
        return float(np.clip(0.2 + 0.6 * (limit - 0.3) / 0.9 + 0.2 * (friction - 0.6), 0.0, 1.0))
    return 0.5


def _maybe_kill_campaign() -> None:
    """With ``NCGRASP_FAKE_KILL_AFTER=K`` and ``NCGRASP_FAKE_COUNTER=FILE``: the K-th trial (over all
    workers, counted in FILE) SIGKILLs the campaign process that started this worker."""
    k, counter = os.environ.get("NCGRASP_FAKE_KILL_AFTER"), os.environ.get("NCGRASP_FAKE_COUNTER")
    if not k or not counter:
        return
    fd = os.open(counter, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        os.write(fd, b"x")
    finally:
        os.close(fd)
    if os.path.getsize(counter) >= int(k):
        os.kill(os.getppid(), signal.SIGKILL)
        time.sleep(5.0)  # the campaign is gone; this trial's row is never logged


def grip_trial(spec, record=None):
    """A trial whose outcome depends on the seed and on the pinned grip budget and friction."""
    _maybe_kill_campaign()
    vals = pinned_values(spec.overrides)
    rng = np.random.default_rng(spec.seed)
    u, v, q = rng.random(), rng.random(), rng.random(4)
    phys = np.random.default_rng([spec.seed, 7])
    result = {"seed": spec.seed, "seen": vals, "phases": dict(PHASES), "time_of_loss": None, "slip": None}
    if u < p_success(spec.planner, vals["limit"], vals["friction"]):
        outcome = "success" if v < 0.7 else "success_sliding"
    elif v < 0.15:
        outcome = "fail_motion_planning"
    else:
        outcome = "fail_sliding"
        # lost at lift (before "lifted" = 7.0 s) or in transport (before "arrive" = 10.0 s)
        result["time_of_loss"] = float(phys.uniform(5.6, 6.9) if v < 0.6 else phys.uniform(7.1, 9.9))
    if outcome != "fail_motion_planning":
        normal = phys.uniform(0.0, 3.0, len(FLANGES))
        result["tactile"] = {"flanges": list(FLANGES), "normal_at_closed": normal.tolist()}
    result["outcome"] = outcome
    metrics = None if outcome == "fail_motion_planning" else {
        "standard_fc": float(q[0]), "nc_fc": float(q[1]) + (0.3 if outcome.startswith("success") else 0.0),
        "standard_vgws": float(q[2]), "nc_vgws": float(q[3])}
    time.sleep(float(os.environ.get("NCGRASP_FAKE_SLEEP", "0.0")))
    return {"outcome": outcome, "grasp_metrics": metrics, "result": result}
