"""Drivers of the station's actuators.

- Arm (UR5) and lifter: plant-level PD (``JointActuator.set_controller_gains``,
  implicit in SAP, so stiff gains are stable) on the desired-state input port
  of their model instances, plus gravity compensation as feed-forward on the
  actuation port (:func:`gravity_compensation_matrix` with Drake's
  ``InverseDynamics`` in gravity-compensation mode).
- Hand (Dora Hand): :class:`ncgrasp.station.closing.driver.GuardedHandDriver`, a PD
  law clipped at a per-joint torque limit that is an *input* (so every trial
  can draw its own finger torque limit while reusing one diagram), or the
  sensor-guarded closing (``hand.closing``).
"""
from __future__ import annotations

import numpy as np
from pydrake.multibody.tree import JointActuatorIndex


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
    return JointActuatorIndex(i)
