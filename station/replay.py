"""Standalone Meshcat replays of a trial, opening on the bin and the hand.

:func:`write_replay` publishes a rig's recorded animation and writes
Meshcat's self-contained HTML (``Meshcat.StaticHtml()``) atomically, after
pointing the camera at the pick: :func:`camera_view` frames the bin, the
tray beside it and the space above the bin where the hand grasps, instead
of Meshcat's default view of the whole floor.  The camera pose is part of
the page (Meshcat replays its ``set_property``/``set_target`` commands), so
a user opening the file sees the pick and can still orbit freely.

Used by ``ncgrasp trial --record`` and by campaign replays
(``ncgrasp table2 --record``).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ncgrasp.models.fileio import write_atomic

#: m, how high above the bin's inner floor the view is centred (grasp height)
TARGET_HEIGHT = 0.2
#: share of the way from the bin towards the tray where the view is centred
TOWARDS_TRAY = 0.3
#: unit-free direction from the target to the camera in W (front, left of the
#: robot's view of the bin, above), scaled by :data:`CAMERA_DISTANCE`
CAMERA_DIRECTION = (1.0, 0.75, 0.95)
#: m, camera distance from the target
CAMERA_DISTANCE = 1.25


@dataclass(frozen=True)
class CameraView:
    """A camera placement in Drake's z-up world frame W.

    Attributes
    ----------
    p_WC : (3,) float, m — camera position.
    p_WT : (3,) float, m — the point it looks at.
    """

    p_WC: tuple[float, float, float]
    p_WT: tuple[float, float, float]


def camera_view(p_W_bin: np.ndarray, p_W_tray: np.ndarray) -> CameraView:
    """The view of the pick from the bin's and the tray's origins (m, in W)."""
    p_bin, p_tray = np.asarray(p_W_bin, float), np.asarray(p_W_tray, float)
    target = p_bin + TOWARDS_TRAY * (p_tray - p_bin) + np.array([0.0, 0.0, TARGET_HEIGHT])
    d = np.asarray(CAMERA_DIRECTION, float)
    camera = target + CAMERA_DISTANCE * d / np.linalg.norm(d)
    return CameraView(tuple(float(x) for x in camera), tuple(float(x) for x in target))


def rig_camera_view(rig) -> CameraView:
    """:func:`camera_view` of a :class:`ncgrasp.station.trial.rig.TrialRig` (its fixed bin and tray frames)."""
    ctx = rig.default_context
    return camera_view(rig.frame_pose(ctx, "bin_origin").translation(),
                       rig.frame_pose(ctx, "tray_origin").translation())


def set_camera(meshcat, view: CameraView) -> None:
    """Point Meshcat's camera (live and in a later ``StaticHtml()``)."""
    meshcat.SetCameraPose(np.array(view.p_WC), np.array(view.p_WT))


def write_replay(rig, path: Path) -> int:
    """Publish the rig's recording and write the standalone replay to *path*.

    Parameters
    ----------
    rig : ncgrasp.station.trial.rig.TrialRig
        A rig built with a Meshcat, after ``run_trial(..., record=True)``.
    path : Path
        The HTML file (written to a temporary file, then renamed).

    Returns
    -------
    int
        Bytes written.
    """
    if rig.meshcat is None or rig.visualizer is None:
        raise ValueError("write_replay needs a rig built with a Meshcat")
    rig.visualizer.StopRecording()
    rig.visualizer.PublishRecording()
    set_camera(rig.meshcat, rig_camera_view(rig))
    html = rig.meshcat.StaticHtml()
    write_atomic(Path(path), html)
    return len(html)
