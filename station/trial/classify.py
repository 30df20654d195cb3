"""Outcome of a bin-picking trial, decided from the simulated state only.

The taxonomy (DESIGN.md, "Outcome taxonomy"):

- ``success``: delivered to the tray, the object never slid in the hand
  beyond the slip thresholds (distance *and* angle) between the end of
  closing and the release;
- ``success_sliding``: delivered, but slid beyond a threshold on the way;
- ``fail_sliding``: grasped, then not delivered (slid out / dropped / never
  held);
- ``fail_motion_planning``: no grasp of the database had feasible IK and
  trajectories for this object pose;
- ``fail_perception``: the pose estimate from the hand camera could not be
  trusted (too few points, low fitness, high residual); the paper-shaped table
  counts it under "fail (motion planning)" and shows it apart;
- ``error``: the simulation broke (NaN, divergence, solver failure).

Sliding is measured on the object's pose in the hand frame H (``palm``),
``X_HO(t)``, relative to its value at the end of closing: the displacement
``|p_HO(t) - p_HO(t0)|`` and the rotation angle of ``R_HO(t0)^T R_HO(t)``.
A value counts as "beyond" a threshold when it is strictly greater.
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Optional

import numpy as np


class Outcome(str, enum.Enum):
    """Outcome of one trial (a ``str`` enum: ``Outcome("success")`` works)."""

    SUCCESS = "success"
    SUCCESS_SLIDING = "success_sliding"
    FAIL_SLIDING = "fail_sliding"
    FAIL_MOTION_PLANNING = "fail_motion_planning"
    FAIL_PERCEPTION = "fail_perception"
    ERROR = "error"

    def __str__(self) -> str:  # so f"{outcome}" prints the value
        return self.value


@dataclass(frozen=True)
class SlipSummary:
    """How far the object moved in the hand between closing and release.

    Attributes
    ----------
    max_distance : float
        m, max over the window of ``|p_HO(t) - p_HO(t0)|``.
    max_angle_deg : float
        deg, max rotation angle of ``R_HO(t0)^T R_HO(t)``.
    time_of_loss : float or None
        s (simulation time), first time the displacement reached the loss
        distance; ``None`` if the object stayed in the hand.
    finite : bool
        False if the trace contained NaN/inf (a broken simulation).
    """

    max_distance: float
    max_angle_deg: float
    time_of_loss: Optional[float]
    finite: bool = True

    def to_dict(self) -> dict:
        return {"max_distance": self.max_distance, "max_angle_deg": self.max_angle_deg,
                "time_of_loss": self.time_of_loss, "finite": self.finite}


@dataclass(frozen=True)
class DeliveryRegion:
    """The tray's inner footprint: a box in the tray frame T.

    Attributes
    ----------
    X_WT : (4, 4) float
        Pose of the tray frame T (centre of the inner floor, +z up) in world.
    half_x, half_y : float
        m, half-extents of the inner floor (already shrunk by any margin).
    max_height : float
        m, the object's position must have ``z_T`` in ``[-0.02, max_height]``.
    """

    X_WT: np.ndarray
    half_x: float
    half_y: float
    max_height: float

    def __post_init__(self):
        X = np.asarray(self.X_WT, dtype=float)
        if X.shape != (4, 4):
            raise ValueError(f"X_WT must be (4, 4), got {X.shape}")
        if self.half_x <= 0 or self.half_y <= 0 or self.max_height <= 0:
            raise ValueError("delivery region extents must be > 0")
        object.__setattr__(self, "X_WT", X)

    def contains(self, p_WO: np.ndarray) -> bool:
        """Whether the point ``p_WO`` (3,), in W, lies in the region."""
        p = np.asarray(p_WO, dtype=float).reshape(3)
        if not np.all(np.isfinite(p)):
            return False
        R, t = self.X_WT[:3, :3], self.X_WT[:3, 3]
        p_T = R.T @ (p - t)
        return bool(abs(p_T[0]) <= self.half_x and abs(p_T[1]) <= self.half_y
                    and -0.02 <= p_T[2] <= self.max_height)


def rotation_angle(R: np.ndarray) -> float:
    """Angle (rad) of a rotation matrix ``R`` (3, 3), robust near 0 and pi."""
    c = (np.trace(R) - 1.0) / 2.0
    s = 0.5 * np.linalg.norm([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    return float(math.atan2(s, float(np.clip(c, -1.0, 1.0))))


def slip_summary(times: np.ndarray, p_HO: np.ndarray, R_HO: np.ndarray,
                 loss_distance: float) -> SlipSummary:
    """Summarize the object's motion in the hand frame over a window.

    Parameters
    ----------
    times : (n,) float
        s, increasing sample times; ``times[0]`` is the end of closing.
    p_HO : (n, 3) float
        m, object origin in the hand frame H.
    R_HO : (n, 3, 3) float
        orientation of the object in H.
    loss_distance : float
        m, displacement at which the object counts as lost.
    """
    t = np.asarray(times, dtype=float).reshape(-1)
    p = np.asarray(p_HO, dtype=float)
    R = np.asarray(R_HO, dtype=float)
    n = t.shape[0]
    if n == 0:
        raise ValueError("slip_summary needs at least one sample")
    if p.shape != (n, 3) or R.shape != (n, 3, 3):
        raise ValueError(f"shapes: times {t.shape}, p_HO {p.shape}, R_HO {R.shape}; "
                         "expected (n,), (n, 3), (n, 3, 3)")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(p)) and np.all(np.isfinite(R))):
        return SlipSummary(math.nan, math.nan, None, finite=False)
    d = np.linalg.norm(p - p[0], axis=1)
    R0T = R[0].T
    ang = np.array([rotation_angle(R0T @ Ri) for Ri in R])
    lost = np.nonzero(d >= loss_distance)[0]
    return SlipSummary(
        max_distance=float(d.max()),
        max_angle_deg=float(np.degrees(ang.max())),
        time_of_loss=float(t[lost[0]]) if lost.size else None,
    )


def classify(*, planned: bool, diverged: bool, slip: Optional[SlipSummary],
             p_WO_final: Optional[np.ndarray], delivery: DeliveryRegion,
             slip_distance: float, slip_angle_deg: float) -> Outcome:
    """Classify a trial from its simulated state.

    Parameters
    ----------
    planned : bool
        Whether a grasp with feasible IK and trajectories was found.
    diverged : bool
        Whether the simulation broke (solver failure, NaN, runaway speed).
    slip : SlipSummary or None
        Motion in the hand between closing and release (``None`` if not executed).
    p_WO_final : (3,) float or None
        m, the object's position in W after release and settling.
    delivery : DeliveryRegion
    slip_distance, slip_angle_deg : float
        Thresholds (m, deg); strictly greater = slid.
    """
    if diverged:
        return Outcome.ERROR
    if not planned:
        return Outcome.FAIL_MOTION_PLANNING
    if slip is None or p_WO_final is None:
        raise ValueError("an executed trial needs its slip summary and final object position")
    if not slip.finite or not np.all(np.isfinite(p_WO_final)):
        return Outcome.ERROR
    if not delivery.contains(p_WO_final):
        return Outcome.FAIL_SLIDING
    slid = (slip.max_distance > slip_distance or slip.max_angle_deg > slip_angle_deg
            or slip.time_of_loss is not None)
    return Outcome.SUCCESS_SLIDING if slid else Outcome.SUCCESS
