"""What touches what: the hand's contact forces by partner, from the plant's contact results.

A tactile sensor cannot tell the object from the bin floor (issue 23), so the trial reads
the plant's own contact results (point pairs and hydroelastic surfaces) and splits, for
each hand body, the contact force into the part from the object and the part from
anything else (bin, floor, tray, another hand body).  The hand's bodies come from its
model instance; the flanges are named by the caller (``models.hand_names.FLANGES``), and
every other hand body (palm, base links) is lumped into the *palm*.  Nothing here knows
how many fingers or joints the hand has.

:class:`HandContacts` reads one state; :func:`summarize` turns the samples of a trial
(end of closing through the lift) into its record (``TrialResult.contacts``).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydrake.multibody.tree import BodyIndex

__all__ = ["FINGER_ON_BIN_N", "ContactSample", "HandContacts", "summarize"]

#: N, a flange counts as pressing on something other than the object above this force
#: (the issue's goal threshold: a finger on the bin or floor at the end of closing)
FINGER_ON_BIN_N = 2.0


@dataclass(frozen=True)
class ContactSample:
    """The hand's contact forces at one instant (N, magnitudes of net forces).

    Attributes
    ----------
    object_N : (F,) float — per flange, the object's net force on it
    other_N : (F,) float — per flange, the sum over other partner bodies of each one's net force
    palm_object_N, palm_other_N : float — the same for the non-flange hand bodies together
    partners : tuple of str — model instance names of the non-object partners in contact
    hand_on_object_W : (3,) float — the hand's net contact force on the object, world frame W
    support_on_object_W : (3,) float — every other body's net contact force on the object (bin,
        floor, tray), W; gravity is not included
    """

    object_N: np.ndarray
    other_N: np.ndarray
    palm_object_N: float
    palm_other_N: float
    partners: tuple
    hand_on_object_W: np.ndarray = field(default_factory=lambda: np.zeros(3))
    support_on_object_W: np.ndarray = field(default_factory=lambda: np.zeros(3))


class HandContacts:
    """The contact forces on the hand's bodies, by partner (module docstring).

    Parameters
    ----------
    plant : MultibodyPlant (finalized)
    scene_graph : SceneGraph (maps hydroelastic geometries to bodies)
    hand : ModelInstanceIndex of the hand
    object_body : Body — the grasped object
    flange_names : sequence of F str — the hand's flange bodies, in the record's order
    """

    def __init__(self, plant, scene_graph, hand, object_body, flange_names):
        self._plant = plant
        self._inspector = scene_graph.model_inspector()
        self.flange_names = tuple(flange_names)
        F = len(self.flange_names)
        flange_index = {int(plant.GetBodyByName(n, hand).index()): k for k, n in enumerate(self.flange_names)}
        self._slot = {int(b): flange_index.get(int(b), F) for b in plant.GetBodyIndices(hand)}
        self._object = int(object_body.index())

    def _pairs(self, plant_context):
        """(body A index, body B index, force on B, W) of every contact."""
        plant = self._plant
        results = plant.get_contact_results_output_port().Eval(plant_context)
        for k in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(k)
            yield int(info.bodyA_index()), int(info.bodyB_index()), np.asarray(info.contact_force())
        for k in range(results.num_hydroelastic_contacts()):
            info = results.hydroelastic_contact_info(k)
            s = info.contact_surface()
            a = plant.GetBodyFromFrameId(self._inspector.GetFrameId(s.id_M())).index()
            b = plant.GetBodyFromFrameId(self._inspector.GetFrameId(s.id_N())).index()
            yield int(a), int(b), -np.asarray(info.F_Ac_W().translational())

    def sample(self, plant_context) -> ContactSample:
        """The forces in the context's state."""
        F = len(self.flange_names)
        net: dict[tuple[int, int], np.ndarray] = {}          # (hand slot, partner body) -> force on the hand
        on_object = {True: np.zeros(3), False: np.zeros(3)}  # from the hand?, -> net force on the object
        for a, b, f_B in self._pairs(plant_context):
            for body, partner, f in ((b, a, f_B), (a, b, -f_B)):   # f: the force on ``body``
                slot = self._slot.get(body)
                if slot is not None:
                    net[(slot, partner)] = net.get((slot, partner), 0.0) + f
                elif body == self._object:
                    on_object[partner in self._slot] += f
        obj, other = np.zeros(F + 1), np.zeros(F + 1)
        partners = set()
        for (slot, partner), f in net.items():
            if partner == self._object:
                obj[slot] += float(np.linalg.norm(f))
            else:
                other[slot] += float(np.linalg.norm(f))
                body = self._plant.get_body(BodyIndex(partner))
                partners.add(self._plant.GetModelInstanceName(body.model_instance()))
        return ContactSample(obj[:F], other[:F], float(obj[F]), float(other[F]), tuple(sorted(partners)),
                             on_object[True], on_object[False])


def summarize(flange_names, times, samples, t_lifted: float, weight_N: float | None = None) -> dict:
    """The trial's contact record from samples (ascending ``times``, s) starting at the end of
    closing: the forces at the end of closing, the extremes through the lift (samples up to
    ``t_lifted``) and whether a finger pressed on something else than the object with more
    than :data:`FINGER_ON_BIN_N` at the end of closing.

    With the object's weight ``weight_N`` (N, > 0), ``hand_lift_share_at_closed`` is the
    upward (+z of W) component of the hand's net force on the object at the end of closing
    over the weight: 1 when the hand alone carries the object, 0 when the bin's floor carries
    all of it, negative when the fingers press the object into the floor. A grasp whose share
    is below 1 must take over the rest of the weight when the lift takes the floor away."""
    if not samples:
        raise ValueError("summarize needs at least one sample")
    s0 = samples[0]
    lift = [s for t, s in zip(times, samples) if t <= t_lifted + 1e-9] or [s0]
    obj = np.array([s.object_N for s in lift])
    other = np.array([s.other_N for s in lift])
    return {
        "flanges": list(flange_names),
        "at_closed": {"object_N": s0.object_N.tolist(), "other_N": s0.other_N.tolist(),
                      "palm_object_N": s0.palm_object_N, "palm_other_N": s0.palm_other_N,
                      "partners": list(s0.partners),
                      "hand_on_object_W": np.asarray(s0.hand_on_object_W, dtype=float).tolist(),
                      "support_on_object_W": np.asarray(s0.support_on_object_W, dtype=float).tolist()},
        "lift": {"samples": len(lift), "object_N_max": obj.max(axis=0).tolist(),
                 "object_N_at_lifted": lift[-1].object_N.tolist(),
                 "object_total_N_min": float(obj.sum(axis=1).min()),
                 "other_N_max": other.max(axis=0).tolist(),
                 "palm_object_N_max": max(s.palm_object_N for s in lift),
                 "palm_other_N_max": max(s.palm_other_N for s in lift),
                 "partners": sorted({p for s in lift for p in s.partners})},
        "finger_on_bin_N": FINGER_ON_BIN_N,
        "finger_on_bin_at_closed": bool(np.any(s0.other_N > FINGER_ON_BIN_N)),
        "hand_lift_share_at_closed": (float(s0.hand_on_object_W[2]) / weight_N
                                      if weight_N is not None and weight_N > 0 else None),
    }
