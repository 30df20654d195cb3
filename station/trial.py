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
   built on first use by ``ncgrasp.planning.grasp.grasp_cache.get_or_build``), express its
   grasps in W, rank them by the scenario's single ranking rule and keep the
   first with feasible IK and collision-free trajectories (ncgrasp.station.task);
4. execute: approach with the hand pre-shaped, close (ncgrasp.station.closing:
   the PD closing under the torque limit for ``hand.close_time``, or the
   sensor-guarded closing until the hand reports done), lift, transport to the
   tray, hold, open, let the object come to rest;
5. classify from the simulated state (ncgrasp.station.outcome): slip = motion of the
   object in the palm frame between the end of closing and the release.

The diagram is built once per process and configuration (:func:`get_rig`);
each trial only resets a context. ``run_trial`` never raises for a broken
simulation: it returns ``Outcome.ERROR`` with diagnostics.
"""
from __future__ import annotations

import dataclasses
import json
import math
import time
import traceback
from dataclasses import dataclass, field
from typing import Optional

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from scipy.spatial.transform import Rotation

import ncgrasp.models.objects
from ncgrasp.models.fileio import json_plain
from ncgrasp.planning.motion.trajectory import JointTrajectory, concatenate, stationary
from ncgrasp.station.build import FLANGES, HAND_JOINTS, MakeStation
from ncgrasp.station.closing.command import ClosingCommand, approach_preshape, closing_command, run_closing
from ncgrasp.station.object_physics import finger_friction, object_friction, set_object_physics
from ncgrasp.station.pinned import PINNED_FACTOR, PinnedProbe
from ncgrasp.station.command import CommandSource, HandStep, Timeline
from ncgrasp.station.outcome import DeliveryRegion, Outcome, classify, rotation_angle, slip_summary
from ncgrasp.station.perception.look import LookError, LookPlan, plan_look
from ncgrasp.station.perception.step import Perceiver
from ncgrasp.station.scenario import Scenario
from ncgrasp.station.task import PickPlanner, rank_candidates

#: simulated seconds between two monitor samples (slip, tactile, divergence)
MONITOR_DT = 0.02
#: simulated seconds between two divergence checks outside the monitored window
CHECK_DT = 0.1
#: simulated seconds after opening before the final object position is read
POST_RELEASE_TIME = 0.8
#: how ``TrialResult.diagnostics`` of a diverged simulation starts (see ``TrialResult.error_kind``)
DIVERGED_PREFIX = "diverged: "


@dataclass
class TrialResult:
    """Everything a trial produced (``to_dict()`` is JSON-serializable).

    ``wall`` holds the wall-clock timings (s); everything else is a pure function
    of (scenario, seed) and compares equal between runs (:meth:`comparable`).
    """

    object_name: str
    planner: str
    seed: int
    outcome: Outcome
    grasp_id: Optional[int] = None
    grasp_score: Optional[float] = None
    grasp_metrics: Optional[dict] = None
    ranking_metric: str = ""
    candidates: int = 0
    candidates_tried: int = 0
    rejections: dict = field(default_factory=dict)
    slip: Optional[dict] = None
    time_of_loss: Optional[float] = None
    tactile: Optional[dict] = None
    #: how far the object moved between perception and the start of closing (the approach
    #: pushing it): {"distance": m, "angle_deg": deg}, object frame origin, in W; None without a plan
    approach_shift: Optional[dict] = None
    #: the guarded closing's squeeze (status, torques, smallest planned normal force); None for the PD closing
    closing: Optional[dict] = None
    #: the perceive step's record (ncgrasp.station.perception.step.Perception.record; truth_noise: mode only)
    perception: Optional[dict] = None
    drawn: dict = field(default_factory=dict)
    phases: dict = field(default_factory=dict)
    final_object_position: Optional[list] = None
    sim_time: float = 0.0
    diagnostics: Optional[str] = None
    wall: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["outcome"] = self.outcome.value
        return json_plain(d)

    @property
    def error_kind(self) -> Optional[str]:
        """Why an ``error`` trial broke: ``"diverged"`` (the simulation itself failed: NaN,
        runaway speed, solver failure; reproducible for the seed) or ``"exception"``
        (the code or its inputs raised); ``None`` for any other outcome."""
        if self.outcome is not Outcome.ERROR:
            return None
        return "diverged" if (self.diagnostics or "").startswith(DIVERGED_PREFIX) else "exception"

    def comparable(self) -> dict:
        """``to_dict()`` without the wall-clock timings."""
        d = self.to_dict()
        d.pop("wall")
        return d

    def to_json(self, **kw) -> str:
        return json.dumps(self.to_dict(), **kw)


# --------------------------------------------------------------------------- #
# the rig: diagram + contexts, cached per process
# --------------------------------------------------------------------------- #
def _rig_key(scenario: Scenario) -> str:
    d = scenario.to_dict()
    hand = dict(d["hand"])
    hand.pop("finger_torque_limit")
    key = {"object_name": d["object_name"], "plant": d["plant"], "arm": d["arm"], "hand": hand,
           "ik": d["ik"], "trajectory": d["trajectory"], "workcell": d["workcell"],
           "camera": d["perception"]["camera"]}
    return json.dumps(key, sort_keys=True)


class TrialRig:
    """The station diagram with a command source, its simulator and a planner.

    Parameters
    ----------
    scenario : Scenario
    meshcat : Meshcat, optional
    """

    def __init__(self, scenario: Scenario, meshcat=None):
        builder = DiagramBuilder()
        station = builder.AddNamedSystem("station", MakeStation(scenario, meshcat))
        self.station = station
        self.plant = station.GetSubsystemByName("plant")
        self.scene_graph = station.GetSubsystemByName("scene_graph")
        plant = self.plant
        self.base = plant.GetModelInstanceByName("mobile_base")
        self.lifter = plant.GetModelInstanceByName("lifter")
        self.ur5 = plant.GetModelInstanceByName("ur5")
        self.hand = plant.GetModelInstanceByName("dora_hand")
        n_b = plant.num_positions(self.base)
        q_base0 = self.base_q(scenario)
        default = Timeline(arm=None, arm_hold=self.park(scenario), base_q=q_base0,
                           hand=[HandStep(0.0, np.zeros(len(HAND_JOINTS)))], torque_limit=0.0)
        self.command = builder.AddNamedSystem("command", CommandSource(
            plant.num_positions(self.lifter), plant.num_positions(self.ur5), n_b, len(HAND_JOINTS), default))
        for name in ("lifter_desired_state", "ur5_desired_state", "base_desired_state",
                     "hand_desired_state", "hand_torque_limit", "hand_closing_command", "settle_damping"):
            builder.Connect(self.command.GetOutputPort(name), station.GetInputPort(name))
        self.diagram = builder.Build()
        self.default_context = self.diagram.CreateDefaultContext()
        self.context = self.diagram.CreateDefaultContext()
        self.plan_context = self.diagram.CreateDefaultContext()
        self.simulator = Simulator(self.diagram, self.context)
        self.planner = PickPlanner(plant, plant.GetMyContextFromRoot(self.plan_context), self.scene_graph,
                                   self.scene_graph.GetMyContextFromRoot(self.plan_context), scenario,
                                   use_hand_probe=scenario.ik.hand_probe)
        self.object_name = scenario.object_name
        info = ncgrasp.models.objects.info(scenario.object_name)
        self.info = info
        self.obj_body = plant.GetBodyByName(info.body_name)
        self.obj_geoms = list(plant.GetCollisionGeometriesForBody(self.obj_body))
        self.palm = plant.GetFrameByName("palm", self.hand)
        self.flange_bodies = [plant.GetBodyByName(f, self.hand) for f in FLANGES]
        self.finger_friction = finger_friction(plant, self.scene_graph, self.flange_bodies[0])
        self.pinned = PinnedProbe(plant, self.scene_graph, self.hand)
        self.perceiver = Perceiver(station, scenario.perception.camera, scenario.object_name)
        self._look_plans: dict = {}
        self.meshcat = meshcat
        self.visualizer = None
        if meshcat is not None:
            from pydrake.geometry import MeshcatVisualizer

            found = [sys_ for sys_ in station.GetSystems() if isinstance(sys_, MeshcatVisualizer)]
            self.visualizer = found[0] if found else None

    # helpers ---------------------------------------------------------------
    @staticmethod
    def park(scenario: Scenario) -> np.ndarray:
        """Lifter + arm parking configuration (7,) of the scenario."""
        return np.array([scenario.workcell.lifter_height, *scenario.workcell.park_arm])

    def base_q(self, scenario: Scenario) -> np.ndarray:
        """The mobile base's (x, y, yaw) (3,) of the scenario (m, m, rad)."""
        w = scenario.workcell
        n_b = self.plant.num_positions(self.base)
        if n_b != 3:
            raise RuntimeError(f"mobile base must have x, y, yaw (3 positions), has {n_b}")
        return np.array([w.base_x, w.base_y, math.radians(w.base_yaw_deg)])

    def _look_key(self, scenario: Scenario) -> str:
        return json.dumps({"look": dataclasses.asdict(scenario.perception.look),
                           "park": self.park(scenario).tolist(), "base": self.base_q(scenario).tolist()},
                          sort_keys=True)

    def look_plan(self, scenario: Scenario) -> LookPlan | None:
        """The arm's trajectory from park to the look pose of ``scenario.perception.look``
        (cached per look pose and park / base configuration); None when there is none
        (:meth:`look_failure` says why)."""
        key = self._look_key(scenario)
        if key not in self._look_plans:
            ctx = self.planner.context
            base = self.plant.GetPositions(ctx, self.base).copy()
            self.plant.SetPositions(ctx, self.base, self.base_q(scenario))
            try:
                self._look_plans[key] = plan_look(self.plant, self.planner, self.park(scenario),
                                                  self.perceiver.X_WB, self.perceiver.X_PC,
                                                  scenario.perception.look, scenario.trajectory.sample_dt,
                                                  self.obj_body)
            except LookError as exc:
                self._look_plans[key] = f"look pose: {exc}"
            finally:
                self.plant.SetPositions(ctx, self.base, base)
        plan = self._look_plans[key]
        return None if isinstance(plan, str) else plan

    def look_failure(self, scenario: Scenario) -> str:
        """Why :meth:`look_plan` is None ("" when there is a plan)."""
        return "" if self.look_plan(scenario) is not None else self._look_plans[self._look_key(scenario)]

    def frame_pose(self, context, name: str) -> RigidTransform:
        return self.plant.GetFrameByName(name).CalcPoseInWorld(self.plant.GetMyContextFromRoot(context))


_RIGS: dict[str, TrialRig] = {}


def get_rig(scenario: Scenario) -> TrialRig:
    """The process-wide cached rig for this scenario's build-relevant settings."""
    key = _rig_key(scenario)
    rig = _RIGS.get(key)
    if rig is None:
        rig = TrialRig(scenario)
        _RIGS[key] = rig
    return rig


# --------------------------------------------------------------------------- #
# draws
# --------------------------------------------------------------------------- #
def _draw(scenario: Scenario, seed: int, rig: TrialRig) -> dict:
    """All random draws of a trial, from independent child streams of ``seed``."""
    ss = np.random.SeedSequence(int(seed))
    s_drop, s_phys, s_perc, s_ik, s_depth = ss.spawn(5)  # spawn keys 0..3 as before: same streams
    r_drop = np.random.default_rng(s_drop)
    r_phys = np.random.default_rng(s_phys)
    r_perc = np.random.default_rng(s_perc)
    o = scenario.object
    if o.drop_orientation == "uniform":
        quat_xyzw = Rotation.random(random_state=r_drop).as_quat()
    else:
        quat_xyzw = Rotation.from_euler("z", r_drop.uniform(-math.pi, math.pi)).as_quat()
    xy = r_drop.uniform(-o.drop_xy_halfwidth, o.drop_xy_halfwidth, 2)
    friction = o.friction.sample(r_phys)
    mass_scale = o.mass_scale.sample(r_phys)
    torque = scenario.hand.finger_torque_limit.sample(r_phys)
    p_noise = r_perc.normal(0.0, scenario.perception.position_noise_std, 3)
    axis = r_perc.normal(size=3)
    axis /= np.linalg.norm(axis)
    angle = math.radians(r_perc.normal(0.0, scenario.perception.rotation_noise_std_deg))
    return {"drop_xy": xy.tolist(), "drop_quat_wxyz": [quat_xyzw[3], *quat_xyzw[:3]],
            "friction": friction, "mass_scale": mass_scale, "mass": mass_scale * rig.info.mass,
            "finger_torque_limit": torque, "perception_position_error": p_noise.tolist(),
            "perception_rotation_axis": axis.tolist(), "perception_rotation_error_deg": math.degrees(angle),
            "_ik_seed": s_ik, "_depth_noise_seed": s_depth}


#: (kept for callers of the old private name; the function lives in station.object_physics)
_object_friction = object_friction


def _reset(rig: TrialRig, scenario: Scenario, drawn: dict) -> None:
    ctx = rig.context
    ctx.SetTimeStateAndParametersFrom(rig.default_context)
    plant = rig.plant
    pc = plant.GetMyContextFromRoot(ctx)
    # robot parked
    plant.SetPositions(pc, rig.base, rig.base_q(scenario))
    park = rig.park(scenario)
    plant.SetPositions(pc, rig.lifter, park[:1])
    plant.SetPositions(pc, rig.ur5, park[1:])
    # object: mass, friction, drop pose
    # Discrete (SAP-family) contact uses the dynamic coefficient: the drawn value is the
    # object-finger dynamic friction; the object's own static coefficient is set equal.
    set_object_physics(plant, rig.scene_graph, ctx, rig.obj_body, rig.obj_geoms, drawn["mass"],
                       drawn["friction"], rig.finger_friction[1])
    w, x, y, z = drawn["drop_quat_wxyz"]
    R = RotationMatrix(np.array(Rotation.from_quat([x, y, z, w]).as_matrix()))
    lo, hi = np.array(rig.info.bounds[0]), np.array(rig.info.bounds[1])
    corners = np.array([[a, b, c] for a in (lo[0], hi[0]) for b in (lo[1], hi[1]) for c in (lo[2], hi[2])])
    lowest = float(np.min((R.matrix() @ corners.T)[2]))
    X_WB = rig.frame_pose(ctx, "bin_origin")
    p = X_WB.multiply(np.array([drawn["drop_xy"][0], drawn["drop_xy"][1], 0.0]))
    p[2] += scenario.object.drop_height - lowest
    plant.SetFreeBodyPose(pc, rig.obj_body, RigidTransform(R, p))
    arm, hold = None, park
    if scenario.perception.mode == "rgbd":  # the arm moves to the look pose while the object settles
        look = rig.look_plan(scenario)
        if look is not None:  # (without one the arm stays parked and the trial is fail_perception)
            arm, hold = look.trajectory.to_piecewise_polynomial(), look.q_look
    timeline = Timeline(arm=arm, arm_hold=hold, base_q=rig.base_q(scenario),
                        hand=[HandStep(0.0, np.zeros(len(HAND_JOINTS)))],
                        torque_limit=drawn["finger_torque_limit"],
                        settle_damping=scenario.object.settle_damping,
                        settle_until=scenario.object.settle_max_time)
    rig.command.set_timeline(rig.command.GetMyContextFromRoot(ctx), timeline)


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
    R_noise = RotationMatrix(Rotation.from_rotvec(
        np.asarray(drawn["perception_rotation_axis"]) * math.radians(drawn["perception_rotation_error_deg"])
    ).as_matrix())
    return RigidTransform(R_noise.multiply(X_WO.rotation()),
                          X_WO.translation() + np.asarray(drawn["perception_position_error"]))


# --------------------------------------------------------------------------- #
# grasp database
# --------------------------------------------------------------------------- #
_DATABASES: dict = {}


def load_database(scenario: Scenario):
    """The grasp database of ``scenario`` (file, or the user cache built on first use).

    Loaded once per process and kept (databases are immutable), so repeated
    trials neither re-plan nor re-read them.
    """
    key = ("file", scenario.grasp_db) if scenario.grasp_db is not None else (
        "cache", scenario.object_name, scenario.planner, scenario.selection.database_grasps)
    db = _DATABASES.get(key)
    if db is None:
        if scenario.grasp_db is not None:
            from ncgrasp.planning.grasp.grasp_db import GraspDatabase

            db = GraspDatabase.load(scenario.grasp_db)
        else:
            from ncgrasp.planning.grasp.grasp_cache import get_or_build

            db = get_or_build(scenario.object_name, scenario.planner,
                              n_grasps=scenario.selection.database_grasps)
        if db.header.object != scenario.object_name:
            raise ValueError(f"grasp database is for {db.header.object!r}, not {scenario.object_name!r}")
        _DATABASES[key] = db
    return db


# --------------------------------------------------------------------------- #
# the trial
# --------------------------------------------------------------------------- #
class _Diverged(RuntimeError):
    pass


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
    except _Diverged as exc:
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


def _check_state(rig: TrialRig, scenario: Scenario) -> None:
    pc = rig.plant.GetMyContextFromRoot(rig.context)
    x = rig.plant.GetPositionsAndVelocities(pc)
    if not np.all(np.isfinite(x)):
        raise _Diverged(f"non-finite state at t={rig.context.get_time():.3f}")
    v = rig.plant.GetVelocities(pc, rig.plant.GetModelInstanceByName(rig.info.model_name))
    if np.linalg.norm(v[3:]) > scenario.thresholds.max_speed:
        raise _Diverged(f"object speed {np.linalg.norm(v[3:]):.1f} m/s at t={rig.context.get_time():.3f}")


def _advance(rig: TrialRig, scenario: Scenario, t_end: float, monitor=None) -> None:
    """Simulate to ``t_end`` in chunks, checking for divergence after each chunk
    (``MONITOR_DT`` while monitoring the slip window, ``CHECK_DT`` otherwise)."""
    sim = rig.simulator
    chunk = MONITOR_DT if monitor is not None else CHECK_DT
    t_start = rig.context.get_time()
    if t_end <= t_start + 1e-12:
        return
    n = max(1, int(math.ceil((t_end - t_start) / chunk - 1e-9)))
    for i in range(1, n + 1):
        t = t_end if i == n else t_start + i * (t_end - t_start) / n
        try:
            sim.AdvanceTo(t)
        except RuntimeError as exc:
            raise _Diverged(f"simulator failed at t={rig.context.get_time():.3f}: {exc}".splitlines()[0]) from None
        _check_state(rig, scenario)
        if monitor is not None:
            monitor(rig.context.get_time())


def _run(rig: TrialRig, scenario: Scenario, seed: int, result: TrialResult, database, record, wall0):
    """The trial's steps, in order; each fills its part of ``result``."""
    drawn, ik_rng = _start(rig, scenario, seed, record, result)
    X_WO_true, w_sim = _settle(rig, scenario, result)
    X_WO = _perceive(rig, scenario, X_WO_true, drawn, w_sim, result)
    if X_WO is None:
        return
    plan, X_WT = _plan_pick(rig, scenario, database, X_WO, ik_rng, result)
    delivery = _delivery_region(rig, scenario, X_WT)
    if plan is None:
        _finish_unplanned(rig, scenario, delivery, w_sim, result)
        return
    _record_grasp(plan, result)
    closing = _plan_closing(rig, scenario, plan, drawn, result)
    phases = _set_pick_timeline(rig, scenario, plan, closing, result)
    monitor = _execute(rig, scenario, plan, phases, closing, X_WO_true, w_sim, result)
    _classify(rig, scenario, monitor, delivery, result)
    if record and rig.visualizer is not None:
        rig.visualizer.StopRecording()


def _start(rig: TrialRig, scenario: Scenario, seed: int, record: bool, result: TrialResult):
    """Draw the trial's parameters, reset the rig's context to them, start the
    simulator (and the Meshcat recording).  -> (drawn, the IK's Generator)."""
    drawn = _draw(scenario, seed, rig)
    ik_rng = np.random.default_rng(drawn.pop("_ik_seed"))
    result.drawn = {k: v for k, v in drawn.items() if not k.startswith("_")}
    _reset(rig, scenario, drawn)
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
    _advance(rig, scenario, max(scenario.object.settle_time, t_look))
    obj_instance = plant.GetModelInstanceByName(rig.info.model_name)
    while rig.context.get_time() < scenario.object.settle_max_time - 1e-9:
        v = plant.GetVelocities(pc, obj_instance)
        if max(np.linalg.norm(v[3:]), 0.1 * np.linalg.norm(v[:3])) < scenario.object.settle_speed:
            break
        _advance(rig, scenario, min(rig.context.get_time() + CHECK_DT, scenario.object.settle_max_time))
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
    drawn = _draw(scenario, int(seed), rig)
    _reset(rig, scenario, drawn)
    rig.simulator.Initialize()
    X_WO_true, _ = _settle(rig, scenario, TrialResult(scenario.object_name, scenario.planner, int(seed),
                                                      Outcome.ERROR))
    return rig, X_WO_true.GetAsMatrix4(), drawn["_depth_noise_seed"]


def _plan_pick(rig: TrialRig, scenario: Scenario, database, X_WO: RigidTransform, ik_rng,
               result: TrialResult):
    """The database's grasps in W, ranked; the first feasible pick from the current
    robot state, planned for the perceived pose ``X_WO``.  -> (PickPlan or None, X_WT)."""
    plant = rig.plant
    pc = plant.GetMyContextFromRoot(rig.context)
    t1 = time.perf_counter()
    db = database if database is not None else load_database(scenario)
    result.wall["database"] = time.perf_counter() - t1
    candidates = rank_candidates(db, X_WO, scenario)
    result.candidates = len(candidates)
    q_start = np.concatenate([plant.GetPositions(pc, rig.lifter), plant.GetPositions(pc, rig.ur5)])
    ppc = plant.GetMyContextFromRoot(rig.plan_context)
    plant.SetPositions(ppc, plant.GetPositions(pc))
    plant.SetFreeBodyPose(ppc, rig.obj_body, X_WO)  # the planner sees the perceived pose
    X_WT = rig.frame_pose(rig.context, "tray_origin")
    t2 = time.perf_counter()
    plan, rejections = rig.planner.plan(q_start, X_WO, candidates, X_WT, np.asarray(rig.info.com), ik_rng)
    result.wall["planning"] = time.perf_counter() - t2
    result.rejections = rejections
    return plan, X_WT


def _finish_unplanned(rig: TrialRig, scenario: Scenario, delivery: DeliveryRegion, w_sim: float,
                      result: TrialResult) -> None:
    """No candidate had a feasible plan: every one was tried; ``fail_motion_planning``."""
    result.candidates_tried = result.candidates
    result.outcome = classify(planned=False, diverged=False, slip=None, p_WO_final=None,
                              delivery=delivery, slip_distance=scenario.thresholds.slip_distance,
                              slip_angle_deg=scenario.thresholds.slip_angle_deg)
    result.sim_time = rig.context.get_time()
    result.wall["simulate"] = w_sim


def _record_grasp(plan, result: TrialResult) -> None:
    cand = plan.candidate
    result.grasp_id = cand.grasp_id
    result.grasp_score = cand.score
    result.grasp_metrics = cand.metrics
    result.candidates_tried = plan.tried


@dataclass(frozen=True)
class _Phases:
    """Simulated times (s) of the pick's phases: planning done (= settled), closing
    starts, closing ends, lifted (the base turn starts), arrival over the tray,
    hand opens, end of the timeline."""

    plan: float
    close: float
    closed: float
    turn: float
    arrive: float
    open: float
    end: float


def _plan_closing(rig: TrialRig, scenario: Scenario, plan, drawn: dict, result: TrialResult) -> ClosingCommand:
    """The hand's closing (:func:`ncgrasp.station.closing.command.closing_command`, the
    lab's too), starting when the approach ends, at the drawn finger torque limit."""
    cand = plan.candidate
    t_close = result.phases["settled"] + plan.to_pregrasp.duration + plan.approach.duration
    closing = closing_command(cand.q_hand, t_close, scenario, rig.planner.hand_lower, rig.planner.hand_upper,
                              drawn["finger_torque_limit"], X_OH=cand.X_OH.GetAsMatrix4(),
                              contacts=cand.contacts)
    result.closing = closing.to_dict()
    return closing


def _set_pick_timeline(rig: TrialRig, scenario: Scenario, plan, closing: ClosingCommand,
                       result: TrialResult) -> _Phases:
    """The command timeline of the pick: approach with the hand pre-shaped, the
    closing (held for ``closing.duration``), lift, turn the base, transport, hold, open."""
    hs, tr = scenario.hand, scenario.trajectory
    planner = rig.planner
    cand = plan.candidate
    t_plan = result.phases["settled"]
    q_pre_hand = approach_preshape(cand.q_hand, scenario, planner.hand_lower, planner.hand_upper)
    post = tr.hold_time + hs.open_time + POST_RELEASE_TIME
    arm = concatenate([plan.to_pregrasp, plan.approach, stationary(plan.approach.q[-1], closing.duration),
                       plan.lift, stationary(plan.lift.q[-1], plan.base_turn.duration), plan.transport,
                       stationary(plan.transport.q[-1], post)]).shifted(t_plan)
    t_turn = closing.t_end + plan.lift.duration
    t_arrive = t_turn + plan.base_turn.duration + plan.transport.duration
    ph = _Phases(t_plan, closing.t_start, closing.t_end, t_turn, t_arrive, t_arrive + tr.hold_time, arm.end_time)
    base_traj = _base_trajectory(plan, ph, arm.end_time)
    result.phases.update({"close": ph.close, "closed": ph.closed, "lifted": ph.turn,
                          "turned": ph.turn + plan.base_turn.duration, "arrive": ph.arrive, "open": ph.open,
                          "end": ph.end})
    timeline = Timeline(arm=arm.to_piecewise_polynomial(), arm_hold=arm.q[-1], base_q=rig.base_q(scenario),
                        hand=[HandStep(0.0, np.zeros(len(HAND_JOINTS))), HandStep(t_plan, q_pre_hand),
                              *closing.steps, HandStep(ph.open, q_pre_hand)],
                        torque_limit=closing.torque_limit, base=base_traj.to_piecewise_polynomial())
    rig.command.set_timeline(rig.command.GetMyContextFromRoot(rig.context), timeline)
    return ph


def _base_trajectory(plan, ph: _Phases, arm_end: float) -> JointTrajectory:
    """The mobile base (x, y, yaw): still until lifted, the planned yaw turn, then still."""
    b0, b1 = plan.base_q_start, plan.base_q_drop
    turn = plan.base_turn
    n = len(turn.times)
    zeros = np.zeros(n)
    return concatenate([
        stationary(b0, ph.turn - ph.plan),
        JointTrajectory(turn.times, np.column_stack([np.full(n, b0[0]), np.full(n, b0[1]), turn.q[:, 0]]),
                        np.column_stack([zeros, zeros, turn.v[:, 0]]),
                        np.column_stack([zeros, zeros, turn.a[:, 0]])),
        stationary(b1, max(arm_end - ph.turn - turn.duration, 0.1))]).shifted(ph.plan)


class _Monitor:
    """Samples, between the end of closing and the release, the object's pose in the
    palm frame (``p`` (3,) m and ``R`` (3, 3), O in H) and the flanges' tactile forces."""

    def __init__(self, rig: TrialRig, ph: _Phases):
        self._rig, self._ph = rig, ph
        self._pc = rig.plant.GetMyContextFromRoot(rig.context)
        self._tactile = rig.station.GetSubsystemByName("tactile")
        self._tac_ctx = self._tactile.GetMyContextFromRoot(rig.context)
        self.t, self.p, self.R, self.normal, self.tangential, self.pinned = [], [], [], [], [], []
        self.torque_limit = 0.0

    def __call__(self, t: float) -> None:
        if self._ph.closed - 1e-9 <= t <= self._ph.open + 1e-9:
            rig, pc = self._rig, self._pc
            X_WH = rig.palm.CalcPoseInWorld(pc)
            X_HO = X_WH.inverse().multiply(rig.plant.EvalBodyPoseInWorld(pc, rig.obj_body))
            self.t.append(t)
            self.p.append(X_HO.translation())
            self.R.append(X_HO.rotation().matrix())
            n, tg = self._tactile.forces(self._tac_ctx)
            self.normal.append(n)
            self.tangential.append(tg)
            self.pinned.append(rig.pinned.evaluate(pc, self.torque_limit))


def _execute(rig: TrialRig, scenario: Scenario, plan, ph: _Phases, closing: ClosingCommand,
             X_WO_true: RigidTransform, w_sim: float, result: TrialResult) -> _Monitor:
    """Simulate the pick: approach (recording how far it pushed the object), the
    closing (a guarded closing's end re-times the rest of the pick), the monitored
    hold from closed to open, the release."""
    pc = rig.plant.GetMyContextFromRoot(rig.context)
    t3 = time.perf_counter()
    _advance(rig, scenario, ph.close)
    X_WO_close = rig.plant.EvalBodyPoseInWorld(pc, rig.obj_body)
    R_rel = X_WO_true.rotation().inverse().multiply(X_WO_close.rotation()).matrix()
    result.approach_shift = {
        "distance": float(np.linalg.norm(X_WO_close.translation() - X_WO_true.translation())),
        "angle_deg": float(np.degrees(rotation_angle(R_rel)))}
    t_closed = _close(rig, scenario, closing)
    if closing.guarded:  # the lift starts when the guarded closing is over
        ph = _set_pick_timeline(rig, scenario, plan, closing.ended_at(t_closed), result)
    monitor = _Monitor(rig, ph)
    monitor.torque_limit = closing.torque_limit
    monitor(rig.context.get_time())
    _advance(rig, scenario, ph.open, monitor)
    _advance(rig, scenario, ph.end)
    result.sim_time = rig.context.get_time()
    result.wall["simulate"] = w_sim + time.perf_counter() - t3
    return monitor


def _close(rig: TrialRig, scenario: Scenario, closing: ClosingCommand) -> float:
    """Simulate the closing (:func:`ncgrasp.station.closing.command.run_closing`).
    -> the simulation time (s) at which it is over."""
    status = rig.station.GetOutputPort("hand_closing_status")
    station_ctx = rig.station.GetMyContextFromRoot(rig.context)
    return run_closing(closing, lambda t: _advance(rig, scenario, t), rig.context.get_time,
                       lambda: status.Eval(station_ctx)[1] > 0.5, MONITOR_DT)


def _classify(rig: TrialRig, scenario: Scenario, monitor: _Monitor, delivery: DeliveryRegion,
              result: TrialResult) -> None:
    """Slip, tactile summary and the outcome, from the simulated state."""
    slip = slip_summary(np.array(monitor.t), np.array(monitor.p), np.array(monitor.R),
                        scenario.thresholds.loss_distance)
    p_final = rig.plant.EvalBodyPoseInWorld(rig.plant.GetMyContextFromRoot(rig.context), rig.obj_body).translation()
    result.slip = slip.to_dict()
    result.time_of_loss = slip.time_of_loss
    result.final_object_position = p_final.tolist()
    N = np.array(monitor.normal)
    T = np.array(monitor.tangential)
    result.tactile = {
        "flanges": list(FLANGES),
        "normal_at_closed": N[0].tolist(),
        "tangential_at_closed": T[0].tolist(),
        "max_normal": N.max(axis=0).tolist(),
        "mean_total_normal": float(N.sum(axis=1).mean()),
        "flanges_in_contact_at_closed": int(np.count_nonzero(N[0] > 0.05)),
        **_pinned_summary(monitor.pinned),
    }
    result.outcome = classify(planned=True, diverged=False, slip=slip, p_WO_final=p_final, delivery=delivery,
                              slip_distance=scenario.thresholds.slip_distance,
                              slip_angle_deg=scenario.thresholds.slip_angle_deg)


def _pinned_summary(pins: list) -> dict:
    """The trial's ``pinned`` diagnostic (:mod:`ncgrasp.station.pinned`) from the monitor
    samples (closed -> open): per finger the force and Jacobian-transpose bound at the end
    of closing, the largest force / bound ratio over the window, and the flag."""
    ratios = np.array([[f["ratio"] for f in sample] for sample in pins])
    worst = ratios.max(axis=0)
    return {"finger_force_at_closed": [f["force"] for f in pins[0]],
            "finger_bound_at_closed": [f["bound"] for f in pins[0]],
            "finger_bound_ratio_max": worst.tolist(),
            "pinned_factor": PINNED_FACTOR,
            "pinned": bool(np.any(worst > PINNED_FACTOR))}


def _delivery_region(rig: TrialRig, scenario: Scenario, X_WT: RigidTransform) -> DeliveryRegion:
    th = scenario.thresholds
    return DeliveryRegion(X_WT.GetAsMatrix4(), th.delivery_half_x, th.delivery_half_y, th.delivery_max_height)
