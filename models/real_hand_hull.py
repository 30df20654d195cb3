"""Convex hulls whose tetrahedra Drake's compliant hydroelastic contact can clip.

Drake gives a compliant ``Convex`` a volume mesh of one tetrahedron per hull
triangle, all sharing the hull's centroid (``MakeConvexVolumeMesh``). When a
rigid triangle meets that mesh, it is clipped by the four face planes of each
tetrahedron it overlaps, each plane built from the *unnormalised* cross product
of two face edges; a plane whose cross product is shorter than 1e-10 m^2 throws
("Cannot instantiate plane from normal ..."). Cutting a link mesh by planes
leaves hull vertices nanometres apart (two mesh edges crossing a cut plane side
by side) and nearly collinear ones, whose triangles and centroid faces are such
slivers (and clusters of vertices a few micrometres apart make tiny triangles).

:func:`sliver_free` removes, one at a time, the hull vertex of a thin face that
lies closest to the hull of the others, until every face of the triangles Drake
itself makes of the hull (``Convex.GetConvexHull``'s polygons, fanned from their
first vertex as ``MakeTriangleFromPolygonMesh`` does) and of their centroid
tetrahedra has a cross product of at least :data:`MIN_FACE_CROSS`. A removed
vertex lies within :data:`MAX_DROP` of the hull that replaces it, so the surface
moves inward by at most that much there. The vertices are checked as the OBJ
stores them (9 significant digits).
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import nnls
from scipy.spatial import ConvexHull, cKDTree

from ncgrasp.models.real_hand_meshes import obj_text

#: m^2, smallest |(B - A) x (C - A)| of any face of Drake's hull triangles and centroid tetrahedra
#: (10x Drake's 1e-10 plane threshold; the vertices are fixed, so the margin is for rounding only)
MIN_FACE_CROSS = 1e-9
#: m, a vertex farther than this outside the hull of the others is never removed
MAX_DROP = 0.05e-3


def face_crosses(vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(t, 4) |cross| [m^2] of each triangle (v0, v1, v2) and of its three centroid faces.

    vertices : (v, 3) [m]; triangles : (t, 3) int, outward. The centroid is the enclosed
    volume's, as Drake's ``MakeConvexVolumeMesh`` computes it."""
    a, b, c = (vertices[triangles[:, k]] for k in range(3))
    six = np.einsum("ij,ij->i", np.cross(a, b), c)
    centre = (six[:, None] * (a + b + c)).sum(axis=0) / (4.0 * six.sum())
    faces = [(a, b, c), (centre, a, b), (centre, b, c), (centre, c, a)]
    return np.stack([np.linalg.norm(np.cross(q - p, r - p), axis=1) for p, q, r in faces], axis=1)


def distance_outside_hull(point: np.ndarray, others: np.ndarray, near: int = 40, weight: float = 1e3) -> float:
    """Distance [m] from ``point`` to the hull of its ``near`` nearest ``others``: an upper bound
    of its distance to the hull of all ``others`` (non-negative least squares over convex weights,
    the unit-sum row weighted by ``weight``)."""
    idx = cKDTree(others).query(point, k=min(near, len(others)))[1]
    V = others[np.atleast_1d(idx)]
    scale = float(np.linalg.norm(V - point, axis=1).max()) or 1.0
    A = np.vstack([(V - point).T / scale, weight * np.ones(len(V))])
    b = np.concatenate([np.zeros(3), [weight]])
    lam = nnls(A, b)[0]
    return float(np.linalg.norm(lam @ V - point))


def _stored(points: np.ndarray) -> np.ndarray:
    """``points`` rounded as :func:`ncgrasp.models.real_hand_meshes.obj_text` writes them."""
    return np.array([[float(f"{x:.9g}") for x in p] for p in points])


def drake_triangles(points: np.ndarray) -> np.ndarray:
    """(t, 3) indices into ``points`` (n, 3) [m] of the triangles Drake makes of their hull."""
    # pydrake only here (the generator's check): planning imports this package without Drake
    from pydrake.common import MemoryFile
    from pydrake.geometry import Convex, InMemoryMesh
    hull = ConvexHull(points)
    text = obj_text(points, hull.simplices, "hull")
    polygons = Convex(InMemoryMesh(mesh_file=MemoryFile(text, ".obj", "piece"))).GetConvexHull()
    V = np.array([polygons.vertex(i) for i in range(polygons.num_vertices())])
    index = cKDTree(points).query(V)[1]
    tris = []
    for f in range(polygons.num_faces()):
        poly = polygons.element(f)
        ring = [int(index[poly.vertex(k)]) for k in range(poly.num_vertices())]
        tris.extend((ring[0], ring[k - 1], ring[k]) for k in range(2, len(ring)))
    return np.array(tris)


def sliver_free(points: np.ndarray) -> np.ndarray:
    """The hull vertices of ``points`` (n, 3) [m] without the thin-face-making ones, as stored.

    Returns (v, 3): vertices whose hull, as Drake triangulates it, has every triangle and
    centroid face with ``|cross| >= MIN_FACE_CROSS``. Raises ValueError if that needs
    moving the surface by more than :data:`MAX_DROP`."""
    pts = _stored(points[ConvexHull(points).vertices])
    while True:
        pts = pts[np.unique(ConvexHull(pts).simplices)]      # the set the OBJ stores
        tri = drake_triangles(pts)
        thin = np.any(face_crosses(pts, tri) < MIN_FACE_CROSS, axis=1)
        if not np.any(thin):
            return pts
        candidates = np.unique(tri[thin])
        drops = [distance_outside_hull(pts[k], np.delete(pts, k, axis=0)) for k in candidates]
        best = int(np.argmin(drops))
        if drops[best] > MAX_DROP:
            raise ValueError(f"a thin hull face needs a {drops[best] * 1e3:.3f} mm move (> MAX_DROP)")
        pts = np.delete(pts, candidates[best], axis=0)
