"""A trial's outcome from the simulated state (the classification rules are
:mod:`ncgrasp.station.trial.classify`'s).

:class:`HoldMonitor` samples, from the end of closing to the release, the object's
pose in the palm frame H and the tactile and pinned-finger readings;
:func:`classify_pick` turns the samples and the object's final position into the
slip and tactile summaries and the outcome; :func:`finish_unplanned` records a trial
without a feasible plan; :func:`delivery_region` is the tray region (tray frame T)
that counts as delivered.
"""
from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform

from ncgrasp.models.hand_names import FLANGES
from ncgrasp.station.contact_record import summarize as summarize_contacts
from ncgrasp.station.trial.classify import DeliveryRegion, classify, slip_summary
from ncgrasp.station.pinned import PINNED_FACTOR
from ncgrasp.station.scenario import Scenario
from ncgrasp.station.trial.phases import PickPhases
from ncgrasp.station.trial.result import TrialResult
from ncgrasp.station.trial.rig import TrialRig


def finish_unplanned(rig: TrialRig, scenario: Scenario, delivery: DeliveryRegion, w_sim: float,
                      result: TrialResult) -> None:
    """No candidate had a feasible plan within the budget: ``fail_motion_planning`` (the
    retrieval record and ``rejections`` say which stage refused each grasp)."""
    result.outcome = classify(planned=False, diverged=False, slip=None, p_WO_final=None,
                              delivery=delivery, slip_distance=scenario.thresholds.slip_distance,
                              slip_angle_deg=scenario.thresholds.slip_angle_deg)
    result.sim_time = rig.context.get_time()
    result.wall["simulate"] = w_sim


class HoldMonitor:
    """Samples, between the end of closing and the release, the object's pose in the
    palm frame (``p`` (3,) m and ``R`` (3, 3), O in H), the flanges' tactile forces and the
    hand's contact forces by partner (object or anything else: ncgrasp.station.contact_record)."""

    def __init__(self, rig: TrialRig, ph: PickPhases):
        self._rig, self._ph = rig, ph
        self._pc = rig.plant.GetMyContextFromRoot(rig.context)
        self._tactile = rig.station.GetSubsystemByName("tactile")
        self._tac_ctx = self._tactile.GetMyContextFromRoot(rig.context)
        self.t, self.p, self.R, self.normal, self.tangential, self.pinned = [], [], [], [], [], []
        self.contacts = []
        self.torque_limit = 0.0

    def __call__(self, t: float) -> None:
        """One sample at simulated time ``t`` (s), kept only within [closed, open]."""
        if self._ph.closed - 1e-9 <= t <= self._ph.open + 1e-9:
            rig, pc = self._rig, self._pc
            X_WH = rig.palm.CalcPoseInWorld(pc)
            X_HO = X_WH.inverse().multiply(rig.plant.EvalBodyPoseInWorld(pc, rig.obj_body))
            self.t.append(t)
            self.p.append(X_HO.translation())
            self.R.append(X_HO.rotation().matrix())
            n, tg = self._tactile.forces(self._tac_ctx)
            self.normal.append(n)
            self.tangential.append(tg)
            self.pinned.append(rig.pinned.evaluate(pc, self.torque_limit))
            self.contacts.append(rig.contacts.sample(pc))

    @property
    def t_lifted(self) -> float:
        """s, when the lift ends (the base turn starts)."""
        return self._ph.turn


def classify_pick(rig: TrialRig, scenario: Scenario, monitor: HoldMonitor, delivery: DeliveryRegion,
              result: TrialResult) -> None:
    """Slip, tactile summary and the outcome, from the simulated state."""
    slip = slip_summary(np.array(monitor.t), np.array(monitor.p), np.array(monitor.R),
                        scenario.thresholds.loss_distance)
    p_final = rig.plant.EvalBodyPoseInWorld(rig.plant.GetMyContextFromRoot(rig.context), rig.obj_body).translation()
    result.slip = slip.to_dict()
    result.time_of_loss = slip.time_of_loss
    result.final_object_position = p_final.tolist()
    N = np.array(monitor.normal)
    T = np.array(monitor.tangential)
    result.tactile = {
        "flanges": list(FLANGES),
        "normal_at_closed": N[0].tolist(),
        "tangential_at_closed": T[0].tolist(),
        "max_normal": N.max(axis=0).tolist(),
        "mean_total_normal": float(N.sum(axis=1).mean()),
        "flanges_in_contact_at_closed": int(np.count_nonzero(N[0] > 0.05)),
        **pinned_summary(monitor.pinned),
    }
    weight = float(np.linalg.norm(rig.plant.gravity_field().gravity_vector())) * float(result.drawn["mass"])
    result.contacts = summarize_contacts(FLANGES, monitor.t, monitor.contacts, monitor.t_lifted, weight)
    result.outcome = classify(planned=True, diverged=False, slip=slip, p_WO_final=p_final, delivery=delivery,
                              slip_distance=scenario.thresholds.slip_distance,
                              slip_angle_deg=scenario.thresholds.slip_angle_deg)


def pinned_summary(pins: list) -> dict:
    """The trial's ``pinned`` diagnostic (:mod:`ncgrasp.station.pinned`) from the monitor
    samples (closed -> open): per finger the force and Jacobian-transpose bound at the end
    of closing, the largest force / bound ratio over the window, and the flag."""
    ratios = np.array([[f["ratio"] for f in sample] for sample in pins])
    worst = ratios.max(axis=0)
    return {"finger_force_at_closed": [f["force"] for f in pins[0]],
            "finger_bound_at_closed": [f["bound"] for f in pins[0]],
            "finger_bound_ratio_max": worst.tolist(),
            "pinned_factor": PINNED_FACTOR,
            "pinned": bool(np.any(worst > PINNED_FACTOR))}


def delivery_region(rig: TrialRig, scenario: Scenario, X_WT: RigidTransform) -> DeliveryRegion:
    """The tray region (tray frame T at ``X_WT``; half sizes and height in m, from
    ``thresholds``) a released object must rest in."""
    th = scenario.thresholds
    return DeliveryRegion(X_WT.GetAsMatrix4(), th.delivery_half_x, th.delivery_half_y, th.delivery_max_height)
