"""Planning for an object that rests on a support plane (the bin floor).

A bin-picking database is only useful where its grasps can be executed on an
object lying in the bin.  The hand cannot reach under the floor, so a grasp
whose palm or fingers would pass below the plane the object rests on can never
be executed, however the object is turned about the vertical.  This module
gives the planners (both of them, one rule: :class:`ncgrasp.planning.grasp.sampler.GraspSampler`)
the object's **resting planes** and a cheap test of a candidate hand pose
against them, in the object frame O:

* :func:`resting_down_directions` -- the faces of the object's convex hull whose
  support polygon holds the centre of mass (coplanar hull triangles merged): the
  faces it can rest on, each as its outward normal ``n`` (the "down" direction
  when resting on it) and its area.
* :class:`RestingPlanes` -- those faces as planes ``{p : n . p = o}`` with
  ``o = max over hull vertices v of n . v``; a point ``p`` lies
  ``o - n . p`` above the floor when the object rests on that face.
* :class:`SupportFilter` -- for a batch of candidates (palm poses ``X_OH``,
  pre-shapes, planned angles): on which resting planes is the hand clear of the
  floor, in the pre-shape at the grasp and at the pregrasp (``approach_distance``
  back along the approach axis), along the closing sweep and at the planned
  angles, with the approach axis not pointing up from the floor beyond
  ``max_approach_up``.
* :meth:`RestingPlanes.groups` -- the resting planes grouped by direction (a face
  within ``group_angle_deg`` of a larger face's normal joins its group: the hull
  facets of a bottle lying on its side form a few groups around its axis).

The sampler fills the groups in turn: batch i of candidates is tested against
group ``i mod G``, and a candidate is kept when one plane of that group passes
every test.  So every resting orientation gets the same share of the
candidates (its share of the grasps follows its pass rate): tested against
all planes at once, 2797 of the duck's 3000 NC grasps fit it upright and 38-53
each of its side planes, while the drops settle the duck on its sides (10 of
10 at seeds 0-9).

The test is the retrieval's executability check reduced to the floor alone (no
walls, no reach; :mod:`ncgrasp.station.retrieval.executable` decides per
perceived pose), on the support function of the hand's collision sample points:
the lowest point of a body along ``n`` is a vertex of the convex hull of its
points, so each body is reduced to those vertices.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from ncgrasp.planning.checks import check_count, check_in_range, check_nonneg
from ncgrasp.planning.grasp.hand import HandModel

__all__ = ["SupportParams", "RestingPlanes", "SupportFilter", "GroupCensus", "census", "resting_down_directions"]


@dataclass(frozen=True)
class SupportParams:
    """How candidates are tested against the object's resting planes (SI units).

    Attributes
    ----------
    max_overlap : float
        m, the deepest any hand sample point may go below the floor (the station passes
        ``retrieval.max_overlap``, 3 mm: the retrieval accepts no more).
    max_approach_up : float
        Largest component of the approach axis (palm +z, pointing at the object) along the
        floor's upward normal (the station passes ``selection.max_approach_z``, 0.3).
    approach_distance : float
        m, the pregrasp stand-off back along the approach axis, checked in the pre-shape
        (the station passes ``trajectory.approach_distance``); 0 skips it.
    sweep_samples : int
        Interior samples of the closing sweep (the joint-space line from the pre-shape to
        the planned angles) besides its two ends.
    group_angle_deg : float
        deg, resting planes whose normals lie within this angle of a larger face's normal
        share its group (:meth:`RestingPlanes.groups`).
    """

    max_overlap: float = 0.003
    max_approach_up: float = 0.3
    approach_distance: float = 0.08
    sweep_samples: int = 3
    group_angle_deg: float = 20.0

    def __post_init__(self):
        check_nonneg("SupportParams.max_overlap", self.max_overlap, finite=True)
        check_in_range("SupportParams.max_approach_up", self.max_approach_up, -1.0, 1.0)
        check_nonneg("SupportParams.approach_distance", self.approach_distance, finite=True)
        check_count("SupportParams.sweep_samples", self.sweep_samples)
        check_in_range("SupportParams.group_angle_deg", self.group_angle_deg, 0.0, 180.0)

    def to_dict(self) -> dict:
        return asdict(self)


def _in_triangle(p: np.ndarray, tri: np.ndarray) -> bool:
    v0, v1, v2 = tri
    e0, e1, w = v1 - v0, v2 - v0, p - v0
    d00, d01, d11, d20, d21 = e0 @ e0, e0 @ e1, e1 @ e1, w @ e0, w @ e1
    den = d00 * d11 - d01 * d01
    if abs(den) < 1e-18:
        return False
    b1 = (d11 * d20 - d01 * d21) / den
    b2 = (d00 * d21 - d01 * d20) / den
    return b1 >= -1e-9 and b2 >= -1e-9 and b1 + b2 <= 1 + 1e-9


def resting_down_directions(mesh, com) -> list[tuple[np.ndarray, float]]:
    """Outward normals (in O) of the convex-hull faces the object can rest on, with their areas.

    Coplanar hull triangles are merged into one face; a face is a resting face
    when the centre of mass ``com`` (3,) projects inside it.  Returns a list of
    ``(n (3,), area m^2)``, largest hull triangles first.
    """
    hull = mesh.convex_hull
    N, A, T = hull.face_normals, hull.area_faces, hull.triangles
    offsets = np.einsum("ij,ij->i", T[:, 0], N)
    used = np.zeros(len(N), dtype=bool)
    com = np.asarray(com, dtype=float)
    out = []
    for i in np.argsort(-A, kind="stable"):
        if used[i]:
            continue
        group = (~used) & (N @ N[i] > math.cos(math.radians(1.0))) & (np.abs(offsets - offsets[i]) < 1e-4)
        used |= group
        n = N[group].T @ A[group]
        n /= np.linalg.norm(n)
        p = com - ((com - T[i, 0]) @ n) * n
        if any(_in_triangle(p, tri) for tri in T[group]):
            out.append((n, float(A[group].sum())))
    return out


@dataclass(frozen=True)
class RestingPlanes:
    """The K planes an object can rest on, in O.

    Attributes
    ----------
    normals : (K, 3) — outward unit normals (down, when resting on the face)
    offsets : (K,) m — ``o_k = max_v n_k . v`` over the hull's vertices (the floor is ``n_k . p = o_k``)
    areas : (K,) m^2 — the faces' areas
    """

    normals: np.ndarray
    offsets: np.ndarray
    areas: np.ndarray

    @classmethod
    def of(cls, mesh, com) -> "RestingPlanes":
        """The resting planes of a mesh (in O) with centre of mass ``com`` (3,); raises ValueError if none."""
        downs = resting_down_directions(mesh, com)
        if not downs:
            raise ValueError("the object has no resting face (its centre of mass projects outside every hull face)")
        normals = np.array([n for n, _ in downs])
        verts = np.asarray(mesh.convex_hull.vertices, dtype=float)
        return cls(normals=normals, offsets=(verts @ normals.T).max(axis=0), areas=np.array([a for _, a in downs]))

    def __len__(self) -> int:
        return len(self.offsets)

    def groups(self, angle_deg: float) -> np.ndarray:
        """(G, K) bool: plane k belongs to group g.  Greedy, largest face first: each plane not
        yet grouped seeds a group holding every ungrouped plane within ``angle_deg`` of it."""
        cos = math.cos(math.radians(angle_deg))
        free = np.ones(len(self), dtype=bool)
        out = []
        for k in np.argsort(-self.areas, kind="stable"):
            if not free[k]:
                continue
            member = free & (self.normals @ self.normals[k] >= cos - 1e-12)
            free &= ~member
            out.append(member)
        return np.array(out)

    def height(self, p_O: np.ndarray) -> np.ndarray:
        """Height of points above each floor: (..., 3) -> (..., K), m (negative = below)."""
        return self.offsets - np.asarray(p_O, dtype=float) @ self.normals.T


def _support_vertices(points: np.ndarray) -> np.ndarray:
    """The points that can be lowest along some direction (their convex hull's vertices)."""
    try:
        return points[ConvexHull(points).vertices]
    except (QhullError, ValueError):   # flat or tiny point sets: keep them all
        return points


class SupportFilter:
    """Tests candidate hand poses against an object's resting planes.

    Parameters
    ----------
    hand : HandModel — the planner's kinematic hand (its collision sample points)
    planes : RestingPlanes — in O
    params : SupportParams
    """

    def __init__(self, hand: HandModel, planes: RestingPlanes, params: SupportParams):
        self.hand, self.planes, self.params = hand, planes, params
        #: (G, K) bool, the planes of each group (:meth:`RestingPlanes.groups`)
        self.groups = planes.groups(params.group_angle_deg)
        self._palm = _support_vertices(hand.palm_points)
        self._links = [[_support_vertices(p) for p in f.points] for f in hand.fingers]

    def _depth(self, X_OH: np.ndarray, q: np.ndarray, planes: np.ndarray | None = None) -> np.ndarray:
        """Deepest hand point below each floor: X_OH (B, 4, 4), q (B, n_q) -> (B, K), m
        (positive = below the floor by that much); ``planes`` (K,) bool, optional: only
        those floors (the others are +inf)."""
        keep = np.ones(len(self.planes), dtype=bool) if planes is None else np.asarray(planes, dtype=bool)
        N, o = self.planes.normals[keep], self.planes.offsets[keep]
        X_HB = self.hand.link_poses(q)                                    # (B, F, L, 4, 4)
        bodies = [(X_OH, self._palm)]
        for i, f in enumerate(self.hand.fingers):
            for j in range(f.n_joints):
                bodies.append((X_OH @ X_HB[:, i, j], self._links[i][j]))
        deepest = np.full((len(X_OH), len(o)), -np.inf)
        for X_OB, pts in bodies:
            d_B = np.swapaxes(X_OB[:, :3, :3], 1, 2) @ N.T                 # n_k in B: (B, 3, K)
            low = (pts @ d_B).max(axis=1)                                  # (B, P, K) -> (B, K)
            deepest = np.maximum(deepest, low + X_OB[:, :3, 3] @ N.T)
        out = np.full((len(X_OH), len(self.planes)), np.inf)
        out[:, keep] = deepest - o
        return out

    def preshape_planes(self, X_OH: np.ndarray, q_open: np.ndarray, planes: np.ndarray | None = None) -> np.ndarray:
        """(B, K) bool: the floors (of ``planes`` (K,) bool, default all) the open hand clears at
        the grasp and at the pregrasp, with an admissible approach direction."""
        X_OH = np.asarray(X_OH, dtype=float)
        q_open = np.asarray(q_open, dtype=float)
        p = self.params
        approach = X_OH[:, :3, 2]                                         # (B, 3), in O
        ok = -(approach @ self.planes.normals.T) <= p.max_approach_up     # up_k = -n_k
        if planes is not None:
            ok &= np.asarray(planes, dtype=bool)
        ok &= self._depth(X_OH, q_open, ok.any(axis=0)) <= p.max_overlap
        if p.approach_distance > 0.0:
            X_pre = X_OH.copy()
            X_pre[:, :3, 3] -= p.approach_distance * approach
            ok &= self._depth(X_pre, q_open, ok.any(axis=0)) <= p.max_overlap
        return ok

    def closed_planes(self, X_OH: np.ndarray, q_open: np.ndarray, q: np.ndarray,
                      planes: np.ndarray | None = None) -> np.ndarray:
        """(B, K) bool: the floors (of ``planes`` (K,) bool, default all) the hand clears at the
        planned angles and at the sweep's interior samples (the pre-shape end is
        :meth:`preshape_planes`)."""
        X_OH = np.asarray(X_OH, dtype=float)
        q_open, q = np.asarray(q_open, dtype=float), np.asarray(q, dtype=float)
        keep = np.ones(len(self.planes), dtype=bool) if planes is None else np.asarray(planes, dtype=bool)
        ok = self._depth(X_OH, q, keep) <= self.params.max_overlap
        n = self.params.sweep_samples
        for s in np.arange(1, n + 1) / (n + 1):
            ok &= self._depth(X_OH, q_open + s * (q - q_open), keep) <= self.params.max_overlap
        return ok

    def screen_batch_preshapes(self, X_OH: np.ndarray, q_open: np.ndarray, kept: np.ndarray,
                               batch_index: int) -> tuple[np.ndarray, np.ndarray]:
        """A sampler's first screen of one candidate batch (B candidates): which planes of the
        batch's group (``groups[batch_index % len(groups)]``: the groups take turns, batch by
        batch) the open hand of each candidate in ``kept`` (indices) clears.
        -> (planes (B, K) bool, False outside ``kept``; the indices of ``kept`` that clear one)."""
        planes = np.zeros((len(X_OH), len(self.planes)), dtype=bool)
        group = self.groups[batch_index % len(self.groups)]
        planes[kept] = self.preshape_planes(X_OH[kept], q_open[kept], group)
        return planes, kept[planes[kept].any(axis=1)]

    def screen_closings(self, planes: np.ndarray, X_OH: np.ndarray, q_open: np.ndarray,
                        q: np.ndarray) -> np.ndarray:
        """The second screen, after closing: (M,) bool, whether each of M closed candidates
        clears, at the planned angles ``q`` and on the sweep, one of the planes it cleared in
        its pre-shape (``planes`` (M, K) bool)."""
        return (planes & self.closed_planes(X_OH, q_open, q, planes.any(axis=0))).any(axis=1)

    def clear_planes(self, X_OH: np.ndarray, q_open: np.ndarray, q: np.ndarray) -> np.ndarray:
        """(B, K) bool: the floors each grasp passes every test on (pre-shape at the grasp and the
        pregrasp, approach, closing sweep, planned angles): what the planners keep a grasp for."""
        ok = self.preshape_planes(X_OH, q_open)
        ok[ok.any(axis=1)] &= self.closed_planes(np.asarray(X_OH)[ok.any(axis=1)],
                                                 np.asarray(q_open)[ok.any(axis=1)],
                                                 np.asarray(q)[ok.any(axis=1)])
        return ok


@dataclass(frozen=True)
class GroupCensus:
    """One resting-plane group of a database: ``down`` (3,) the largest face's outward normal
    in O, ``area`` m² of its faces, ``n_planes``, ``n_clear`` grasps that clear one of its planes
    and ``n_force_closure`` of those in force closure (the standard and the expanded metric)."""

    down: tuple
    area: float
    n_planes: int
    n_clear: int
    n_force_closure_standard: int
    n_force_closure_expanded: int


def census(filt: SupportFilter, X_OH: np.ndarray, q_open: np.ndarray, q: np.ndarray,
           fc_standard: np.ndarray, fc_expanded: np.ndarray) -> list[GroupCensus]:
    """Per resting-plane group (:attr:`SupportFilter.groups`), how many of the grasps (B of them:
    ``X_OH`` (B, 4, 4), ``q_open`` and ``q`` (B, n_q), ``fc_*`` (B,) bool) clear it, and how many
    of those are in force closure.  A grasp may clear several groups."""
    ok = filt.clear_planes(X_OH, q_open, q) if len(X_OH) else np.zeros((0, len(filt.planes)), bool)
    fc_s, fc_e = np.asarray(fc_standard, dtype=bool), np.asarray(fc_expanded, dtype=bool)
    out = []
    for member in filt.groups:
        clear = ok[:, member].any(axis=1)
        k = int(np.argmax(np.where(member, filt.planes.areas, -np.inf)))
        out.append(GroupCensus(tuple(float(x) for x in filt.planes.normals[k]),
                               float(filt.planes.areas[member].sum()), int(member.sum()),
                               int(clear.sum()), int((clear & fc_s).sum()), int((clear & fc_e).sum())))
    return out
