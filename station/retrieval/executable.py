"""Is each grasp of a database executable in the bin, for a perceived object pose?

A fast, hand-agnostic check vectorised over all grasps (issue 23, item 1).  For the
perceived object pose ``X_WO`` and every grasp (palm pose ``X_OH`` in the object
frame O, planned joint angles ``q_plan``, approach pre-shape ``q_pre``), the palm
pose is ``X_WH = X_WO X_OH`` and the grasp is refused at the first stage, in this
order (the grasp itself, then the way in), that fails:

1. ``from_below``: the approach axis (palm +z) has a world z-component above
   ``max_approach_z`` (the same rule as ``rank_candidates`` in station/task.py);
2. ``unreachable``: the palm is outside the arm's reach sphere (:mod:`.reach`);
3. ``blocked_preshape``: the hand at ``X_WH`` in the pre-shape overlaps the bin,
   tray or floor by more than ``max_overlap``;
4. ``blocked_planned``: ... at the planned angles;
5. ``blocked_sweep``: ... somewhere on the closing sweep, the joint-space line from
   ``q_pre`` to ``q_plan`` (the guarded closing moves all joints together), both
   ends being clear;
6. ``blocked_approach``: ... in the pre-shape on the straight approach from the
   pregrasp (``approach_distance`` back along the approach axis) to ``X_WH``.

Geometry: the workcell's boxes (:mod:`.workcell_boxes`, read from its model
directives) and the hand's collision surfaces as sample points
(:mod:`.hand_points`, read from the hand SDF).  Every pair counts, the fingers
against the bin floor included (unlike the station's hand probe, which leaves
that pair to a separate 15 mm check).

Guarantee.  A stage accepts only if the deepest sample overlaps the workcell by
at most ``max_overlap - h - r/2``, with ``h`` the points' covering radius and ``r``
the largest displacement of any hand point between two consecutive samples of a
motion (0 for the static stages; at most ``sweep_resolution`` on the sweep and
the approach, whose sample counts are chosen for that).  Signed distance is
1-Lipschitz, so an accepted grasp's collision surfaces overlap the workcell by at
most ``max_overlap`` at every configuration of the checked motions, and a grasp
whose true overlap stays below ``max_overlap - h - r/2`` is accepted.  (The
surface points see every overlap of a workcell box into a hand shape up to half
the box's thinnest dimension, 5 mm for the tray's walls: more than
``max_overlap``.)
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.math import RigidTransform

from ncgrasp.models.hand_names import chain_link_name
from ncgrasp.planning.checks import check_nonneg, check_positive
from ncgrasp.station.retrieval.hand_points import HandPoints, load_hand_points
from ncgrasp.station.retrieval.reach import ReachSphere
from ncgrasp.station.retrieval.workcell_boxes import WorkcellBoxes, load_workcell_boxes

__all__ = ["ExecStatus", "STAGE_ORDER", "ExecutableConfig", "StageResult", "GraspCheck",
           "ExecutableReport", "ExecutableCheck"]


class ExecStatus(str, enum.Enum):
    """A grasp's verdict: executable, or the first stage that refuses it."""

    EXECUTABLE = "executable"
    FROM_BELOW = "from_below"
    UNREACHABLE = "unreachable"
    PRESHAPE = "blocked_preshape"
    SWEEP = "blocked_sweep"
    PLANNED = "blocked_planned"
    APPROACH = "blocked_approach"


#: the refusing stages, in the order a refusal is reported
STAGE_ORDER = (ExecStatus.FROM_BELOW, ExecStatus.UNREACHABLE, ExecStatus.PRESHAPE, ExecStatus.PLANNED,
               ExecStatus.SWEEP, ExecStatus.APPROACH)
#: sample points evaluated per batch at most (memory of the temporaries: ~K x this x 24 B)
_CHUNK_POINTS = 100_000
#: motion samples evaluated together (a grasp leaves the motion after the block that refuses it)
_BLOCK = 8
#: the stages decided by the hand's overlap with the workcell
GEOMETRIC = (ExecStatus.PRESHAPE, ExecStatus.SWEEP, ExecStatus.PLANNED, ExecStatus.APPROACH)


@dataclass(frozen=True)
class ExecutableConfig:
    """Parameters of the check (SI units).

    Attributes
    ----------
    max_overlap : float
        m, the largest overlap of any hand collision surface with the bin, tray or
        floor an accepted grasp may have, at any checked configuration.  Default 3 mm:
        (i) below ~1.7 mm a planned overlap is not resolvable, because the IK places
        the palm only within sqrt(3) x 0.5 mm + 0.25 deg x 0.2 m = 1.7 mm of its
        target (``ik.position_tolerance``, ``ik.orientation_tolerance_deg``, the
        hand's 0.2 m extent); (ii) the check certifies ``max_overlap`` from samples,
        which costs the covering radius (1.5 mm at 2 mm spacing) plus half the sweep
        resolution (1 mm), so 3 mm is the smallest round value whose sampled limits
        stay positive (1.47 mm static, 0.47 mm on motions): every grasp overlapping
        less than 0.47-1.47 mm is accepted, none overlapping more than 3 mm is;
        (iii) it stays below half the thinnest workcell box (the tray's 10 mm walls),
        so no overlap can hide from the surface points; (iv) it is 5x below the
        15 mm ``ik.finger_floor_penetration`` it replaces (that one let fingers jam on the floor;
        issue 23); the planner's finger-bin floor check uses ``retrieval.max_overlap`` too.
    point_spacing : float
        m, sample spacing on the hand's collision surfaces.
    sweep_resolution : float
        m, the closing sweep and the approach are sampled so that no hand point moves
        more than this between two samples.
    approach_distance : float
        m, pregrasp stand-off along the approach axis (``trajectory.approach_distance``);
        0 skips the approach stage.
    max_approach_z : float
        Largest world z-component of the approach axis (``selection.max_approach_z``).
    """

    max_overlap: float = 0.003
    point_spacing: float = 0.002
    sweep_resolution: float = 0.002
    approach_distance: float = 0.08
    max_approach_z: float = 0.3

    def __post_init__(self):
        for name in ("max_overlap", "point_spacing", "sweep_resolution"):
            check_positive(f"ExecutableConfig.{name}", getattr(self, name))
        check_nonneg("ExecutableConfig.approach_distance", self.approach_distance)

    @classmethod
    def from_scenario(cls, scenario, **overrides) -> "ExecutableConfig":
        """The approach distance and direction rule from a scenario; the rest default or ``overrides``."""
        kw = {"approach_distance": scenario.trajectory.approach_distance,
              "max_approach_z": scenario.selection.max_approach_z}
        kw.update(overrides)
        return cls(**kw)


@dataclass(frozen=True)
class StageResult:
    """One geometric stage over all G grasps.

    Attributes
    ----------
    gap : (G,) float
        m, the smallest signed distance of a hand sample to the workcell over the
        stage's samples: exact where the stage refuses, a lower bound elsewhere.
    limit : float
        m, the stage refuses where ``gap < -limit``.
    body : (G,) int
        Index into ``ExecutableReport.body_names`` of the body attaining a refusing
        gap, -1 elsewhere.
    point_W : (G, 3) float
        m, W: the attaining sample point where the stage refuses, NaN elsewhere.
    samples : int
        Configurations sampled per grasp.
    """

    gap: np.ndarray
    limit: float
    body: np.ndarray
    point_W: np.ndarray
    samples: int

    @property
    def refused(self) -> np.ndarray:
        return self.gap < -self.limit


@dataclass(frozen=True)
class GraspCheck:
    """The verdict on one grasp.

    Attributes
    ----------
    grasp_id : int
    status : ExecStatus
    depth : float
        m, the deepest sampled overlap at the refusing stage, or a lower bound on it
        above the stage's limit for overlaps deeper than a point cell (0 when
        executable or refused by a non-geometric stage).
    hand_body : str
        The hand body attaining it ("" when none).
    workcell_geometry : str
        The workcell box it overlaps ("" when none).
    """

    grasp_id: int
    status: ExecStatus
    depth: float = 0.0
    hand_body: str = ""
    workcell_geometry: str = ""


@dataclass(frozen=True)
class ExecutableReport:
    """The check over G grasps: per-grasp status and every stage's result."""

    grasp_ids: np.ndarray
    status: tuple
    from_below: np.ndarray
    reachable: np.ndarray
    stages: dict
    body_names: tuple
    boxes: WorkcellBoxes = field(repr=False, default=None)

    @property
    def executable(self) -> np.ndarray:
        """(G,) bool."""
        return np.array([s is ExecStatus.EXECUTABLE for s in self.status], dtype=bool)

    def counts(self) -> dict:
        """{status value: number of grasps}, every status present (0 included)."""
        out = {s.value: 0 for s in ExecStatus}
        for s in self.status:
            out[s.value] += 1
        return out

    def checks(self) -> list:
        """One :class:`GraspCheck` per grasp, in input order."""
        out = []
        for g, (gid, st) in enumerate(zip(self.grasp_ids, self.status)):
            stage = self.stages.get(st)
            if stage is None:
                out.append(GraspCheck(int(gid), st))
                continue
            p = stage.point_W[g]
            box = self.boxes.names[int(self.boxes.nearest(p))] if self.boxes is not None else ""
            out.append(GraspCheck(int(gid), st, float(-stage.gap[g]), self.body_names[stage.body[g]], box))
        return out


class ExecutableCheck:
    """The vectorised executability check (see the module docstring).

    Parameters
    ----------
    config : ExecutableConfig
    boxes : WorkcellBoxes, optional
        Default the station's workcell (:func:`load_workcell_boxes`).
    hand : HandPoints, optional
        Default the station's hand at ``config.point_spacing``.
    reference : bool
        Evaluate every sample's distance in W with numpy (the original path, kept for the
        side-by-side benchmark and its test) instead of by the compiled loops of
        :mod:`.box_kernels` with the poses in each box's own frame: the same decisions, the
        gaps and points equal up to rounding.
    """

    def __init__(self, config: ExecutableConfig = ExecutableConfig(), boxes: WorkcellBoxes | None = None,
                 hand: HandPoints | None = None, reference: bool = False):
        self.config = config
        self.reference = bool(reference)
        self.boxes = boxes if boxes is not None else load_workcell_boxes()
        self.hand = hand if hand is not None else load_hand_points(config.point_spacing)
        model = self.hand.model
        self.body_names = ("palm",) + tuple(chain_link_name(i, j) for i, f in enumerate(model.fingers)
                                            for j in range(f.n_joints))
        self.static_limit = config.max_overlap - self.hand.covering_radius
        self.motion_limit = self.static_limit - 0.5 * config.sweep_resolution
        if self.motion_limit <= 0.0:
            raise ValueError(f"max_overlap {config.max_overlap} m leaves no margin over the point covering "
                             f"radius {self.hand.covering_radius:.4f} m plus half the sweep resolution; "
                             "refine point_spacing or sweep_resolution")
        self.hand_radius = _hand_radius(self.hand)

    @property
    def joint_names(self) -> tuple:
        return self.hand.model.joint_names

    def check(self, X_OH: np.ndarray, q_plan: np.ndarray, q_pre: np.ndarray, X_WO,
              reach: ReachSphere | None = None, grasp_ids: np.ndarray | None = None,
              all_stages: bool = False) -> ExecutableReport:
        """Check G grasps for one object pose.

        Parameters
        ----------
        X_OH : (G, 4, 4) float
            Palm poses in O.
        q_plan : (G, n_q) float
            Planned joint angles (rad, the hand model's joint order); clipped to the limits.
        q_pre : (G, n_q) float
            Approach pre-shapes (rad).
        X_WO : RigidTransform or (4, 4) float
            Perceived object pose in W.
        reach : ReachSphere, optional
            None skips the reach stage.
        grasp_ids : (G,) int, optional
            Default 0..G-1.
        all_stages : bool
            Evaluate every geometric stage for every grasp (diagnostics).  By default a
            stage only sees the grasps no earlier stage refused (their gaps are NaN in the
            later stages); the statuses are the same either way.
        """
        X_OH, q_plan, q_pre = self._validated(X_OH, q_plan, q_pre)
        X_WO = np.asarray(X_WO.GetAsMatrix4() if isinstance(X_WO, RigidTransform) else X_WO, dtype=float)
        X_WH = X_WO @ X_OH
        G = len(X_WH)
        from_below = X_WH[:, 2, 2] > self.config.max_approach_z
        reachable = np.ones(G, bool) if reach is None else reach.contains(X_WH[:, :3, 3])
        boxes = self._near_boxes(X_WH)
        alive = np.flatnonzero(~from_below & reachable) if not all_stages else np.arange(G)
        runs = ((ExecStatus.PRESHAPE, lambda a: self._static(X_WH[a], q_pre[a], boxes, with_palm=True)),
                (ExecStatus.PLANNED, lambda a: self._static(X_WH[a], q_plan[a], boxes, with_palm=False)),
                (ExecStatus.SWEEP, lambda a: self._sweep(X_WH[a], q_pre[a], q_plan[a], boxes)),
                (ExecStatus.APPROACH, lambda a: self._approach(X_WH[a], q_pre[a], boxes)))
        stages = {}
        for stage, run in runs:
            stages[stage] = _scatter(run(alive), alive, G)
            if not all_stages:
                alive = alive[~stages[stage].refused[alive]]
        status = _first_refusal(G, from_below, reachable, stages)
        ids = np.arange(G) if grasp_ids is None else np.asarray(grasp_ids, dtype=int)
        return ExecutableReport(ids, status, from_below, reachable, stages, self.body_names, self.boxes)

    # ----------------------------------------------------------------- stages
    def _validated(self, X_OH, q_plan, q_pre):
        X_OH = np.asarray(X_OH, dtype=float)
        n_q = self.hand.model.n_q
        if X_OH.ndim != 3 or X_OH.shape[1:] != (4, 4):
            raise ValueError(f"X_OH must be (G, 4, 4), got {X_OH.shape}")
        q_plan = np.asarray(q_plan, dtype=float).reshape(len(X_OH), n_q)
        q_pre = np.asarray(q_pre, dtype=float).reshape(len(X_OH), n_q)
        lo, hi = self.hand.model.lower, self.hand.model.upper
        return X_OH, np.clip(q_plan, lo, hi), np.clip(q_pre, lo, hi)

    def _near_boxes(self, X_WH: np.ndarray) -> WorkcellBoxes:
        """The workcell boxes some hand pose of this call (approach included) can touch: a
        hand point is within ``hand_radius`` of the palm origin, which is within half the
        approach distance of the grasp pose or the pregrasp."""
        a = X_WH[:, :3, 2]
        p = np.concatenate([X_WH[:, :3, 3], X_WH[:, :3, 3] - self.config.approach_distance * a])
        d = self.boxes.distances(p)                                        # (2G, K)
        return self.boxes.subset((d <= self.hand_radius + 0.5 * self.config.approach_distance).any(axis=0))

    def _static(self, X_WH, q, boxes, with_palm: bool) -> StageResult:
        """The hand at palm poses X_WH (n, 4, 4), joint angles q (n, n_q)."""
        acc = _Deepest(len(X_WH))
        if with_palm:
            acc.add(0, *self._body_gap(self.hand.palm_cells, self.hand.palm_sphere, X_WH, boxes, self.static_limit))
        self._add_flanges(acc, np.arange(len(X_WH)), X_WH, q, boxes, self.static_limit)
        return acc.result(self.static_limit, 1)

    def _sweep(self, X_WH, q_pre, q_plan, boxes) -> StageResult:
        """The fingers on the closing sweep (the palm does not move), sampled so that no
        point moves more than ``sweep_resolution`` between samples; a grasp leaves the
        loop at its first refusing sample."""
        disp = self.hand.sweep_displacement(q_pre, q_plan)
        n = max(1, int(math.ceil(float(disp.max(initial=0.0)) / self.config.sweep_resolution)))
        acc = _Deepest(len(X_WH))
        alive = np.arange(len(X_WH))
        t_all = np.linspace(0.0, 1.0, n + 1)[1:-1]                         # interior samples
        for t in np.array_split(t_all, max(1, math.ceil(len(t_all) / _BLOCK))):
            if not len(alive) or not len(t):
                break
            rep = np.repeat(alive, len(t))                                  # grasp of each (grasp, t) row
            tt = np.tile(t, len(alive))[:, None]
            q = q_pre[rep] + tt * (q_plan[rep] - q_pre[rep])
            self._add_flanges(acc, rep, X_WH[rep], q, boxes, self.motion_limit)
            alive = alive[acc.gap[alive] >= -self.motion_limit]
        return acc.result(self.motion_limit, len(t_all))

    def _approach(self, X_WH, q_pre, boxes) -> StageResult:
        """The hand in the pre-shape on the straight approach, from the grasp pose back to
        the pregrasp (the grasp pose itself is the pre-shape stage's)."""
        d = self.config.approach_distance
        n = int(math.ceil(d / self.config.sweep_resolution))
        acc = _Deepest(len(X_WH))
        alive = np.arange(len(X_WH))
        backs = d * np.arange(1, n + 1) / max(n, 1)
        for back in np.array_split(backs, max(1, math.ceil(n / _BLOCK))):
            if not len(alive) or not len(back):
                break
            rep = np.repeat(alive, len(back))
            X = X_WH[rep].copy()
            X[:, :3, 3] -= np.tile(back, len(alive))[:, None] * X[:, :3, 2]
            acc.add(0, *self._body_gap(self.hand.palm_cells, self.hand.palm_sphere, X, boxes, self.motion_limit),
                    idx=rep)
            self._add_flanges(acc, rep, X, q_pre[rep], boxes, self.motion_limit)
            alive = alive[acc.gap[alive] >= -self.motion_limit]
        return acc.result(self.motion_limit, n)

    def _add_flanges(self, acc, idx, X_WH, q, boxes, limit) -> None:
        """Flange gaps of grasps ``idx`` at palm poses X_WH (n, 4, 4), joint angles q (n, n_q)."""
        X_HB = self.hand.model.link_poses(q)                                # (n, F, k, 4, 4)
        X_WB = X_WH[:, None, None] @ X_HB
        body = 1
        for i, f in enumerate(self.hand.model.fingers):
            for j in range(f.n_joints):
                acc.add(body, *self._body_gap(self.hand.flange_cells(i, j), self.hand.flange_spheres[i, j],
                                              X_WB[:, i, j], boxes, limit), idx=idx)
                body += 1

    def _body_gap(self, cells, sphere, X_WB, boxes, limit) -> tuple:
        """Smallest sample signed distance of one body at poses X_WB (N, 4, 4) to the boxes,
        decided against ``-limit``: a bounding-sphere test per box first, then the point
        cells of the poses that may overlap that box (:func:`_cells_gap`), with the poses
        in that box's frame (with ``self.reference``: in W).
        -> (gap (N,), attaining point (N, 3) in W, NaN where not refused)."""
        N = len(X_WB)
        gap = np.full(N, np.inf)
        point = np.full((N, 3), np.nan)
        c_W = X_WB[:, :3, :3] @ sphere[:3] + X_WB[:, :3, 3]
        lower = boxes.distances(c_W) - sphere[3]                           # (N, K)
        is_near = lower <= -limit
        gap = np.where(is_near, np.inf, lower).min(axis=1, initial=np.inf)
        for k in np.flatnonzero(is_near.any(axis=0)):
            near = np.flatnonzero(is_near[:, k])
            if not len(near):
                continue
            if self.reference:
                g, p = _cells_gap(cells, X_WB[near], lambda P, k=k: boxes.box_distance(k, P), limit)
            else:
                g, p_B = _cells_gap_in_box(cells, boxes.poses_in_box(k, X_WB[near]), boxes.half[k], limit)
                p = boxes.points_to_world(k, p_B)
            better = g < gap[near]
            gap[near[better]], point[near[better]] = g[better], p[better]
        return gap, point


def _cells_gap(cells, X: np.ndarray, sdf, limit: float) -> tuple:
    """One body's smallest sample signed distance at poses X (n, 4, 4), via its point cells.

    A cell whose centre is deeper than ``limit + radius`` holds a sample deeper than
    ``limit``: the pose is refused without evaluating its points (its gap is then that
    cell's bound, an upper bound on the smallest sample's).  A pose none of whose cells
    can reach ``-limit`` is clear (gap = a lower bound).  The rest are evaluated point
    by point (exact), in batches that bound the temporaries' memory.

    Poses are taken in blocks of about ``_CHUNK_POINTS`` cell centres: every result is a
    function of its own pose, so the blocks change no value, and the temporaries stay a
    few MB (unblocked, a body with thousands of cells at 3000 poses made arrays of up to
    270 MB, which the allocator maps and zeroes afresh on every call).
    -> (gap (n,), point (n, 3): the attaining sample or cell centre, in W)."""
    block = max(1, _CHUNK_POINTS // max(1, len(cells.centers)))
    if len(X) <= block:
        return _cells_gap_block(cells, X, sdf, limit)
    parts = [_cells_gap_block(cells, X[i:i + block], sdf, limit) for i in range(0, len(X), block)]
    return np.concatenate([g for g, _ in parts]), np.concatenate([p for _, p in parts])


def _cells_gap_block(cells, X: np.ndarray, sdf, limit: float) -> tuple:
    """:func:`_cells_gap` on one block of poses."""
    centers_W = np.matmul(cells.centers, np.swapaxes(X[:, :3, :3], -1, -2)) + X[:, None, :3, 3]   # (n, C, 3)
    d = sdf(centers_W)                                                                         # (n, C)
    upper, lower = d + cells.radii, d - cells.radii
    rows = np.arange(len(X))
    k_up = upper.argmin(axis=1)
    gap = np.where(upper[rows, k_up] < -limit, upper[rows, k_up], lower.min(axis=1))
    point = centers_W[rows, k_up].copy()
    unsure = np.flatnonzero((upper[rows, k_up] >= -limit) & (lower.min(axis=1) <= -limit))
    chunk = max(1, _CHUNK_POINTS // cells.members.size)
    for start in range(0, len(unsure), chunk):
        idx = unsure[start:start + chunk]
        gap[idx], point[idx] = cells.closest_sample(sdf, X[idx], threshold=-limit)
    return gap, point


def _cells_gap_in_box(cells, X_B: np.ndarray, half: np.ndarray, limit: float) -> tuple:
    """:func:`_cells_gap` against one box, with the body's poses X_B (n, 4, 4) in the box's
    frame B (half sizes ``half`` (3,) m), by the compiled loops of :mod:`.box_kernels`.
    -> (gap (n,), point (n, 3) in B)."""
    # imported here: numba's import and the compiled code's load (~1-3 s) are paid only by a
    # process that runs a check, not by every one that imports the retrieval package
    from ncgrasp.station.retrieval.box_kernels import cell_bounds, closest_samples
    X_B = np.ascontiguousarray(X_B, dtype=float)
    k_up, upper, lower = cell_bounds(cells.centers, cells.radii, X_B, half)
    gap = np.where(upper < -limit, upper, lower)
    point = np.einsum("nij,nj->ni", X_B[:, :3, :3], cells.centers[k_up]) + X_B[:, :3, 3]
    unsure = np.flatnonzero((upper >= -limit) & (lower <= -limit))
    if len(unsure):
        gap[unsure], point[unsure] = closest_samples(cells.points, cells.members, cells.centers, cells.radii,
                                                     X_B[unsure], half, -limit)
    return gap, point


class _Deepest:
    """Running minimum of per-body gaps over G grasps."""

    def __init__(self, G: int):
        self.gap = np.full(G, np.inf)
        self.body = np.full(G, -1)
        self.point = np.full((G, 3), np.nan)

    def add(self, body: int, gap: np.ndarray, point: np.ndarray, idx: np.ndarray | None = None) -> None:
        """Gaps (n,) and points (n, 3) of ``body`` for grasps ``idx`` (default all)."""
        idx = np.arange(len(self.gap)) if idx is None else np.asarray(idx)
        order = np.lexsort((gap, idx))                                      # per grasp, its smallest gap first
        first = order[np.r_[True, idx[order][1:] != idx[order][:-1]]] if len(idx) else order
        g, i = gap[first], idx[first]
        better = g < self.gap[i]
        self.gap[i[better]], self.body[i[better]], self.point[i[better]] = g[better], body, point[first][better]

    def result(self, limit: float, samples: int) -> StageResult:
        refused = self.gap < -limit
        body = np.where(refused, self.body, -1)
        point = np.where(refused[:, None], self.point, np.nan)
        return StageResult(self.gap, float(limit), body, point, int(samples))


def _scatter(r: StageResult, idx: np.ndarray, G: int) -> StageResult:
    """A stage evaluated on grasps ``idx`` as a stage over all G (NaN gaps elsewhere)."""
    gap = np.full(G, np.nan)
    body = np.full(G, -1)
    point = np.full((G, 3), np.nan)
    gap[idx], body[idx], point[idx] = r.gap, r.body, r.point_W
    return StageResult(gap, r.limit, body, point, r.samples)


def _hand_radius(hand: HandPoints) -> float:
    """m, a bound on any hand point's distance from the palm origin, in any configuration."""
    palm = float(np.linalg.norm(hand.model.palm_points, axis=1).max())
    fingers = [float(np.linalg.norm(f.X_PF[0][:3, 3])) + hand.lever[hand.model.finger_slice(i)][0]
               for i, f in enumerate(hand.model.fingers)]
    return max([palm] + fingers)


def _first_refusal(G: int, from_below, reachable, stages: dict) -> tuple:
    """The first refusing stage per grasp in STAGE_ORDER (EXECUTABLE when none)."""
    refused = {ExecStatus.FROM_BELOW: from_below, ExecStatus.UNREACHABLE: ~reachable}
    refused.update({s: r.refused for s, r in stages.items()})
    out = []
    for g in range(G):
        out.append(next((s for s in STAGE_ORDER if refused[s][g]), ExecStatus.EXECUTABLE))
    return tuple(out)
