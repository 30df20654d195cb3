"""The records of a planning run: its status, a proposed candidate batch, a planned grasp, the run's result.

Shared by :mod:`ncgrasp.planning.grasp.sampler` (which re-exports them),
:mod:`ncgrasp.planning.grasp.batch_closing` and the planners.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from ncgrasp.planning.grasp.selection import SelectionRecord
from ncgrasp.planning.metric.quality import GraspQuality

__all__ = ["PlanStatus", "CandidateBatch", "PlannedGrasp", "PlanResult"]


class PlanStatus(str, enum.Enum):
    COMPLETE = "complete"                      #: n_grasps valid grasps found
    TIME_BUDGET = "time_budget"                #: stopped by the time budget
    CANDIDATE_LIMIT = "candidate_limit"        #: stopped by max_candidates
    NO_CONCAVE_REGION = "no_concave_region"    #: NC planner: the mesh has no concave edges


@dataclass(frozen=True)
class CandidateBatch:
    """What :meth:`GraspSampler.propose` returns.

    Attributes
    ----------
    X_OH : (b, 4, 4) — palm poses in O
    q_open : (b, n_q) — open pre-shapes (rad)
    close : tuple of int — the fingers that close (0-based)
    fixed : tuple of length b, each None or a :class:`HandContact` placed by
        construction (it replaces the closing's contact of that finger)
    skip_clearance_finger : int or None — finger placed in contact on purpose,
        checked against ``penetration_tol`` by the proposer itself
    rejected : (b,) bool or None — candidates the proposer already found
        penetrating (counted as open-hand penetrations, not closed)
    no_placement : (b,) bool or None — candidates for which the proposer found
        no admissible pose (counted in ``n_no_placement``, not closed)
    group : (b,) int or None — best-of-K: rows with the same (non-decreasing) group id are
        alternative configurations of ONE grasp, and the sampler keeps the best one by the
        NC ranking key (:mod:`ncgrasp.planning.grasp.selection`); None: every row is a grasp of its own
    tries : (b,) int or None — with ``group``: each row's index among its group's sampled
        configurations (draw order)
    n_tries : int — with ``group``: configurations sampled per point (K)
    groups_per_point : int — with ``group``: group ids of one sampled point span
        ``groups_per_point`` consecutive values (the NC planner's approach-direction bins:
        group = point x bins + bin), so the point of a group is ``group // groups_per_point``
    """

    X_OH: np.ndarray
    q_open: np.ndarray
    close: tuple
    fixed: tuple
    skip_clearance_finger: int | None = None
    rejected: np.ndarray | None = None
    no_placement: np.ndarray | None = None
    group: np.ndarray | None = None
    tries: np.ndarray | None = None
    n_tries: int = 1
    groups_per_point: int = 1


@dataclass(frozen=True)
class PlannedGrasp:
    """One valid grasp: three finger contacts, κ and both metrics.

    Attributes
    ----------
    X_OH : (4, 4) — palm pose in O
    q_open : (n_q,) — the open pre-shape it was closed from (rad)
    q : (n_q,) — joint angles at contact (rad)
    contacts : tuple of 3 HandContact — one per finger (its most distal touching flange)
    kappa : (3, m) — κ along the m pyramid-edge directions at each contact (1/m)
    quality : GraspQuality — standard and expanded (NC) metrics
    candidate : int — index of the candidate in the seed's stream (best-of-K: of its group)
    selection : SelectionRecord or None — best-of-K: how it was chosen among its group
    """

    X_OH: np.ndarray
    q_open: np.ndarray
    q: np.ndarray
    contacts: tuple
    kappa: np.ndarray
    quality: GraspQuality
    candidate: int
    selection: SelectionRecord | None = None


@dataclass
class PlanResult:
    """Outcome of one planning run."""

    planner: str
    status: PlanStatus
    grasps: list
    n_requested: int
    n_candidates: int = 0
    n_open_penetrating: int = 0
    n_not_three_fingers: int = 0
    n_no_placement: int = 0          #: NC: edge points none of whose finger-1 placements was admissible
    n_kappa_failed: int = 0          #: valid closings dropped because mesh_kappa raised
    n_configurations: int = 0        #: best-of-K: configurations closed (candidates count groups)
    n_evaluated: int = 0             #: best-of-K: configurations scored (three contacts and κ)
    n_support_refused: int = 0       #: configurations that clear no resting plane (PlannerParams.support)
    n_support_batches: int = 0       #: batches tested against the resting planes (batch i: group i mod G)
    time_s: float = 0.0
    time_generate_s: float = 0.0     #: proposing + closing + contact extraction
    time_propose_s: float = 0.0      #: the part of time_generate_s spent in propose()
    time_evaluate_s: float = 0.0     #: κ + standard and NC metrics
    time_kappa_s: float = 0.0        #: the part of time_evaluate_s spent computing κ
    time_rank_s: float = 0.0         #: best-of-K: the part spent ranking configurations (NC hulls, screening)
    message: str = ""

    @property
    def grasps_per_s(self) -> float:
        return len(self.grasps) / self.time_s if self.time_s > 0 else 0.0
