"""Object pose from a cropped scene cloud: global search, then ICP refinement.

The model is the object's mesh sampled evenly (:class:`ModelCloud`, in O).
Registration aligns the scene points (source, in W) to the model (target,
in O), so a partial view matches the part of the model it saw:

1. **hypotheses** (global registration): the object lies on the bin floor,
   so its orientation is one of its resting orientations (faces of the convex
   hull whose support polygon holds the centre of mass, merged within 15
   degrees and modulo the object's symmetries) turned by one of
   ``yaw_steps`` yaws about the vertical; each hypothesis' position puts the
   centroid of the model's camera-facing points on the scene's centroid;
2. **coarse ICP** of every hypothesis on the ``voxel_coarse`` scene cloud,
   scored by :func:`score`: the share of scene points near the model minus
   the share of camera-facing model points that the depth image contradicts
   (the camera saw something *behind* them: free space) or that lie under
   the bin floor;
3. **fine ICP** of the ``keep_hypotheses`` best on the ``voxel_fine`` cloud,
   in two passes with shrinking correspondence distance; the best score wins.

ICP is a maintained library's, not ours: ``small_gicp`` (GICP, the
project's dependency) or ``open3d`` (GICP, optional, only to compare); both
run single-threaded, so a seed fixes the result. The library was chosen by
``ncgrasp bench-perception --backends small_gicp open3d`` (docs/results/perception.md).

The model cloud and step 1 live in :mod:`ncgrasp.station.perception.pose_hypotheses`,
the ICP libraries' interface in :mod:`ncgrasp.station.perception.icp_backends`; this
module scores, refines and decides.

The estimate is trusted (:class:`RegistrationStatus.OK`) only with enough
points, an inlier fraction of at least ``min_fitness`` and an inlier RMSE of
at most ``max_rmse``; otherwise the trial's outcome is ``fail_perception``.
"""
from __future__ import annotations

import enum
import math
import time
from dataclasses import dataclass
from typing import Optional

import numpy as np
from scipy.spatial import cKDTree

from ncgrasp.station.perception.cloud import transform
from ncgrasp.station.perception.config import Registration
from ncgrasp.station.perception.icp_backends import BACKENDS, model_target
from ncgrasp.station.perception.pose_hypotheses import ModelCloud, hypotheses, model_cloud
from ncgrasp.station.perception.symmetry import axis_angle

#: ``model_cloud`` is re-exported (its home is pose_hypotheses; the tests import it from here)
__all__ = ["RegistrationStatus", "View", "RegistrationResult", "fitness_rmse", "contradicted", "score",
           "visible_model_points", "chamfer_objective", "polish", "estimate_pose", "model_cloud"]

#: m, a camera-facing model point this far in front of the measured depth is contradicted
FREE_SPACE_TOLERANCE = 0.006
#: m, a model point this far under the bin floor is impossible
FLOOR_TOLERANCE = 0.003
#: a model point with cos(normal, view direction) above this counts as seen, for the
#: initial position (the depth noise model drops steeper views: ncgrasp.station.perception.noise)
FACING_COSINE = 0.34
#: rounds of the visible-model -> scene point-to-point ICP in the refinement
REVERSE_ROUNDS = 2
#: m, distances are truncated here in the two-sided objective of the final polish
CHAMFER_CAP = 0.005
#: m per unit contradicted share, in the polish objective
SILHOUETTE_WEIGHT = 0.02
#: (deg, m) step sizes of the polish's coordinate search, coarse to fine
POLISH_STEPS = ((2.0, 0.001), (1.0, 0.0005), (0.5, 0.00025), (0.25, 0.000125))
#: sweeps over the 6 dofs per step size at most
POLISH_SWEEPS = 3
#: repeats of one improving move in the polish
POLISH_LINE = 6
#: m, the lowest model point may float this far above the bin floor without penalty
SUPPORT_TOLERANCE = 0.005
#: m, each of these beyond the tolerance counts like a fully contradicted model
SUPPORT_SCALE = 0.01
#: weight of the contradicted share in the score
FREE_SPACE_WEIGHT = 1.0


class RegistrationStatus(str, enum.Enum):
    OK = "ok"
    TOO_FEW_POINTS = "too_few_points"
    LOW_FITNESS = "low_fitness"
    HIGH_RMSE = "high_rmse"

    def __str__(self) -> str:
        return self.value


@dataclass(frozen=True)
class View:
    """What the camera saw, for the free-space test.

    Attributes
    ----------
    depth : (h, w) float
        Measured depth [m] (NaN = no value).
    K : (3, 3) float
        Intrinsics.
    X_WC : (4, 4) float
        Camera pose in W.
    X_WB : (4, 4) float
        Bin frame in W (its floor is at ``floor_z`` in B).
    floor_z : float
    """

    depth: np.ndarray
    K: np.ndarray
    X_WC: np.ndarray
    X_WB: np.ndarray
    floor_z: float


@dataclass
class RegistrationResult:
    """A pose estimate and how far to trust it.

    Attributes
    ----------
    status : RegistrationStatus
    X_WO : (4, 4) float or None
        Estimated object pose (None without points).
    fitness : float
        Share of the fine scene points within ``inlier_distance`` of the posed model.
    inlier_rmse : float
        m, RMS distance of those inliers.
    points : int
        Object points after the crop (before voxel downsampling).
    hypotheses : int
        Coarse hypotheses tried.
    score : float
        :func:`score` of the estimate.
    seconds : float
        Wall time of the registration [s].
    reason : str
        Why the estimate is not trusted ("" when OK).
    """

    status: RegistrationStatus
    X_WO: Optional[np.ndarray]
    fitness: float = 0.0
    inlier_rmse: float = math.inf
    points: int = 0
    hypotheses: int = 0
    score: float = -math.inf
    seconds: float = 0.0
    reason: str = ""

    @property
    def ok(self) -> bool:
        return self.status is RegistrationStatus.OK



# --------------------------------------------------------------------------- #
# scoring
# --------------------------------------------------------------------------- #
def fitness_rmse(model: ModelCloud, X_WO: np.ndarray, scene_W: np.ndarray,
                 inlier_distance: float) -> tuple[float, float]:
    """Inlier share and inlier RMSE [m] of ``scene_W`` (n, 3) against the model posed at ``X_WO``."""
    d = model.nearest(transform(np.linalg.inv(X_WO), scene_W))
    inl = d <= inlier_distance
    if not np.any(inl):
        return 0.0, math.inf
    return float(np.mean(inl)), float(np.sqrt(np.mean(d[inl] ** 2)))


def _rotation_only(X: np.ndarray) -> np.ndarray:
    R = np.eye(4)
    R[:3, :3] = X[:3, :3]
    return R


def contradicted(model: ModelCloud, X_WO: np.ndarray, view: View) -> float:
    """Share of the model points the view and the bin rule out.

    A camera-facing point (seen steeply enough to be measured) is ruled out when
    the camera saw something behind it (free space); any point is ruled out when
    it lies under the bin floor. Plus the support gap: the object rests in the
    bin, so its lowest point more than ``SUPPORT_TOLERANCE`` above the floor
    adds ``(gap - SUPPORT_TOLERANCE) / SUPPORT_SCALE``.
    """
    p_W = transform(X_WO, model.points)
    n_W = transform(_rotation_only(X_WO), model.normals)
    z_B = transform(np.linalg.inv(view.X_WB), p_W)[:, 2] - view.floor_z
    below_all = z_B < -FLOOR_TOLERANCE
    support = max(0.0, float(np.min(z_B)) - SUPPORT_TOLERANCE) / SUPPORT_SCALE
    ray = view.X_WC[:3, 3] - p_W
    ray /= np.linalg.norm(ray, axis=1, keepdims=True)
    facing = np.einsum("ij,ij->i", n_W, ray) > FACING_COSINE  # seen steeply enough to be measured
    if not np.any(facing):
        return 1.0
    below = below_all[facing]
    p_C = transform(np.linalg.inv(view.X_WC), p_W[facing])
    z = p_C[:, 2]
    h, w = view.depth.shape
    with np.errstate(invalid="ignore", divide="ignore"):
        u = np.floor(view.K[0, 0] * p_C[:, 0] / z + view.K[0, 2])
        v = np.floor(view.K[1, 1] * p_C[:, 1] / z + view.K[1, 2])
    inside = (z > 0) & (u >= 0) & (u < w) & (v >= 0) & (v < h)
    u = np.where(inside, u, 0).astype(np.int64)
    v = np.where(inside, v, 0).astype(np.int64)
    seen_behind = np.zeros(len(z), dtype=bool)
    idx = np.nonzero(inside)[0]
    measured = view.depth[v[idx], u[idx]]
    seen_behind[idx] = np.isfinite(measured) & (measured > z[idx] + FREE_SPACE_TOLERANCE)
    n_facing = int(np.count_nonzero(facing))
    ruled_out = np.count_nonzero(below | seen_behind) + np.count_nonzero(below_all) - np.count_nonzero(below)
    return float(ruled_out / (n_facing + np.count_nonzero(below_all) - np.count_nonzero(below))) + support


def score(model: ModelCloud, X_WO: np.ndarray, scene_W: np.ndarray, view: View,
          inlier_distance: float) -> float:
    """Fitness minus the weighted contradicted share (higher is better)."""
    fit, _ = fitness_rmse(model, X_WO, scene_W, inlier_distance)
    return fit - FREE_SPACE_WEIGHT * contradicted(model, X_WO, view)


# --------------------------------------------------------------------------- #
# the estimate
# --------------------------------------------------------------------------- #
def _initial_pose(model: ModelCloud, R_WO: np.ndarray, centroid_W: np.ndarray, cam_W: np.ndarray) -> np.ndarray:
    view_dir = (cam_W - centroid_W) / np.linalg.norm(cam_W - centroid_W)
    X_R = np.eye(4)
    X_R[:3, :3] = R_WO
    n_W = transform(X_R, model.normals)
    facing = n_W[:, 0] * view_dir[0] + n_W[:, 1] * view_dir[1] + n_W[:, 2] * view_dir[2] > FACING_COSINE
    c_O = model.points[facing].mean(axis=0) if np.any(facing) else model.points.mean(axis=0)
    X = np.eye(4)
    X[:3, :3] = R_WO
    X[:3, 3] = centroid_W - R_WO @ c_O
    return X


def visible_model_points(model: ModelCloud, X_WO: np.ndarray, view: View) -> np.ndarray:
    """Model points (in O) the camera would see at ``X_WO``: facing it and not self-occluded.

    Self-occlusion by a z-buffer over the image pixels: a point is kept when
    it lies within ``FREE_SPACE_TOLERANCE / 2`` of the nearest model point of
    its pixel.
    """
    p_W = transform(X_WO, model.points)
    n_W = transform(_rotation_only(X_WO), model.normals)
    ray = view.X_WC[:3, 3] - p_W
    ray /= np.linalg.norm(ray, axis=1, keepdims=True)
    facing = np.einsum("ij,ij->i", n_W, ray) > FACING_COSINE
    p_C = transform(np.linalg.inv(view.X_WC), p_W)
    z = p_C[:, 2]
    h, w = view.depth.shape
    with np.errstate(invalid="ignore", divide="ignore"):
        u = np.floor(view.K[0, 0] * p_C[:, 0] / z + view.K[0, 2])
        v = np.floor(view.K[1, 1] * p_C[:, 1] / z + view.K[1, 2])
    ok = facing & (z > 0) & (u >= 0) & (u < w) & (v >= 0) & (v < h)
    if not np.any(ok):
        return model.points[ok]
    u0, v0 = int(u[ok].min()), int(v[ok].min())
    bw = int(u[ok].max()) - u0 + 1
    pix = np.where(ok, (v - v0) * bw + (u - u0), 0).astype(np.int64)
    zbuf = np.full((int(v[ok].max()) - v0 + 1) * bw, np.inf)  # over the points' bounding box of pixels
    np.minimum.at(zbuf, pix[ok], z[ok])
    ok &= z <= zbuf[pix] + FREE_SPACE_TOLERANCE / 2
    return model.points[ok]


def _refine(model: ModelCloud, backend, fine_target, scene_fine, X_WO: np.ndarray, view: View,
            settings: Registration) -> np.ndarray:
    """Fine ICP of one hypothesis: scene -> model GICP, then rounds of model -> scene
    point-to-point ICP of the visible model points (it pins the silhouette, which
    plane-to-plane terms leave free on flat faces) alternated with scene -> model GICP."""
    X = X_WO
    for max_d in (4 * settings.voxel_fine, 2 * settings.voxel_fine):
        X = np.linalg.inv(backend.align(fine_target, scene_fine, np.linalg.inv(X), max_d, 30))
    for k in range(REVERSE_ROUNDS):
        visible = visible_model_points(model, X, view)
        if len(visible) < 10:
            break
        # the first round reaches model points far outside the seen silhouette
        max_d = 2 * settings.voxel_coarse if k == 0 else 2 * settings.voxel_fine
        X = backend.align(scene_fine, backend.cloud(visible, 0.5 * settings.voxel_fine), X, max_d, 15, kind="ICP")
        X = np.linalg.inv(backend.align(fine_target, scene_fine, np.linalg.inv(X), 2 * settings.voxel_fine, 15))
    return X


def _scene_tree(points: np.ndarray):
    return cKDTree(points)


def chamfer_objective(model: ModelCloud, X_WO: np.ndarray, scene_W: np.ndarray, scene_tree, view: View) -> float:
    """Two-sided fit of a pose [m]: mean scene -> model distance plus mean distance of the
    model's visible points to the scene (each truncated at ``CHAMFER_CAP``), plus
    ``SILHOUETTE_WEIGHT`` times the contradicted share (:func:`contradicted`).

    The one-sided scene -> model terms of ICP are nearly flat when a flat face
    turns in its own plane; the visible-model term and the free-space term see
    the silhouette."""
    fwd = np.minimum(model.nearest(transform(np.linalg.inv(X_WO), scene_W)), CHAMFER_CAP).mean()
    visible = visible_model_points(model, X_WO, view)
    if len(visible) == 0:
        return math.inf
    rev = np.minimum(scene_tree.query(transform(X_WO, visible), k=1)[0], CHAMFER_CAP).mean()
    return float(fwd + rev + SILHOUETTE_WEIGHT * contradicted(model, X_WO, view))


def _turn_about(X: np.ndarray, axis: int, angle: float, center: np.ndarray) -> np.ndarray:
    a = np.zeros(3)
    a[axis] = 1.0

    R = axis_angle(a, angle)
    out = X.copy()
    out[:3, :3] = R @ X[:3, :3]
    out[:3, 3] = R @ (X[:3, 3] - center) + center
    return out


def polish(model: ModelCloud, X_WO: np.ndarray, scene_W: np.ndarray, view: View) -> np.ndarray:
    """Coordinate search of :func:`chamfer_objective` over the 6 dofs (turns about W's axes
    through the object's centre of mass, shifts along them), with halving steps; an
    improving move is repeated while it improves (at most ``POLISH_LINE`` times)."""
    tree = _scene_tree(scene_W)
    X = np.asarray(X_WO, dtype=float)
    best = chamfer_objective(model, X, scene_W, tree, view)
    for angle, shift in POLISH_STEPS:
        for _ in range(POLISH_SWEEPS):
            improved = False
            for dof in range(6):
                for sign in (1.0, -1.0):
                    for _ in range(POLISH_LINE):  # repeat an improving move (a line search)
                        center = X[:3, :3] @ model.symmetry.center + X[:3, 3]
                        if dof < 3:
                            Y = _turn_about(X, dof, sign * math.radians(angle), center)
                        else:
                            Y = X.copy()
                            Y[dof - 3, 3] += sign * shift
                        j = chamfer_objective(model, Y, scene_W, tree, view)
                        if not j < best - 1e-9:
                            break
                        X, best, improved = Y, j, True
            if not improved:
                break
    return X


def estimate_pose(model: ModelCloud, scene_W: np.ndarray, view: View, settings: Registration) -> RegistrationResult:
    """Estimate X_WO from the cropped object points ``scene_W`` (n, 3) (see the module docstring)."""
    t0 = time.perf_counter()
    n = len(scene_W)
    if n < settings.min_points:
        return RegistrationResult(RegistrationStatus.TOO_FEW_POINTS, None, points=n,
                                  seconds=time.perf_counter() - t0,
                                  reason=f"{n} object points in the bin, need {settings.min_points}")
    backend = BACKENDS[settings.backend]
    coarse_t = model_target(model, backend, settings.voxel_coarse)
    fine_t = model_target(model, backend, settings.voxel_fine)
    src_coarse = backend.cloud(scene_W, settings.voxel_coarse)
    src_fine = backend.cloud(scene_W, settings.voxel_fine)
    pts_coarse = backend.points(src_coarse)
    pts_fine = backend.points(src_fine)
    centroid = scene_W.mean(axis=0)
    cam = view.X_WC[:3, 3]
    rows = []
    hyps = hypotheses(model, settings.yaw_steps, view.X_WB[:3, :3])
    for R_WO in hyps:
        X0 = _initial_pose(model, R_WO, centroid, cam)
        T = backend.align(coarse_t, src_coarse, np.linalg.inv(X0), 3 * settings.voxel_coarse, 20)
        X = np.linalg.inv(T)
        rows.append((score(model, X, pts_coarse, view, 2 * settings.inlier_distance), len(rows), X))
    rows.sort(key=lambda r: (-r[0], r[1]))
    best = None
    for _, _, X in rows[: settings.keep_hypotheses]:
        X = _refine(model, backend, fine_t, src_fine, X, view, settings)
        s = score(model, X, pts_fine, view, settings.inlier_distance)
        if best is None or s > best[0] + 1e-12:
            best = (s, X)
    s, X = best
    X = polish(model, X, pts_fine, view)
    s = score(model, X, pts_fine, view, settings.inlier_distance)
    fit, rmse = fitness_rmse(model, X, pts_fine, settings.inlier_distance)
    result = RegistrationResult(RegistrationStatus.OK, X, fit, rmse, n, len(hyps), s,
                                time.perf_counter() - t0)
    if fit < settings.min_fitness:
        result.status = RegistrationStatus.LOW_FITNESS
        result.reason = f"fitness {fit:.2f} < {settings.min_fitness}"
    elif rmse > settings.max_rmse:
        result.status = RegistrationStatus.HIGH_RMSE
        result.reason = f"inlier RMSE {1000 * rmse:.2f} mm > {1000 * settings.max_rmse} mm"
    return result
