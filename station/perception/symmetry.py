"""Symmetries of an object mesh, and pose errors measured modulo them.

A pose estimate of a symmetric object is as good as the truth when it differs
from it by a symmetry of the object: a bottle turned about its axis, a box
turned by 180 degrees about one of its axes. :func:`detect` finds the
symmetries of a mesh from its geometry (so a replaced model needs no table):

- ``axial``: invariant under every rotation about an axis through the centre
  of mass (bottle, cylinder);
- ``discrete``: invariant under a finite set of rotations about the centre of
  mass (a box's three 180-degree turns); the identity is always in the set;
- ``none``.

The test of a candidate rotation S (about the centre of mass c) is the
largest distance from the transformed surface samples ``S (p - c) + c`` to
the mesh; it is a symmetry when that stays below ``tolerance``. Candidate
axes are the principal axes of inertia.

:func:`pose_error` then gives the translation error [m] and the rotation
error [deg] between a true and an estimated pose ``X_WO``, minimized over the
symmetries: ``min_S angle(R_true S, R_est)``, with the position error taken for
the same S (``p_true + R_true (c - S c)`` is where S moves the frame origin).
For an axial symmetry the minimum over the continuous turn is computed in
closed form.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Literal

import numpy as np
import trimesh

import ncgrasp.models.objects
from ncgrasp.planning.grasp.mesh_geometry import closest_points


@dataclass(frozen=True)
class Symmetry:
    """The symmetry group of an object (in its frame O).

    Attributes
    ----------
    kind : {"none", "axial", "discrete"}
    center : (3,) float
        Centre of mass c in O [m]: every symmetry rotates about it.
    axis : (3,) float or None
        Unit axis in O of an ``axial`` symmetry.
    rotations : tuple of (3, 3) arrays
        The group's rotations S (identity first); for ``axial`` the identity
        and, if the object is also symmetric under a half turn about an axis
        perpendicular to its axis (a cylinder, not a bottle), that half turn;
        the continuous turn about the axis is handled in closed form.
    """

    kind: Literal["none", "axial", "discrete"]
    center: np.ndarray
    axis: np.ndarray | None = None
    rotations: tuple = field(default_factory=lambda: (np.eye(3),))

    def describe(self) -> str:
        if self.kind == "axial":
            flip = " and a half turn across it" if len(self.rotations) > 1 else ""
            return f"axial about {np.round(self.axis, 3).tolist()}{flip}"
        if self.kind == "discrete":
            return f"discrete, {len(self.rotations)} rotations"
        return "none"


def axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    a = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def _max_deviation(mesh, samples: np.ndarray, center: np.ndarray, S: np.ndarray) -> float:
    moved = (samples - center) @ S.T + center
    return float(np.max(closest_points(mesh, moved)[1]))


def detect(mesh, center, tolerance: float = 5e-4, n_samples: int = 600) -> Symmetry:
    """Symmetry group of ``mesh`` about ``center`` (see the module docstring).

    Parameters
    ----------
    mesh : trimesh.Trimesh
        Watertight mesh in O [m].
    center : (3,) float
        Centre of mass in O [m].
    tolerance : float
        Largest surface deviation [m] a symmetry may leave (coarse
        tessellations of round objects pass at 0.5 mm).
    n_samples : int
        Surface samples tested (fixed seed).
    """
    c = np.asarray(center, dtype=float)
    samples, _ = trimesh.sample.sample_surface_even(mesh, n_samples, seed=0)
    _, axes = np.linalg.eigh(np.asarray(mesh.moment_inertia))  # principal axes of inertia (volume-based)
    for k in range(3):
        a = axes[:, k]
        if all(_max_deviation(mesh, samples, c, axis_angle(a, ang)) < tolerance
               for ang in np.radians([17.0, 90.0, 143.0])):
            flip = axis_angle(axes[:, (k + 1) % 3], math.pi)
            rotations = (np.eye(3), flip) if _max_deviation(mesh, samples, c, flip) < tolerance else (np.eye(3),)
            return Symmetry("axial", c, a / np.linalg.norm(a), rotations)
    rotations = [np.eye(3)]
    for k in range(3):
        S = axis_angle(axes[:, k], math.pi)
        if _max_deviation(mesh, samples, c, S) < tolerance:
            rotations.append(S)
    if len(rotations) > 1:
        return Symmetry("discrete", c, None, tuple(rotations))
    return Symmetry("none", c, None, (np.eye(3),))


@lru_cache(maxsize=16)
def object_symmetry(name: str) -> Symmetry:
    """:func:`detect` on the shipped object ``name`` (cached per process)."""
    mesh = trimesh.load(ncgrasp.models.objects.mesh_path(name), force="mesh", process=False)
    return detect(mesh, ncgrasp.models.objects.info(name).com)


def _angle(R: np.ndarray) -> float:
    return math.acos(max(-1.0, min(1.0, (np.trace(R) - 1.0) / 2.0)))


def _best_axial_turn(D: np.ndarray, a: np.ndarray) -> float:
    """phi maximizing trace(R_a(phi)^T D), i.e. the turn about ``a`` closest to D."""
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    A = np.trace(D) - a @ D @ a
    B = np.trace(K.T @ D)
    return math.atan2(B, A)


def pose_error(X_true: np.ndarray, X_est: np.ndarray, symmetry: Symmetry) -> tuple[float, float]:
    """Position error [m] and rotation error [deg] of ``X_est`` modulo ``symmetry``.

    Parameters
    ----------
    X_true, X_est : (4, 4) float
        Poses X_WO of the object.
    symmetry : Symmetry

    Returns
    -------
    (position_error, rotation_error_deg)
        For the symmetry S minimizing the rotation error.
    """
    X_true = np.asarray(X_true, dtype=float)
    X_est = np.asarray(X_est, dtype=float)
    R_t, p_t = X_true[:3, :3], X_true[:3, 3]
    R_e, p_e = X_est[:3, :3], X_est[:3, 3]
    c = symmetry.center
    if symmetry.kind == "axial":
        candidates = [F @ axis_angle(symmetry.axis, _best_axial_turn((R_t @ F).T @ R_e, symmetry.axis))
                      for F in symmetry.rotations]
    else:
        candidates = list(symmetry.rotations)
    best = None
    for S in candidates:
        rot = math.degrees(_angle((R_t @ S).T @ R_e))
        pos = float(np.linalg.norm(p_t + R_t @ (c - S @ c) - p_e))
        if best is None or rot < best[1] - 1e-12:
            best = (pos, rot)
    return best
