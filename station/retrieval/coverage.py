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

``python -m ncgrasp.station.retrieval.coverage --object duck --drops 20``
"""
from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass

import numpy as np

from ncgrasp.station.trial import load_database
from ncgrasp.station.retrieval.executable import ExecutableCheck, ExecutableConfig
from ncgrasp.station.retrieval.grasp_arrays import grasp_arrays
from ncgrasp.station.retrieval.reach import reach_sphere_from_plant
from ncgrasp.station.scenario import load_scenario
from ncgrasp.station.trial import settle_for_perception

__all__ = ["SettledPose", "Coverage", "settled_poses", "coverage", "main"]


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
    """One object x planner over N poses.

    Attributes
    ----------
    n_executable : (N,) int — executable grasps per pose that retrieval can rank (score > 0:
        ``rank_candidates`` drops the others)
    n_executable_any : (N,) int — executable grasps per pose, whatever their score
    best_ratio : (N,) float — best executable score / the database's best (0 when none)
    statuses : dict — status value -> total count over all poses
    check_cpu_s : (N,) float — CPU time of each pose's check of all grasps
    n_grasps : int
    n_ranked : int — grasps with a positive score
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
                "check_cpu_max_s": float(self.check_cpu_s.max())}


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


def coverage(object_name: str, planner: str, poses: list, config: ExecutableConfig | None = None,
             overrides: tuple = ()) -> Coverage:
    """The executable grasps of ``planner``'s database on each settled pose."""
    scenario = load_scenario(None, [f"object_name={object_name}", f"planner={planner}", *overrides])
    check = ExecutableCheck(config or ExecutableConfig.from_scenario(scenario))
    m = check.hand.model
    ga = grasp_arrays(load_database(scenario), scenario, m.lower, m.upper, m.joint_names)
    valid = np.isfinite(ga.score) & (ga.score > 0.0)
    best = float(ga.score[valid].max())
    n_exec, n_any, ratio, cpu, statuses = [], [], [], [], {}
    for pose in poses:
        t0 = time.process_time()
        rep = check.check(ga.X_OH, ga.q_plan, ga.q_pre, pose.X_WO, pose.reach, ga.grasp_ids)
        cpu.append(time.process_time() - t0)
        ok = rep.executable & valid
        n_exec.append(int(ok.sum()))
        n_any.append(int(rep.executable.sum()))
        ratio.append(float(ga.score[ok].max()) / best if ok.any() else 0.0)
        for k, v in rep.counts().items():
            statuses[k] = statuses.get(k, 0) + v
    return Coverage(object_name, planner, np.array(n_exec), np.array(n_any), np.array(ratio), statuses,
                    np.array(cpu), len(ga), int(valid.sum()))


def main(argv=None) -> int:
    """Print the coverage of each planner's database for one object (one JSON line each)."""
    p = argparse.ArgumentParser(prog="python -m ncgrasp.station.retrieval.coverage")
    p.add_argument("--object", required=True)
    p.add_argument("--planner", nargs="+", default=["nc", "random"])
    p.add_argument("--drops", type=int, default=20)
    p.add_argument("--seed0", type=int, default=0)
    p.add_argument("--max-overlap", type=float, default=ExecutableConfig.max_overlap)
    a = p.parse_args(argv)
    if a.drops < 1:
        print("--drops must be >= 1", file=sys.stderr)
        return 2
    import json

    poses = settled_poses(a.object, a.drops, a.seed0)
    settle = np.array([s.settle_s for s in poses])
    print(json.dumps({"object": a.object, "drops": a.drops, "settle_wall_s_median": float(np.median(settle)),
                      "settle_wall_s_first": float(settle[0])}))
    for planner in a.planner:
        scenario = load_scenario(None, [f"object_name={a.object}", f"planner={planner}"])
        cfg = ExecutableConfig.from_scenario(scenario, max_overlap=a.max_overlap)
        cov = coverage(a.object, planner, poses, cfg)
        print(json.dumps({**cov.summary(), "max_overlap": a.max_overlap, "statuses": cov.statuses}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
