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

The exclusion is applied per context (:func:`apply_hand_chain_contact`), to the simulation's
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


def apply_hand_chain_contact(scenario, plant, scene_graph, instance, root_contexts) -> int:
    """The scenario's ``plant.hand_chain_contact`` on a simulation's ``root_contexts``:
    ``filtered`` excludes the :data:`APART` pairs (:func:`exclude_apart_pairs`), ``all``
    keeps every pair. -> the number of body pairs excluded (0 for ``all``).

    Call it on simulation contexts only; planning contexts keep every pair."""
    if scenario.plant.hand_chain_contact == "filtered":
        return exclude_apart_pairs(plant, scene_graph, instance, root_contexts)
    return 0
