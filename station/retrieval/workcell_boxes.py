"""The static workcell (bin, tray, floor) as boxes in W, with vectorised signed distances.

The boxes are read from the workcell's own model directives
(:func:`ncgrasp.models.workcell_directives_path`) through a Drake
``MultibodyPlant`` of the workcell alone, so the models stay the single source
of truth: every proximity geometry of the ``bin``, ``tray`` and ``floor`` model
instances, its pose in W and its size.  Every such geometry must be a
``Box`` (they are today: models/workcell/*.sdf); any other shape raises, rather
than being silently ignored.

Signed distance of a point to a box (exact, m): outside, the Euclidean distance
to the box; inside, minus the distance to the nearest face.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from pydrake.geometry import Box, Role
from pydrake.multibody.parsing import LoadModelDirectives, Parser, ProcessModelDirectives
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder

from ncgrasp import models

__all__ = ["STATIC_MODELS", "WorkcellBoxes", "load_workcell_boxes"]

#: model instances whose geometry counts as the static workcell (as station/hand_probe.py)
STATIC_MODELS = ("bin", "tray", "floor")


@dataclass(frozen=True)
class WorkcellBoxes:
    """K boxes of the static workcell.

    Attributes
    ----------
    names : tuple of K str
        ``model::geometry`` names (e.g. ``bin::floor_plate_collision``).
    R_WB : (K, 3, 3) float
        Box orientations in W.
    p_WB : (K, 3) float
        Box centres in W (m).
    half : (K, 3) float
        Half sizes along the box axes (m).
    """

    names: tuple
    R_WB: np.ndarray
    p_WB: np.ndarray
    half: np.ndarray

    def __len__(self) -> int:
        return len(self.names)

    def subset(self, keep: np.ndarray) -> "WorkcellBoxes":
        """The boxes where the boolean (K,) mask ``keep`` is true."""
        idx = np.flatnonzero(keep)
        return WorkcellBoxes(tuple(self.names[i] for i in idx), self.R_WB[idx], self.p_WB[idx], self.half[idx])

    def box_distance(self, k: int, p_W: np.ndarray) -> np.ndarray:
        """Signed distance of points to box ``k``: p_W (..., 3) -> (...), m."""
        q = (np.asarray(p_W, dtype=float) - self.p_WB[k]) @ self.R_WB[k]      # p_B rows
        np.abs(q, out=q)
        q -= self.half[k]
        inside = np.maximum(q[..., 0], q[..., 1], out=np.empty(q.shape[:-1]))  # per component: numpy's
        np.maximum(inside, q[..., 2], out=inside)       # reductions over a length-3 axis are slow;
        np.minimum(inside, 0.0, out=inside)             # in place: the temporaries of large batches
        np.maximum(q, 0.0, out=q)                       # cost more than their arithmetic
        np.multiply(q, q, out=q)
        out = np.add(q[..., 0], q[..., 1], out=np.empty(q.shape[:-1]))
        out += q[..., 2]
        np.sqrt(out, out=out)
        out += inside
        return out[()]

    def poses_in_box(self, k: int, X_W: np.ndarray) -> np.ndarray:
        """Poses X_W (N, 4, 4) in W, expressed in box ``k``'s frame B: -> X_B (N, 4, 4)."""
        R_BW = self.R_WB[k].T
        X_B = np.empty_like(np.asarray(X_W, dtype=float))
        X_B[:, :3, :3] = R_BW @ X_W[:, :3, :3]
        X_B[:, :3, 3] = (X_W[:, :3, 3] - self.p_WB[k]) @ self.R_WB[k]
        X_B[:, 3, :] = (0.0, 0.0, 0.0, 1.0)
        return X_B

    def points_to_world(self, k: int, p_B: np.ndarray) -> np.ndarray:
        """Points p_B (..., 3) in box ``k``'s frame B -> p_W (..., 3) in W (NaN stays NaN)."""
        return np.asarray(p_B, dtype=float) @ self.R_WB[k].T + self.p_WB[k]

    def distances(self, p_W: np.ndarray) -> np.ndarray:
        """Signed distance of points to every box: p_W (..., 3) -> (..., K), m."""
        p_W = np.asarray(p_W, dtype=float)
        out = np.empty(p_W.shape[:-1] + (len(self),))
        for k in range(len(self)):
            out[..., k] = self.box_distance(k, p_W)
        return out

    def signed_distance(self, p_W: np.ndarray) -> np.ndarray:
        """Signed distance of points to the workcell (the nearest box): (..., 3) -> (...), m."""
        if len(self) == 0:
            return np.full(np.shape(p_W)[:-1], np.inf)
        return self.distances(p_W).min(axis=-1)

    def nearest(self, p_W: np.ndarray) -> tuple:
        """Index of the box nearest to each point: (..., 3) -> (...) int."""
        return self.distances(p_W).argmin(axis=-1)


@functools.lru_cache(maxsize=2)
def load_workcell_boxes(directives_path: str | None = None) -> WorkcellBoxes:
    """The static workcell's boxes from its model directives (cached per path).

    Parameters
    ----------
    directives_path : str, optional
        Default :func:`ncgrasp.models.workcell_directives_path` (the station's workcell).
    """
    path = str(directives_path or models.workcell_directives_path())
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    parser = Parser(plant)
    models.register_package(parser)
    ProcessModelDirectives(LoadModelDirectives(path), plant, parser)
    plant.Finalize()
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    query = plant.get_geometry_query_input_port().Eval(plant.GetMyContextFromRoot(context))
    inspector = scene_graph.model_inspector()
    names, R, p, half = [], [], [], []
    for model in STATIC_MODELS:
        for bi in plant.GetBodyIndices(plant.GetModelInstanceByName(model)):
            frame = plant.GetBodyFrameIdOrThrow(bi)
            for gid in inspector.GetGeometries(frame, Role.kProximity):
                shape = inspector.GetShape(gid)
                name = f"{model}::{inspector.GetName(gid).split('::')[-1]}"
                if not isinstance(shape, Box):
                    raise ValueError(f"workcell geometry {name} is a {type(shape).__name__}, not a Box")
                X_WG = query.GetPoseInWorld(gid)
                names.append(name)
                R.append(X_WG.rotation().matrix())
                p.append(X_WG.translation())
                half.append(0.5 * np.array([shape.width(), shape.depth(), shape.height()]))
    if not names:
        raise ValueError(f"workcell {path}: no collision geometry in {STATIC_MODELS}")
    return WorkcellBoxes(tuple(names), np.array(R), np.array(p), np.array(half))
