"""GraspIt!-style finger closing against an object, vectorized over hand poses.

From a hand pose ``X_OH`` and an open pre-shape, each finger closes its
flexion joints proximal first (a finger of any number of joints; held joints,
``FingerChain.closes`` False — the spin joints — keep the pre-shape's angle): joint j sweeps from its current angle toward its upper
limit (the closing direction) while every flange distal to it moves along;
when a flange f >= j touches the object (signed distance <= 0), joints j..f
stop there and the joints distal to f keep closing (the GraspIt! auto-grasp
rule: when a link touches, the joints proximal to it stop).  The touch angle is
refined by regula falsi between sweep steps.  Contacts are then projected onto
the object's TRUE mesh (exact closest point, that face's outward normal).

Signed distances in the sweep come from a precomputed
:class:`~ncgrasp.planning.grasp.mesh_geometry.SignedDistanceGrid` (one per mesh, cached), so
no Drake and no per-point mesh query runs in the inner loop.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np
import trimesh

from ncgrasp.planning.checks import check_count, check_positive
from ncgrasp.planning.grasp.hand import HandModel
from ncgrasp.planning.grasp.mesh_checks import mesh_sha256, validate_mesh
from ncgrasp.planning.grasp.mesh_geometry import SignedDistanceGrid, closest_points

__all__ = ["ClosingParams", "ClosingStatus", "HandContact", "ClosingResult", "ObjectGeometry",
           "prepare_object", "open_hand_clearance", "close_fingers"]


@dataclass(frozen=True)
class ClosingParams:
    """Parameters of the closing simulation (identical for every planner).

    Attributes
    ----------
    angle_step : float — sweep increment of a joint (rad)
    contact_tol : float — a flange is in contact when the signed distance of
        its closest sample point is at most this (m)
    penetration_tol : float — the open hand may penetrate the object by at most
        this (m); deeper poses are rejected
    grid_spacing : float — voxel size of the object's signed-distance grid (m)
    refine_iters : int — regula-falsi iterations refining a touch angle
    """

    angle_step: float = 0.08
    contact_tol: float = 0.001
    penetration_tol: float = 0.002
    grid_spacing: float = 0.002
    refine_iters: int = 3

    def __post_init__(self):
        for name in ("angle_step", "contact_tol", "penetration_tol", "grid_spacing"):
            check_positive(f"ClosingParams.{name}", getattr(self, name), finite=True)
        check_count("ClosingParams.refine_iters", self.refine_iters)


class ClosingStatus(enum.Enum):
    OK = "ok"                                      #: closed; see contacts
    OPEN_HAND_PENETRATES = "open_hand_penetrates"  #: rejected before closing
    MISSING_FINGER = "missing_finger"              #: a required finger touches nothing (no contacts listed)


@dataclass(frozen=True)
class HandContact:
    """One flange touching the object.

    Attributes
    ----------
    finger, flange : int — 0-based ids (finger 0 = the SDF's finger1; flange 0 = proximal)
    p_OC : (3,) float — contact point on the mesh surface, in O (m)
    n_O : (3,) float — unit outward mesh normal there, in O
    gap : float — signed distance of the flange's closest sample point (m; <0 = penetration)
    """

    finger: int
    flange: int
    p_OC: np.ndarray
    n_O: np.ndarray
    gap: float


@dataclass(frozen=True)
class ClosingResult:
    """Result of closing the hand at one pose."""

    status: ClosingStatus
    q: np.ndarray                          #: (n_q,) joint angles after closing (rad)
    contacts: tuple = field(default=())    #: HandContact, sorted by (finger, flange)

    def fingers_in_contact(self) -> set:
        return {c.finger for c in self.contacts}


@dataclass(frozen=True)
class ObjectGeometry:
    """A validated mesh with its signed-distance grid (built once per mesh)."""

    mesh: trimesh.Trimesh
    sha256: str
    sdf: SignedDistanceGrid


#: in-process cache of prepared objects, keyed by (mesh sha256, grid spacing); oldest dropped first
_PREPARED: dict = {}
_PREPARED_MAX = 16


def prepare_object(mesh: trimesh.Trimesh, params: ClosingParams | None = None) -> ObjectGeometry:
    """Validate a mesh and build (or fetch from the in-process cache) its SDF grid."""
    params = params or ClosingParams()
    validate_mesh(mesh)
    key = (mesh_sha256(mesh), float(params.grid_spacing))
    obj = _PREPARED.get(key)
    if obj is None:
        obj = ObjectGeometry(mesh=mesh, sha256=key[0], sdf=SignedDistanceGrid.build(mesh, spacing=key[1]))
        if len(_PREPARED) >= _PREPARED_MAX:
            _PREPARED.pop(next(iter(_PREPARED)))
        _PREPARED[key] = obj
    return obj


def open_hand_clearance(hand: HandModel, obj: ObjectGeometry, X_OH: np.ndarray, q: np.ndarray,
                        skip_finger: int | None = None) -> np.ndarray:
    """Smallest signed distance of the hand's sample points to the object.

    Parameters
    ----------
    X_OH : (B, 4, 4) — palm poses in O
    q : (B, n_q) — joint angles
    skip_finger : int, optional — leave this finger's flanges out (e.g. the
        NC planner's finger 1, placed in contact on purpose)

    Returns
    -------
    (B,) float — metres; negative means the hand penetrates
    """
    X_OH = np.asarray(X_OH, dtype=float)
    best = hand.palm_cells.min_gap(obj.sdf, X_OH)
    X_HB = hand.link_poses(q)  # (B, F, k, 4, 4)
    for i, f in enumerate(hand.fingers):
        if i == skip_finger:
            continue
        for j in range(f.n_joints):
            best = np.minimum(best, f.cells[j].min_gap(obj.sdf, X_OH @ X_HB[:, i, j]))
    return best


#: sweep steps evaluated per chunk (poses that touched leave the sweep between chunks)
_SWEEP_CHUNK = 4
#: fewest poses for which the sweep is chunked
_CHUNK_MIN_POSES = 24


def _link_gaps(obj, X_OH, chain, Q, links):
    """Min signed distance per link: Q (b, A, k) -> (b, A, len(links))."""
    X_HB = chain.link_poses(Q)                      # (b, A, k, 4, 4)
    X_OB = X_OH[:, None, None] @ X_HB[:, :, links]   # (b, A, L, 4, 4)
    out = np.empty(Q.shape[:2] + (len(links),))
    for n, l in enumerate(links):
        out[..., n] = chain.cells[l].min_gap(obj.sdf, X_OB[:, :, n].reshape(-1, 4, 4)).reshape(Q.shape[:2])
    return out


def _close_one_finger(obj, X_OH, chain, q0, params):
    """Close one finger for B poses: q0 (B, k) -> q (B, k)."""
    B, k = q0.shape
    q = q0.copy()
    next_joint = np.zeros(B, dtype=int)
    for s in range(k):
        act = np.flatnonzero(next_joint == s)
        if len(act) == 0:
            continue
        if not chain.closes[s]:                     # a held joint (spin): keeps its angle
            next_joint[act] = s + 1
            continue
        links = list(range(s, k))
        span = np.maximum(chain.upper[s] - q[act, s], 0.0)
        n_steps = int(np.ceil(span.max() / params.angle_step)) + 1 if span.max() > 0 else 1
        t = np.linspace(0.0, 1.0, max(n_steps, 2))
        Q = np.repeat(q[act, None, :], len(t), axis=1)
        Q[:, :, s] = q[act, s, None] + span[:, None] * t[None, :]
        # sweep in chunks of angles; a pose leaves the sweep at its first touching step
        nb, L = len(act), len(links)
        any_hit = np.zeros(nb, dtype=bool)
        first = np.full(nb, len(t) - 1)
        D_hit = np.zeros((nb, L))
        D_prev = np.zeros((nb, L))
        D_last = np.zeros((nb, L))
        # small batches: one chunk (the per-chunk overhead would outweigh the saving)
        chunk = _SWEEP_CHUNK if nb >= _CHUNK_MIN_POSES else len(t)
        for c0 in range(0, len(t), chunk):
            live = np.flatnonzero(~any_hit)
            if len(live) == 0:
                break
            c1 = min(c0 + chunk, len(t))
            Dc = _link_gaps(obj, X_OH[act[live]], chain, Q[live, c0:c1], links)   # (b', c, L)
            hit = (Dc <= 0.0).any(axis=2)
            h = hit.any(axis=1)
            fa = hit.argmax(axis=1)
            hl = live[h]
            any_hit[hl] = True
            first[hl] = c0 + fa[h]
            D_hit[hl] = Dc[h, fa[h]]
            rows_h = np.flatnonzero(h)
            inside = fa[h] > 0                       # the step before the touch is in this chunk
            D_prev[hl[inside]] = Dc[rows_h[inside], fa[h][inside] - 1]
            at_start = hl[~inside]                   # touch at the chunk's first step
            D_prev[at_start] = D_last[at_start] if c0 > 0 else Dc[rows_h[~inside], 0]
            D_last[live] = Dc[:, -1]
        # no touch: joint s reaches its limit and the next joint closes
        free = act[~any_hit]
        q[free, s] = chain.upper[s]
        next_joint[free] = s + 1
        # touch: refine the angle where min-gap g(theta) crosses 0 by regula falsi
        hb = np.flatnonzero(any_hit)
        if len(hb):
            rows = act[hb]
            a = first[hb]
            at0 = a == 0
            a_prev = np.maximum(a - 1, 0)
            lo_t, hi_t = Q[hb, a_prev, s], Q[hb, a, s]
            d_lo = D_prev[hb].min(axis=1)
            d_hi = D_hit[hb].min(axis=1)
            lnk = D_hit[hb].argmin(axis=1)
            ref = np.flatnonzero(~at0)
            for _ in range(params.refine_iters if len(ref) else 0):
                den = d_lo[ref] - d_hi[ref]
                frac = np.where(den > 0, d_lo[ref] / np.where(den > 0, den, 1.0), 0.5)
                mid = lo_t[ref] + (hi_t[ref] - lo_t[ref]) * np.clip(frac, 0.05, 0.95)
                Qm = q[rows[ref]].copy()
                Qm[:, s] = mid
                dm = _link_gaps(obj, X_OH[rows[ref]], chain, Qm[:, None, :], links)[:, 0, :]
                gm = dm.min(axis=1)
                pen = gm <= 0.0
                r_p, r_n = ref[pen], ref[~pen]
                hi_t[r_p], d_hi[r_p], lnk[r_p] = mid[pen], gm[pen], dm[pen].argmin(axis=1)
                lo_t[r_n], d_lo[r_n] = mid[~pen], gm[~pen]
                ref = ref[np.abs(d_hi[ref]) > 0.25 * params.contact_tol]
                if len(ref) == 0:
                    break
            # stop on the touching side when within tolerance, else just before it
            theta = np.where(at0 | (d_hi >= -params.contact_tol), hi_t, lo_t)
            q[rows, s] = theta
            next_joint[rows] = s + 1 + lnk
    return q


def close_fingers(hand: HandModel, obj: ObjectGeometry, X_OH: np.ndarray, q_open: np.ndarray,
                  fingers=(0, 1, 2), params: ClosingParams | None = None,
                  skip_clearance_finger: int | None = None, required_fingers=None) -> list:
    """Close the given fingers at B hand poses.

    Parameters
    ----------
    hand : HandModel
    obj : ObjectGeometry
    X_OH : (B, 4, 4) — palm poses in O
    q_open : (B, n_q) — pre-shape joint angles (fingers not in ``fingers`` keep theirs)
    fingers : sequence of int — which fingers close (0-based)
    params : ClosingParams
    skip_clearance_finger : int, optional — finger left out of the open-hand
        penetration check (it is placed in contact on purpose)
    required_fingers : sequence of int, optional — poses where one of these
        fingers touches nothing get status ``MISSING_FINGER`` and no contacts
        (saves projecting contacts a caller would discard)

    Returns
    -------
    list of B :class:`ClosingResult`; one contact per finger that touches
    (including fingers that did not close): its most distal flange within
    ``contact_tol`` of the object.
    """
    params = params or ClosingParams()
    X_OH = np.asarray(X_OH, dtype=float).reshape(-1, 4, 4)
    q = np.array(q_open, dtype=float).reshape(len(X_OH), hand.n_q)
    clear = open_hand_clearance(hand, obj, X_OH, q, skip_finger=skip_clearance_finger)
    ok = clear >= -params.penetration_tol
    idx = np.flatnonzero(ok)
    if len(idx):
        for i in fingers:
            sl = hand.finger_slice(i)
            q[idx, sl] = _close_one_finger(obj, X_OH[idx], hand.fingers[i], q[idx, sl], params)
    results = [ClosingResult(ClosingStatus.OPEN_HAND_PENETRATES, q[b]) for b in range(len(X_OH))]
    if len(idx) == 0:
        return results
    # contacts: per finger, the most distal flange within contact_tol (bounding-sphere culled)
    X_HB = hand.link_poses(q[idx])
    touch = np.zeros((len(idx), len(hand.fingers)), dtype=int) - 1   # flange id, -1 = none
    where = np.full((len(idx), len(hand.fingers), 3), np.nan)
    gaps = np.zeros((len(idx), len(hand.fingers)))
    for i, f in enumerate(hand.fingers):
        for j in reversed(range(f.n_joints)):
            g, pt = f.cells[j].closest_sample(obj.sdf, X_OH[idx] @ X_HB[:, i, j], params.contact_tol)
            new = (g <= params.contact_tol) & (touch[:, i] < 0)
            touch[new, i] = j
            where[new, i] = pt[new]
            gaps[new, i] = g[new]
    keep = np.ones(len(idx), dtype=bool)
    for i in (required_fingers or ()):
        keep &= touch[:, i] >= 0
    for n in np.flatnonzero(~keep):
        results[idx[n]] = ClosingResult(ClosingStatus.MISSING_FINGER, q[idx[n]])
    cand = [(int(n), i, int(touch[n, i]), where[n, i], float(gaps[n, i]))
            for n in np.flatnonzero(keep) for i in range(len(hand.fingers)) if touch[n, i] >= 0]
    per = {int(n): [] for n in range(len(idx))}
    if cand:
        pts = np.array([c[3] for c in cand])
        cp, _, _, nrm = closest_points(obj.mesh, pts)
        for c, p, nn in zip(cand, cp, nrm):
            per[c[0]].append(HandContact(c[1], c[2], p, nn, c[4]))
    for n, b in enumerate(idx):
        if keep[n]:
            results[b] = ClosingResult(ClosingStatus.OK, q[b], tuple(per[n]))
    return results
