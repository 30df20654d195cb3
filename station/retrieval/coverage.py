"""How many of a database's grasps are executable on the poses an object settles in
(issue 23, item 3's measurement).

For N drops (the trial seeds ``seed0 .. seed0 + N - 1``), the object is dropped and
settled exactly as a trial does it (:func:`ncgrasp.station.trial.settle_for_perception`:
the trial's draws, drop, settle with the arm moving to the look pose), and every grasp
of each planner's database is checked at the object's TRUE settled pose by
:class:`.executable.ExecutableCheck`, with the reach sphere read from the settled
robot state.  Per object x planner: the number of executable grasps per pose (min,
p10, median) and the best executable grasp's score (``selection.ranking_metric``)
over the database's best.

The command line is ``ncgrasp coverage`` (:mod:`ncgrasp.experiments.tools.coverage`).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ncgrasp.models import objects
from ncgrasp.station.closing.command import planned_lift_capacity
from ncgrasp.station.closing.lift_capacity import STANDARD_GRAVITY
from ncgrasp.station.trial import load_database
from ncgrasp.station.retrieval.executable import ExecutableCheck, ExecutableConfig
from ncgrasp.station.retrieval.grasp_arrays import grasp_arrays
from ncgrasp.station.retrieval.search import executable_config
from ncgrasp.station.retrieval.reach import reach_sphere_from_plant
from ncgrasp.station.scenario import load_scenario
from ncgrasp.station.trial import settle_for_perception

__all__ = ["SettledPose", "Coverage", "PoseChecks", "settled_poses", "check_poses", "coverage_of", "coverage"]


@dataclass(frozen=True)
class SettledPose:
    """One drop: the trial seed, the settled object pose X_WO (4, 4), the reach sphere
    of the robot's settled state, and the wall time the drop and settle took (s)."""

    seed: int
    X_WO: np.ndarray
    reach: object
    settle_s: float


@dataclass(frozen=True)
class Coverage:
    """One object x planner over N poses (the database's first ``n_grasps`` grasps).

    Attributes
    ----------
    n_executable : (N,) int — executable grasps per pose in force closure (score > 0), the
        ones ``rank_candidates`` ranks first
    n_executable_any : (N,) int — executable grasps per pose, whatever their score: the ones
        retrieval tries with ``selection.non_force_closure: last`` (with ``drop``, only
        ``n_executable``)
    best_ratio : (N,) float — best executable score / the database's best (0 when none)
    statuses : dict — status value -> total count over all poses
    check_cpu_s : (N,) float — CPU time of each pose's check of all the database's grasps
    n_liftable : (N,) int or None — executable grasps per pose whose planned lift capacity
        there reaches the object's nominal weight (:func:`ncgrasp.station.closing.command.planned_lift_capacity`:
        the squeeze's torque bound and friction), whatever their score
    n_grasps : int
    n_ranked : int — grasps with a positive score
    blockers : dict — (status value, hand body, workcell box) -> count over all poses of the
        geometric refusals (the body and box attaining the refusing stage's deepest overlap)
    """

    object_name: str
    planner: str
    n_executable: np.ndarray
    n_executable_any: np.ndarray
    best_ratio: np.ndarray
    statuses: dict
    check_cpu_s: np.ndarray
    n_grasps: int
    n_ranked: int
    blockers: dict = field(default_factory=dict)
    n_liftable: np.ndarray | None = None

    def top_blockers(self, k: int = 5) -> list:
        """The ``k`` most frequent ``(count, status, hand body, workcell box)``, most first."""
        rows = sorted(((n, *key) for key, n in self.blockers.items()), key=lambda r: (-r[0], r[1:]))
        return rows[:k]

    def summary(self) -> dict:
        n = self.n_executable
        return {"object": self.object_name, "planner": self.planner, "poses": len(n), "grasps": self.n_grasps,
                "min": int(n.min()), "p10": float(np.percentile(n, 10)), "median": float(np.median(n)),
                "poses_with_none": int((n == 0).sum()), "ranked_grasps": self.n_ranked,
                "any_score_min": int(self.n_executable_any.min()),
                "any_score_p10": float(np.percentile(self.n_executable_any, 10)),
                "any_score_median": float(np.median(self.n_executable_any)),
                "best_ratio_median": float(np.median(self.best_ratio)),
                "best_ratio_p10": float(np.percentile(self.best_ratio, 10)),
                "check_cpu_median_s": float(np.median(self.check_cpu_s)),
                "check_cpu_max_s": float(self.check_cpu_s.max()),
                **({} if self.n_liftable is None else {
                    "liftable_min": int(self.n_liftable.min()),
                    "liftable_p10": float(np.percentile(self.n_liftable, 10)),
                    "liftable_median": float(np.median(self.n_liftable))}),
                "top_blockers": [list(r) for r in self.top_blockers()]}


@dataclass(frozen=True)
class PoseChecks:
    """Every grasp of one database checked on N poses: ``executable`` (N, G) bool,
    ``status`` (N, G) ExecStatus values, ``score`` (G,), ``cpu_s`` (N,) per check,
    ``hand_body`` and ``workcell_box`` (N, G) str: what a geometric refusal overlapped ("" else),
    ``liftable`` (N, G) bool: executable and its planned lift capacity at the pose reaches the
    object's nominal weight."""

    executable: np.ndarray
    status: np.ndarray
    score: np.ndarray
    cpu_s: np.ndarray
    hand_body: np.ndarray | None = None
    workcell_box: np.ndarray | None = None
    liftable: np.ndarray | None = None


def settled_poses(object_name: str, drops: int, seed0: int = 0, overrides: tuple = ()) -> list[SettledPose]:
    """The settled poses of ``drops`` trial seeds (the trial's own drop and settle)."""
    scenario = load_scenario(None, [f"object_name={object_name}", *overrides])
    out = []
    for seed in range(seed0, seed0 + drops):
        t0 = time.perf_counter()
        rig, X_WO, _ = settle_for_perception(scenario, seed)
        reach = reach_sphere_from_plant(rig.plant, rig.plant.GetMyContextFromRoot(rig.context))
        out.append(SettledPose(seed, np.asarray(X_WO, dtype=float), reach, time.perf_counter() - t0))
    return out


def check_poses(object_name: str, planner: str, poses: list, config: ExecutableConfig | None = None,
                overrides: tuple = ()) -> PoseChecks:
    """Check every grasp of ``planner``'s database on each settled pose (at its true pose),
    with the scenario's retrieval settings unless ``config`` is given."""
    scenario = load_scenario(None, [f"object_name={object_name}", f"planner={planner}", *overrides])
    check = ExecutableCheck(config or executable_config(scenario))
    m = check.hand.model
    database = load_database(scenario)
    ga = grasp_arrays(database, scenario, m.lower, m.upper, m.joint_names)
    ex, st, cpu, body, box, lift = [], [], [], [], [], []
    for pose in poses:
        t0 = time.process_time()
        rep = check.check(ga.X_OH, ga.q_plan, ga.q_pre, pose.X_WO, pose.reach, ga.grasp_ids)
        cpu.append(time.process_time() - t0)
        ex.append(rep.executable)
        lift.append(_liftable(database, rep.executable, pose.X_WO, scenario))
        st.append([s.value for s in rep.status])
        verdicts = rep.checks()
        body.append([v.hand_body for v in verdicts])
        box.append([v.workcell_geometry for v in verdicts])
    shape = (len(poses), len(ga))
    return PoseChecks(np.array(ex).reshape(shape), np.array(st, dtype=object).reshape(shape),
                      ga.score, np.array(cpu), np.array(body, dtype=object).reshape(shape),
                      np.array(box, dtype=object).reshape(shape), np.array(lift).reshape(shape))


def _liftable(database, executable: np.ndarray, X_WO: np.ndarray, scenario) -> np.ndarray:
    """(G,) bool: the executable grasps whose planned lift capacity at ``X_WO`` (4, 4) reaches
    the object's nominal weight (:data:`STANDARD_GRAVITY` along -z of W)."""
    info = objects.info(scenario.object_name)
    up_O = np.asarray(X_WO, dtype=float)[:3, :3].T @ np.array([0.0, 0.0, 1.0])
    weight = STANDARD_GRAVITY * info.mass
    com = np.asarray(info.com, dtype=float)
    out = np.zeros(len(database.grasps), dtype=bool)
    for k in np.flatnonzero(executable):
        g = database.grasps[k]
        out[k] = planned_lift_capacity(g.X_OH, g.q_hand, g.contacts, com, up_O, scenario) >= weight
    return out


def coverage_of(object_name: str, planner: str, checks: PoseChecks, n_grasps: int | None = None) -> Coverage:
    """The coverage of the database's first ``n_grasps`` grasps (None: all) from its checks."""
    G = checks.executable.shape[1] if n_grasps is None else min(int(n_grasps), checks.executable.shape[1])
    ex, score = checks.executable[:, :G], checks.score[:G]
    valid = np.isfinite(score) & (score > 0.0)
    best = float(score[valid].max()) if valid.any() else 0.0
    ok = ex & valid
    ratio = np.array([float(score[row].max()) / best if row.any() and best > 0 else 0.0 for row in ok])
    statuses: dict = {}
    for value in checks.status[:, :G].ravel():
        statuses[value] = statuses.get(value, 0) + 1
    blockers: dict = {}
    if checks.hand_body is not None:
        for st, body, box in zip(checks.status[:, :G].ravel(), checks.hand_body[:, :G].ravel(),
                                 checks.workcell_box[:, :G].ravel()):
            if body:
                blockers[(st, body, box)] = blockers.get((st, body, box), 0) + 1
    liftable = None if checks.liftable is None else checks.liftable[:, :G].sum(axis=1)
    return Coverage(object_name, planner, ok.sum(axis=1), ex.sum(axis=1), ratio, statuses, checks.cpu_s, G,
                    int(valid.sum()), blockers, liftable)


def coverage(object_name: str, planner: str, poses: list, config: ExecutableConfig | None = None,
             overrides: tuple = ()) -> Coverage:
    """The executable grasps of ``planner``'s database on each settled pose."""
    return coverage_of(object_name, planner, check_poses(object_name, planner, poses, config, overrides))
