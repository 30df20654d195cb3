"""The pick's trajectory assembly and its collision checks, on the planner's context.

For one candidate whose IK configurations the planner (:class:`ncgrasp.station.task.PickPlanner`)
has solved, :func:`build_trajectories` makes the ruckig trajectories (start -> pregrasp,
the Cartesian approach line, the lift, the base's yaw turn, the transport) and
:func:`check_trajectories` collision-checks every one on its samples (the object follows
the hand after the grasp); both raise :class:`ncgrasp.station.pick_candidates.Rejected`
naming the first step that fails. :func:`line` IK-samples a straight palm motion.
Every function takes the ``planner`` (a :class:`ncgrasp.station.task.PickPlanner`) and works
in its planning context (``planner.context``) through its state setters and clearance
queries; the planner imports this module, not the other way round.
"""
from __future__ import annotations

from typing import Optional

import numpy as np
from pydrake.math import RigidTransform

from ncgrasp.planning.motion.trajectory import JointTrajectory, TrajectoryError, path_segment, ruckig_segment
from ncgrasp.station.pick_candidates import CandidatePoses, GraspCandidate, Rejected


def line(planner, q_from, X_from: RigidTransform, X_to: RigidTransform, q_hand, X_WO, X_HO, rng):
    """IK samples of the straight palm motion X_from -> X_to (same orientation)."""
    n = planner.scenario.trajectory.cartesian_steps
    qs = [np.asarray(q_from, dtype=float)]
    for s in np.linspace(0.0, 1.0, n)[1:]:
        p = (1 - s) * X_from.translation() + s * X_to.translation()
        planner.set_state(qs[-1], q_hand, X_WO)
        if X_HO is not None:  # object moves with the hand
            planner.set_object_pose(RigidTransform(X_from.rotation(), p).multiply(X_HO))
        res = planner.ik.solve(planner.context, RigidTransform(X_to.rotation(), p), qs[-1], rng, collision=False)
        if not res.ok:
            planner.last_line_failure = "ik"
            return None
        if np.max(np.abs(res.q_active - qs[-1])) > 0.5:
            planner.last_line_failure = "jump"
            return None
        qs.append(res.q_active)
    return np.array(qs)


def build_trajectories(planner, q_start, q_pre, q_drop, base_q0, base_drop, lift_by_lifter, X_WO,
                        cand: GraspCandidate, g: CandidatePoses, rng) -> tuple:
    """ruckig trajectories: start -> pregrasp (joint space), pregrasp -> grasp (a
    straight Cartesian line, IK-sampled), grasp -> lift (by the lifter, or an
    IK-sampled line), the base's yaw turn, lift -> drop (joint space).
    -> (to_pregrasp, approach, lift, base_turn, transport)."""
    t = planner.scenario.trajectory
    try:
        base_turn = ruckig_segment(base_q0[2:3], base_drop[2:3], planner.base_limits, t.sample_dt)
        to_pre = ruckig_segment(q_start, q_pre, planner.limits, t.sample_dt)
        q_line = line(planner, q_pre, g.X_pre, g.X_WH, g.q_pre_hand, X_WO, None, rng)
        if q_line is None:
            raise Rejected(f"approach_line_{planner.last_line_failure}")
        appr = path_segment(q_line, planner.limits, t.sample_dt)
        if lift_by_lifter:
            q_top = appr.q[-1].copy()
            q_top[0] += t.lift_height
            lift = ruckig_segment(appr.q[-1], q_top, planner.limits, t.sample_dt)
        else:
            q_up = line(planner, appr.q[-1], g.X_WH, g.X_lift, cand.q_hand, X_WO, g.X_HO, rng)
            if q_up is None:
                raise Rejected(f"lift_line_{planner.last_line_failure}")
            lift = path_segment(q_up, planner.limits, t.sample_dt)
        transport = ruckig_segment(lift.q[-1], q_drop, planner.limits, t.sample_dt)
    except TrajectoryError:
        raise Rejected("trajectory") from None
    return to_pre, appr, lift, base_turn, transport


def check_trajectories(planner, segments, X_WO, cand: GraspCandidate, g: CandidatePoses, base_q0,
                        base_drop) -> None:
    """Every trajectory collision-checked on its samples (the object follows the hand
    after the grasp); raises :class:`Rejected` naming the first one that collides."""
    to_pre, appr, lift, base_turn, transport = segments
    if not trajectory_clear(planner, to_pre, g.q_pre_hand, None, X_WO):
        raise Rejected("collision_to_pregrasp")
    if not trajectory_clear(planner, appr, g.q_pre_hand, None, X_WO):
        raise Rejected("collision_approach")
    if not trajectory_clear(planner, lift, cand.q_hand, g.X_HO, X_WO, object_bin_min=-0.003):
        raise Rejected("collision_lift")
    if not base_turn_clear(planner, base_turn, lift.q[-1], cand.q_hand, g.X_HO, base_q0):
        raise Rejected("collision_base_turn")
    planner.set_base(base_drop)
    clear = trajectory_clear(planner, transport, cand.q_hand, g.X_HO, X_WO, object_bin_min=0.0)
    planner.set_base(base_q0)
    if not clear:
        raise Rejected("collision_transport")


def trajectory_clear(planner, traj: JointTrajectory, q_hand, X_HO: Optional[RigidTransform],
                      X_WO: RigidTransform, stride_s: float = 0.05,
                      object_bin_min: Optional[float] = None) -> bool:
    """Every ~stride_s sample keeps clearance >= 0 (object in hand when X_HO is given;
    then also object-bin clearance >= ``object_bin_min`` when given)."""
    step = max(1, int(round(stride_s / max(traj.times[1] - traj.times[0], 1e-9))))
    idx = list(range(0, len(traj.times), step)) + [len(traj.times) - 1]
    for i in idx:
        planner.set_state(traj.q[i], q_hand, X_WO)
        if X_HO is not None:
            planner.carry_object(X_HO)
        if planner.clearance() < 0.0 or not planner.finger_floor_ok():
            return False
        if object_bin_min is not None and planner.object_bin_clearance() < object_bin_min:
            return False
    return True


def base_turn_clear(planner, turn: JointTrajectory, q_arm, q_hand, X_HO, base_q0,
                    stride_s: float = 0.05) -> bool:
    """Clearance along the base's yaw turn, arm held at ``q_arm``, object in hand."""
    step = max(1, int(round(stride_s / max(turn.times[1] - turn.times[0], 1e-9))))
    ok = True
    for i in list(range(0, len(turn.times), step)) + [len(turn.times) - 1]:
        b = base_q0.copy()
        b[2] = turn.q[i, 0]
        planner.set_base(b)
        planner.set_state(q_arm, q_hand, None)
        planner.carry_object(X_HO)
        if planner.clearance() < 0.0 or planner.object_bin_clearance() < 0.0:
            ok = False
            break
    planner.set_base(base_q0)
    return ok
