"""Drivers of the station's actuators.

- Arm (UR5) and lifter: plant-level PD (``JointActuator.set_controller_gains``,
  implicit in SAP, so stiff gains are stable) on the desired-state input port
  of their model instances, plus gravity compensation as feed-forward on the
  actuation port (:func:`gravity_compensation_matrix` with Drake's
  ``InverseDynamics`` in gravity-compensation mode).
- Hand (Dora Hand): :class:`HandDriver`, a PD law whose output is clipped at a
  per-joint torque limit that is an *input* (so every trial can draw its own
  finger torque limit from the scenario while reusing one diagram). The clip
  is the only thing that sets the grasp force once a finger touches the
  object: the closing target lies beyond contact.
"""
from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem


class HandDriver(LeafSystem):
    """Torque-limited PD on the hand joints.

    ``tau = clip(kp (q_d - q) + kd (v_d - v), -limit, limit)`` per joint.

    Parameters
    ----------
    num_joints : int
        Number of hand joints n (positions and velocities in the same order).
    kp : float
        N m/rad, proportional gain.
    kd : float
        N m s/rad, derivative gain.

    Ports
    -----
    inputs ``hand_state`` (2n: q then v), ``hand_desired_state`` (2n),
    ``torque_limit`` (n, N m, >= 0); output ``hand_torque`` (n, N m).
    """

    def __init__(self, num_joints: int, kp: float, kd: float):
        super().__init__()
        if num_joints < 1:
            raise ValueError("num_joints must be >= 1")
        if kp <= 0 or kd < 0:
            raise ValueError("kp must be > 0 and kd >= 0")
        self._n = int(num_joints)
        self._kp = float(kp)
        self._kd = float(kd)
        self.DeclareVectorInputPort("hand_state", 2 * self._n)
        self.DeclareVectorInputPort("hand_desired_state", 2 * self._n)
        self.DeclareVectorInputPort("torque_limit", self._n)
        self.DeclareVectorOutputPort("hand_torque", self._n, self._calc)

    def _calc(self, context, output: BasicVector):
        n = self._n
        x = self.get_input_port(0).Eval(context)
        xd = self.get_input_port(1).Eval(context)
        limit = np.maximum(self.get_input_port(2).Eval(context), 0.0)
        tau = self._kp * (xd[:n] - x[:n]) + self._kd * (xd[n:] - x[n:])
        output.SetFromVector(np.clip(tau, -limit, limit))


def actuator_selection(plant, model_instances) -> np.ndarray:
    """Matrix S (nu, nv) with ``u = S tau`` picking the generalized forces of the
    actuators of ``model_instances`` (others get zero).

    Parameters
    ----------
    plant : MultibodyPlant (finalized)
    model_instances : iterable of ModelInstanceIndex
    """
    wanted = {int(m) for m in model_instances}
    S = np.zeros((plant.num_actuators(), plant.num_velocities()))
    for i in range(plant.num_actuators()):
        actuator = plant.get_joint_actuator(_actuator_index(i))
        if int(actuator.model_instance()) not in wanted:
            continue
        joint = actuator.joint()
        if joint.num_velocities() != 1:
            raise ValueError(f"actuated joint {joint.name()} must have one dof")
        S[actuator.input_start(), joint.velocity_start()] = 1.0
    return S


def _actuator_index(i: int):
    from pydrake.multibody.tree import JointActuatorIndex

    return JointActuatorIndex(i)
