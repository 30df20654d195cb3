"""How far an object's convex collision pieces fill its concavities.

The station's collision geometry is a union of convex pieces (declared convex,
so Drake uses each piece's convex hull). Where a piece bulges past the mesh
surface, the simulated concavity is shallower than the planned one: a planned
contact point then lies *inside* the collision geometry. This module measures
that depth, exactly as issue 11 defines it:

    depth(p) = max over pieces k of ( - max over facets f of k of (n_f . p + b_f) )

with ``(n_f, b_f)`` the unit outward normal and offset of facet ``f`` of
piece ``k``'s convex hull (``n_f . x + b_f <= 0`` inside). ``depth > 0``: ``p``
lies inside the union, at least ``depth`` from the boundary of the piece that
holds it deepest (exact for that piece). ``depth < 0``: ``p`` lies outside
every piece; ``-depth`` is then the facet-plane lower bound of its distance
to the nearest piece. All in metres, in the object frame O.

:func:`concave_edge_fill` samples every concave edge of the mesh (spacing
<= 1 mm, endpoints included) and reports the depth there; :func:`depth_in_pieces`
evaluates any points (e.g. a grasp database's contacts). Pure numpy/scipy/
trimesh: no simulator.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
import trimesh
from scipy.spatial import ConvexHull

import ncgrasp.models.objects as mo
from ncgrasp.planning.grasp.mesh_checks import load_mesh
from ncgrasp.planning.metric.curvature import DEFAULT_CONCAVE_ANGLE, concave_edges

__all__ = ["FillReport", "piece_planes", "object_piece_planes", "depth_in_pieces",
           "concave_edge_points", "concave_edge_fill", "object_concave_edge_fill", "fill_summary"]

#: m, largest spacing of the samples along a concave edge
DEFAULT_SPACING = 0.001


def piece_planes(pieces: Sequence[np.ndarray]) -> list[np.ndarray]:
    """Facet planes of each piece's convex hull.

    Parameters
    ----------
    pieces : sequence of (n_k, 3) float
        Vertices of each convex piece, in O, m.

    Returns
    -------
    list of (F_k, 4) float
        Rows ``[n_x, n_y, n_z, b]``, ``|n| = 1``, ``n . x + b <= 0`` inside.
    """
    out = []
    for k, v in enumerate(pieces):
        v = np.asarray(v, dtype=float)
        if v.ndim != 2 or v.shape[1] != 3 or len(v) < 4:
            raise ValueError(f"piece {k}: expected (n >= 4, 3) vertices, got shape {v.shape}")
        out.append(np.asarray(ConvexHull(v).equations, dtype=float))
    if not out:
        raise ValueError("no convex pieces given")
    return out


def object_piece_planes(name: str) -> list[np.ndarray]:
    """:func:`piece_planes` of a shipped object's collision pieces (``collision_XX.obj``)."""
    return piece_planes([np.asarray(trimesh.load(p, force="mesh", process=False).vertices)
                         for p in mo.collision_paths(name)])


def depth_in_pieces(points: np.ndarray, planes: Sequence[np.ndarray]) -> np.ndarray:
    """Signed depth of points inside the union of convex pieces (module docstring).

    Parameters
    ----------
    points : (n, 3) float, in O, m.
    planes : output of :func:`piece_planes`.

    Returns
    -------
    (n,) float, m; > 0 inside the union, < 0 outside every piece.
    """
    p = np.asarray(points, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"points must be (n, 3), got shape {p.shape}")
    depth = np.full(len(p), -np.inf)
    for eq in planes:
        signed = p @ eq[:, :3].T + eq[:, 3]          # (n, F_k)
        depth = np.maximum(depth, -signed.max(axis=1))
    return depth


def concave_edge_points(mesh, spacing: float = DEFAULT_SPACING,
                        angle_threshold: float = DEFAULT_CONCAVE_ANGLE) -> np.ndarray:
    """Points along every concave edge of ``mesh`` (endpoints included), at most
    ``spacing`` apart along each edge: (k, 3) float, in O, m (empty for a convex mesh)."""
    if not spacing > 0:
        raise ValueError(f"spacing must be > 0, got {spacing}")
    edges = concave_edges(mesh, angle_threshold)
    if len(edges) == 0:
        return np.zeros((0, 3))
    counts = np.maximum(1, np.ceil(edges.lengths / spacing).astype(int))
    idx = np.repeat(np.arange(len(edges)), counts + 1)
    t = np.concatenate([np.linspace(0.0, 1.0, c + 1) for c in counts])
    return edges.point_on(idx, t)


@dataclass(frozen=True)
class FillReport:
    """Depth of points inside the pieces' union.

    Attributes
    ----------
    points : (n, 3) float, in O, m.
    depth : (n,) float, m (see :func:`depth_in_pieces`).
    """

    points: np.ndarray
    depth: np.ndarray

    def summary(self, over: float = 0.001) -> dict:
        """:func:`fill_summary` of :attr:`depth`."""
        return fill_summary(self.depth, over)


def fill_summary(depth: np.ndarray, over: float = 0.001) -> dict:
    """``{n, median_mm, p90_mm, max_mm, share_over}``: depths in mm, and the share of
    points deeper than ``over`` (m) inside the pieces (None entries when ``n == 0``)."""
    d = np.asarray(depth, dtype=float)
    if len(d) == 0:
        return {"n": 0, "median_mm": None, "p90_mm": None, "max_mm": None, "share_over": None,
                "over_mm": over * 1e3}
    return {"n": int(len(d)), "median_mm": float(np.median(d) * 1e3),
            "p90_mm": float(np.percentile(d, 90) * 1e3), "max_mm": float(d.max() * 1e3),
            "share_over": float(np.mean(d > over)), "over_mm": over * 1e3}


def concave_edge_fill(mesh, planes: Sequence[np.ndarray], spacing: float = DEFAULT_SPACING,
                      angle_threshold: float = DEFAULT_CONCAVE_ANGLE) -> FillReport:
    """Depth inside the pieces at every concave-edge point of ``mesh`` (in O, m)."""
    pts = concave_edge_points(mesh, spacing, angle_threshold)
    return FillReport(pts, depth_in_pieces(pts, planes))


def object_concave_edge_fill(name: str, spacing: float = DEFAULT_SPACING) -> FillReport:
    """:func:`concave_edge_fill` of a shipped object (its mesh and its collision pieces)."""
    return concave_edge_fill(load_mesh(mo.mesh_path(name)), object_piece_planes(name), spacing)
