"""The look pose: where the arm holds the hand camera to see the bin.

:func:`look_camera_pose` puts the camera frame C (Drake convention, +z =
optical axis) ``look.height`` above the look point on the bin floor, looking
straight down, image right along +x of the bin (its long side in the wide
field of view). :func:`plan_look` solves the station's collision-aware IK for
the palm pose that puts the camera there (``X_WP = X_WC X_PC^-1``, the hand's
fingers straight as during the settle phase) and a ruckig segment from the
parked arm; both are the task planner's own (:class:`ncgrasp.station.task.PickPlanner`).
The IK's random restarts come from a fixed seed: the look pose is a property
of the station, the same in every trial.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform

from ncgrasp.planning.motion.trajectory import TrajectoryError, ruckig_segment
from ncgrasp.station.perception.config import LookPose

#: seed of the look pose IK's random restarts (a constant: the pose belongs to the station)
LOOK_IK_SEED = 0
#: s, spacing of the collision checks along the look trajectory
CHECK_STRIDE = 0.05


class LookError(RuntimeError):
    """No collision-free look pose or trajectory."""


@dataclass(frozen=True)
class LookPlan:
    """A reachable look pose and the trajectory to it.

    Attributes
    ----------
    q_look : (7,) float
        Lifter + arm positions at the look pose.
    trajectory : JointTrajectory
        From the parked arm to ``q_look`` (starts at t = 0).
    X_WC : (4, 4) float
        The camera pose the IK reached.
    """

    q_look: np.ndarray
    trajectory: object
    X_WC: np.ndarray


def look_camera_pose(X_WB: np.ndarray, look: LookPose) -> np.ndarray:
    """(4, 4) X_WC of the look pose, given the bin frame X_WB (4, 4)."""
    c, s = np.cos(np.radians(look.yaw_deg)), np.sin(np.radians(look.yaw_deg))
    R_yaw = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    R_BC = R_yaw @ np.diag([1.0, -1.0, -1.0])  # x_C = x_B turned by yaw, z_C = -z_B (down)
    X_BC = np.eye(4)
    X_BC[:3, :3] = R_BC
    X_BC[:3, 3] = [look.offset_x, look.offset_y, look.height]
    return np.asarray(X_WB) @ X_BC


def plan_look(plant, planner, q_park: np.ndarray, X_WB: np.ndarray, X_PC: np.ndarray, look: LookPose,
              sample_dt: float, object_body) -> LookPlan:
    """IK + ruckig from the parked arm ``q_park`` (7,) to the look pose (raises :class:`LookError`).

    Parameters
    ----------
    plant : MultibodyPlant
        The station's plant.
    planner : ncgrasp.station.task.PickPlanner
        The rig's planner (its IK, limits and planning context).
    q_park : (7,) float
    X_WB : (4, 4) float
        Bin frame.
    X_PC : (4, 4) float
        Camera frame in the palm frame (the hand's ``camera`` frame).
    look : LookPose
    sample_dt : float
        s, trajectory sampling.
    object_body : Body
        The object; planned as lying at the bin's floor centre (where it drops).
    """
    X_WC = look_camera_pose(X_WB, look)
    X_WP = RigidTransform(X_WC @ np.linalg.inv(X_PC))
    ctx = planner.context
    hand_q = plant.GetPositions(ctx, plant.GetModelInstanceByName("dora_hand")).copy()
    X_WO_before = plant.GetFreeBodyPose(ctx, object_body)
    plant.SetPositions(ctx, plant.GetModelInstanceByName("dora_hand"), np.zeros_like(hand_q))
    plant.SetFreeBodyPose(ctx, object_body, RigidTransform(np.asarray(X_WB)))
    try:
        res = planner.ik.solve(ctx, X_WP, np.asarray(q_park, dtype=float), np.random.default_rng(LOOK_IK_SEED))
        if not res.ok:
            raise LookError(f"no IK solution for the look pose ({res.status.value})")
        try:
            traj = ruckig_segment(np.asarray(q_park, dtype=float), res.q_active, planner.limits, sample_dt)
        except TrajectoryError as exc:
            raise LookError(f"no trajectory to the look pose: {exc}") from None
        step = max(1, int(round(CHECK_STRIDE / sample_dt)))
        for i in list(range(0, len(traj.times), step)) + [len(traj.times) - 1]:
            if planner.ik.min_distance(ctx, traj.q[i]) < 0.0:
                raise LookError(f"the look trajectory collides at t = {traj.times[i]:.2f} s")
        X_reached = planner.ik.fk(ctx, res.q_active).GetAsMatrix4() @ X_PC
    finally:
        plant.SetPositions(ctx, plant.GetModelInstanceByName("dora_hand"), hand_q)
        plant.SetFreeBodyPose(ctx, object_body, X_WO_before)
    return LookPlan(res.q_active.copy(), traj, X_reached)
