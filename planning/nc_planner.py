"""The NC (negative-curvature) grasp planner of the paper, Section IV.A.

1. Locate the mesh's concave edges (:func:`planning.curvature.concave_edges`).
2. Repeatedly pick a random point on a concave edge (uniform by length).
3. Place finger 1 so that its distal flange touches that point, facing into
   the concavity: the touch feature is the distal edge of the flange's pad
   face (a line along the flange's width, the fingertip), its normal
   ``n_touch(β) = cos β · pad normal + sin β · tip normal`` is set to
   ``-n`` (``n`` = the edge's outward normal, the mean of its two faces), the
   touch line is aligned with the concave edge (the direction the surface does
   not bend in, ± a roll jitter), and the tilt β ∈ [0, π/2] lets the fingertip
   reach into concavities narrower than the flat pad.  β = 0 is a flat pad.
4. Sample finger 1's joint space: every joint vector gives, by inverse
   placement of the touch frame, one palm pose ``X_OH``.
5. Close fingers 2 and 3 (:mod:`planning.closing`), keep the poses where all
   three fingers touch, and evaluate both metrics (:class:`GraspSampler`).

Finger 1's contact is the sampled edge point itself, so it lies on the
negative-curvature region by construction; poses where any part of the hand
(finger 1 included) penetrates the object beyond the closing tolerance are
rejected.  On a mesh without concave edges (box, cylinder) the planner returns
status ``NO_CONCAVE_REGION`` with a message — the paper's stated limitation.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planning import curvature
from planning.closing import HandContact
from planning.hand import rotation_about_axes
from planning.sampler import CandidateBatch, GraspSampler, PlannerParams

__all__ = ["NCParams", "NCPlanner", "plan"]


@dataclass(frozen=True)
class NCParams:
    """NC-specific sampling parameters.

    Attributes
    ----------
    concave_angle : float — concave-edge threshold (rad), see :func:`planning.curvature.concave_edges`
    roll_jitter : float — uniform jitter of the touch line about the edge direction (rad)
    max_tilt : float — largest fingertip tilt β (rad)
    """

    concave_angle: float = curvature.DEFAULT_CONCAVE_ANGLE
    roll_jitter: float = float(np.deg2rad(30.0))
    max_tilt: float = float(np.pi / 2)


def _frame_from_zy(z: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Rotations (b, 3, 3) with columns (x, y, z), z exact and y orthogonalized."""
    y = y - np.einsum("bi,bi->b", y, z)[:, None] * z
    y = y / np.linalg.norm(y, axis=1, keepdims=True)
    x = np.cross(y, z)
    return np.stack([x, y, z], axis=2)


class NCPlanner(GraspSampler):
    """Finger 1 on a concave edge point, finger 1's joint space sampled, fingers 2, 3 closed."""

    name = "nc"

    def __init__(self, mesh, hand=None, params: PlannerParams | None = None, com=None,
                 nc: NCParams | None = None):
        super().__init__(mesh, hand, params, com)
        self.nc = nc if nc is not None else NCParams()
        self.edges = curvature.concave_edges(self.mesh, self.nc.concave_angle)
        chain = self.hand.fingers[0]
        self._flange = chain.n_joints - 1
        # touch feature on finger 1's distal flange: the pad face's distal edge midpoint
        X_B_pad = chain.X_B_pad[self._flange]
        pts = chain.points[self._flange]
        pad_n = X_B_pad[:3, 2]
        p_pad = X_B_pad[:3, 3]
        X_HB0 = chain.link_poses(np.zeros(chain.n_joints))[self._flange]
        # the flange's long axis (tip direction) in its body frame: away from its joint
        X_HB_prev = np.eye(4) if self._flange == 0 else chain.link_poses(np.zeros(chain.n_joints))[self._flange - 1]
        tip = np.linalg.inv(X_HB0)[:3, :3] @ (X_HB0[:3, 3] - X_HB_prev[:3, 3])
        tip = tip - tip.dot(pad_n) * pad_n
        if np.linalg.norm(tip) < 1e-9:  # joint at the flange origin: use the points' extent
            tip = np.array([0.0, 0.0, 1.0])
        tip = tip / np.linalg.norm(tip)
        reach = float(((pts - p_pad) @ tip).max())
        self._tip_n = tip
        self._pad_n = pad_n
        self._p_touch = p_pad + reach * tip          # in the flange frame
        self._line = np.cross(tip, pad_n)            # touch line direction, in the flange frame
        self._q_open = self.open_preshape()[None, :]

    def applicable(self) -> str | None:
        if len(self.edges) == 0:
            return ("nc: the mesh has no concave edges (no negative-curvature region), so the NC planner "
                    "has nothing to place finger 1 on; use the random planner for convex objects")
        return None

    def planner_config(self) -> dict:
        return {"concave_angle": self.nc.concave_angle, "roll_jitter": self.nc.roll_jitter,
                "max_tilt": self.nc.max_tilt, "n_concave_edges": len(self.edges),
                "touch_flange": self._flange}

    def _touch_frame_in_flange(self, beta: np.ndarray) -> np.ndarray:
        """X_BT (b, 4, 4): origin at the touch point, z = touch normal, y = touch line."""
        z = np.cos(beta)[:, None] * self._pad_n + np.sin(beta)[:, None] * self._tip_n
        y = np.broadcast_to(self._line, z.shape)
        X = np.zeros((len(beta), 4, 4))
        X[:, :3, :3] = _frame_from_zy(z, y)
        X[:, :3, 3] = self._p_touch
        X[:, 3, 3] = 1.0
        return X

    def propose(self, rng: np.random.Generator, n: int) -> CandidateBatch:
        p_OE, e_idx = self.edges.sample(rng, n)
        n_O = self.edges.normals[e_idx]
        d = self.edges.points[e_idx, 1] - self.edges.points[e_idx, 0]
        d = d / np.linalg.norm(d, axis=1, keepdims=True)
        roll = rng.uniform(-self.nc.roll_jitter, self.nc.roll_jitter, n) + np.pi * rng.integers(0, 2, n)
        chain = self.hand.fingers[0]
        q1 = rng.uniform(chain.lower, chain.upper, (n, chain.n_joints))
        beta = rng.uniform(0.0, self.nc.max_tilt, n)
        # desired touch frame in O: z = -n, y = edge direction rolled about z
        z = -n_O
        y0 = d - np.einsum("bi,bi->b", d, z)[:, None] * z
        y0 /= np.linalg.norm(y0, axis=1, keepdims=True)
        R_roll = rotation_about_axes(z, roll)
        X_OT = np.zeros((n, 4, 4))
        X_OT[:, :3, :3] = _frame_from_zy(z, np.einsum("bij,bj->bi", R_roll, y0))
        X_OT[:, :3, 3] = p_OE
        X_OT[:, 3, 3] = 1.0
        X_HB = chain.link_poses(q1)[:, self._flange]            # (n, 4, 4)
        X_HT = X_HB @ self._touch_frame_in_flange(beta)
        X_OH = X_OT @ np.linalg.inv(X_HT)
        q_open = np.repeat(self._q_open, n, axis=0)
        q_open[:, self.hand.finger_slice(0)] = q1
        # finger 1 (placed on purpose) must not penetrate beyond the closing tolerance
        X_HB_all = chain.link_poses(q1)
        gap = np.full(n, np.inf)
        for j in range(chain.n_joints):
            gap = np.minimum(gap, chain.cells[j].min_gap(self.obj.sdf, X_OH @ X_HB_all[:, j]))
        bad = gap < -self.params.closing.penetration_tol
        fixed = tuple(None if bad[b] else HandContact(0, self._flange, p_OE[b].copy(), n_O[b].copy(), 0.0)
                      for b in range(n))
        return CandidateBatch(X_OH=X_OH, q_open=q_open, close=(1, 2), fixed=fixed, skip_clearance_finger=0,
                             rejected=bad)


def plan(mesh, n_grasps: int, seed: int, params: PlannerParams | None = None, hand=None,
         nc: NCParams | None = None, com=None):
    """Plan ``n_grasps`` NC grasps on a mesh: -> :class:`planning.sampler.PlanResult`."""
    return NCPlanner(mesh, hand=hand, params=params, com=com, nc=nc).plan(n_grasps, seed)
