"""A trial's random draws and the reset of the rig to them.

:func:`draw_parameters` derives every random quantity of a trial (drop pose,
friction, mass scale, finger torque limit, perception noise, and the seeds of the
IK and depth-noise streams) from independent child streams of the trial seed;
:func:`reset_rig` puts the rig's context at t = 0 with the robot parked, the object
(with the drawn mass and friction) above the bin at the drawn pose, and the
settling command timeline.
"""
from __future__ import annotations

import math

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from scipy.spatial.transform import Rotation

from ncgrasp.models.hand_names import HAND_JOINTS
from ncgrasp.station.timeline import HandStep, Timeline
from ncgrasp.station.trial.physics import set_object_physics
from ncgrasp.station.scenario import Scenario
from ncgrasp.station.trial.rig import TrialRig


def draw_parameters(scenario: Scenario, seed: int, rig: TrialRig) -> dict:
    """All random draws of a trial, from independent child streams of ``seed``."""
    ss = np.random.SeedSequence(int(seed))
    s_drop, s_phys, s_perc, s_ik, s_depth = ss.spawn(5)  # spawn keys 0..3 as before: same streams
    r_drop = np.random.default_rng(s_drop)
    r_phys = np.random.default_rng(s_phys)
    r_perc = np.random.default_rng(s_perc)
    o = scenario.object
    if o.drop_orientation == "uniform":
        quat_xyzw = Rotation.random(random_state=r_drop).as_quat()
    else:
        quat_xyzw = Rotation.from_euler("z", r_drop.uniform(-math.pi, math.pi)).as_quat()
    xy = r_drop.uniform(-o.drop_xy_halfwidth, o.drop_xy_halfwidth, 2)
    friction = o.friction.sample(r_phys)
    mass_scale = o.mass_scale.sample(r_phys)
    torque = scenario.hand.finger_torque_limit.sample(r_phys)
    p_noise = r_perc.normal(0.0, scenario.perception.position_noise_std, 3)
    axis = r_perc.normal(size=3)
    axis /= np.linalg.norm(axis)
    angle = math.radians(r_perc.normal(0.0, scenario.perception.rotation_noise_std_deg))
    return {"drop_xy": xy.tolist(), "drop_quat_wxyz": [quat_xyzw[3], *quat_xyzw[:3]],
            "friction": friction, "mass_scale": mass_scale, "mass": mass_scale * rig.info.mass,
            "finger_torque_limit": torque, "perception_position_error": p_noise.tolist(),
            "perception_rotation_axis": axis.tolist(), "perception_rotation_error_deg": math.degrees(angle),
            "_ik_seed": s_ik, "_depth_noise_seed": s_depth}


def reset_rig(rig: TrialRig, scenario: Scenario, drawn: dict) -> None:
    """The rig's context at t = 0: robot parked, the object with the drawn mass and friction
    above the bin at the drawn pose (lowest corner ``object.drop_height`` above the bin
    origin), the settling timeline (in ``rgbd`` mode the arm moves to the look pose)."""
    ctx = rig.context
    ctx.SetTimeStateAndParametersFrom(rig.default_context)
    plant = rig.plant
    pc = plant.GetMyContextFromRoot(ctx)
    # robot parked
    plant.SetPositions(pc, rig.base, rig.base_q(scenario))
    park = rig.park(scenario)
    plant.SetPositions(pc, rig.lifter, park[:1])
    plant.SetPositions(pc, rig.ur5, park[1:])
    # object: mass, friction, drop pose
    # Discrete (SAP-family) contact uses the dynamic coefficient: the drawn value is the
    # object-finger dynamic friction; the object's own static coefficient is set equal.
    set_object_physics(plant, rig.scene_graph, ctx, rig.obj_body, rig.obj_geoms, drawn["mass"],
                       drawn["friction"], rig.finger_friction[1])
    w, x, y, z = drawn["drop_quat_wxyz"]
    R = RotationMatrix(np.array(Rotation.from_quat([x, y, z, w]).as_matrix()))
    lo, hi = np.array(rig.info.bounds[0]), np.array(rig.info.bounds[1])
    corners = np.array([[a, b, c] for a in (lo[0], hi[0]) for b in (lo[1], hi[1]) for c in (lo[2], hi[2])])
    lowest = float(np.min((R.matrix() @ corners.T)[2]))
    X_WB = rig.frame_pose(ctx, "bin_origin")
    p = X_WB.multiply(np.array([drawn["drop_xy"][0], drawn["drop_xy"][1], 0.0]))
    p[2] += scenario.object.drop_height - lowest
    plant.SetFreeBodyPose(pc, rig.obj_body, RigidTransform(R, p))
    arm, hold = None, park
    if scenario.perception.mode == "rgbd":  # the arm moves to the look pose while the object settles
        look = rig.look_plan(scenario)
        if look is not None:  # (without one the arm stays parked and the trial is fail_perception)
            arm, hold = look.trajectory.to_piecewise_polynomial(), look.q_look
    timeline = Timeline(arm=arm, arm_hold=hold, base_q=rig.base_q(scenario),
                        hand=[HandStep(0.0, np.zeros(len(HAND_JOINTS)))],
                        torque_limit=drawn["finger_torque_limit"],
                        settle_damping=scenario.object.settle_damping,
                        settle_until=scenario.object.settle_max_time)
    rig.command.set_timeline(rig.command.GetMyContextFromRoot(ctx), timeline)
