"""A grasp database as the arrays the executability check takes."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ncgrasp.station.pick_candidates import RANKING, preshape

__all__ = ["GraspArrays", "grasp_arrays"]


@dataclass(frozen=True)
class GraspArrays:
    """G grasps of one database.

    Attributes
    ----------
    grasp_ids : (G,) int
    X_OH : (G, 4, 4) float — palm poses in the object frame O (m)
    q_plan : (G, n_q) float — planned joint angles (rad, the database's joint order)
    q_pre : (G, n_q) float — approach pre-shapes (rad): ``q_plan`` opened by ``hand.preshape_open``
    score : (G,) float — the scenario's ranking metric (``selection.ranking_metric``)
    """

    grasp_ids: np.ndarray
    X_OH: np.ndarray
    q_plan: np.ndarray
    q_pre: np.ndarray
    score: np.ndarray

    def __len__(self) -> int:
        return len(self.grasp_ids)


def grasp_arrays(database, scenario, lower: np.ndarray, upper: np.ndarray,
                 joint_names: tuple | None = None) -> GraspArrays:
    """The database's grasps as arrays; pre-shapes as the pick planner makes them
    (``station.task.preshape``: ``q_hand - hand.preshape_open`` within ``lower``/``upper``, rad).

    ``joint_names``, when given, must equal the database's joint order.
    """
    names = tuple(database.header.joint_names)
    if joint_names is not None and names != tuple(joint_names):
        raise ValueError(f"grasp database joint order {names} differs from the hand's {tuple(joint_names)}")
    score_of = RANKING[scenario.selection.ranking_metric]
    recs = list(database.grasps)
    q_plan = np.array([np.asarray(r.q_hand, dtype=float) for r in recs]).reshape(len(recs), len(names))
    q_pre = np.array([preshape(q, scenario.hand.preshape_open, lower, upper) for q in q_plan])
    return GraspArrays(grasp_ids=np.array([int(r.id) for r in recs], dtype=int),
                       X_OH=np.array([np.asarray(r.X_OH, dtype=float) for r in recs]).reshape(len(recs), 4, 4),
                       q_plan=q_plan, q_pre=q_pre.reshape(q_plan.shape),
                       score=np.array([float(score_of(r)) for r in recs]))
