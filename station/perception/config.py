"""Typed settings of the perception step (the scenario's ``perception`` section).

Plain frozen dataclasses (standard library only), loaded strictly by
:mod:`ncgrasp.station.scenario` from ``station/scenarios/default.yaml``, where every
default value is documented. A bad value raises ``ValueError`` naming the
field; the scenario loader prefixes the dotted section (``perception.camera:
width must be > 0``).

``mode``
    ``rgbd``: the hand's camera looks at the bin and the pose is estimated
    from the depth image (:class:`ncgrasp.station.perception.step.Perceiver`);
    ``truth_noise``: the true pose perturbed by Gaussian noise
    (``position_noise_std``, ``rotation_noise_std_deg``), the arm stays parked.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal


from ncgrasp.station.checks import check_nonneg as _nonneg, check_positive as _positive


@dataclass(frozen=True)
class CameraSettings:
    """Intrinsics and range of the eye-in-hand RGBD camera (the frame is the hand's ``camera``).

    Attributes
    ----------
    width, height : int
        Image size [px] (colour, depth and label images share it).
    fov_x_deg, fov_y_deg : float
        Horizontal and vertical field of view [deg] (focal lengths
        ``f = (size / 2) / tan(fov / 2)``, principal point at the image centre).
    depth_min, depth_max : float
        Valid depth range [m]; outside it the depth image holds no value.
    """

    width: int
    height: int
    fov_x_deg: float
    fov_y_deg: float
    depth_min: float
    depth_max: float

    def __post_init__(self):
        for name in ("width", "height"):
            if getattr(self, name) < 8:
                raise ValueError(f"{name} must be >= 8 px, got {getattr(self, name)}")
        for name in ("fov_x_deg", "fov_y_deg"):
            if not 1.0 <= getattr(self, name) <= 170.0:
                raise ValueError(f"{name} must be in [1, 170] deg, got {getattr(self, name)}")
        _positive("depth_min", self.depth_min)
        if self.depth_max <= self.depth_min:
            raise ValueError(f"depth_max must exceed depth_min, got {self.depth_max} <= {self.depth_min}")


@dataclass(frozen=True)
class DepthNoise:
    """Depth noise of a stereo camera (:mod:`ncgrasp.station.perception.noise`).

    ``model: none`` returns the rendered depth unchanged (tests);
    ``stereo``: per-pixel Gaussian ``sigma(z) = sigma_at_1m * z**2`` (z in m),
    and a dropout probability rising linearly from 0 at an incidence angle of
    ``grazing_start_deg`` to 1 at ``grazing_full_deg`` (angle between the
    viewing ray and the surface normal).
    """

    model: Literal["none", "stereo"]
    sigma_at_1m: float
    grazing_start_deg: float
    grazing_full_deg: float

    def __post_init__(self):
        _nonneg("sigma_at_1m", self.sigma_at_1m)
        if not 0.0 <= self.grazing_start_deg < self.grazing_full_deg <= 90.0:
            raise ValueError("need 0 <= grazing_start_deg < grazing_full_deg <= 90, got "
                             f"{self.grazing_start_deg}, {self.grazing_full_deg}")


@dataclass(frozen=True)
class LookPose:
    """Where the camera looks from: straight down at the bin (bin frame B, +z up).

    The camera's optical centre is put ``height`` above the point
    (``offset_x``, ``offset_y``) of the bin's inner floor, its optical axis
    pointing down (-z of B) and its image right along +x of B turned by
    ``yaw_deg`` about +z of B. The arm reaches it by the station's IK
    (camera frame as end effector) while the object settles.
    """

    height: float
    offset_x: float
    offset_y: float
    yaw_deg: float

    def __post_init__(self):
        _positive("height", self.height)
        if not -180.0 <= self.yaw_deg <= 180.0:
            raise ValueError(f"yaw_deg must be in [-180, 180], got {self.yaw_deg}")


@dataclass(frozen=True)
class Registration:
    """Pose estimation from the cropped cloud (:mod:`ncgrasp.station.perception.registration`).

    Attributes
    ----------
    backend : str
        ICP library: ``small_gicp`` (the project's dependency) or ``open3d``
        (optional; only for the library comparison).
    model_points : int
        Points sampled on the object's mesh (its model cloud), seed-free
        (even surface sampling with a fixed seed).
    voxel_coarse, voxel_fine : float
        Voxel sizes [m] of the scene cloud for the global search and for the
        ICP refinement.
    yaw_steps : int
        Yaw hypotheses per resting orientation in the global search.
    keep_hypotheses : int
        Best coarse hypotheses refined by the fine ICP.
    inlier_distance : float
        A scene point within this distance of the posed model is an inlier [m].
    min_points : int
        Fewer cropped object points than this: ``fail_perception`` (too few points).
    min_fitness : float
        Inlier fraction of the scene points below this: ``fail_perception``.
    max_rmse : float
        Inlier RMSE above this [m]: ``fail_perception``.
    crop_margin : float
        Points closer than this to the bin's floor or walls are removed [m].
    """

    backend: Literal["small_gicp", "open3d"]
    model_points: int
    voxel_coarse: float
    voxel_fine: float
    yaw_steps: int
    keep_hypotheses: int
    inlier_distance: float
    min_points: int
    min_fitness: float
    max_rmse: float
    crop_margin: float

    def __post_init__(self):
        if self.model_points < 100:
            raise ValueError(f"model_points must be >= 100, got {self.model_points}")
        _positive("voxel_coarse", self.voxel_coarse)
        _positive("voxel_fine", self.voxel_fine)
        if self.yaw_steps < 1 or self.keep_hypotheses < 1:
            raise ValueError("yaw_steps and keep_hypotheses must be >= 1")
        _positive("inlier_distance", self.inlier_distance)
        if self.min_points < 10:
            raise ValueError(f"min_points must be >= 10, got {self.min_points}")
        if not 0.0 <= self.min_fitness <= 1.0:
            raise ValueError(f"min_fitness must be in [0, 1], got {self.min_fitness}")
        _positive("max_rmse", self.max_rmse)
        _nonneg("crop_margin", self.crop_margin)


@dataclass(frozen=True)
class Perception:
    """How the trial learns the object's pose (see the module docstring)."""

    mode: Literal["rgbd", "truth_noise"]
    position_noise_std: float
    rotation_noise_std_deg: float
    camera: CameraSettings
    noise: DepthNoise
    look: LookPose
    registration: Registration

    def __post_init__(self):
        _nonneg("position_noise_std", self.position_noise_std)
        _nonneg("rotation_noise_std_deg", self.rotation_noise_std_deg)
        if not math.isfinite(self.rotation_noise_std_deg):
            raise ValueError("rotation_noise_std_deg must be finite")
