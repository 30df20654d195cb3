"""The gripping faces of the real Dora Hand's links, as height maps seen from the closing side.

Definition (used by the generator to place its cuts and, re-implemented, by
``tests/test_real_hand_model.py`` to check the pieces): look at a link along
``-n`` (n = its closing direction, the outward normal of its gripping face) on a
grid of spacing :data:`SPACING` over the plane normal to n. At each grid point
the mesh's first hit has height ``h = n . p``. The point is on the **gripping
face** when

1. the hit triangle faces the closing side (its normal within 45 deg of n);
2. it lies within :data:`DEPTH` of the link's outermost point along n (the pad,
   the shell around it and the first millimetres of the rounded ends);
3. a ball of radius :data:`BALL` moving along -n touches it (h is within
   0.05 mm of the morphological closing of the height map by that ball: recesses
   narrower than the ball are not gripping surface);
4. it is outside the palm (a back link) / between the fingers (the palm): the
   ``keep`` mask the caller passes.

A piece set fits when, at every gripping-face point, the height of the pieces'
union differs from the mesh's by at most the tolerance (a bound on the distance
from the mesh point to the pieces' surface along n, and on how far the pieces
protrude there).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

SPACING = 0.5e-3
DEPTH = 3e-3
BALL = 5e-3
FACING_COS = float(np.cos(np.radians(45.0)))
CLOSING_TOL = 0.05e-3


@dataclass(frozen=True)
class View:
    """A raster frame: ``u = p . l``, ``v = p . m``, ``h = p . n`` (n, l, m orthonormal), grid origin ``lo``."""

    n: np.ndarray
    l: np.ndarray
    m: np.ndarray
    lo: np.ndarray
    shape: tuple[int, int]

    @staticmethod
    def of(vertices: np.ndarray, n: np.ndarray, l: np.ndarray) -> "View":
        n = n / np.linalg.norm(n)
        l = l - n * (l @ n)
        l = l / np.linalg.norm(l)
        m = np.cross(n, l)
        uv = np.stack([vertices @ l, vertices @ m], axis=1)
        lo = uv.min(axis=0) - 2 * SPACING
        shape = tuple(int(k) for k in np.ceil((uv.max(axis=0) + 2 * SPACING - lo) / SPACING) + 1)
        return View(n, l, m, lo, shape)

    def points(self, H: np.ndarray) -> np.ndarray:
        """(nu, nv, 3) points of a height map in the link frame (heights -inf -> 0)."""
        u = self.lo[0] + SPACING * np.arange(self.shape[0])
        v = self.lo[1] + SPACING * np.arange(self.shape[1])
        h = np.where(np.isfinite(H), H, 0.0)
        return u[:, None, None] * self.l + v[None, :, None] * self.m + h[..., None] * self.n


def height_map(view: View, vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(H, cos): per grid point the largest height of the surface and the cosine between the hit
    triangle's normal and n; -inf / 0 where no triangle covers the point."""
    P = np.stack([vertices @ view.l, vertices @ view.m, vertices @ view.n], axis=1)
    H = np.full(view.shape, -np.inf)
    C = np.zeros(view.shape)
    T = P[faces]
    cross = np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0])
    norm = np.linalg.norm(cross, axis=1)
    for k in np.nonzero(np.abs(cross[:, 2]) > 1e-14)[0]:
        a, b, c = T[k]
        i0, j0 = np.ceil((np.minimum(np.minimum(a, b), c)[:2] - view.lo) / SPACING).astype(int)
        i1, j1 = np.floor((np.maximum(np.maximum(a, b), c)[:2] - view.lo) / SPACING).astype(int)
        i0, j0, i1, j1 = max(i0, 0), max(j0, 0), min(i1, view.shape[0] - 1), min(j1, view.shape[1] - 1)
        if i1 < i0 or j1 < j0:
            continue
        uu, vv = np.meshgrid(view.lo[0] + SPACING * np.arange(i0, i1 + 1),
                             view.lo[1] + SPACING * np.arange(j0, j1 + 1), indexing="ij")
        d = cross[k, 2]
        w1 = ((uu - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (vv - a[1])) / d
        w2 = ((b[0] - a[0]) * (vv - a[1]) - (uu - a[0]) * (b[1] - a[1])) / d
        w0 = 1 - w1 - w2
        h = w0 * a[2] + w1 * b[2] + w2 * c[2]
        sub, csub = H[i0:i1 + 1, j0:j1 + 1], C[i0:i1 + 1, j0:j1 + 1]
        better = (w0 >= -1e-9) & (w1 >= -1e-9) & (w2 >= -1e-9) & (h > sub)
        sub[better] = h[better]
        csub[better] = abs(d) / norm[k]
    return H, C


def _ball_closing(H: np.ndarray) -> np.ndarray:
    k = int(round(BALL / SPACING))
    yy, xx = np.mgrid[-k:k + 1, -k:k + 1] * SPACING
    r = np.hypot(xx, yy)
    inside = r <= BALL
    ball = np.where(inside, np.sqrt(np.maximum(BALL ** 2 - r ** 2, 0.0)) - BALL, 0.0)
    floor = float(np.min(H[np.isfinite(H)])) - 1.0
    Hf = np.where(np.isfinite(H), H, floor)
    dil = ndimage.grey_dilation(Hf, footprint=inside, structure=ball, mode="constant", cval=floor)
    # outside the raster nothing constrains the ball: erosion reads +inf-like values there
    return ndimage.grey_erosion(dil, footprint=inside, structure=ball, mode="constant", cval=-floor)


def gripping_mask(H: np.ndarray, C: np.ndarray, keep: np.ndarray | None = None) -> np.ndarray:
    """The gripping-face grid points of a mesh height map (rules 1-4 of the module docstring)."""
    finite = np.isfinite(H)
    top = float(np.max(H[finite]))
    mask = finite & (C >= FACING_COS) & (H >= top - DEPTH)
    mask &= H >= _ball_closing(H) - CLOSING_TOL
    return mask & keep if keep is not None else mask
