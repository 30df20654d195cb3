"""Depth image -> point cloud in the world, and the crop to the bin's inside.

Frames: C = camera (Drake convention: +z optical axis, +x image right, +y
image down), W = world, B = bin (``bin_origin``: centre of the inner floor,
+z up). Image coordinates are continuous with pixel (u, v) = (column, row)
covering [u, u + 1) x [v, v + 1), so its centre (u + 1/2, v + 1/2) with depth
z back-projects to ``p_C = ((u + 1/2 - cx) z / fx, (v + 1/2 - cy) z / fy, z)``;
the principal point of a centred camera is (w / 2, h / 2). (Measured: with
``u - cx`` and cx = (w - 1) / 2, noise-free estimates were off by half a
pixel, 0.8 mm at 0.37 m.)

The bin's inner volume is read from the bin's own collision boxes
(:func:`bin_interior`: floor top and the inner faces of the four walls), so
the crop follows the model. Cropping keeps the points strictly inside the
inner volume, ``margin`` away from the floor and from every wall, and below
``max_height`` above the floor: what remains is the object (and noise).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.geometry import Box

from ncgrasp.models.fileio import write_atomic


@dataclass(frozen=True)
class BinInterior:
    """The bin's inner free volume, an axis-aligned box in the bin frame B [m].

    Attributes
    ----------
    x_min, x_max, y_min, y_max : float
        Inner faces of the walls.
    floor_z : float
        Top of the floor plate.
    top_z : float
        Top of the walls.
    """

    x_min: float
    x_max: float
    y_min: float
    y_max: float
    floor_z: float
    top_z: float


def intrinsics_matrix(width: int, height: int, fov_x_deg: float, fov_y_deg: float) -> np.ndarray:
    """(3, 3) K of a pinhole camera with the principal point at the image centre (w / 2, h / 2).

    Continuous image coordinates (see the module docstring): a point projects
    to ``(fx x / z + cx, fy y / z + cy)`` and lies in the pixel of that
    coordinate's floor.
    """
    fx = (width / 2.0) / np.tan(np.radians(fov_x_deg) / 2.0)
    fy = (height / 2.0) / np.tan(np.radians(fov_y_deg) / 2.0)
    return np.array([[fx, 0.0, width / 2.0], [0.0, fy, height / 2.0], [0.0, 0.0, 1.0]])


def backproject_image(depth: np.ndarray, K: np.ndarray) -> np.ndarray:
    """(h, w, 3) points p_C of every pixel (NaN where the depth is NaN)."""
    h, w = depth.shape
    u, v = np.meshgrid(np.arange(w, dtype=float) + 0.5, np.arange(h, dtype=float) + 0.5)
    z = depth
    return np.stack([(u - K[0, 2]) * z / K[0, 0], (v - K[1, 2]) * z / K[1, 1], z], axis=2)


def depth_to_points(depth: np.ndarray, K: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Valid pixels of ``depth`` (h, w) [m, NaN = invalid] as points in C.

    Returns
    -------
    p_C : (n, 3) float
    pixels : (n, 2) int
        (row, column) of each point.
    """
    P = backproject_image(depth, K)
    ok = np.isfinite(depth)
    rows, cols = np.nonzero(ok)
    return P[ok], np.column_stack([rows, cols])


def transform(X: np.ndarray, p: np.ndarray) -> np.ndarray:
    """``X`` (4, 4) applied to points ``p`` (n, 3).

    Written out per column: a (n, 3) x (3, 3) product through a multi-threaded
    BLAS is ~10x slower on a loaded machine, and this is bitwise independent
    of the thread count.
    """
    p = np.asarray(p, dtype=float)
    X = np.asarray(X, dtype=float)
    out = np.empty_like(p)
    for i in range(3):
        out[:, i] = p[:, 0] * X[i, 0] + p[:, 1] * X[i, 1] + p[:, 2] * X[i, 2] + X[i, 3]
    return out


def crop_to_bin(p_B: np.ndarray, interior: BinInterior, margin: float, max_height: float) -> np.ndarray:
    """Mask (n,) of the points inside the bin, ``margin`` off floor and walls.

    Parameters
    ----------
    p_B : (n, 3) float
        Points in the bin frame B.
    interior : BinInterior
    margin : float
        m, removes the floor and walls (and their depth noise).
    max_height : float
        m above the floor; higher points are not in the bin (e.g. the rim).
    """
    m = margin
    return ((p_B[:, 0] > interior.x_min + m) & (p_B[:, 0] < interior.x_max - m)
            & (p_B[:, 1] > interior.y_min + m) & (p_B[:, 1] < interior.y_max - m)
            & (p_B[:, 2] > interior.floor_z + m)
            & (p_B[:, 2] < min(interior.floor_z + max_height, interior.top_z + max_height)))


def bin_interior(plant, scene_graph, bin_instance) -> BinInterior:
    """The bin's inner volume from its collision boxes (in its body frame = B).

    B is at the centre of the inner floor, +z up: boxes centred below it hold
    the floor (the highest top among them), boxes above it are walls; a wall
    thinner along x than along y faces x.
    """
    inspector = scene_graph.model_inspector()
    (body_index,) = plant.GetBodyIndices(bin_instance)
    body = plant.get_body(body_index)
    boxes = []
    for gid in plant.GetCollisionGeometriesForBody(body):
        shape = inspector.GetShape(gid)
        if not isinstance(shape, Box):
            continue
        X_BG = inspector.GetPoseInFrame(gid)
        boxes.append((X_BG.translation(), np.array([shape.width(), shape.depth(), shape.height()])))
    # B is at the centre of the inner floor: walls stand above it, the floor (and any stand) below
    below = [b for b in boxes if b[0][2] < 0.0]
    walls = [b for b in boxes if b[0][2] >= 0.0]
    if not below or len(walls) < 4:
        raise RuntimeError(f"the bin needs a floor and four walls, found {len(below)} boxes below its "
                           f"origin and {len(walls)} above")
    floor_z = max(c[2] + s[2] / 2 for c, s in below)
    x_min, x_max, y_min, y_max = -np.inf, np.inf, -np.inf, np.inf
    top = -np.inf
    for c, s in walls:
        top = max(top, c[2] + s[2] / 2)
        if s[0] < s[1]:  # thin along x: a wall facing x
            if c[0] > 0:
                x_max = min(x_max, c[0] - s[0] / 2)
            else:
                x_min = max(x_min, c[0] + s[0] / 2)
        else:
            if c[1] > 0:
                y_max = min(y_max, c[1] - s[1] / 2)
            else:
                y_min = max(y_min, c[1] + s[1] / 2)
    return BinInterior(float(x_min), float(x_max), float(y_min), float(y_max),
                       float(floor_z), float(top))


def write_ply(path, points: np.ndarray, colors: np.ndarray | None = None) -> None:
    """Write an ASCII PLY of ``points`` (n, 3) [m] with optional ``colors`` (n, 3) uint8, atomically."""
    points = np.asarray(points, dtype=float)
    header = ["ply", "format ascii 1.0", f"element vertex {len(points)}",
              "property float x", "property float y", "property float z"]
    if colors is not None:
        header += ["property uchar red", "property uchar green", "property uchar blue"]
    header.append("end_header")
    rows = []
    for i, p in enumerate(points):
        row = f"{p[0]:.6f} {p[1]:.6f} {p[2]:.6f}"
        if colors is not None:
            c = colors[i]
            row += f" {int(c[0])} {int(c[1])} {int(c[2])}"
        rows.append(row)
    write_atomic(path, "\n".join(header + rows) + "\n")
