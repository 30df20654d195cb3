"""The trial rig: the station diagram with a command source, its simulator, contexts
and pick planner, built once per process and build-relevant configuration
(:func:`get_rig`; :func:`rig_key` says which settings are build-relevant: everything a
trial does not reset, i.e. not the finger torque limit, the object's draws or the
perception noise).
"""
from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
from pydrake.geometry import MeshcatVisualizer
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from ncgrasp.models.hand_names import FLANGES, HAND_JOINTS
import ncgrasp.models.objects
from ncgrasp.station.build import MakeStation
from ncgrasp.station.contact_record import HandContacts
from ncgrasp.station.perception.look import LookError, LookPlan, plan_look
from ncgrasp.station.perception.step import Perceiver
from ncgrasp.station.pinned import PinnedProbe
from ncgrasp.station.retrieval.search import Retriever
from ncgrasp.station.self_contact import apply_hand_chain_contact
from ncgrasp.station.scenario import Scenario
from ncgrasp.station.task import PickPlanner
from ncgrasp.station.timeline import CommandSource, HandStep, Timeline
from ncgrasp.station.trial.physics import finger_friction


def rig_key(scenario: Scenario) -> str:
    """The JSON of the scenario's build-relevant settings (the rig cache's key): object,
    plant, arm, hand (without the drawn finger torque limit), IK, trajectory, workcell, camera,
    retrieval (the rig's executability check and the planner's budget)."""
    d = scenario.to_dict()
    hand = dict(d["hand"])
    hand.pop("finger_torque_limit")
    key = {"object_name": d["object_name"], "plant": d["plant"], "arm": d["arm"], "hand": hand,
           "ik": d["ik"], "trajectory": d["trajectory"], "workcell": d["workcell"],
           "camera": d["perception"]["camera"], "retrieval": d["retrieval"],
           "max_approach_z": d["selection"]["max_approach_z"]}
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
        # simulation contexts only: the planning context keeps every pair
        apply_hand_chain_contact(scenario, plant, self.scene_graph, self.hand, (self.default_context, self.context))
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
        self.pinned = PinnedProbe(plant, self.scene_graph, self.hand, object_body=self.obj_body)
        self.contacts = HandContacts(plant, self.scene_graph, self.hand, self.obj_body, FLANGES)
        self.retriever = Retriever(scenario)
        self.perceiver = Perceiver(station, scenario.perception.camera, scenario.object_name)
        self._look_plans: dict = {}
        self.meshcat = meshcat
        self.visualizer = None
        if meshcat is not None:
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
        """The pose in W of the plant frame ``name`` in ``context`` (a root context of the diagram)."""
        return self.plant.GetFrameByName(name).CalcPoseInWorld(self.plant.GetMyContextFromRoot(context))


_RIGS: dict[str, TrialRig] = {}


def get_rig(scenario: Scenario) -> TrialRig:
    """The process-wide cached rig for this scenario's build-relevant settings."""
    key = rig_key(scenario)
    rig = _RIGS.get(key)
    if rig is None:
        rig = TrialRig(scenario)
        _RIGS[key] = rig
    return rig
