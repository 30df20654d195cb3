"""The names of the Dora hand's joints and flange bodies, in the station's order.

The station (``ncgrasp.station``: diagram, drivers, sensors, task, trial, labs)
addresses the hand's nine joints and nine flange bodies by these names, always
in this order: finger-major, proximal flange first (``finger1_joint1``,
``finger1_joint2``, ..., ``finger3_joint3``). The names are the ones the
generator writes into the SDF (:func:`ncgrasp.models.dora_hand.joint_name`,
:func:`ncgrasp.models.dora_hand.flange_name`); this module only fixes the
station's hand: 3 fingers of 3 flanges.
"""
from __future__ import annotations

from ncgrasp.models.dora_hand import flange_name, joint_name

#: fingers of the station's hand
NUM_FINGERS = 3
#: flanges (= joints) per finger
NUM_FLANGES = 3
#: the hand's joint names (9), the order of every hand vector of the station (rad)
HAND_JOINTS = tuple(joint_name(i, j) for i in range(1, NUM_FINGERS + 1) for j in range(1, NUM_FLANGES + 1))
#: the hand's flange body names (9), the order of the tactile sensor's outputs
FLANGES = tuple(flange_name(i, j) for i in range(1, NUM_FINGERS + 1) for j in range(1, NUM_FLANGES + 1))
