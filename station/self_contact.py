"""Hand self-contact in the simulation: the pairs of hand bodies that cannot touch.

Drake filters contact between two bodies joined by one joint (or welded). The
manufacturer's hand has further pairs within one finger's chain. Their convex pieces
overlap in bounding boxes at most hand poses, so the geometry engine runs a
compliant-compliant narrow phase on about a hundred piece pairs every step. Two kinds
of them stay apart everywhere within the joint limits (:data:`APART`):

- the palm (``base_link``) and a finger's middle link (closest 3.4 mm);
- a finger's back link and its front link (closest 17 mm).

``tests/test_self_contact.py`` certifies a positive distance over the whole joint box
of every such pair, with a grid and a Lipschitz bound, so excluding them changes no
contact force. The palm and a finger's front link *can* touch (a finger curled by
about 67 degrees at both joints reaches the palm: the same test finds the overlap),
and pairs of two fingers can too (fingers closing on nothing meet): both stay checked.

The exclusion is applied per context (:func:`exclude_apart_pairs`), to the simulation's
contexts only: planning contexts keep the model's filters, so every planning decision
is unchanged. ``plant.hand_chain_contact: all`` (:mod:`ncgrasp.station.scenario`)
keeps every pair, for a side-by-side check.
"""
from __future__ import annotations

from pydrake.geometry import CollisionFilterDeclaration, GeometrySet

from ncgrasp.models.real_hand import FINGERS, PALM, link_name

#: (inboard, outboard) body names, per finger, that cannot touch within the joint limits
APART = tuple(pair for f in FINGERS for pair in ((PALM, link_name(f, "middle")),
                                                 (link_name(f, "back"), link_name(f, "front"))))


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
    welded to the palm). :data:`APART` is the subset that cannot touch."""
    parents = chain_parents(plant, instance)
    pairs = []
    for body in plant.GetBodyIndices(instance):
        ancestor = parents.get(body)
        ancestor = parents.get(ancestor) if ancestor is not None else None
        while ancestor is not None:
            pairs.append((ancestor, body))
            ancestor = parents.get(ancestor)
    return pairs


def apart_pairs(plant, instance) -> list[tuple]:
    """The :data:`APART` pairs of the hand ``instance`` as (inboard, outboard) body indices."""
    return [(plant.GetBodyByName(a, instance).index(), plant.GetBodyByName(b, instance).index())
            for a, b in APART]


def exclude_apart_pairs(plant, scene_graph, instance, root_contexts) -> int:
    """Exclude contact between the collision geometries of every :func:`apart_pairs`
    pair of the hand ``instance`` in each of ``root_contexts`` (diagram contexts that
    contain ``scene_graph``). -> the number of body pairs excluded."""
    declarations = []
    for a, b in apart_pairs(plant, instance):
        geoms_a = list(plant.GetCollisionGeometriesForBody(plant.get_body(a)))
        geoms_b = list(plant.GetCollisionGeometriesForBody(plant.get_body(b)))
        if geoms_a and geoms_b:
            declarations.append(CollisionFilterDeclaration().ExcludeBetween(GeometrySet(geoms_a),
                                                                            GeometrySet(geoms_b)))
    for root in root_contexts:
        manager = scene_graph.collision_filter_manager(scene_graph.GetMyMutableContextFromRoot(root))
        for declaration in declarations:
            manager.Apply(declaration)
    return len(declarations)
