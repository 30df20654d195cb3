"""The hand pairs the simulation excludes (ncgrasp.station.self_contact) cannot touch.

Certificate, per excluded pair (A, B) of one chain: over the box of the joint limits
between A and B, the signed distance d(q) between A's and B's convex pieces is > 0.
A point of B moves, for a change dq of the chain's joints, by at most
``sum_i rho_i |dq_i|``, with ``rho_i`` a bound on its distance from joint i's axis:
the sum of the distances between the chain's successive joint origins (each pair
fixed in one link) plus the largest distance of B's hull vertices from its own joint
origin (Lipschitz, by the triangle inequality). So a box of half-widths ``w`` about
``q_c`` holds no contact if ``d(q_c) > sum_i rho_i w_i``; boxes that fail are split
(up to a depth). A box whose centre is in contact fails the test.
"""
from __future__ import annotations

import itertools

import numpy as np
import pytest

pytest.importorskip("pydrake", reason="the hand's self-contact needs Drake")

from pydrake.multibody.parsing import Parser  # noqa: E402
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig  # noqa: E402
from pydrake.systems.framework import DiagramBuilder  # noqa: E402

from ncgrasp import models  # noqa: E402
from ncgrasp.station.self_contact import apart_pairs  # noqa: E402

MAX_DEPTH = 9


def chain_parents(plant, instance) -> dict:
    """``{body index: parent body index}`` over the joints of ``instance`` that join two of
    its own bodies (its root body, welded to another instance or the world, maps to
    nothing)."""
    bodies = set(plant.GetBodyIndices(instance))
    parents = {}
    for ji in plant.GetJointIndices(instance):
        joint = plant.get_joint(ji)
        if joint.child_body().index() in bodies and joint.parent_body().index() in bodies:
            parents[joint.child_body().index()] = joint.parent_body().index()
    return parents


def chain_pairs(plant, instance) -> list[tuple]:
    """Pairs ``(ancestor, descendant)`` of body indices of ``instance``, the ancestor at
    least two joints inboard of the descendant: the pairs of one chain that Drake does
    not filter. For the hand: the palm with each finger's middle and front links, and
    each finger's back link with its front link (the ``middle`` finger's back link is
    welded to the palm). :data:`ncgrasp.station.self_contact.APART` is the subset that cannot touch."""
    parents = chain_parents(plant, instance)
    pairs = []
    for body in plant.GetBodyIndices(instance):
        ancestor = parents.get(body)
        ancestor = parents.get(ancestor) if ancestor is not None else None
        while ancestor is not None:
            pairs.append((ancestor, body))
            ancestor = parents.get(ancestor)
    return pairs


@pytest.fixture(scope="module")
def hand_alone():
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(time_step=0.0), builder)
    parser = Parser(plant)
    models.register_package(parser)
    (hand,) = parser.AddModels(str(models.resolve("hand/dorahand_3f/dorahand_3f.sdf")))
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base_link", hand))
    plant.Finalize()
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    return plant, scene_graph, hand, plant.GetMyMutableContextFromRoot(context)


def test_chain_pairs_are_the_palm_and_each_fingers_outer_links(hand_alone):
    plant, _, hand, _ = hand_alone
    names = {(plant.get_body(a).name(), plant.get_body(b).name()) for a, b in chain_pairs(plant, hand)}
    expected = set()
    for finger in ("left", "right", "middle"):
        expected |= {("base_link", f"finger_{finger}_middle_link"), ("base_link", f"finger_{finger}_front_link"),
                     (f"finger_{finger}_back_link", f"finger_{finger}_front_link")}
    assert names == expected
    # no pair of two fingers, and none with a body one joint away
    parents = chain_parents(plant, hand)
    for a, b in chain_pairs(plant, hand):
        assert parents[b] != a


def _chain_joints(plant, hand, a, b):
    """The joints from body a out to body b (a an ancestor of b), inboard first."""
    by_child = {plant.get_joint(j).child_body().index(): plant.get_joint(j) for j in plant.GetJointIndices(hand)}
    joints, body = [], b
    while body != a:
        joints.append(by_child[body])
        body = joints[-1].parent_body().index()
    return joints[::-1]


def _hull_vertices_W(plant, scene_graph, context, body):
    query = plant.get_geometry_query_input_port().Eval(context)
    inspector = query.inspector()
    points = []
    for gid in plant.GetCollisionGeometriesForBody(body):
        hull = inspector.GetShape(gid).GetConvexHull()
        X_WG = query.GetPoseInWorld(gid)
        points.extend(X_WG.multiply(hull.vertex(i)) for i in range(hull.num_vertices()))
    return np.array(points)


def _levers(plant, scene_graph, context, joints, body_b):
    """rho_i (m) per joint of the chain: the bound described in the module docstring."""
    plant.SetPositions(context, np.zeros(plant.num_positions()))
    origins = [j.frame_on_child().CalcPoseInWorld(context).translation() for j in joints]
    reach_b = np.max(np.linalg.norm(_hull_vertices_W(plant, scene_graph, context, body_b) - origins[-1], axis=1))
    steps = [np.linalg.norm(origins[k + 1] - origins[k]) for k in range(len(origins) - 1)]
    return np.array([sum(steps[i:]) + reach_b for i in range(len(origins))])


def _distance(plant, context, geoms_a, geoms_b, q_index, q, within):
    """min signed distance (m) between the two bodies' pieces at the chain angles q,
    or ``within`` when no pair is closer than that."""
    x = np.zeros(plant.num_positions())
    x[q_index] = q
    plant.SetPositions(context, x)
    query = plant.get_geometry_query_input_port().Eval(context)
    best = within
    for pair in query.ComputeSignedDistancePairwiseClosestPoints(within):
        if (pair.id_A in geoms_a and pair.id_B in geoms_b) or (pair.id_A in geoms_b and pair.id_B in geoms_a):
            best = min(best, pair.distance)
    return best


def _certify(plant, scene_graph, hand, context, a, b):
    """Split the joint box between bodies a and b until every box is certified free of
    contact (-> (boxes checked, closest centre distance m)), or return the first centre
    in contact as (None, that distance)."""
    joints = [j for j in _chain_joints(plant, hand, a, b) if j.num_positions() == 1]
    rho = _levers(plant, scene_graph, context, joints, plant.get_body(b))
    q_index = [j.position_start() for j in joints]
    lo = np.array([j.position_lower_limits()[0] for j in joints])
    hi = np.array([j.position_upper_limits()[0] for j in joints])
    geoms_a = set(plant.GetCollisionGeometriesForBody(plant.get_body(a)))
    geoms_b = set(plant.GetCollisionGeometriesForBody(plant.get_body(b)))
    boxes = [((lo + hi) / 2, (hi - lo) / 2, 0)]
    closest, checked = np.inf, 0
    while boxes:
        centre, half, depth = boxes.pop()
        bound = float(rho @ half)
        d = _distance(plant, context, geoms_a, geoms_b, q_index, centre, bound + 1e-3)
        checked += 1
        closest = min(closest, d)
        if d <= 0.0:
            return None, d
        if d > bound:
            continue
        assert depth < MAX_DEPTH, f"not certified at depth {MAX_DEPTH}: {centre} d={d} bound={bound}"
        for signs in itertools.product((-0.5, 0.5), repeat=len(joints)):
            boxes.append((centre + np.array(signs) * half, half / 2, depth + 1))
    return checked, closest


def _names(plant, a, b):
    return f"{plant.get_body(a).name()} - {plant.get_body(b).name()}"


@pytest.mark.parametrize("index", range(6))
def test_apart_pairs_cannot_touch_within_the_joint_limits(hand_alone, index):
    """The excluded pairs: certified free of contact over their whole joint box."""
    plant, scene_graph, hand, context = hand_alone
    pairs = apart_pairs(plant, hand)
    assert len(pairs) == 6 and set(pairs) <= set(chain_pairs(plant, hand))
    a, b = pairs[index]
    checked, closest = _certify(plant, scene_graph, hand, context, a, b)
    assert checked is not None, f"{_names(plant, a, b)} touch ({1e3 * closest:.1f} mm)"
    print(f"{_names(plant, a, b)}: {checked} boxes, closest centre {1e3 * closest:.1f} mm")


def test_the_kept_chain_pairs_can_touch(hand_alone):
    """Why the palm and a front link stay checked: a curled finger reaches the palm."""
    plant, scene_graph, hand, context = hand_alone
    kept = sorted(set(chain_pairs(plant, hand)) - set(apart_pairs(plant, hand)))
    assert [plant.get_body(b).name().split("_")[-2] for _, b in kept] == ["front"] * 3
    for a, b in kept:
        checked, closest = _certify(plant, scene_graph, hand, context, a, b)
        assert checked is None and closest < 0.0, _names(plant, a, b)


@pytest.mark.parametrize("mode", ["filtered", "all"])
def test_the_labs_simulation_skips_exactly_the_apart_pairs(mode):
    """``plant.hand_chain_contact``: the simulation context filters the APART pairs
    (``filtered``) or none of them (``all``); the palm and front links stay checked."""
    from ncgrasp.station.hold.setup import HoldLab
    from ncgrasp.station.scenario import load_scenario

    lab = HoldLab(load_scenario(None, ["object_name=box", f"plant.hand_chain_contact={mode}"]))
    plant = lab.plant
    inspector = plant.get_geometry_query_input_port().Eval(lab.plant_context).inspector()
    apart = set(apart_pairs(plant, lab.hand))
    for a, b in chain_pairs(plant, lab.hand):
        for ga in plant.GetCollisionGeometriesForBody(plant.get_body(a)):
            for gb in plant.GetCollisionGeometriesForBody(plant.get_body(b)):
                assert inspector.CollisionFiltered(ga, gb) == (mode == "filtered" and (a, b) in apart)
