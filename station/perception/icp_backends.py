"""The ICP libraries the registration can use, behind one interface
(:data:`BACKENDS`: ``small_gicp``, the project's dependency, and ``open3d``, optional,
only to compare; both single-threaded, so a seed fixes the result).

A backend has ``cloud(points (n, 3), voxel m) -> cloud`` (voxel-downsampled, with
covariances from 10 neighbours), ``points(cloud) -> (m, 3)`` and
``align(target, source, T_init (4, 4), max_distance m, iterations, kind="GICP" | "ICP")
-> T_target_source (4, 4)``.  :func:`model_target` caches a model's target cloud per
backend and voxel.
"""
from __future__ import annotations

import numpy as np

from ncgrasp.station.perception.pose_hypotheses import ModelCloud


class _SmallGicp:
    """small_gicp: a cloud is (PointCloud, KdTree) with normals and covariances from 10 neighbours."""

    name = "small_gicp"

    @staticmethod
    def cloud(points: np.ndarray, voxel: float):
        import small_gicp  # each ICP backend imports its library when chosen (open3d is optional)

        return small_gicp.preprocess_points(np.asarray(points, dtype=float), downsampling_resolution=voxel,
                                            num_neighbors=10, num_threads=1)

    @staticmethod
    def points(cloud) -> np.ndarray:
        return np.asarray(cloud[0].points())[:, :3]

    @staticmethod
    def align(target, source, T_init: np.ndarray, max_distance: float, iterations: int,
              kind: str = "GICP") -> np.ndarray:
        """T_target_source; ``kind`` GICP (plane-to-plane) or ICP (point-to-point)."""
        import small_gicp  # each ICP backend imports its library when chosen (open3d is optional)

        res = small_gicp.align(target[0], source[0], target[1], init_T_target_source=T_init,
                               registration_type=kind, max_correspondence_distance=max_distance,
                               num_threads=1, max_iterations=iterations)
        return np.asarray(res.T_target_source)


class _Open3d:
    """open3d: a cloud is a PointCloud (voxel-downsampled) with covariances from 10 neighbours."""

    name = "open3d"

    @staticmethod
    def cloud(points: np.ndarray, voxel: float):
        import open3d as o3d  # each ICP backend imports its library when chosen (open3d is optional)

        pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(points, dtype=float)))
        pc = pc.voxel_down_sample(voxel)
        pc.estimate_covariances(o3d.geometry.KDTreeSearchParamKNN(10))
        return pc

    @staticmethod
    def points(cloud) -> np.ndarray:
        return np.asarray(cloud.points)

    @staticmethod
    def align(target, source, T_init: np.ndarray, max_distance: float, iterations: int,
              kind: str = "GICP") -> np.ndarray:
        import open3d as o3d  # each ICP backend imports its library when chosen (open3d is optional)

        reg = o3d.pipelines.registration
        criteria = reg.ICPConvergenceCriteria(max_iteration=iterations)
        if kind == "GICP":
            res = reg.registration_generalized_icp(source, target, max_distance, T_init,
                                                   reg.TransformationEstimationForGeneralizedICP(), criteria)
        else:
            res = reg.registration_icp(source, target, max_distance, T_init,
                                       reg.TransformationEstimationPointToPoint(), criteria)
        return np.asarray(res.transformation)


BACKENDS = {"small_gicp": _SmallGicp, "open3d": _Open3d}


def model_target(model: ModelCloud, backend, voxel: float):
    """The model's points as ``backend``'s target cloud at ``voxel`` (cached on the model)."""
    key = (backend.name, round(voxel, 6))
    if key not in model.targets:
        model.targets[key] = backend.cloud(model.points, voxel)
    return model.targets[key]
