"""Lift capacity: the largest weight a grasp's planned contacts can carry within the hand's torque budget.

A grasp lifts its object only if some set of contact forces, each inside its friction
pyramid, balances the object's weight (a force through its centre of mass, no torque)
while every joint torque ``J^T f`` stays within the budget. :func:`lift_capacity` is the
linear programme

    maximise  lam
    s.t.      sum_c f_c = lam * up_H,   sum_c (p_c - p_cm) x f_c = 0,
              f_c = G_c beta_c,  beta_c >= 0          (pyramid of m edges at mu),
              |tau_j| <= tau_max  for every joint j of every finger,

on the planned contacts in the palm frame H (:class:`ncgrasp.station.closing.squeeze.PlannedContact`,
the same rows as the balanced squeeze). ``lam`` (N) is the heaviest object the grasp can
hold still against gravity along ``-up_H``; the weight over it says how far short the
budget falls. The capacity is 0 when no balance exists at all: contacts that are not in
force closure against that direction.

It is a static, point-contact bound: it ignores the patch's torsional friction (so it can
under-estimate) and the lift's acceleration (so it can over-estimate by ``a / g``).
"""
from __future__ import annotations

from typing import Sequence

import numpy as np
from scipy.optimize import linprog

from ncgrasp.station.closing.squeeze import PlannedContact, friction_pyramid, torque_rows, wrench_columns

__all__ = ["STANDARD_GRAVITY", "lift_capacity"]

#: m/s^2, the magnitude of the station plant's gravity (Drake's default field, -z of W): the
#: weight an offline count (coverage) or a report divides a lift capacity by
STANDARD_GRAVITY = 9.81


def lift_capacity(contacts: Sequence[PlannedContact], finger_joints: Sequence[int], p_Hcm: np.ndarray,
                  up_H: np.ndarray, mu: float, tau_max: float, m: int = 8) -> float:
    """N, the largest weight the contacts carry (module docstring); 0 if none.

    Parameters
    ----------
    contacts : sequence of PlannedContact — in H, with their finger Jacobians
    finger_joints : sequence of int — joints per finger, finger-major (the real hand: 2, 3, 3)
    p_Hcm : (3,) — the object's centre of mass in H (m)
    up_H : (3,) — the direction opposite to gravity, in H (normalised here)
    mu : float > 0 — friction coefficient of the pyramids
    tau_max : float >= 0 — N m, bound on every joint's torque
    m : int — pyramid edges
    """
    if mu <= 0 or tau_max < 0:
        raise ValueError(f"mu must be > 0 and tau_max >= 0, got mu={mu}, tau_max={tau_max}")
    up = np.asarray(up_H, dtype=float)
    if not np.linalg.norm(up) > 0:
        raise ValueError("up_H must be a non-zero vector")
    nc = len(contacts)
    if nc == 0 or tau_max == 0.0:
        return 0.0
    G = [friction_pyramid(c.n_H, mu, m) for c in contacts]
    nvar = nc * m + 1                                            # beta (nc m), lam
    A_eq = np.zeros((6, nvar))
    A_eq[:, :nc * m] = wrench_columns(contacts, G, np.asarray(p_Hcm, dtype=float))
    A_eq[:3, -1] = -up / np.linalg.norm(up)                      # sum f - lam up = 0
    A_ub = torque_rows(contacts, G, int(max(finger_joints)), nvar)
    cost = np.zeros(nvar)
    cost[-1] = -1.0
    res = linprog(cost, A_ub=A_ub, b_ub=np.full(len(A_ub), float(tau_max)), A_eq=A_eq, b_eq=np.zeros(6),
                  bounds=[(0, None)] * nvar, method="highs")
    if res.status == 3:   # unbounded: the contacts carry any weight without joint torque (none here)
        return float("inf")
    if res.status != 0:
        return 0.0
    lam = float(res.x[-1])
    return lam if lam > 0.0 else 0.0   # the solver's -0.0 or round-off below 0: none
