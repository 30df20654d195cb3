"""One bin-picking trial end to end (the paper's Fig. 12 pipeline).

``run_trial(scenario, seed) -> TrialResult``:

1. draw the trial's parameters from ``seed`` (object drop pose, friction,
   mass, finger torque limit, perception noise) and reset the cached diagram's
   context to them; the object drops into the bin and settles
   (``object.settle_time``) while the robot stays parked (``truth_noise``) or
   moves the hand camera to the look pose (``rgbd``);
2. perceive the object's pose: ``perception.mode: rgbd`` renders the hand
   camera's depth and estimates the pose (ncgrasp.station.perception; an
   untrusted estimate ends the trial as ``fail_perception``); ``truth_noise``
   takes the true pose plus Gaussian noise;
3. take the planner's grasp database (``scenario.grasp_db`` or the user cache,
   built on first use by ``ncgrasp.planning.grasp.database_cache.get_or_build``), check
   every grasp for executability at the perceived pose, rank the executable ones by the
   scenario's single ranking rule (ncgrasp.station.retrieval.search) and keep the first
   with feasible IK and collision-free trajectories within the budget (ncgrasp.station.task);
4. execute: approach with the hand pre-shaped, close (ncgrasp.station.closing:
   the PD closing under the torque limit for ``hand.close_time``, or the
   sensor-guarded closing until the hand reports done), lift, transport to the
   tray, hold, open, let the object come to rest;
5. classify from the simulated state (ncgrasp.station.trial.classify): slip = motion of the
   object in the palm frame between the end of closing and the release.

The diagram is built once per process and configuration
(:func:`ncgrasp.station.trial.rig.get_rig`); each trial only resets a context.
``run_trial`` never raises for a broken simulation: it returns ``Outcome.ERROR``
with diagnostics.

The steps live in their own modules of this package (``ncgrasp.station.trial``): the
rig (``rig``), the draws and reset (``draws``), simulating with divergence checks
(``stepping``), the grasp database's loading (``database_loading``), the pick's phase times
(``phases``), timeline and execution (``execution``), the outcome from the simulated state
(``outcome``) by the classification rules (``classify``), the result (``result``) and the
object's physical parameters (``physics``).
"""
from __future__ import annotations

import math
import time
import traceback
from typing import Optional

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from scipy.spatial.transform import Rotation

from ncgrasp.station.trial.database_loading import load_database
from ncgrasp.station.trial.classify import Outcome
from ncgrasp.station.trial.execution import execute_pick, plan_closing, set_pick_timeline
from ncgrasp.station.scenario import Scenario
from ncgrasp.station.retrieval.reach import reach_sphere_from_plant
from ncgrasp.station.trial.draws import draw_parameters, reset_rig
from ncgrasp.station.trial.outcome import classify_pick, delivery_region, finish_unplanned
from ncgrasp.station.trial.result import DIVERGED_PREFIX, TrialResult
from ncgrasp.station.trial.rig import TrialRig, get_rig
from ncgrasp.station.trial.stepping import CHECK_DT, Diverged, advance

#: what other code imports from here (re-exported by the package, ``ncgrasp.station.trial``):
#: ``run_trial``, ``settle_for_perception`` (defined here)
__all__ = ["run_trial", "settle_for_perception"]


def run_trial(scenario: Scenario, seed: int, *, rig: TrialRig | None = None, database=None,
              record: bool = False) -> TrialResult:
    """Run one trial; never raises for a broken simulation (outcome ``error``).

    Parameters
    ----------
    scenario : Scenario
    seed : int
        Trial seed: every random draw derives from it.
    rig : TrialRig, optional
        A rig to use (e.g. one with Meshcat); default the cached one.
    database : GraspDatabase, optional
        Overrides :func:`load_database` (tests).
    record : bool
        Record the Meshcat animation (needs a rig with Meshcat).
    """
    wall0 = time.perf_counter()
    result = TrialResult(scenario.object_name, scenario.planner, int(seed), Outcome.ERROR,
                         ranking_metric=scenario.selection.ranking_metric)
    try:
        rig = rig or get_rig(scenario)
        _run(rig, scenario, int(seed), result, database, record, wall0)
    except Diverged as exc:
        result.outcome = Outcome.ERROR
        result.diagnostics = f"{DIVERGED_PREFIX}{exc}"
    except Exception as exc:  # the caller (a campaign) must survive any broken trial
        result.outcome = Outcome.ERROR
        tb = traceback.extract_tb(exc.__traceback__)[-1]
        result.diagnostics = f"{type(exc).__name__}: {exc} (at {tb.filename}:{tb.lineno})"
    result.wall["total"] = time.perf_counter() - wall0
    if result.sim_time > 0:
        result.wall["real_time_factor"] = result.sim_time / max(result.wall.get("simulate", 1e-9), 1e-9)
    return result


def _run(rig: TrialRig, scenario: Scenario, seed: int, result: TrialResult, database, record, wall0):
    """The trial's steps, in order; each fills its part of ``result``."""
    drawn, ik_rng = _start(rig, scenario, seed, record, result)
    X_WO_true, w_sim = _settle(rig, scenario, result)
    X_WO = _perceive(rig, scenario, X_WO_true, drawn, w_sim, result)
    if X_WO is None:
        return
    plan, X_WT = _plan_pick(rig, scenario, database, X_WO, ik_rng, result)
    delivery = delivery_region(rig, scenario, X_WT)
    if plan is None:
        finish_unplanned(rig, scenario, delivery, w_sim, result)
        return
    _record_grasp(plan, result)
    closing = plan_closing(rig, scenario, plan, drawn, result, X_WO)
    phases = set_pick_timeline(rig, scenario, plan, closing, result)
    monitor = execute_pick(rig, scenario, plan, phases, closing, X_WO_true, w_sim, result)
    classify_pick(rig, scenario, monitor, delivery, result)
    if record and rig.visualizer is not None:
        rig.visualizer.StopRecording()


def _start(rig: TrialRig, scenario: Scenario, seed: int, record: bool, result: TrialResult):
    """Draw the trial's parameters, reset the rig's context to them, start the
    simulator (and the Meshcat recording).  -> (drawn, the IK's Generator)."""
    drawn = draw_parameters(scenario, seed, rig)
    ik_rng = np.random.default_rng(drawn.pop("_ik_seed"))
    result.drawn = {k: v for k, v in drawn.items() if not k.startswith("_")}
    reset_rig(rig, scenario, drawn)
    rig.simulator.Initialize()
    if record and rig.visualizer is not None:
        rig.visualizer.DeleteRecording()
        rig.visualizer.StartRecording()
    return drawn, ik_rng


def _settle(rig: TrialRig, scenario: Scenario, result: TrialResult) -> tuple[RigidTransform, float]:
    """Simulate at least ``settle_time`` (and, in ``rgbd`` mode, until the arm is at the
    look pose), then until the object is at rest (or ``settle_max_time``).
    -> (the object's true pose X_WO, wall time simulated, s)."""
    plant = rig.plant
    pc = plant.GetMyContextFromRoot(rig.context)
    t0 = time.perf_counter()
    look = rig.look_plan(scenario) if scenario.perception.mode == "rgbd" else None
    t_look = look.trajectory.end_time if look is not None else 0.0
    advance(rig, scenario, max(scenario.object.settle_time, t_look))
    obj_instance = plant.GetModelInstanceByName(rig.info.model_name)
    while rig.context.get_time() < scenario.object.settle_max_time - 1e-9:
        v = plant.GetVelocities(pc, obj_instance)
        if max(np.linalg.norm(v[3:]), 0.1 * np.linalg.norm(v[:3])) < scenario.object.settle_speed:
            break
        advance(rig, scenario, min(rig.context.get_time() + CHECK_DT, scenario.object.settle_max_time))
    w_sim = time.perf_counter() - t0
    result.phases["settled"] = rig.context.get_time()
    return plant.EvalBodyPoseInWorld(pc, rig.obj_body), w_sim


def _perceive(rig: TrialRig, scenario: Scenario, X_WO_true: RigidTransform, drawn: dict, w_sim: float,
              result: TrialResult) -> Optional[RigidTransform]:
    """The perceived object pose: the hand camera's estimate (``rgbd``; None when it is
    not trusted, and the trial ends as ``fail_perception``) or the truth plus noise."""
    if scenario.perception.mode != "rgbd":
        result.perception = {"mode": "truth_noise"}
        return _perceive_truth_noise(X_WO_true, drawn)
    if rig.look_plan(scenario) is None:
        result.perception = {"mode": "rgbd", "status": "no_look_pose", "reason": rig.look_failure(scenario)}
        X_WO = None
    else:
        X_WO = _perceive_rgbd(rig, scenario, X_WO_true, drawn["_depth_noise_seed"], result)
    if X_WO is None:
        result.outcome = Outcome.FAIL_PERCEPTION
        result.diagnostics = f"perception: {result.perception['reason']}"
        result.sim_time = rig.context.get_time()
        result.wall["simulate"] = w_sim
    return X_WO


def _perceive_rgbd(rig: TrialRig, scenario: Scenario, X_WO_true: RigidTransform, depth_seed,
                   result: TrialResult) -> Optional[RigidTransform]:
    """Capture and estimate (ncgrasp.station.perception.step); None when the estimate is not trusted."""
    capture = rig.perceiver.capture(rig.context)
    seen = rig.perceiver.estimate(capture, scenario.perception, np.random.default_rng(depth_seed),
                                  X_WO_true.GetAsMatrix4())
    result.perception = seen.record
    result.wall.update({f"perception_{k}": v for k, v in seen.wall.items()})
    return None if seen.X_WO is None else RigidTransform(seen.X_WO)


def _perceive_truth_noise(X_WO: RigidTransform, drawn: dict) -> RigidTransform:
    """The true pose ``X_WO`` plus the drawn noise: orientation ``R_noise R_WO`` (the drawn
    axis-angle error, in W), position plus the drawn position error (m, in W)."""
    R_noise = RotationMatrix(Rotation.from_rotvec(
        np.asarray(drawn["perception_rotation_axis"]) * math.radians(drawn["perception_rotation_error_deg"])
    ).as_matrix())
    return RigidTransform(R_noise.multiply(X_WO.rotation()),
                          X_WO.translation() + np.asarray(drawn["perception_position_error"]))


def settle_for_perception(scenario: Scenario, seed: int, rig: TrialRig | None = None):
    """A trial's first phase only: draws of ``seed``, drop, settle with the arm at the look pose.

    For perception benchmarks (``ncgrasp perceive``, ``bench-perception``): the
    object rests where the trial of this seed would see it.

    Returns
    -------
    (rig, X_WO_true, depth_noise_seed)
        The rig (its context holds the settled state), the true object pose
        (4, 4) and the seed of the depth noise stream of this trial.
    """
    if scenario.perception.mode != "rgbd":
        raise ValueError("settle_for_perception needs perception.mode = rgbd")
    rig = rig or get_rig(scenario)
    if rig.look_plan(scenario) is None:
        raise ValueError(rig.look_failure(scenario))
    drawn = draw_parameters(scenario, int(seed), rig)
    reset_rig(rig, scenario, drawn)
    rig.simulator.Initialize()
    X_WO_true, _ = _settle(rig, scenario, TrialResult(scenario.object_name, scenario.planner, int(seed),
                                                      Outcome.ERROR))
    return rig, X_WO_true.GetAsMatrix4(), drawn["_depth_noise_seed"]


def _plan_pick(rig: TrialRig, scenario: Scenario, database, X_WO: RigidTransform, ik_rng,
               result: TrialResult):
    """Retrieval (every grasp checked at the perceived pose ``X_WO``, the executable ones
    ranked) and the first feasible pick from the current robot state, within the budget.
    -> (PickPlan or None, X_WT)."""
    plant = rig.plant
    pc = plant.GetMyContextFromRoot(rig.context)
    t1 = time.perf_counter()
    db = database if database is not None else load_database(scenario)
    result.wall["database"] = time.perf_counter() - t1
    q_start = np.concatenate([plant.GetPositions(pc, rig.lifter), plant.GetPositions(pc, rig.ur5)])
    ppc = plant.GetMyContextFromRoot(rig.plan_context)
    plant.SetPositions(ppc, plant.GetPositions(pc))
    plant.SetFreeBodyPose(ppc, rig.obj_body, X_WO)  # the planner sees the perceived pose
    retrieval = rig.retriever.retrieve(db, X_WO, reach_sphere_from_plant(plant, ppc), scenario)
    result.retrieval = retrieval.record()
    result.wall["retrieval_cpu"] = retrieval.check_cpu_s
    result.candidates = len(retrieval.candidates)
    X_WT = rig.frame_pose(rig.context, "tray_origin")
    t2, c2 = time.perf_counter(), time.process_time()
    plan, rejections = rig.planner.plan(q_start, X_WO, retrieval.candidates, X_WT, np.asarray(rig.info.com),
                                        ik_rng)
    result.wall["planning"] = time.perf_counter() - t2
    result.wall["planning_cpu"] = time.process_time() - c2
    result.rejections = rejections
    result.retrieval.update(rig.planner.last_search)
    result.candidates_tried = int(rig.planner.last_search.get("tried", 0))
    return plan, X_WT


def _record_grasp(plan, result: TrialResult) -> None:
    """The planned candidate's id, score and metrics and the candidates tried, into ``result``."""
    cand = plan.candidate
    result.grasp_id = cand.grasp_id
    result.grasp_score = cand.score
    result.grasp_metrics = cand.metrics
    result.candidates_tried = plan.tried
