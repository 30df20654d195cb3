"""Compiled loops of the executability check: a body's point cells against one box.

The check (:mod:`.executable`) asks, for one hand body at N poses and one workcell box,
for the smallest signed distance of the body's sample points to the box.  The numpy
form of that question builds (N, C, 3) arrays of transformed cell centres and runs a
dozen array passes over them (the change of frame, ``abs``, the clamps, the squares and
the root); these loops do the same arithmetic per point in registers, in one pass,
without temporaries (numba, ``cache=True``: compiled once per installation).

Every pose here is the body's pose in the box's own frame B (``X_B``, (N, 4, 4)), whose
half sizes are ``half`` (3,) m; a point ``p`` of the body maps to ``R p + t``.  The
results equal the numpy path's up to rounding (the products are summed in the same
order; ``tests/test_retrieval_executable.py`` holds them together), and ties go to the
first cell and the first member, as ``numpy.argmin``'s do.
"""
from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["cell_bounds", "closest_samples"]


@numba.njit(cache=True, inline="always")
def _box_distance(x: float, y: float, z: float, half: np.ndarray) -> float:
    """Signed distance (m) of the point (x, y, z) in B to the box of half sizes ``half``."""
    q0 = abs(x) - half[0]
    q1 = abs(y) - half[1]
    q2 = abs(z) - half[2]
    inside = min(max(max(q0, q1), q2), 0.0)
    a = max(q0, 0.0)
    b = max(q1, 0.0)
    c = max(q2, 0.0)
    return math.sqrt(a * a + b * b + c * c) + inside


@numba.njit(cache=True, inline="always")
def _moved(X: np.ndarray, i: int, x: float, y: float, z: float):
    """The point (x, y, z) of the body at pose ``X[i]``, in B."""
    return (x * X[i, 0, 0] + y * X[i, 0, 1] + z * X[i, 0, 2] + X[i, 0, 3],
            x * X[i, 1, 0] + y * X[i, 1, 1] + z * X[i, 1, 2] + X[i, 1, 3],
            x * X[i, 2, 0] + y * X[i, 2, 1] + z * X[i, 2, 2] + X[i, 2, 3])


@numba.njit(cache=True)
def cell_bounds(centers: np.ndarray, radii: np.ndarray, X: np.ndarray, half: np.ndarray):
    """Per pose, the cells' distance bounds.

    Parameters
    ----------
    centers : (C, 3) float, cell centres in the body frame (m)
    radii : (C,) float, cell radii (m)
    X : (N, 4, 4) float, the body's poses in B
    half : (3,) float, the box's half sizes (m)

    Returns
    -------
    k_up : (N,) int, the cell of smallest upper bound (centre distance + radius)
    upper : (N,) float, that bound (m): some sample is at most this far
    lower : (N,) float, the smallest lower bound (centre distance - radius) (m): no sample is nearer
    """
    n = X.shape[0]
    k_up = np.zeros(n, np.int64)
    upper = np.empty(n)
    lower = np.empty(n)
    for i in range(n):
        best_up = np.inf
        best_lo = np.inf
        best_k = 0
        for c in range(centers.shape[0]):
            x, y, z = _moved(X, i, centers[c, 0], centers[c, 1], centers[c, 2])
            d = _box_distance(x, y, z, half)
            if d + radii[c] < best_up:
                best_up = d + radii[c]
                best_k = c
            if d - radii[c] < best_lo:
                best_lo = d - radii[c]
        k_up[i] = best_k
        upper[i] = best_up
        lower[i] = best_lo
    return k_up, upper, lower


@numba.njit(cache=True)
def closest_samples(points: np.ndarray, members: np.ndarray, centers: np.ndarray, radii: np.ndarray,
                    X: np.ndarray, half: np.ndarray, threshold: float):
    """Per pose, the smallest sample distance where it is at most ``threshold``
    (:meth:`ncgrasp.planning.grasp.hand.PointCells.closest_sample` against the box).

    A cell whose lower bound exceeds ``threshold`` counts with that bound; the others with
    their members' exact smallest distance.

    Parameters
    ----------
    points : (n, 3) float, the body's sample points (m, body frame)
    members : (C, M) int, each cell's point indices (short cells padded by repetition)
    centers, radii, X, half : as :func:`cell_bounds`
    threshold : float, m

    Returns
    -------
    gap : (N,) float, exact where <= threshold, else a lower bound above it (m)
    point : (N, 3) float, the attaining sample in B where exact, NaN elsewhere
    """
    n = X.shape[0]
    gap = np.empty(n)
    point = np.full((n, 3), np.nan)
    for i in range(n):
        best = np.inf
        bx = by = bz = np.nan
        for c in range(centers.shape[0]):
            x, y, z = _moved(X, i, centers[c, 0], centers[c, 1], centers[c, 2])
            d = _box_distance(x, y, z, half) - radii[c]
            px = py = pz = np.nan
            if d <= threshold:
                d = np.inf
                for m in range(members.shape[1]):
                    k = members[c, m]
                    x, y, z = _moved(X, i, points[k, 0], points[k, 1], points[k, 2])
                    e = _box_distance(x, y, z, half)
                    if e < d:
                        d = e
                        px, py, pz = x, y, z
            if d < best:
                best = d
                bx, by, bz = px, py, pz
        gap[i] = best
        point[i, 0] = bx
        point[i, 1] = by
        point[i, 2] = bz
    return gap, point
