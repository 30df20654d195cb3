"""The hold-test lab's diagram, its object physics and the grasps it measures.

:class:`HoldLab` holds a discrete MultibodyPlant built from the scenario with
the station's own builders: :func:`ncgrasp.station.build.plant_config` (time step,
contact model, SAP family, stiction), :func:`ncgrasp.station.build.configure_instance_contact`
(hydroelastic properties: object rigid, hand compliant), the hand SDF
(``ncgrasp.models.hand_sdf_path``, the one the station's robot directives weld to the
UR5) and :func:`ncgrasp.station.build.add_hand_drive` (the station's hand driver),
fed by the station's :class:`ncgrasp.station.timeline.CommandSource` playing a trial's
closing (:func:`ncgrasp.station.closing.command.closing_command`). The palm is welded
with its frame H at the world origin; gravity is zero (the load protocol
applies the object's weight as an external force instead).

The object's physics (:func:`lab_physics`) come from the scenario: the
combined object-finger friction is the scenario's lowest friction draw
(``object.friction.low``, the metric's μ = 0.5 by default), the mass the
nominal one (``mass_scale`` 1), the finger torque limit the lowest draw of
``hand.finger_torque_limit``.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, replace

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import LoadModelDirectives, Parser, ProcessModelDirectives
from pydrake.multibody.plant import AddMultibodyPlant
from pydrake.multibody.tree import FixedOffsetFrame, PdControllerGains, PrismaticJoint, SpatialInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Adder, ConstantVectorSource
from pydrake.trajectories import PiecewisePolynomial

from ncgrasp import models
from ncgrasp.models.hand_names import FLANGES, HAND_JOINTS
import ncgrasp.models.objects
from ncgrasp.station.build import add_hand_drive, add_tactile_sensor, configure_instance_contact, plant_config
from ncgrasp.station.closing.command import ClosingCommand, approach_preshape, closing_command
from ncgrasp.station.hold.preshape import clear_preshape
from ncgrasp.station.self_contact import apply_hand_chain_contact
from ncgrasp.station.hold.push import ObjectPush, PushProfile
from ncgrasp.station.pick_candidates import RANKING
from ncgrasp.station.scenario import Scenario
from ncgrasp.station.timeline import CommandSource, HandStep, Timeline
from ncgrasp.station.trial.physics import finger_friction, set_object_physics

__all__ = ["LabPhysics", "lab_physics", "HoldLab", "get_lab", "select_grasps"]

#: the command source's arm / lifter / base sizes (outputs unused in the lab)
_N_LIFTER, _N_ARM, _N_BASE = 1, 6, 3


@dataclass(frozen=True)
class LabPhysics:
    """The per-run physics of the lab (SI units)."""

    friction: float
    mass: float
    weight: float
    torque_limit: float

    def to_dict(self) -> dict:
        return {"friction": self.friction, "mass": self.mass, "weight": self.weight,
                "torque_limit": self.torque_limit}


def lab_physics(scenario: Scenario, gravity: float) -> LabPhysics:
    """The lab's friction, mass, weight (N, with ``gravity`` m/s^2) and torque limit."""
    mass = ncgrasp.models.objects.info(scenario.object_name).mass
    return LabPhysics(friction=float(scenario.object.friction.low), mass=float(mass),
                      weight=float(mass * gravity), torque_limit=float(scenario.hand.finger_torque_limit.low))


def _lab_key(scenario: Scenario, lift: bool = False) -> str:
    d = scenario.to_dict()
    keys = ("object_name", "plant", "hand", "object") + (("arm",) if lift else ())
    return json.dumps({"lift": bool(lift), **{k: d[k] for k in keys}}, sort_keys=True)


#: the station's workcell model instances (models/workcell), compliant as in the station
_WORKCELL = ("bin", "tray", "floor")
#: kg, and box size (m), of the lift rig's carriage (it only carries the palm)
_CARRIAGE_MASS, _CARRIAGE_SIZE = 1.0, 0.1


def _add_lift_rig(plant, parser, hand, scenario: Scenario):
    """The lift rig's parts (before Finalize): the workcell, a carriage on a +z prismatic
    joint to W with the lifter's PD gains, the palm welded to the carriage's ``palm_mount``
    frame. -> (rig model instance, palm_mount FixedOffsetFrame, lift joint)."""
    ProcessModelDirectives(LoadModelDirectives(str(models.workcell_directives_path())), plant, parser)
    rig = plant.AddModelInstance("lift_rig")
    carriage = plant.AddRigidBody("carriage", rig, SpatialInertia.SolidBoxWithMass(_CARRIAGE_MASS, _CARRIAGE_SIZE, _CARRIAGE_SIZE,
                                                                                    _CARRIAGE_SIZE))
    joint = plant.AddJoint(PrismaticJoint("lift_joint", plant.world_frame(), carriage.body_frame(),
                                          [0.0, 0.0, 1.0]))
    actuator = plant.AddJointActuator("lift_actuator", joint)
    actuator.set_controller_gains(PdControllerGains(p=scenario.arm.lifter_kp, d=scenario.arm.lifter_kd))
    mount = plant.AddFrame(FixedOffsetFrame("palm_mount", carriage.body_frame(), RigidTransform()))
    plant.WeldFrames(mount, plant.GetFrameByName("palm", hand), RigidTransform())
    return rig, mount, joint


def _add_lift_feedforward(builder, plant, hand, lift_joint, hand_u):
    """The lift actuator's gravity feed-forward (carriage + hand weight, N) added to the
    hand driver's full actuation vector. -> the sum's output port."""
    context = plant.CreateDefaultContext()
    mass = _CARRIAGE_MASS + plant.CalcTotalMass(context, [hand])
    g = float(np.linalg.norm(plant.gravity_field().gravity_vector()))
    ff = np.zeros(plant.num_actuators())
    (ai,) = [a for a in plant.GetJointActuatorIndices(lift_joint.model_instance())]
    ff[plant.get_joint_actuator(ai).input_start()] = mass * g
    const = builder.AddNamedSystem("lift_feedforward", ConstantVectorSource(ff))
    total = builder.AddNamedSystem("lift_actuation_sum", Adder(2, plant.num_actuators()))
    builder.Connect(const.get_output_port(), total.get_input_port(0))
    builder.Connect(hand_u, total.get_input_port(1))
    return total.get_output_port()


class HoldLab:
    """Hand + one floating object, palm welded at the origin, no gravity.

    With ``lift=True`` the lab is the lift rig instead (:mod:`ncgrasp.station.hold.lift`):
    gravity on, the station's workcell (bin, tray, floor; compliant, as in the station)
    around the object, and the palm welded to a carriage on a vertical prismatic joint
    (``lift_joint``, +z of W) under the lifter's plant-level PD gains
    (``arm.lifter_kp/kd``) with gravity feed-forward, driven by the command source's
    ``lifter_desired_state``; the palm's pose at joint position 0 is the Context
    parameter of the frame ``palm_mount`` (:meth:`set_mount`).

    Attributes
    ----------
    plant, scene_graph, diagram, simulator, context
        The Drake objects (``context`` is the simulator's root context).
    hand, obj : ModelInstanceIndex
    obj_body : RigidBody
    flange_bodies : list of RigidBody, in :data:`ncgrasp.station.build.FLANGES` order.
    palm_frame : Frame
    gravity : float
        m/s^2, the magnitude of the plant's default gravity (then switched off).
    physics : LabPhysics
    """

    def __init__(self, scenario: Scenario, lift: bool = False):
        self.scenario = scenario
        self.lift = bool(lift)
        builder = DiagramBuilder()
        plant, scene_graph, parser, hand, obj = self._add_models(builder, scenario)
        self.gravity = float(np.linalg.norm(plant.gravity_field().gravity_vector()))
        if self.lift:
            self._build_lift_rig(builder, plant, scene_graph, parser, hand, obj)
        else:
            self._build_welded(builder, plant, scene_graph, hand, obj)
        info = ncgrasp.models.objects.info(scenario.object_name)
        self._add_push(builder, plant, obj, info)
        self.diagram = builder.Build()
        self._keep_parts(plant, scene_graph, hand, obj, info)
        self._make_contexts()

    # ------------------------------------------------------------------ build steps
    @staticmethod
    def _add_models(builder, scenario: Scenario):
        """The plant (the station's configuration) with the hand and the object.
        -> (plant, scene_graph, parser, hand, obj)."""
        plant, scene_graph = AddMultibodyPlant(plant_config(scenario), builder)
        plant.set_name("plant")
        scene_graph.set_name("scene_graph")
        parser = Parser(plant)
        models.register_package(parser)
        (hand,) = parser.AddModels(str(models.hand_sdf_path()))
        (obj,) = parser.AddModels(str(ncgrasp.models.objects.sdf_path(scenario.object_name)))
        return plant, scene_graph, parser, hand, obj

    def _build_welded(self, builder, plant, scene_graph, hand, obj) -> None:
        """The welded lab: the palm welded with H at the world origin, gravity off; then the
        contact properties, Finalize, the hand drive and the command source."""
        plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("palm", hand), RigidTransform())
        plant.mutable_gravity_field().set_gravity_vector(np.zeros(3))
        self._configure_contacts(plant, scene_graph, obj, hand, workcell=())
        plant.Finalize()
        driver, hand_u = add_hand_drive(builder, plant, hand, self.scenario)
        self._wire_hand(builder, plant, scene_graph, hand, driver, hand_u)

    def _build_lift_rig(self, builder, plant, scene_graph, parser, hand, obj) -> None:
        """The lift rig: the workcell and the palm on the carriage of ``lift_joint``
        (:func:`_add_lift_rig`), gravity on; the contact properties (the workcell's too),
        Finalize, the hand drive plus the lift's gravity feed-forward, the command source,
        whose ``lifter_desired_state`` drives the carriage."""
        self.rig, self.mount, self.lift_joint = _add_lift_rig(plant, parser, hand, self.scenario)
        self._configure_contacts(plant, scene_graph, obj, hand, workcell=_WORKCELL)
        plant.Finalize()
        driver, hand_u = add_hand_drive(builder, plant, hand, self.scenario)
        hand_u = _add_lift_feedforward(builder, plant, hand, self.lift_joint, hand_u)
        self._wire_hand(builder, plant, scene_graph, hand, driver, hand_u)
        builder.Connect(self.command.GetOutputPort("lifter_desired_state"),
                        plant.get_desired_state_input_port(self.rig))

    def _configure_contacts(self, plant, scene_graph, obj, hand, workcell) -> None:
        """Hydroelastic properties as in the station: the object rigid, the hand and the
        ``workcell`` model instances (names) compliant."""
        scenario = self.scenario
        configure_instance_contact(plant, scene_graph, scenario, obj, compliant=False)
        configure_instance_contact(plant, scene_graph, scenario, hand, compliant=True)
        for name in workcell:
            configure_instance_contact(plant, scene_graph, scenario, plant.GetModelInstanceByName(name),
                                       compliant=True)

    def _wire_hand(self, builder, plant, scene_graph, hand, driver, hand_u) -> None:
        """The actuation ``hand_u`` into the plant, the tactile sensor, and the command
        source feeding the hand driver."""
        builder.Connect(hand_u, plant.get_actuation_input_port())
        self.tactile = add_tactile_sensor(builder, plant, scene_graph, hand, driver,
                                          reference=self.scenario.hand.systems == "reference")
        default = Timeline(arm=None, arm_hold=np.zeros(_N_LIFTER + _N_ARM), base_q=np.zeros(_N_BASE),
                           hand=[HandStep(0.0, np.zeros(len(HAND_JOINTS)))], torque_limit=0.0)
        self.command = builder.AddNamedSystem("command", CommandSource(
            _N_LIFTER, _N_ARM, _N_BASE, len(HAND_JOINTS), default))
        for source, sink in (("hand_desired_state", "hand_desired_state"), ("hand_torque_limit", "torque_limit"),
                             ("hand_closing_command", "closing_command")):
            builder.Connect(self.command.GetOutputPort(source), driver.GetInputPort(sink))
        self.driver = driver

    def _add_push(self, builder, plant, obj, info) -> None:
        """The external push on the object's centre of mass (:class:`ObjectPush`)."""
        self.obj_body = plant.GetBodyByName(info.body_name, obj)
        self.push = builder.AddNamedSystem("push", ObjectPush(self.obj_body.index(), np.asarray(info.com)))
        builder.Connect(self.push.get_output_port(), plant.get_applied_spatial_force_input_port())

    def _keep_parts(self, plant, scene_graph, hand, obj, info) -> None:
        """The handles the protocols use: bodies, geometries, the hand's joints and limits
        (rad), the finger friction, the lab's physics."""
        self.plant, self.scene_graph, self.hand, self.obj, self.info = plant, scene_graph, hand, obj, info
        self.flange_bodies = [plant.GetBodyByName(f, hand) for f in FLANGES]
        self.palm_frame = plant.GetFrameByName("palm", hand)
        self.obj_geoms = list(plant.GetCollisionGeometriesForBody(self.obj_body))
        self.joints = [plant.GetJointByName(n, hand) for n in HAND_JOINTS]
        self.lower = np.array([j.position_lower_limits()[0] for j in self.joints])
        self.upper = np.array([j.position_upper_limits()[0] for j in self.joints])
        self.finger_friction = finger_friction(plant, scene_graph, self.flange_bodies[0])
        self.physics = lab_physics(self.scenario, self.gravity)
        self._p_OOcm = np.asarray(info.com, dtype=float)

    def _make_contexts(self) -> None:
        """The default context (reset source), the simulator's context and its plant context."""
        self.default_context = self.diagram.CreateDefaultContext()
        self.context = self.diagram.CreateDefaultContext()
        apply_hand_chain_contact(self.scenario, self.plant, self.scene_graph, self.hand,
                                 (self.default_context, self.context))
        self.simulator = Simulator(self.diagram, self.context)
        self.plant_context = self.plant.GetMyMutableContextFromRoot(self.context)

    # ------------------------------------------------------------------ set-up
    def reset(self, record, X_WH: RigidTransform | None = None, X_WO: RigidTransform | None = None,
              physics: "LabPhysics | None" = None) -> ClosingCommand:
        """Put the hand at the approach pre-shape of a grasp (a GraspRecord: ``q_hand``
        (8,) rad planned, ``X_OH`` (4, 4), its planned ``contacts``) and the object at rest
        at ``X_HO = X_OH^-1``, set the lab's physics and the trial's closing from t = 0;
        return that closing. Each finger is opened only as far as it is clear of the object
        (:func:`ncgrasp.station.hold.preshape.clear_preshape`; the fractions kept per finger
        are ``self.open_fraction``, (3,)).

        The lift rig takes the palm's pose ``X_WH`` (at lift-joint position 0), the
        object's pose ``X_WO`` (default: the planned ``X_WH X_OH^-1``) and the run's
        ``physics`` (default: the lab's); the welded lab only the defaults."""
        X_OH, q_hand = np.asarray(record.X_OH, float), np.asarray(record.q_hand, float)
        ctx, pc = self.context, self.plant_context
        ctx.SetTimeStateAndParametersFrom(self.default_context)
        if X_WH is None:
            X_WH = RigidTransform()
        elif not self.lift:
            raise ValueError("the welded hold lab's palm is at the origin: X_WH is for the lift rig")
        if self.lift:
            self.mount.SetPoseInParentFrame(pc, X_WH)
        if X_WO is None:
            X_WO = X_WH.multiply(RigidTransform(X_OH).inverse())
        ph = self.physics if physics is None else physics
        set_object_physics(self.plant, self.scene_graph, ctx, self.obj_body, self.obj_geoms, ph.mass,
                           ph.friction, self.finger_friction[1])
        self.plant.SetFreeBodyPose(pc, self.obj_body, X_WO)
        q_pre, self.open_fraction = clear_preshape(
            self, q_hand, approach_preshape(q_hand, self.scenario, self.lower, self.upper))
        for joint, angle in zip(self.joints, q_pre):
            joint.set_angle(pc, float(angle))
        closing = closing_command(q_hand, 0.0, self.scenario, self.lower, self.upper, ph.torque_limit,
                                  X_OH=X_OH, contacts=record.contacts)
        self.timeline = Timeline(arm=None, arm_hold=np.zeros(_N_LIFTER + _N_ARM), base_q=np.zeros(_N_BASE),
                                 hand=[HandStep(0.0, q_pre), *closing.steps], torque_limit=closing.torque_limit)
        self.command.set_timeline(self.command.GetMyContextFromRoot(ctx), self.timeline)
        self.set_push(PushProfile.none())
        return closing

    def play_lift(self, lift) -> None:
        """Lift rig: play ``lift`` (a 1-dof JointTrajectory of the lift joint's position,
        m; on the command source's lifter entry, its arm entries 0) from now on, the hand
        keeping its last command."""
        if not self.lift:
            raise ValueError("only the lift rig has a lift joint")
        n = _N_LIFTER + _N_ARM
        q = np.zeros((n, len(lift.times)))
        v = np.zeros_like(q)
        q[0], v[0] = lift.q[:, 0], lift.v[:, 0]
        self.timeline = replace(self.timeline, arm=PiecewisePolynomial.CubicHermite(lift.times, q, v))
        self.command.set_timeline(self.command.GetMyContextFromRoot(self.context), self.timeline)

    @staticmethod
    def X_WO_planned(X_OH: np.ndarray) -> RigidTransform:
        """The object's planned pose in W (= H): ``X_OH^-1``."""
        return RigidTransform(np.asarray(X_OH, dtype=float)).inverse()

    def set_push(self, profile: PushProfile) -> None:
        """Replace the external load on the object (a parameter of the context)."""
        self.push.set_profile(self.push.GetMyContextFromRoot(self.context), profile)

    def closing_done(self) -> bool:
        """Whether the hand driver reports the closing done (``closing_status[1]``, as the trial reads it)."""
        return bool(self.driver.GetOutputPort("closing_status").Eval(
            self.driver.GetMyContextFromRoot(self.context))[1] > 0.5)

    def tactile_normal(self) -> np.ndarray:
        """(9,) N: the links' tactile normal forces (FLANGES order)."""
        return self.tactile.GetOutputPort("tactile_normal").Eval(self.tactile.GetMyContextFromRoot(self.context))

    def hand_q(self) -> np.ndarray:
        """(8,) rad: the hand's joint angles (HAND_JOINTS order)."""
        return np.array([j.get_angle(self.plant_context) for j in self.joints])

    def R_WH(self) -> np.ndarray:
        """(3, 3): the palm's orientation in W (identity: the palm is welded at the origin)."""
        return self.palm_frame.CalcPoseInWorld(self.plant_context).rotation().matrix()

    def p_WOcm(self) -> np.ndarray:
        """(3,) m: the object's centre of mass in W (= H), from its free-body positions
        ``[qw, qx, qy, qz, x, y, z]`` (cheap: the load protocol calls it every step)."""
        w, x, y, z, px, py, pz = self.plant.GetPositions(self.plant_context, self.obj)
        n = w * w + x * x + y * y + z * z
        c = self._p_OOcm
        # R(q) c for a (possibly unnormalized) quaternion
        t = 2.0 / n
        R = np.array([[1 - t * (y * y + z * z), t * (x * y - w * z), t * (x * z + w * y)],
                      [t * (x * y + w * z), 1 - t * (x * x + z * z), t * (y * z - w * x)],
                      [t * (x * z - w * y), t * (y * z + w * x), 1 - t * (x * x + y * y)]])
        return np.array([px, py, pz]) + R @ c


_LABS: dict[str, HoldLab] = {}


def get_lab(scenario: Scenario, lift: bool = False) -> HoldLab:
    """The process-wide cached lab (``lift``: the lift rig) of this scenario's
    build-relevant settings."""
    key = _lab_key(scenario, lift)
    lab = _LABS.get(key)
    if lab is None:
        lab = _LABS[key] = HoldLab(scenario, lift=lift)
    return lab


def select_grasps(database, scenario: Scenario, n: int, seed: int) -> list[tuple[str, int, object]]:
    """The lab's grasps: the top ``n`` by the scenario's ranking metric (ties by id; every
    grasp, no bin so no approach filter), then ``n`` drawn uniformly without replacement
    from the rest with ``numpy.random.default_rng(seed)``.

    Returns
    -------
    list of (group, rank, GraspRecord)
        ``group`` is ``"top"`` or ``"random"``; ``rank`` is the 0-based position in
        the ranking. Fewer when the database holds fewer than ``2 n`` grasps.
    """
    if n < 1:
        raise ValueError(f"the number of grasps must be >= 1, got {n}")
    score = RANKING[scenario.selection.ranking_metric]

    def key(rec):
        s = float(score(rec))
        return (-(s if math.isfinite(s) else -math.inf), int(rec.id))

    ranked = sorted(database.grasps, key=key)
    top = [("top", k, rec) for k, rec in enumerate(ranked[:n])]
    rest = list(range(n, len(ranked)))
    rng = np.random.default_rng(seed)
    pick = sorted(rng.choice(len(rest), size=min(n, len(rest)), replace=False).tolist()) if rest else []
    return top + [("random", rest[i], ranked[rest[i]]) for i in pick]
