"""Directional curvature kappa (the paper's nabla g'_v) and concave mesh edges.

Definition (DESIGN.md): at a surface point p with unit OUTWARD normal n, read
the surface along a unit tangent direction v as the height function
``g_v(s)`` = height along n above the tangent plane of the surface point at
tangent coordinate ``s v``. Then::

    kappa_v = (g_v'(h) - g_v'(0)) / h

with h a hand-dependent step (about a finger pad's size). Concave
(negative-curvature) surfaces bend up towards +n and give kappa > 0. For the
curve x = alpha y^2 + c at (c, 0), kappa = 2 alpha along +y and -y; for
x = alpha y^3 + c, kappa = 3 alpha h along +y and -3 alpha h along -y.

Three evaluators:

* :func:`kappa_height_function` -- a height function over the tangent plane;
* :func:`kappa_implicit` -- an implicit surface/curve phi(x) = 0 (phi < 0 inside);
* :func:`mesh_kappa` -- a triangle mesh, from the mesh's own section polyline
  (see :mod:`ncgrasp.planning.metric.mesh_section`).

Derivatives of analytic functions are central differences with step
``delta = h / 4`` (default), which is exact for polynomials up to degree 3 in
the difference g'(h) - g'(0).

:func:`concave_edges` finds the mesh edges whose two faces meet concavely
beyond an angle threshold (the paper's Fig. 6).

Only numpy and trimesh are imported.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from ncgrasp.planning.metric.mesh_section import section_kappa
from ncgrasp.planning.metric.section_batch import section_kappa_batch

#: default step h for the Dora Hand: about a finger pad's size, m
DEFAULT_H = 0.01
#: default concave-edge threshold: bending angle between the two face normals, rad (2 degrees;
#: a smooth concavity tessellated finer than this per edge is not reported)
DEFAULT_CONCAVE_ANGLE = float(np.deg2rad(2.0))


def _check_h(h: float) -> float:
    if not np.isfinite(h) or h <= 0:
        raise ValueError(f"step h must be a finite number > 0, got {h}")
    return float(h)


def _delta(h: float, delta: float | None) -> float:
    d = h / 4.0 if delta is None else float(delta)
    if not np.isfinite(d) or d <= 0:
        raise ValueError(f"difference step delta must be > 0, got {delta}")
    return d


def kappa_height_function(
    height: Callable[[np.ndarray], np.ndarray],
    directions,
    h: float = DEFAULT_H,
    delta: float | None = None,
) -> np.ndarray:
    """kappa along tangent directions for a surface given as a height function.

    Parameters
    ----------
    height : callable, (k, d-1) tangent-plane coordinates -> (k,) heights
        Height of the surface along the outward normal above the tangent
        plane at p; ``height(0) = 0``. For curves (2D), d-1 = 1.
    directions : (m, d-1) float, unit tangent-plane directions v_j (for 2D a
        (m,) array of +1/-1 is accepted).
    h : step, m.
    delta : central-difference step for g', default h / 4.

    Returns
    -------
    kappa : (m,) float, 1/m.
    """
    h = _check_h(h)
    dl = _delta(h, delta)
    v = np.asarray(directions, dtype=float)
    if v.ndim == 1:
        v = v[:, None]
    if v.ndim != 2 or not np.all(np.isfinite(v)):
        raise ValueError("directions must be a finite (m, d-1) array")
    v = v / np.linalg.norm(v, axis=1, keepdims=True)
    s = np.array([-dl, dl, h - dl, h + dl])
    x = s[None, :, None] * v[:, None, :]  # (m, 4, d-1)
    g = np.asarray(height(x.reshape(-1, v.shape[1])), dtype=float).reshape(v.shape[0], 4)
    g0 = (g[:, 1] - g[:, 0]) / (2 * dl)
    gh = (g[:, 3] - g[:, 2]) / (2 * dl)
    return (gh - g0) / h


def _grad(phi, x: np.ndarray, eps: float) -> np.ndarray:
    d = x.shape[0]
    pts = np.concatenate([x + eps * np.eye(d), x - eps * np.eye(d)])
    vals = np.asarray(phi(pts), dtype=float)
    return (vals[:d] - vals[d:]) / (2 * eps)


def kappa_implicit(
    phi: Callable[[np.ndarray], np.ndarray],
    point,
    directions,
    h: float = DEFAULT_H,
    normal=None,
    delta: float | None = None,
    newton_iters: int = 30,
) -> np.ndarray:
    """kappa along tangent directions for an implicit surface/curve ``phi(x) = 0``.

    The section of the surface by the plane through p spanned by n and v is
    solved for its height ``g(s)`` (phi(p + s v + g n) = 0, Newton's method
    from g = 0), then kappa = (g'(h) - g'(0)) / h by central differences.

    Parameters
    ----------
    phi : callable, (k, d) points -> (k,) values; phi < 0 inside, > 0 outside.
    point : (d,) float, a point on the surface, m (d = 2 or 3).
    directions : (m, d) float, tangent directions (projected onto the tangent
        plane and normalized here).
    h : step, m.
    normal : (d,) float, optional outward unit normal; default grad(phi)/|grad(phi)|.
    delta : central-difference step for g', default h / 4.
    newton_iters : maximum Newton iterations per height value.

    Returns
    -------
    kappa : (m,) float, 1/m.
    """
    h = _check_h(h)
    dl = _delta(h, delta)
    p = np.asarray(point, dtype=float)
    if p.ndim != 1 or p.shape[0] not in (2, 3):
        raise ValueError(f"point must have length 2 or 3, got shape {p.shape}")
    fd = 1e-3 * dl
    if normal is None:
        n = _grad(phi, p, fd)
    else:
        n = np.asarray(normal, dtype=float)
    n = n / np.linalg.norm(n)
    v = np.asarray(directions, dtype=float)
    if v.ndim != 2 or v.shape[1] != p.shape[0]:
        raise ValueError(f"directions must be an (m, {p.shape[0]}) array")
    v = v - (v @ n)[:, None] * n[None, :]
    v = v / np.linalg.norm(v, axis=1, keepdims=True)
    s = np.array([-dl, dl, h - dl, h + dl])
    base = p[None, None, :] + s[None, :, None] * v[:, None, :]  # (m, 4, d)
    base = base.reshape(-1, p.shape[0])
    z = np.zeros(base.shape[0])
    for _ in range(newton_iters):
        f0 = np.asarray(phi(base + z[:, None] * n), dtype=float)
        fp = np.asarray(phi(base + (z + fd)[:, None] * n), dtype=float)
        fm = np.asarray(phi(base + (z - fd)[:, None] * n), dtype=float)
        dz = f0 / ((fp - fm) / (2 * fd))
        z = z - dz
        if np.all(np.abs(dz) < 1e-15 * max(1.0, np.max(np.abs(p)))):
            break
    g = z.reshape(v.shape[0], 4)
    g0 = (g[:, 1] - g[:, 0]) / (2 * dl)
    gh = (g[:, 3] - g[:, 2]) / (2 * dl)
    return (gh - g0) / h


def mesh_kappa(mesh, point, normal, directions, h: float = DEFAULT_H, window: float | None = None) -> np.ndarray:
    """kappa along tangent directions at a point of a triangle mesh.

    For each direction v the mesh is cut by the plane through p spanned by n
    and v; the connected section polyline through p is read in coordinates
    (s along v, z along n). The slope g' at arc length sigma is the slope of
    the chord between the polyline points at sigma - W and sigma + W (the mean
    tangent over a window of half-width W, robust to the tessellation), and
    kappa = (g'(s = h) - g'(s = 0)) / h. See :mod:`ncgrasp.planning.metric.mesh_section`.

    Parameters
    ----------
    mesh : trimesh.Trimesh, ideally watertight, m.
    point : (3,) float, a point on (or within round-off of) the surface, mesh frame.
    normal : (3,) float, unit outward normal at the point.
    directions : (m, 3) float, tangent directions (projected onto the tangent
        plane and normalized here).
    h : step, m (default :data:`DEFAULT_H`).
    window : chord half-width W, m; default max(h / 2, 2 x the longest section
        segment near p), never across a sharp turn (see :mod:`ncgrasp.planning.metric.mesh_section`).

    Returns
    -------
    kappa : (m,) float, 1/m (positive = concave).
    """
    # one contact: the reference path is as fast as the batched one or faster (the batch's
    # lockstep machinery pays off from a few contacts per call on: use mesh_kappa_batch)
    return section_kappa(mesh, point, normal, directions, _check_h(h), window)


def mesh_kappa_batch(mesh, points, normals, directions, h: float = DEFAULT_H,
                     window: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """:func:`mesh_kappa` at many contacts of one mesh at once (the same values, faster
    from a few contacts per call on).

    Parameters
    ----------
    mesh : trimesh.Trimesh, m.
    points : (c, 3) float, points on the surface, mesh frame, m.
    normals : (c, 3) float, unit outward normals.
    directions : (c, m, 3) float, tangent directions of each contact.
    h, window : as :func:`mesh_kappa`.

    Returns
    -------
    kappa : (c, m) float, 1/m (NaN rows where ``ok`` is False).
    ok : (c,) bool, False where :func:`mesh_kappa` would raise ValueError because a
        section plane does not cut the mesh near the point.
    """
    return section_kappa_batch(mesh, points, normals, directions, _check_h(h), window)


@dataclass(frozen=True)
class ConcaveEdges:
    """Mesh edges whose adjacent faces meet concavely.

    Attributes
    ----------
    edges : (e, 2) int, vertex indices of each edge.
    faces : (e, 2) int, the two adjacent faces.
    points : (e, 2, 3) float, edge endpoints, mesh frame, m.
    face_normals : (e, 2, 3) float, unit outward normals of the two faces.
    dihedral_angles : (e,) float, bending angle between the two face normals, rad
        (0 = flat; the interior dihedral angle is pi + this value).
    """

    edges: np.ndarray
    faces: np.ndarray
    points: np.ndarray
    face_normals: np.ndarray
    dihedral_angles: np.ndarray

    def __len__(self) -> int:
        return int(self.edges.shape[0])

    @property
    def lengths(self) -> np.ndarray:
        """(e,) float, edge lengths, m."""
        return np.linalg.norm(self.points[:, 1] - self.points[:, 0], axis=1)

    @property
    def normals(self) -> np.ndarray:
        """(e, 3) float, unit mean of the two face normals (the edge's outward normal)."""
        s = self.face_normals.sum(axis=1)
        return s / np.linalg.norm(s, axis=1, keepdims=True)

    def point_on(self, edge_index: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Points at fractions t (n,) in [0, 1] along edges edge_index (n,) int: (n, 3), m."""
        a, b = self.points[edge_index, 0], self.points[edge_index, 1]
        return a + np.asarray(t, dtype=float)[:, None] * (b - a)

    def sample(self, rng: np.random.Generator, size: int | None = None, weights: np.ndarray | None = None):
        """Sample points on the concave edges, uniformly by length (or by given edge weights).

        Parameters
        ----------
        rng : numpy Generator (explicit seed).
        size : number of samples; None for one sample.
        weights : (E,) float >= 0, not all 0, optional — the probability of an edge is
            proportional to it (default: the edge lengths); the point is uniform along the edge.

        Returns
        -------
        points : (3,) or (size, 3) float, m.
        edge_index : int or (size,) int, the edge each point lies on.
        """
        if len(self) == 0:
            raise ValueError("no concave edges to sample from")
        if not isinstance(rng, np.random.Generator):
            raise TypeError("rng must be a numpy.random.Generator")
        n = 1 if size is None else int(size)
        w = self.lengths if weights is None else np.asarray(weights, dtype=float)
        if w.shape != (len(self),) or not np.all(np.isfinite(w)) or np.any(w < 0) or not w.sum() > 0:
            raise ValueError(f"weights must be {len(self)} finite values >= 0, not all 0")
        idx = rng.choice(len(self), size=n, p=w / w.sum())
        pts = self.point_on(idx, rng.random(n))
        if size is None:
            return pts[0], int(idx[0])
        return pts, idx


def concave_edges(mesh, angle_threshold: float = DEFAULT_CONCAVE_ANGLE) -> ConcaveEdges:
    """Edges of a mesh whose adjacent faces meet concavely beyond a threshold.

    Uses trimesh's face adjacency: an edge is concave when the opposite vertex
    of one face lies above the plane of the other (not
    ``face_adjacency_convex``) and the bending angle between the face normals
    exceeds ``angle_threshold``.

    Parameters
    ----------
    mesh : trimesh.Trimesh with consistent outward winding.
    angle_threshold : rad, >= 0 (default 2 degrees).

    Returns
    -------
    ConcaveEdges
    """
    if not np.isfinite(angle_threshold) or angle_threshold < 0:
        raise ValueError(f"angle_threshold must be a finite angle >= 0 rad, got {angle_threshold}")
    adj = np.asarray(mesh.face_adjacency, dtype=int).reshape(-1, 2)
    angles = np.asarray(mesh.face_adjacency_angles, dtype=float)
    convex = np.asarray(mesh.face_adjacency_convex, dtype=bool)
    sel = (~convex) & (angles > angle_threshold)
    edges = np.asarray(mesh.face_adjacency_edges, dtype=int).reshape(-1, 2)[sel]
    faces = adj[sel]
    return ConcaveEdges(
        edges=edges,
        faces=faces,
        points=np.asarray(mesh.vertices, dtype=float)[edges].reshape(-1, 2, 3),
        face_normals=np.asarray(mesh.face_normals, dtype=float)[faces].reshape(-1, 2, 3),
        dihedral_angles=angles[sel],
    )
