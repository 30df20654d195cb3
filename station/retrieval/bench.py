"""Benchmark of the executability check: CPU time of one check of all of a database's
grasps, on random resting poses of the object in the bin (no simulation).

``python -m ncgrasp.station.retrieval.bench [poses per database]`` prints, per object x
planner, the median and largest CPU time (``time.process_time``) of the default check
(stages gated) and of the all-stages check (diagnostics).
"""
from __future__ import annotations

import sys
import time

import numpy as np
import trimesh

from ncgrasp.models import objects
from ncgrasp.station.trial import load_database
from ncgrasp.station.retrieval.agreement import random_resting_pose
from ncgrasp.station.retrieval.executable import ExecutableCheck, ExecutableConfig
from ncgrasp.station.retrieval.grasp_arrays import grasp_arrays
from ncgrasp.station.retrieval.reach import ReachSphere
from ncgrasp.station.scenario import load_scenario

#: m, the UR5 shoulder in W with the default base pose and lifter height (only the
#: reach stage's cost depends on it, and that is negligible)
SHOULDER_W = np.array([0.2, 0.0, 0.70])


def bench(object_name: str, planner: str, poses: int, rng: np.random.Generator) -> dict:
    """CPU seconds per check of all grasps: median and max, gated and all-stages."""
    scenario = load_scenario(None, [f"object_name={object_name}", f"planner={planner}"])
    check = ExecutableCheck(ExecutableConfig.from_scenario(scenario))
    m = check.hand.model
    ga = grasp_arrays(load_database(scenario), scenario, m.lower, m.upper, m.joint_names)
    verts = np.asarray(trimesh.load(objects.mesh_path(object_name), force="mesh").vertices)
    reach = ReachSphere(SHOULDER_W)
    t_gated, t_all, n_ok = [], [], []
    for _ in range(poses):
        X_WO = random_resting_pose(verts, check, rng)
        for all_stages, out in ((False, t_gated), (True, t_all)):
            t0 = time.process_time()
            rep = check.check(ga.X_OH, ga.q_plan, ga.q_pre, X_WO, reach, ga.grasp_ids, all_stages=all_stages)
            out.append(time.process_time() - t0)
        n_ok.append(int(rep.executable.sum()))
    return {"object": object_name, "planner": planner, "grasps": len(ga), "poses": poses,
            "cpu_median_s": float(np.median(t_gated)), "cpu_max_s": float(np.max(t_gated)),
            "all_stages_cpu_median_s": float(np.median(t_all)), "all_stages_cpu_max_s": float(np.max(t_all)),
            "executable_median": float(np.median(n_ok))}


def main(argv=None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    poses = int(args[0]) if args else 10
    rng = np.random.default_rng(7)
    print("object   planner grasps  cpu median / max (s)  all-stages median / max (s)  executable (median)")
    for name in ("duck", "bottle", "doralogo"):
        for planner in ("nc", "random"):
            r = bench(name, planner, poses, rng)
            print(f"{name:8s} {planner:7s} {r['grasps']:6d}  {r['cpu_median_s']:.3f} / {r['cpu_max_s']:.3f}"
                  f"          {r['all_stages_cpu_median_s']:.3f} / {r['all_stages_cpu_max_s']:.3f}"
                  f"                {r['executable_median']:.0f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
