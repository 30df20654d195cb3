"""Benchmark of the executability check: CPU time of one check of all of a database's
grasps, on random resting poses of the object in the bin (no simulation).

``python -m ncgrasp.station.retrieval.bench [poses per database]`` prints, per object x
planner, the median and largest CPU time (``time.process_time``) of the default check
(stages gated) and of the all-stages check (diagnostics), and the same for the numpy
reference (``ExecutableCheck(reference=True)``) on the same poses, one after the other, with
the ratio of the medians (the statuses are asserted equal).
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
    """CPU seconds per check of all grasps: median and max, gated and all-stages, for the
    default check and (keys prefixed ``reference_``) the numpy reference on the same poses."""
    scenario = load_scenario(None, [f"object_name={object_name}", f"planner={planner}"])
    check = ExecutableCheck(ExecutableConfig.from_scenario(scenario))
    reference = ExecutableCheck(check.config, boxes=check.boxes, hand=check.hand, reference=True)
    m = check.hand.model
    ga = grasp_arrays(load_database(scenario), scenario, m.lower, m.upper, m.joint_names)
    verts = np.asarray(trimesh.load(objects.mesh_path(object_name), force="mesh").vertices)
    reach = ReachSphere(SHOULDER_W)
    times = {key: [] for key in ("", "all_stages_", "reference_", "reference_all_stages_")}
    n_ok = []
    for _ in range(poses):
        X_WO = random_resting_pose(verts, check, rng)
        statuses = []
        for chk, prefix in ((check, ""), (reference, "reference_")):
            for all_stages in (False, True):
                t0 = time.process_time()
                rep = chk.check(ga.X_OH, ga.q_plan, ga.q_pre, X_WO, reach, ga.grasp_ids, all_stages=all_stages)
                times[prefix + ("all_stages_" if all_stages else "")].append(time.process_time() - t0)
                statuses.append(rep.status)
        if any(s != statuses[0] for s in statuses):
            raise AssertionError(f"{object_name}/{planner}: the checks disagree at a pose")
        n_ok.append(int(rep.executable.sum()))
    out = {"object": object_name, "planner": planner, "grasps": len(ga), "poses": poses,
           "executable_median": float(np.median(n_ok))}
    for prefix, t in times.items():
        out[f"{prefix}cpu_median_s"], out[f"{prefix}cpu_max_s"] = float(np.median(t)), float(np.max(t))
    return out


def main(argv=None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    poses = int(args[0]) if args else 10
    rng = np.random.default_rng(7)
    print("CPU s per check of all grasps, median / max; ref = the numpy reference on the same poses")
    print("object   planner grasps  gated         ref gated     ratio  all-stages    ref all-stages ratio  "
          "executable (median)")
    for name in ("duck", "bottle", "doralogo"):
        for planner in ("nc", "random"):
            r = bench(name, planner, poses, rng)
            cells = []
            for prefix in ("", "all_stages_"):
                new, ref = r[f"{prefix}cpu_median_s"], r[f"reference_{prefix}cpu_median_s"]
                cells.append(f"{new:.3f} / {r[f'{prefix}cpu_max_s']:.3f}  {ref:.3f} / "
                             f"{r[f'reference_{prefix}cpu_max_s']:.3f}  {ref / new:4.1f}x")
            print(f"{name:8s} {planner:7s} {r['grasps']:6d}  {'  '.join(cells)}  {r['executable_median']:.0f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
