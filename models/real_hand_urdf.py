"""Reading the manufacturer's Dora Hand URDF: links, joints and the zero-configuration link poses.

The shipped URDF (``models/hand/dorahand_3f/dorahand_3f.urdf``, Dorabot's
SolidWorks export, copied verbatim) is the source of truth of the real hand's
kinematics, masses and inertias; :mod:`ncgrasp.models.real_hand` writes the SDF
from what this module reads. URDF conventions: a joint's ``origin`` is the pose
of its frame (= the child link's frame) in the parent link's frame at q = 0,
``rpy`` means R = Rz(yaw) Ry(pitch) Rx(roll), the ``axis`` is expressed in the
joint frame.
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class UrdfLink:
    """A URDF link's inertial data (SI units, link frame L).

    com : (x, y, z) [m]; inertia : (ixx, ixy, ixz, iyy, iyz, izz) about the com, axes of L [kg m^2];
    mesh : the visual mesh's file name (upstream ``package://`` URL).
    """

    name: str
    mass: float
    com: tuple[float, float, float]
    inertia: tuple[float, float, float, float, float, float]
    mesh: str


@dataclass(frozen=True)
class UrdfJoint:
    """A URDF joint: ``type`` ``revolute`` or ``fixed``; origin ``xyz`` [m] / ``rpy`` [rad]; unit ``axis``
    in the joint frame ((0, 0, 0) for a fixed joint); ``lower``/``upper`` [rad]; ``effort`` [N m] and
    ``velocity`` [rad/s] as written (the SolidWorks exporter writes 0 for both)."""

    name: str
    type: str
    parent: str
    child: str
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]
    axis: tuple[float, float, float]
    lower: float
    upper: float
    effort: float
    velocity: float


@dataclass(frozen=True)
class UrdfModel:
    """The URDF's robot: links and joints in file order."""

    name: str
    links: tuple[UrdfLink, ...]
    joints: tuple[UrdfJoint, ...]

    def link(self, name: str) -> UrdfLink:
        for link in self.links:
            if link.name == name:
                return link
        raise KeyError(f"URDF has no link {name!r}")

    def joint(self, name: str) -> UrdfJoint:
        for joint in self.joints:
            if joint.name == name:
                return joint
        raise KeyError(f"URDF has no joint {name!r}")

    def parent_joint(self, link: str) -> UrdfJoint | None:
        """The joint whose child is ``link`` (None for the root)."""
        return next((j for j in self.joints if j.child == link), None)


def _floats(text: str | None, n: int, default: float = 0.0) -> tuple[float, ...]:
    values = tuple(float(v) for v in (text or "").split()) or (default,) * n
    if len(values) != n:
        raise ValueError(f"URDF: expected {n} numbers, got {text!r}")
    return values


def _link(el: ET.Element) -> UrdfLink:
    inertial = el.find("inertial")
    origin = inertial.find("origin")
    if any(abs(v) > 0 for v in _floats(origin.get("rpy"), 3)):
        raise ValueError(f"URDF link {el.get('name')}: rotated inertial frames are not supported")
    i = inertial.find("inertia")
    mesh = el.find("visual/geometry/mesh")
    return UrdfLink(name=el.get("name"), mass=float(inertial.find("mass").get("value")),
                    com=_floats(origin.get("xyz"), 3),
                    inertia=tuple(float(i.get(k)) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")),
                    mesh=mesh.get("filename") if mesh is not None else "")


def _joint(el: ET.Element) -> UrdfJoint:
    origin, axis, limit = el.find("origin"), el.find("axis"), el.find("limit")
    kind = el.get("type")
    if kind not in ("revolute", "fixed"):
        raise ValueError(f"URDF joint {el.get('name')}: type {kind!r} is not supported")
    a = _floats(axis.get("xyz") if axis is not None else None, 3)
    norm = math.sqrt(sum(v * v for v in a))
    if kind == "revolute" and not norm > 0:
        raise ValueError(f"URDF joint {el.get('name')}: revolute joint without an axis")
    lim = {k: float(limit.get(k, 0.0)) if limit is not None else 0.0 for k in ("lower", "upper", "effort", "velocity")}
    return UrdfJoint(name=el.get("name"), type=kind, parent=el.find("parent").get("link"),
                     child=el.find("child").get("link"), xyz=_floats(origin.get("xyz"), 3),
                     rpy=_floats(origin.get("rpy"), 3),
                     axis=tuple(v / norm for v in a) if norm > 0 else (0.0, 0.0, 0.0), **lim)


def read_urdf(path: str | Path) -> UrdfModel:
    """Parse the URDF at ``path`` (links with inertials; revolute and fixed joints only)."""
    root = ET.parse(str(path)).getroot()
    return UrdfModel(name=root.get("name"), links=tuple(_link(el) for el in root.findall("link")),
                     joints=tuple(_joint(el) for el in root.findall("joint")))


def rpy_matrix(rpy: tuple[float, float, float]) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll), (3, 3)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def matrix_rpy(R: np.ndarray) -> tuple[float, float, float]:
    """(roll, pitch, yaw) of a rotation matrix (inverse of :func:`rpy_matrix`; pitch in [-pi/2, pi/2])."""
    R = np.asarray(R, float)
    pitch = math.asin(max(-1.0, min(1.0, -R[2, 0])))
    if abs(R[2, 0]) < 1 - 1e-12:
        return math.atan2(R[2, 1], R[2, 2]), pitch, math.atan2(R[1, 0], R[0, 0])
    return math.atan2(-R[1, 2], R[1, 1]), pitch, 0.0


def origin_matrix(joint: UrdfJoint) -> np.ndarray:
    """(4, 4) pose of the joint frame in the parent link frame."""
    X = np.eye(4)
    X[:3, :3] = rpy_matrix(joint.rpy)
    X[:3, 3] = joint.xyz
    return X


def zero_poses(model: UrdfModel) -> dict[str, np.ndarray]:
    """``{link: X_PL}``: every link frame in the root link frame P at q = 0, (4, 4) each."""
    root = model.links[0].name
    poses = {root: np.eye(4)}
    pending = list(model.joints)
    while pending:
        ready = [j for j in pending if j.parent in poses]
        if not ready:
            raise ValueError("URDF: joints do not form a tree from the first link")
        for j in ready:
            poses[j.child] = poses[j.parent] @ origin_matrix(j)
            pending.remove(j)
    return poses
