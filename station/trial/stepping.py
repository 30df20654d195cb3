"""Simulating a trial rig forward: :func:`advance` steps the simulator to a time in
chunks and checks the state after each (non-finite state, runaway object speed,
solver failure raise :class:`Diverged`), calling an optional monitor per chunk.
"""
from __future__ import annotations

import math

import numpy as np

from ncgrasp.station.scenario import Scenario
from ncgrasp.station.trial.rig import TrialRig

#: simulated seconds between two monitor samples (slip, tactile, divergence)
MONITOR_DT = 0.02
#: simulated seconds between two divergence checks outside the monitored window
CHECK_DT = 0.1


class Diverged(RuntimeError):
    """The simulation itself failed (NaN, runaway speed, solver failure)."""


def check_state(rig: TrialRig, scenario: Scenario) -> None:
    """Raise :class:`Diverged` for a non-finite plant state or an object faster than
    ``thresholds.max_speed`` (m/s, translational)."""
    pc = rig.plant.GetMyContextFromRoot(rig.context)
    x = rig.plant.GetPositionsAndVelocities(pc)
    if not np.all(np.isfinite(x)):
        raise Diverged(f"non-finite state at t={rig.context.get_time():.3f}")
    v = rig.plant.GetVelocities(pc, rig.plant.GetModelInstanceByName(rig.info.model_name))
    if np.linalg.norm(v[3:]) > scenario.thresholds.max_speed:
        raise Diverged(f"object speed {np.linalg.norm(v[3:]):.1f} m/s at t={rig.context.get_time():.3f}")


def advance(rig: TrialRig, scenario: Scenario, t_end: float, monitor=None) -> None:
    """Simulate to ``t_end`` in chunks, checking for divergence after each chunk
    (``MONITOR_DT`` while monitoring the slip window, ``CHECK_DT`` otherwise)."""
    sim = rig.simulator
    chunk = MONITOR_DT if monitor is not None else CHECK_DT
    t_start = rig.context.get_time()
    if t_end <= t_start + 1e-12:
        return
    n = max(1, int(math.ceil((t_end - t_start) / chunk - 1e-9)))
    for i in range(1, n + 1):
        t = t_end if i == n else t_start + i * (t_end - t_start) / n
        try:
            sim.AdvanceTo(t)
        except RuntimeError as exc:
            raise Diverged(f"simulator failed at t={rig.context.get_time():.3f}: {exc}".splitlines()[0]) from None
        check_state(rig, scenario)
        if monitor is not None:
            monitor(rig.context.get_time())
