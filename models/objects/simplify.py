"""Stage 2b of the object generator: each convex piece with fewer vertices, within a stated distance.

The constructive pieces are the CSG's own tessellated primitives: a duck ellipsoid of 48
circular segments has ~1000 hull triangles. The station makes the objects' pieces rigid
hydroelastic, and the cost of a contact surface against the compliant hand or bin grows
with the rigid piece's triangles. So the generator thins every piece's vertex set:

- **Vertex removal only.** A piece's new vertices are a subset of its old ones, so the new
  hull lies inside the old one: the pieces never fill space the object does not have
  (their union only shrinks).
- **Bounded error.** Every vertex of the original piece lies within ``tolerance`` of the
  new hull (the exact distance, by non-negative least squares over all of its vertices):
  the surface moves inward by at most that much anywhere. The generator uses
  :data:`PIECE_TOLERANCE`, 0.5 mm, the bound issue 24 sets for the hand's pieces on their
  gripping faces.
- **Seams kept.** A vertex on another piece of the same object (within
  :data:`SEAM_DISTANCE` of its boundary) is never removed. Where two pieces share a face
  (the bottle's neck on its body, the DoraLogo's slabs), removing such a vertex would open
  a gap between them that the object does not have.
- **Drake-safe faces.** The result goes through
  :func:`ncgrasp.models.real_hand_hull.sliver_free` (no thin triangle in the hull Drake
  makes; at most 0.05 mm more).

Each round takes the removable vertices that lie closest to the hull of the others (an
upper bound over their 40 nearest neighbours), below ``ROUND_FRACTION * tolerance``, no two
of them on one hull triangle; it keeps the round only if the exact check passes, else it
retries with the first half of the batch, else it stops. Deterministic for given inputs.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull

from ncgrasp.models.real_hand_hull import distance_outside_hull, sliver_free

#: m, how far a simplified piece may lie inside its original anywhere (its vertices' distance)
PIECE_TOLERANCE = 0.5e-3
#: m, a vertex this close to another piece's boundary is a seam vertex (never removed)
SEAM_DISTANCE = 1e-6
#: a round removes vertices whose estimated drop is below this fraction of the tolerance
ROUND_FRACTION = 0.9


def hull_vertices(points: np.ndarray) -> np.ndarray:
    """(v, 3) [m]: the vertices of the convex hull of ``points`` (n, 3), in input order."""
    return points[np.sort(ConvexHull(points).vertices)]


def deviation(original: np.ndarray, simplified: np.ndarray) -> np.ndarray:
    """(n,) [m]: exact distance of each of ``original`` (n, 3) outside the hull of ``simplified``
    (m, 3); 0 for a point inside it."""
    planes = ConvexHull(simplified).equations
    bound = (original @ planes[:, :3].T + planes[:, 3]).max(axis=1)
    out = np.zeros(len(original))
    for i in np.flatnonzero(bound > 1e-12):
        out[i] = distance_outside_hull(original[i], simplified, near=len(simplified))
    return out


def seam_vertices(points: np.ndarray, others: list[np.ndarray]) -> np.ndarray:
    """(n,) bool: which of ``points`` (n, 3) [m] lie on the boundary of one of the convex hulls of
    ``others`` (each (k, 3) [m]), within :data:`SEAM_DISTANCE`."""
    seam = np.zeros(len(points), bool)
    for other in others:
        planes = ConvexHull(other).equations
        signed = (points @ planes[:, :3].T + planes[:, 3]).max(axis=1)
        seam |= np.abs(signed) <= SEAM_DISTANCE
    return seam


def _round_batch(points: np.ndarray, fixed: np.ndarray, limit: float) -> list[int]:
    """Indices to remove in one round: cheapest estimated drop first, below ``limit`` [m], no two
    sharing a hull triangle, never a ``fixed`` one."""
    drops = np.array([np.inf if fixed[k] else distance_outside_hull(points[k], np.delete(points, k, axis=0))
                      for k in range(len(points))])
    neighbours = [set() for _ in points]
    for triangle in ConvexHull(points).simplices:
        for k in triangle:
            neighbours[k].update(triangle)
    batch, blocked = [], set()
    for k in np.argsort(drops, kind="stable"):
        if drops[k] > limit:
            break
        if k not in blocked:
            batch.append(int(k))
            blocked.update(neighbours[k])
    return batch


def simplify_piece(points: np.ndarray, tolerance: float, fixed: np.ndarray | None = None) -> np.ndarray:
    """The vertices (m, 3) [m] of a simplified convex piece.

    points : (n, 3) [m], the piece's hull vertices; tolerance [m] > 0, the largest distance of any
    of ``points`` outside the result; fixed : (n,) bool, vertices never removed (default none).
    The result is a subset of ``points`` before :func:`sliver_free`, which may drop up to
    0.05 mm more and rounds to the 9 significant digits an OBJ stores."""
    if tolerance <= 0:
        raise ValueError(f"tolerance must be positive, got {tolerance}")
    points = np.asarray(points, float)
    fixed = np.zeros(len(points), bool) if fixed is None else np.asarray(fixed, bool).copy()
    if fixed.shape != (len(points),):
        raise ValueError(f"fixed has shape {fixed.shape}, expected ({len(points)},)")
    current, keep_fixed = points, fixed
    while True:
        batch = _round_batch(current, keep_fixed, ROUND_FRACTION * tolerance)
        accepted = None
        for attempt in (batch, batch[: len(batch) // 2]):
            if not attempt:
                break
            trial = np.delete(current, attempt, axis=0)
            if deviation(points, trial).max() <= tolerance:
                accepted = attempt
                break
        if accepted is None:
            break
        current, keep_fixed = np.delete(current, accepted, axis=0), np.delete(keep_fixed, accepted)
    return sliver_free(current)


def simplify_pieces(pieces: list[np.ndarray], tolerance: float = PIECE_TOLERANCE) -> list[np.ndarray]:
    """Every piece of one object simplified (:func:`simplify_piece`), its seam vertices on the other
    pieces kept. pieces : list of (n_i, 3) [m] point sets, each a convex piece; returns the same
    number of (m_i, 3) vertex arrays, in order."""
    hulls = [hull_vertices(np.asarray(p, float)) for p in pieces]
    return [simplify_piece(h, tolerance, seam_vertices(h, hulls[:i] + hulls[i + 1:]))
            for i, h in enumerate(hulls)]
