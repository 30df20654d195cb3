"""The hand's closing: ONE definition, used by a trial and by any lab that closes the hand.

A trial (:mod:`ncgrasp.station.trial`) and a lab with the hand alone close the
hand the same way: from the approach pre-shape (:func:`approach_preshape`),
the command source plays the steps of a :class:`ClosingCommand`
(:func:`closing_command`) into the hand driver (built by
:func:`ncgrasp.station.build.add_hand_drive` in every diagram), and
:func:`run_closing` simulates until the closing is over: when the trial lifts
and a lab starts loading the object. A new closing controller changes this
module (and, if it needs more sensors, the driver); every user picks it up.

Two closings (``scenario.hand.closing``):

- ``pd``: a torque-limited PD pulls every joint towards ``q_hand +
  close_overshoot`` (clipped to the joint limits) for a fixed ``close_time``;
  the torque limit, not the target, sets the grip force.
- ``guarded``: the sensor-guarded closing of
  :class:`ncgrasp.station.closing.driver.GuardedHandDriver` onto the planned
  angles, with the balanced squeeze torques of a grasp-force optimisation on
  the planned contacts (:func:`ncgrasp.station.closing.squeeze.balanced_squeeze`);
  it is over when the driver reports done (``hand_closing_status[1]``), at the
  latest after ``hand.guarded.timeout``.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Callable, Optional, Sequence

import numpy as np

from ncgrasp.models.hand_names import FINGER_JOINTS, HAND_JOINTS, HELD_MASK
from ncgrasp.station.closing.lift_capacity import lift_capacity
from ncgrasp.station.closing.squeeze import Squeeze, balanced_squeeze, hand_kinematics
from ncgrasp.station.pick_candidates import close_target, preshape
from ncgrasp.station.scenario import Scenario
from ncgrasp.station.timeline import HandStep

__all__ = ["ClosingCommand", "closing_command", "approach_preshape", "run_closing", "planned_squeeze",
           "planned_contacts", "planned_lift_capacity", "squeeze_friction"]

#: the hand's layout the squeeze is computed for (joints per finger, finger-major, as ``HAND_JOINTS``)
_FINGER_JOINTS = tuple(len(joints) for joints in FINGER_JOINTS)


@dataclass(frozen=True)
class ClosingCommand:
    """What the hand is told from the start of closing on.

    Attributes
    ----------
    steps : tuple of HandStep
        Hand targets (HAND_JOINTS order, rad); the first starts at ``t_start``. A
        guarded closing's step carries its squeeze torques (``HandStep.squeeze``).
    t_start : float
        s, simulation time at which the closing starts.
    duration : float
        s, how long the closing lasts: ``hand.close_time`` for the PD closing; for the
        guarded closing its timeout, an upper bound (:func:`run_closing` returns when
        the driver reports done; :meth:`ended_at` gives the command with the actual end).
    torque_limit : float
        N m, per finger joint.
    guarded : bool
        The sensor-guarded closing (else the PD closing).
    squeeze : Squeeze or None
        The guarded closing's balanced squeeze (None for the PD closing).
    lift_capacity_N : float or None
        N, the guarded closing's planned lift capacity (:func:`planned_lift_capacity`) when
        :func:`closing_command` was given the object's centre of mass and up direction.
    """

    steps: tuple
    t_start: float
    duration: float
    torque_limit: float
    guarded: bool = False
    squeeze: Optional[Squeeze] = None
    lift_capacity_N: Optional[float] = None

    @property
    def t_end(self) -> float:
        """s, simulation time at which the closing is over (``t_start + duration``)."""
        return self.t_start + self.duration

    def ended_at(self, t: float) -> "ClosingCommand":
        """The same closing, over at simulation time ``t`` (s)."""
        return dataclasses.replace(self, duration=float(t) - self.t_start)

    def to_dict(self) -> Optional[dict]:
        """The guarded closing's squeeze (status, torques N m, smallest planned normal
        force N, the friction coefficient it counts on, and the planned lift capacity N when
        computed); None for the PD closing."""
        if self.squeeze is None:
            return None
        s = self.squeeze
        out = {"status": s.status.value, "tau": s.tau.tolist(), "min_normal": float(s.min_normal),
               "friction_used": None if not np.isfinite(s.friction_used) else float(s.friction_used)}
        if self.lift_capacity_N is not None:
            out["lift_capacity_N"] = float(self.lift_capacity_N)
        return out


def approach_preshape(q_hand: np.ndarray, scenario: Scenario, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """(8,) rad: the hand's pre-shape while it approaches the grasp (the trial's and the lab's)."""
    return preshape(q_hand, scenario.hand.preshape_open, lower, upper)


def closing_command(q_hand: np.ndarray, t_close: float, scenario: Scenario, lower: np.ndarray,
                    upper: np.ndarray, torque_limit: float, X_OH: Optional[np.ndarray] = None,
                    contacts: Sequence = (), lift: Optional[tuple] = None) -> ClosingCommand:
    """The closing of a grasp whose planned joint angles are ``q_hand`` (8,) rad (``HAND_JOINTS``), starting
    at ``t_close`` (s), within joint limits ``lower``/``upper`` (8,) rad, at ``torque_limit`` N m.

    The guarded closing also needs the grasp's palm pose in the object ``X_OH`` (4, 4) and
    its planned contacts (``finger``, ``flange`` 0-based, ``p_OC``, ``n_O`` in O:
    ``ncgrasp.planning.grasp.database.ContactRecord``) for its squeeze. With ``lift =
    (p_Ocm, up_O)`` (the object's centre of mass and the direction opposite to gravity, (3,)
    each in O) it also gets the planned lift capacity (``lift_capacity_N``), from the same
    planned contacts.
    """
    hs = scenario.hand
    q_hand = np.asarray(q_hand, dtype=float)
    if hs.closing != "guarded":
        q_target = close_target(q_hand, hs.close_overshoot, lower, upper)
        return ClosingCommand(steps=(HandStep(t_close, q_target),), t_start=t_close, duration=hs.close_time,
                              torque_limit=float(torque_limit))
    if X_OH is None:
        raise ValueError("the guarded closing needs the grasp's X_OH and planned contacts")
    planned = planned_contacts(X_OH, q_hand, contacts)
    squeeze = _squeeze_of(planned, scenario)
    capacity = None if lift is None else _lift_capacity_of(planned, X_OH, *lift, scenario)
    return ClosingCommand(steps=(HandStep(t_close, q_hand.copy(), squeeze=squeeze.tau),), t_start=t_close,
                          duration=hs.guarded.timeout, torque_limit=float(torque_limit), guarded=True,
                          squeeze=squeeze, lift_capacity_N=capacity)


def planned_squeeze(X_OH: np.ndarray, q_hand: np.ndarray, contacts: Sequence, scenario: Scenario) -> Squeeze:
    """The balanced squeeze of a planned grasp: its contacts in the palm frame H with their
    finger Jacobians at ``q_hand``, joint torques within ``hand.guarded.squeeze_torque``,
    friction at most ``min(hand.guarded.squeeze_friction, object.friction.low)`` (the lowest
    object-finger friction the grasp may meet)."""
    return _squeeze_of(planned_contacts(X_OH, q_hand, contacts), scenario)


def _squeeze_of(planned: list, scenario: Scenario) -> Squeeze:
    """The balanced squeeze of planned contacts in H (:func:`planned_squeeze`)."""
    return balanced_squeeze(planned, _FINGER_JOINTS, squeeze_friction(scenario),
                            scenario.hand.guarded.squeeze_torque, held=HELD_MASK)


def squeeze_friction(scenario: Scenario) -> float:
    """The friction coefficient the squeeze (and the lift capacity) count on: the lowest the
    grasp may meet, ``min(hand.guarded.squeeze_friction, object.friction.low)``."""
    return min(scenario.hand.guarded.squeeze_friction, float(scenario.object.friction.low))


def planned_contacts(X_OH: np.ndarray, q_hand: np.ndarray, contacts: Sequence) -> list:
    """The planned contacts (``ContactRecord``: finger, flange, ``p_OC``, ``n_O`` in O) in the
    palm frame H with their finger Jacobians at ``q_hand`` (8,) rad: -> [PlannedContact]."""
    R_HO, p_HO = _object_in_palm(X_OH)
    kin = hand_kinematics(tuple(HAND_JOINTS))
    q = np.asarray(q_hand, dtype=float)
    return [kin.contact(q, int(c.finger), int(c.flange), R_HO @ np.asarray(c.p_OC) + p_HO,
                        R_HO @ np.asarray(c.n_O)) for c in contacts]


def planned_lift_capacity(X_OH: np.ndarray, q_hand: np.ndarray, contacts: Sequence, p_Ocm: np.ndarray,
                          up_O: np.ndarray, scenario: Scenario) -> float:
    """N: :func:`ncgrasp.station.closing.lift_capacity.lift_capacity` of a planned grasp, with the
    squeeze's friction and torque bound (``hand.guarded.squeeze_torque``): the heaviest object
    its planned contacts hold against gravity. ``p_Ocm`` (3,) m is the object's centre of mass
    and ``up_O`` (3,) the direction opposite to gravity, both in the object frame O."""
    return _lift_capacity_of(planned_contacts(X_OH, q_hand, contacts), X_OH, p_Ocm, up_O, scenario)


def _lift_capacity_of(planned: list, X_OH: np.ndarray, p_Ocm: np.ndarray, up_O: np.ndarray,
                      scenario: Scenario) -> float:
    """N: :func:`planned_lift_capacity` of planned contacts already in H."""
    X_OH = np.asarray(X_OH, dtype=float)
    R_HO = _object_in_palm(X_OH)[0]
    p_Hcm = R_HO @ (np.asarray(p_Ocm, dtype=float) - X_OH[:3, 3])
    return lift_capacity(planned, _FINGER_JOINTS, p_Hcm,
                         R_HO @ np.asarray(up_O, dtype=float), squeeze_friction(scenario),
                         scenario.hand.guarded.squeeze_torque)


def _object_in_palm(X_OH: np.ndarray) -> tuple:
    """``(R_HO (3, 3), p_HO (3,) m)``: the object frame O in the palm frame H, from X_OH (4, 4)."""
    X_OH = np.asarray(X_OH, dtype=float)
    R_HO = X_OH[:3, :3].T
    return R_HO, -R_HO @ X_OH[:3, 3]


def run_closing(closing: ClosingCommand, advance_to: Callable[[float], None], now: Callable[[], float],
                done: Callable[[], bool], check_dt: float) -> float:
    """Simulate the closing; returns the simulation time (s) at which it is over.

    Parameters
    ----------
    closing : ClosingCommand
        Already playing in the diagram's command source; the simulation is at
        ``closing.t_start``.
    advance_to : callable(t)
        Advances the simulation to time ``t`` (s).
    now : callable() -> float
        The simulation time (s).
    done : callable() -> bool
        Whether the hand driver reports the closing done (``hand_closing_status[1]``).
    check_dt : float
        s between two looks at ``done`` (guarded closing).

    The PD closing is over at ``closing.t_end``; the guarded closing at the first look
    that sees ``done`` (so within ``check_dt`` after the driver's ``t_done``), at the
    latest at ``closing.t_end`` (its timeout).
    """
    if not closing.guarded:
        advance_to(closing.t_end)
        return closing.t_end
    while now() < closing.t_end - 1e-9:
        advance_to(min(now() + check_dt, closing.t_end))
        if done():
            break
    return now()
