"""ncgrasp.station.contact_record: the hand's contact forces split by partner (object vs the rest).

A free hand with small welded boxes straddling the collision surfaces of some of its
bodies: one box is the object (on a distal flange of one finger), two belong to the
``floor`` model instance (on a distal flange of another finger, and on the palm).  The record must put each
force where it belongs, under point contact and under the station's hydroelastic
contact (compliant hand and floor, rigid object), and the trial summary must flag a
finger on the bin exactly above its threshold.
"""
import numpy as np
import pytest
from pydrake.geometry import Box
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, ContactModel, CoulombFriction
from pydrake.multibody.tree import SpatialInertia
from pydrake.systems.framework import DiagramBuilder

from ncgrasp import models
from ncgrasp.models.hand_names import FLANGES, LINK_FINGER
from ncgrasp.station.build import configure_instance_contact
from ncgrasp.station.contact_record import FINGER_ON_BIN_N, ContactSample, HandContacts, summarize
from ncgrasp.station.scenario import load_scenario

#: m, edge of the probe boxes (small beside a flange or the palm)
EDGE = 0.003


def _distal_flanges_of_two_fingers() -> tuple[str, str]:
    """The most distal flange of the first finger and of the last (FLANGES in finger order,
    proximal to distal; LINK_FINGER names each one's finger)."""
    by_finger: dict[int, list[str]] = {}
    for name, finger in zip(FLANGES, LINK_FINGER):
        by_finger.setdefault(int(finger), []).append(name)
    fingers = sorted(by_finger)
    return by_finger[fingers[0]][-1], by_finger[fingers[-1]][-1]


def _welded_box(plant, instance_name: str, body_name: str, X_WB: RigidTransform):
    """A small box body welded to the world at X_WB, with collision geometry; -> the body."""
    instance = plant.AddModelInstance(instance_name) if not plant.HasModelInstanceNamed(instance_name) \
        else plant.GetModelInstanceByName(instance_name)
    body = plant.AddRigidBody(body_name, instance, SpatialInertia.SolidBoxWithMass(0.01, EDGE, EDGE, EDGE))
    plant.RegisterCollisionGeometry(body, RigidTransform(), Box(EDGE, EDGE, EDGE), body_name,
                                    CoulombFriction(0.5, 0.5))
    plant.WeldFrames(plant.world_frame(), body.body_frame(), X_WB)
    return body


def _surface_point(plant, context, body) -> RigidTransform:
    """A point on the body's collision surface nearest its centre of mass (in W): a box
    centred there straddles the surface (half in, half out), so its contact has a net force."""
    X_WB = plant.EvalBodyPoseInWorld(context, body)
    p_Wcm = X_WB.multiply(body.CalcCenterOfMassInBodyFrame(context))
    query = plant.get_geometry_query_input_port().Eval(context)
    mine = set(plant.GetCollisionGeometriesForBody(body))
    hits = [d for d in query.ComputeSignedDistanceToPoint(p_Wcm, 1.0) if d.id_G in mine]
    best = min(hits, key=lambda d: d.distance)
    X_WG = query.GetPoseInWorld(best.id_G)
    return RigidTransform(X_WG.multiply(best.p_GN))


def _station_like_plant(contact_model: str):
    """The hand (free) and boxes placed at the two flanges' and the palm's centres of mass."""
    scenario = load_scenario(None, [f"plant.contact_model={contact_model}"])
    flange_obj, flange_floor = _distal_flanges_of_two_fingers()
    # first pass: where the bodies are at the hand's default state
    probe_builder = DiagramBuilder()
    probe, _ = AddMultibodyPlantSceneGraph(probe_builder, time_step=0.0)
    parser = Parser(probe)
    models.register_package(parser)
    (hand0,) = parser.AddModels(str(models.hand_sdf_path()))
    probe.Finalize()
    ctx0 = probe.GetMyContextFromRoot(probe_builder.Build().CreateDefaultContext())
    palm_name = probe.GetFrameByName("palm", hand0).body().name()
    targets = {name: _surface_point(probe, ctx0, probe.GetBodyByName(name, hand0))
               for name in (flange_obj, flange_floor, palm_name)}
    # the plant under test
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)  # continuous: results of this state
    parser = Parser(plant)
    models.register_package(parser)
    (hand,) = parser.AddModels(str(models.hand_sdf_path()))
    obj = _welded_box(plant, "object", "object_box", targets[flange_obj])
    _welded_box(plant, "floor", "floor_at_flange", targets[flange_floor])
    _welded_box(plant, "floor", "floor_at_palm", targets[palm_name])
    if contact_model != "point":
        configure_instance_contact(plant, scene_graph, scenario, hand, compliant=True)
        configure_instance_contact(plant, scene_graph, scenario, plant.GetModelInstanceByName("object"),
                                   compliant=False)
        configure_instance_contact(plant, scene_graph, scenario, plant.GetModelInstanceByName("floor"),
                                   compliant=True)
    plant.set_contact_model(_drake_contact_model(contact_model))
    plant.Finalize()
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    return plant, scene_graph, hand, obj, plant.GetMyContextFromRoot(context), (flange_obj, flange_floor)


def _drake_contact_model(name: str):
    return {"point": ContactModel.kPoint, "hydroelastic_with_fallback": ContactModel.kHydroelasticWithFallback}[name]


@pytest.mark.parametrize("contact_model", ["point", "hydroelastic_with_fallback"])
def test_forces_go_to_the_object_or_the_floor(contact_model):
    plant, scene_graph, hand, obj, pc, (flange_obj, flange_floor) = _station_like_plant(contact_model)
    rec = HandContacts(plant, scene_graph, hand, obj, FLANGES)
    s = rec.sample(pc)
    i_obj, i_floor = FLANGES.index(flange_obj), FLANGES.index(flange_floor)
    assert s.object_N[i_obj] > 1e-3, s
    assert s.other_N[i_obj] == 0.0, s
    assert s.other_N[i_floor] > 1e-3, s
    assert s.object_N[i_floor] == 0.0, s
    others = [k for k in range(len(FLANGES)) if k not in (i_obj, i_floor)]
    assert np.all(s.object_N[others] == 0.0) and np.all(s.other_N[others] == 0.0), s
    assert s.palm_other_N > 1e-3 and s.palm_object_N == 0.0, s
    assert s.partners == ("floor",)
    # the object's reaction: every contact force on the object box, from the contact results
    # directly, equals what the record gave the object's flange
    results = plant.get_contact_results_output_port().Eval(pc)
    on_obj = np.zeros(3)
    for k in range(results.num_point_pair_contacts()):
        info = results.point_pair_contact_info(k)
        f = np.asarray(info.contact_force())
        on_obj += f if int(info.bodyB_index()) == int(obj.index()) else (
            -f if int(info.bodyA_index()) == int(obj.index()) else 0.0)
    for k in range(results.num_hydroelastic_contacts()):
        info = results.hydroelastic_contact_info(k)
        surf = info.contact_surface()
        body_M = plant.GetBodyFromFrameId(scene_graph.model_inspector().GetFrameId(surf.id_M()))
        body_N = plant.GetBodyFromFrameId(scene_graph.model_inspector().GetFrameId(surf.id_N()))
        f_M = np.asarray(info.F_Ac_W().translational())
        on_obj += f_M if body_M.index() == obj.index() else (-f_M if body_N.index() == obj.index() else 0.0)
    assert np.linalg.norm(on_obj) == pytest.approx(s.object_N[i_obj], rel=1e-9)
    # the object touches only the hand: its net force from the hand is that same vector, and
    # nothing else supports it (the hand's own contacts with the floor boxes are not the object's)
    np.testing.assert_allclose(s.hand_on_object_W, on_obj, rtol=1e-9, atol=1e-12)
    assert np.all(s.support_on_object_W == 0.0), s


def _sample(obj, other, palm_other=0.0):
    return ContactSample(np.asarray(obj, float), np.asarray(other, float), 0.0, palm_other, ())


def test_summary_flags_a_finger_on_the_bin_above_the_threshold_only():
    names = ("a", "b")
    below = summarize(names, [0.0], [_sample([1.0, 1.0], [0.0, FINGER_ON_BIN_N - 0.01])], 1.0)
    above = summarize(names, [0.0], [_sample([1.0, 1.0], [0.0, FINGER_ON_BIN_N + 0.01])], 1.0)
    assert not below["finger_on_bin_at_closed"] and above["finger_on_bin_at_closed"]
    assert below["finger_on_bin_N"] == FINGER_ON_BIN_N


def test_summary_reads_the_end_of_closing_and_the_lift_window():
    names = ("a", "b")
    samples = [_sample([3.0, 1.0], [5.0, 0.0]), _sample([4.0, 0.5], [0.0, 0.0], 2.0),
               _sample([0.0, 0.0], [9.0, 9.0], 7.0)]          # the last one is after the lift
    rec = summarize(names, [0.0, 0.5, 1.5], samples, t_lifted=1.0)
    assert rec["at_closed"]["object_N"] == [3.0, 1.0] and rec["at_closed"]["other_N"] == [5.0, 0.0]
    assert rec["lift"]["samples"] == 2
    assert rec["lift"]["object_N_max"] == [4.0, 1.0]
    assert rec["lift"]["object_N_at_lifted"] == [4.0, 0.5]
    assert rec["lift"]["object_total_N_min"] == pytest.approx(4.0)
    assert rec["lift"]["other_N_max"] == [5.0, 0.0]
    assert rec["lift"]["palm_other_N_max"] == 2.0
    assert rec["finger_on_bin_at_closed"]
    with pytest.raises(ValueError):
        summarize(names, [], [], 1.0)


def test_summary_gives_the_hands_share_of_the_weight_at_the_end_of_closing():
    """share = the hand's upward force on the object / its weight: negative when the fingers
    press the object into the floor, 1 when the hand carries it (first sample only)."""
    def at(f_hand, f_support):
        s = _sample([1.0, 1.0], [0.0, 0.0])
        return ContactSample(s.object_N, s.other_N, 0.0, 0.0, (), np.asarray(f_hand, float),
                             np.asarray(f_support, float))
    pressed = summarize(("a", "b"), [0.0, 0.1], [at([0.1, -0.4, -1.2], [-0.1, 0.4, 1.65]),
                                                 at([0.0, 0.0, 0.45], [0.0, 0.0, 0.0])], 1.0, weight_N=0.45)
    assert pressed["hand_lift_share_at_closed"] == pytest.approx(-1.2 / 0.45)
    assert pressed["at_closed"]["hand_on_object_W"] == [0.1, -0.4, -1.2]
    assert pressed["at_closed"]["support_on_object_W"] == [-0.1, 0.4, 1.65]
    carried = summarize(("a", "b"), [0.0], [at([0.0, 0.2, 0.45], [0.0, 0.0, 0.0])], 1.0, weight_N=0.45)
    assert carried["hand_lift_share_at_closed"] == pytest.approx(1.0)
    assert summarize(("a", "b"), [0.0], [at([0, 0, 1], [0, 0, 0])], 1.0)["hand_lift_share_at_closed"] is None
