"""Balanced squeeze torques: a small grasp-force optimisation on the planned contacts.

Finger 1 opposes fingers 2 and 3, so equal joint torques on the three fingers
do not put the object in equilibrium. :func:`balanced_squeeze` finds contact
forces ``f_c`` (one per planned contact, in the palm frame H) that

- lie inside friction pyramids of ``m`` edges with the least coefficient
  ``mu' <= mu`` that still admits a balance (times 1.1: forces deep inside the
  real cones)
  (``f_c = sum_e beta_ce (t_c + mu (cos a_e u_c + sin a_e w_c))``, ``beta >= 0``,
  ``t_c = -n_c`` the push direction, ``n_c`` the object's outward normal);
- sum to zero wrench on the object (``sum f_c = 0``, ``sum p_c x f_c = 0``: the
  closing happens without load);
- need finger joint torques ``tau = J_c^T f_c`` within ``+-tau_max`` per joint
  (``J_c`` the translational Jacobian of the contact point fixed in its flange,
  with respect to its finger's joints, in H);

and maximise the smallest normal force. The squeeze is then ``tau = J^T f``:
the commanded torques whose equilibrium is the planned grasp.

:class:`HandKinematics` evaluates ``p_HC`` and ``J_c`` on a hand-alone Drake
plant read from the station's hand SDF (one source of truth).
"""
from __future__ import annotations

import enum
import functools
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from scipy.optimize import linprog

from ncgrasp.models.hand_names import FINGER_JOINTS, chain_link_name

__all__ = ["SqueezeStatus", "PlannedContact", "Squeeze", "HandKinematics", "balanced_squeeze",
           "friction_pyramid", "wrench_columns", "torque_rows"]

#: length (m) that scales torques in the equilibrium rows (conditioning only)
_TORQUE_SCALE = 0.05
#: a balanced squeeze must reach at least this smallest normal force (N)
_MIN_BALANCED_NORMAL = 1e-3
#: bisection steps of the least balancing friction coefficient
_FRICTION_BISECTIONS = 7


class SqueezeStatus(enum.Enum):
    BALANCED = "balanced"        #: an equilibrium inside the friction pyramids was found
    UNBALANCED = "unbalanced"    #: none exists: equal pure normal forces, scaled into the budget
    NO_CONTACTS = "no_contacts"  #: nothing to squeeze: zero torques


@dataclass(frozen=True)
class PlannedContact:
    """A planned contact in the palm frame H at the planned joint angles.

    Attributes
    ----------
    finger, flange : int
        0-based ids (finger 0 = ``middle``; flange = the link along the finger's chain of
        actuated joints, 0 = proximal: ``ncgrasp.models.hand_names.CHAIN_LINKS``).
    p_HC : (3,) float
        Contact point, in H (m).
    n_H : (3,) float
        Unit outward normal of the object there, in H.
    J_HC : (3, k) float
        d p_HC / d q of the contact point fixed in its flange, columns = the
        finger's k joints (proximal first), m/rad.
    """

    finger: int
    flange: int
    p_HC: np.ndarray
    n_H: np.ndarray
    J_HC: np.ndarray


@dataclass(frozen=True)
class Squeeze:
    """The squeeze of one grasp.

    Attributes
    ----------
    status : SqueezeStatus
    tau : (n,) float
        Joint torques (N m), finger-major (``HAND_JOINTS`` order; 0 on held joints).
    forces_H : (n_contacts, 3) float
        Contact forces on the object, in H (N).
    min_normal : float
        Smallest normal force (N).
    friction_used : float
        The friction coefficient of the pyramids the forces lie in (NaN unless balanced).
    """

    status: SqueezeStatus
    tau: np.ndarray
    forces_H: np.ndarray
    min_normal: float
    friction_used: float = float("nan")


def friction_pyramid(n: np.ndarray, mu: float, m: int = 8) -> np.ndarray:
    """Edge directions (3, m) of the friction pyramid pushing along ``-n``."""
    t = -np.asarray(n, dtype=float) / np.linalg.norm(n)
    a = np.array([1.0, 0.0, 0.0]) if abs(t[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(t, a)
    u /= np.linalg.norm(u)
    w = np.cross(t, u)
    ang = 2.0 * np.pi * np.arange(m) / m
    return t[:, None] + mu * (np.cos(ang)[None, :] * u[:, None] + np.sin(ang)[None, :] * w[:, None])


def balanced_squeeze(contacts: Sequence[PlannedContact], finger_joints: Sequence[int],
                     mu: float, tau_max: float, m: int = 8, held: Sequence[bool] | None = None) -> Squeeze:
    """The balanced squeeze of ``contacts`` (see the module docstring).

    Parameters
    ----------
    contacts : sequence of PlannedContact
    finger_joints : sequence of int
        Joints per finger, finger-major: the layout of the returned torque vector (the
        real hand: 2, 3, 3). A contact's ``J_HC`` columns are its finger's joints.
    held : sequence of bool, optional
        Joints held by position (the spin joints): their torque still bounds the forces
        (the servo must hold them) but their squeeze torque is 0.
    mu : float
        Friction coefficient of the pyramids (> 0).
    tau_max : float
        N m, bound on every joint's squeeze torque (>= 0).
    m : int
        Pyramid edges.
    """
    if mu <= 0 or tau_max < 0:
        raise ValueError("mu must be > 0 and tau_max >= 0")
    starts = np.concatenate([[0], np.cumsum(finger_joints)]).astype(int)
    k = int(max(finger_joints))
    tau = np.zeros(int(starts[-1]))
    nc = len(contacts)
    if nc == 0 or tau_max == 0.0:
        return Squeeze(SqueezeStatus.NO_CONTACTS, tau, np.zeros((nc, 3)), 0.0)
    forces = None
    mu_used = mu
    if _solve(contacts, k, mu, tau_max, m) is not None:
        # the least friction that still balances (bisection), with a 10 % margin: the
        # forces then sit as deep inside the real cones as the contacts allow
        lo, hi = 0.0, mu
        for _ in range(_FRICTION_BISECTIONS):
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if _solve(contacts, k, mid, tau_max, m) is not None else (mid, hi)
        mu_used = min(mu, 1.1 * hi)
        forces = _solve(contacts, k, mu_used, tau_max, m)
    if forces is not None:
        status = SqueezeStatus.BALANCED
    else:
        forces = _equal_normal_forces(contacts, k, tau_max)
        status = SqueezeStatus.UNBALANCED
    for ci, c in enumerate(contacts):
        kc = c.J_HC.shape[1]
        tau[starts[c.finger]: starts[c.finger] + kc] += c.J_HC.T @ forces[ci]
    if held is not None:
        tau[np.asarray(held, dtype=bool)] = 0.0
    normals = [float(-np.dot(f, c.n_H) / np.linalg.norm(c.n_H)) for f, c in zip(forces, contacts)]
    return Squeeze(status, tau, forces, min(normals), mu_used if status is SqueezeStatus.BALANCED else float('nan'))


def _solve(contacts, k: int, mu: float, tau_max: float, m: int):
    """Forces (nc, 3) of the max-min-normal balanced squeeze at friction ``mu``, or None."""
    nc = len(contacts)
    G = [friction_pyramid(c.n_H, mu, m) for c in contacts]
    p_bar = np.mean([c.p_HC for c in contacts], axis=0)
    nvar = nc * m + 1                                  # beta (nc*m), s
    A_eq = np.zeros((6, nvar))
    s_rows = []
    A_eq[:, :nc * m] = wrench_columns(contacts, G, p_bar)
    for ci in range(nc):
        row = np.zeros(nvar)
        row[ci * m:(ci + 1) * m] = -1.0
        row[-1] = 1.0                                  # s - sum_e beta_ce <= 0
        s_rows.append(row)
    t_rows = list(torque_rows(contacts, G, k, nvar))
    A_ub = np.array(s_rows + t_rows)
    b_ub = np.concatenate([np.zeros(len(s_rows)), np.full(len(t_rows), tau_max)])
    cost = np.zeros(nvar)
    cost[-1] = -1.0
    res = linprog(cost, A_ub=A_ub, b_ub=b_ub, A_eq=A_eq, b_eq=np.zeros(6),
                  bounds=[(0, None)] * nvar, method="highs")
    if res.status != 0 or res.x[-1] <= _MIN_BALANCED_NORMAL:
        return None
    beta = res.x[:-1].reshape(nc, m)
    return np.array([G[ci] @ beta[ci] for ci in range(nc)])


def wrench_columns(contacts, G, p_ref) -> np.ndarray:
    """(6, nc m): the object wrench of each pyramid edge of each contact (force; torque about
    ``p_ref`` (3,) in H, over :data:`_TORQUE_SCALE`), ``G`` the contacts' (3, m) edge directions."""
    cols = []
    for c, g in zip(contacts, G):
        cols.append(np.vstack([g, np.cross((c.p_HC - p_ref) / _TORQUE_SCALE, g.T).T]))
    return np.hstack(cols)


def torque_rows(contacts, G, k: int, nvar: int) -> np.ndarray:
    """(2 F k, nvar): rows ``+tau_j`` and ``-tau_j`` of every finger's k joint torques
    ``J^T f`` as linear functions of the pyramid-edge weights (the first nc m of ``nvar``
    variables), for the bound ``|tau_j| <= tau_max``. A finger's torque sums its contacts'."""
    m = G[0].shape[1]
    rows = []
    for finger in sorted({c.finger for c in contacts}):
        T = np.zeros((k, nvar))
        for ci, c in enumerate(contacts):
            if c.finger == finger:
                T[: c.J_HC.shape[1], ci * m:(ci + 1) * m] += c.J_HC.T @ G[ci]
        rows.extend(T)
        rows.extend(-T)
    return np.array(rows)


def _equal_normal_forces(contacts, k: int, tau_max: float) -> np.ndarray:
    """Pure normal pushes of one common magnitude, the largest the torque budget allows."""
    dirs = np.array([-c.n_H / np.linalg.norm(c.n_H) for c in contacts])
    tau = {}
    for c, d in zip(contacts, dirs):
        t = tau.setdefault(c.finger, np.zeros(k))
        t[: c.J_HC.shape[1]] += c.J_HC.T @ d
    peak = max(float(np.max(np.abs(t))) for t in tau.values())
    return dirs * (tau_max / peak if peak > 0 else 0.0)


class HandKinematics:
    """Contact points and Jacobians of the Dora Hand, on a hand-alone plant.

    Parameters
    ----------
    joint_names : sequence of str
        The hand joints in the order of ``q`` (``ncgrasp.models.hand_names.HAND_JOINTS``).
    sdf_path : str, optional
        Default the station's hand SDF (``ncgrasp.models.hand_sdf_path()``).
    """

    def __init__(self, joint_names: Sequence[str], sdf_path: str | None = None):
        from pydrake.multibody.parsing import Parser
        from pydrake.multibody.plant import MultibodyPlant

        from ncgrasp import models

        plant = MultibodyPlant(0.0)
        parser = Parser(plant)
        models.register_package(parser)
        (hand,) = parser.AddModels(str(sdf_path or models.hand_sdf_path()))
        plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("palm", hand))
        plant.Finalize()
        self._plant, self._hand = plant, hand
        self._ctx = plant.CreateDefaultContext()
        self.joint_names = tuple(joint_names)
        self._joints = [plant.GetJointByName(n, hand) for n in self.joint_names]
        self._palm = plant.GetFrameByName("palm", hand)

    def contact(self, q: np.ndarray, finger: int, flange: int, p_HC: np.ndarray, n_H: np.ndarray) -> PlannedContact:
        """The :class:`PlannedContact` of point ``p_HC`` (in H, at angles ``q``) on
        ``finger``'s ``flange`` (0-based)."""
        plant, ctx = self._plant, self._ctx
        for j, v in zip(self._joints, np.asarray(q, dtype=float)):
            j.set_angle(ctx, float(v))
        from pydrake.multibody.tree import JacobianWrtVariable

        F = plant.GetBodyByName(chain_link_name(finger, flange), self._hand).body_frame()
        X_HF = plant.CalcRelativeTransform(ctx, self._palm, F)
        p_FC = X_HF.inverse().multiply(np.asarray(p_HC, dtype=float))
        J = plant.CalcJacobianTranslationalVelocity(ctx, JacobianWrtVariable.kV, F, p_FC, self._palm, self._palm)
        finger_joints = [j for j in self._joints if j.name() in FINGER_JOINTS[finger]]
        cols = [j.velocity_start() for j in finger_joints]
        n = np.asarray(n_H, dtype=float)
        return PlannedContact(int(finger), int(flange), np.asarray(p_HC, dtype=float).copy(),
                              n / np.linalg.norm(n), J[:, cols].copy())


@functools.lru_cache(maxsize=4)
def hand_kinematics(joint_names: tuple) -> HandKinematics:
    """A process-wide :class:`HandKinematics` of the station's hand."""
    return HandKinematics(joint_names)
