"""Executing a planned pick on the trial rig.

:func:`plan_closing` makes the hand's closing command, :func:`set_pick_timeline`
the command timeline (approach with the hand pre-shaped, close, lift, turn the
base, transport, hold, open; phase times :class:`PickPhases`, simulated s) and
:func:`execute_pick` simulates it, sampling the hold with a
:class:`ncgrasp.station.trial.outcome.HoldMonitor`.
"""
from __future__ import annotations

import time

import numpy as np
from pydrake.math import RigidTransform

from ncgrasp.planning.motion.trajectory import JointTrajectory, concatenate, stationary
from ncgrasp.models.hand_names import HAND_JOINTS
from ncgrasp.station.closing.command import (ClosingCommand, approach_preshape, closing_command,
                                             run_closing)
from ncgrasp.station.timeline import HandStep, Timeline
from ncgrasp.station.trial.classify import rotation_angle
from ncgrasp.station.scenario import Scenario
from ncgrasp.station.trial.outcome import HoldMonitor
from ncgrasp.station.trial.phases import PickPhases
from ncgrasp.station.trial.result import TrialResult
from ncgrasp.station.trial.rig import TrialRig
from ncgrasp.station.trial.stepping import MONITOR_DT, advance

#: simulated seconds after opening before the final object position is read
POST_RELEASE_TIME = 0.8


def plan_closing(rig: TrialRig, scenario: Scenario, plan, drawn: dict, result: TrialResult,
                 X_WO: RigidTransform | None = None) -> ClosingCommand:
    """The hand's closing (:func:`ncgrasp.station.closing.command.closing_command`, the
    lab's too), starting when the approach ends, at the drawn finger torque limit.

    With the perceived object pose ``X_WO``, the guarded closing's record also gets the
    planned grasp's lift capacity there (``lift_capacity_N``:
    :func:`ncgrasp.station.closing.command.planned_lift_capacity`, gravity along -z of W)."""
    cand = plan.candidate
    t_close = result.phases["settled"] + plan.to_pregrasp.duration + plan.approach.duration
    lift = None
    if X_WO is not None:
        lift = (np.asarray(rig.info.com), X_WO.rotation().inverse().multiply(np.array([0.0, 0.0, 1.0])))
    closing = closing_command(cand.q_hand, t_close, scenario, rig.planner.hand_lower, rig.planner.hand_upper,
                              drawn["finger_torque_limit"], X_OH=cand.X_OH.GetAsMatrix4(), contacts=cand.contacts,
                              lift=lift)
    result.closing = closing.to_dict()
    return closing


def set_pick_timeline(rig: TrialRig, scenario: Scenario, plan, closing: ClosingCommand,
                       result: TrialResult) -> PickPhases:
    """The command timeline of the pick: approach with the hand pre-shaped, the
    closing (held for ``closing.duration``), lift, turn the base, transport, hold, open."""
    hs, tr = scenario.hand, scenario.trajectory
    planner = rig.planner
    cand = plan.candidate
    t_plan = result.phases["settled"]
    q_pre_hand = approach_preshape(cand.q_hand, scenario, planner.hand_lower, planner.hand_upper)
    post = tr.hold_time + hs.open_time + POST_RELEASE_TIME
    arm = concatenate([plan.to_pregrasp, plan.approach, stationary(plan.approach.q[-1], closing.duration),
                       plan.lift, stationary(plan.lift.q[-1], plan.base_turn.duration), plan.transport,
                       stationary(plan.transport.q[-1], post)]).shifted(t_plan)
    t_turn = closing.t_end + plan.lift.duration
    t_arrive = t_turn + plan.base_turn.duration + plan.transport.duration
    ph = PickPhases(t_plan, closing.t_start, closing.t_end, t_turn, t_arrive, t_arrive + tr.hold_time, arm.end_time)
    base_traj = base_trajectory(plan, ph, arm.end_time)
    result.phases.update({"close": ph.close, "closed": ph.closed, "lifted": ph.turn,
                          "turned": ph.turn + plan.base_turn.duration, "arrive": ph.arrive, "open": ph.open,
                          "end": ph.end})
    timeline = Timeline(arm=arm.to_piecewise_polynomial(), arm_hold=arm.q[-1], base_q=rig.base_q(scenario),
                        hand=[HandStep(0.0, np.zeros(len(HAND_JOINTS))), HandStep(t_plan, q_pre_hand),
                              *closing.steps, HandStep(ph.open, q_pre_hand)],
                        torque_limit=closing.torque_limit, base=base_traj.to_piecewise_polynomial())
    rig.command.set_timeline(rig.command.GetMyContextFromRoot(rig.context), timeline)
    return ph


def base_trajectory(plan, ph: PickPhases, arm_end: float) -> JointTrajectory:
    """The mobile base (x, y, yaw): still until lifted, the planned yaw turn, then still."""
    b0, b1 = plan.base_q_start, plan.base_q_drop
    turn = plan.base_turn
    n = len(turn.times)
    zeros = np.zeros(n)
    return concatenate([
        stationary(b0, ph.turn - ph.plan),
        JointTrajectory(turn.times, np.column_stack([np.full(n, b0[0]), np.full(n, b0[1]), turn.q[:, 0]]),
                        np.column_stack([zeros, zeros, turn.v[:, 0]]),
                        np.column_stack([zeros, zeros, turn.a[:, 0]])),
        stationary(b1, max(arm_end - ph.turn - turn.duration, 0.1))]).shifted(ph.plan)


def execute_pick(rig: TrialRig, scenario: Scenario, plan, ph: PickPhases, closing: ClosingCommand,
             X_WO_true: RigidTransform, w_sim: float, result: TrialResult) -> HoldMonitor:
    """Simulate the pick: approach (recording how far it pushed the object), the
    closing (a guarded closing's end re-times the rest of the pick), the monitored
    hold from closed to open, the release."""
    pc = rig.plant.GetMyContextFromRoot(rig.context)
    t3 = time.perf_counter()
    advance(rig, scenario, ph.close)
    X_WO_close = rig.plant.EvalBodyPoseInWorld(pc, rig.obj_body)
    R_rel = X_WO_true.rotation().inverse().multiply(X_WO_close.rotation()).matrix()
    result.approach_shift = {
        "distance": float(np.linalg.norm(X_WO_close.translation() - X_WO_true.translation())),
        "angle_deg": float(np.degrees(rotation_angle(R_rel)))}
    t_closed = simulate_closing(rig, scenario, closing)
    if closing.guarded:  # the lift starts when the guarded closing is over
        ph = set_pick_timeline(rig, scenario, plan, closing.ended_at(t_closed), result)
    monitor = HoldMonitor(rig, ph)
    monitor.torque_limit = closing.torque_limit
    monitor(rig.context.get_time())
    advance(rig, scenario, ph.open, monitor)
    advance(rig, scenario, ph.end)
    result.sim_time = rig.context.get_time()
    result.wall["simulate"] = w_sim + time.perf_counter() - t3
    return monitor


def simulate_closing(rig: TrialRig, scenario: Scenario, closing: ClosingCommand) -> float:
    """Simulate the closing (:func:`ncgrasp.station.closing.command.run_closing`).
    -> the simulation time (s) at which it is over."""
    status = rig.station.GetOutputPort("hand_closing_status")
    station_ctx = rig.station.GetMyContextFromRoot(rig.context)
    return run_closing(closing, lambda t: advance(rig, scenario, t), rig.context.get_time,
                       lambda: status.Eval(station_ctx)[1] > 0.5, MONITOR_DT)
