"""The object's per-run physics: mass and object-finger friction, set in a Context.

Shared by the trial (drawn values) and the hold-test lab (the scenario's lowest
friction, nominal mass), so both give the object the same physics the same way.
"""
from __future__ import annotations

from pydrake.geometry import ProximityProperties, RoleAssign
from pydrake.multibody.plant import CoulombFriction
from pydrake.multibody.tree import SpatialInertia

__all__ = ["object_friction", "finger_friction", "set_object_physics"]


def object_friction(target: float, finger: float) -> float:
    """Object coefficient whose Drake combination 2ab/(a+b) with ``finger`` equals ``target``."""
    if target >= 2 * finger:
        raise ValueError(f"friction {target} not reachable with finger friction {finger}")
    return target * finger / (2 * finger - target)


def finger_friction(plant, scene_graph, flange_body) -> tuple[float, float]:
    """(static, dynamic) Coulomb friction of a flange body's first collision geometry."""
    gid = plant.GetCollisionGeometriesForBody(flange_body)[0]
    f = scene_graph.model_inspector().GetProximityProperties(gid).GetProperty("material", "coulomb_friction")
    return f.static_friction(), f.dynamic_friction()


def set_object_physics(plant, scene_graph, root_context, body, geometries, mass: float, friction: float,
                       finger_mu_dynamic: float) -> None:
    """Set the object's mass (kg; centre of mass and unit inertia unchanged) and its friction
    so that the combined object-finger coefficient is ``friction`` (static = dynamic:
    discrete SAP-family contact uses the dynamic one), in ``root_context`` (a diagram context)."""
    pc = plant.GetMyContextFromRoot(root_context)
    M = body.default_spatial_inertia()
    body.SetSpatialInertiaInBodyFrame(pc, SpatialInertia(mass, M.get_com(), M.get_unit_inertia()))
    sg_ctx = scene_graph.GetMyContextFromRoot(root_context)
    inspector = scene_graph.model_inspector()
    mu_o = object_friction(friction, finger_mu_dynamic)
    for gid in geometries:
        props = ProximityProperties(inspector.GetProximityProperties(gid))
        props.UpdateProperty("material", "coulomb_friction", CoulombFriction(mu_o, mu_o))
        scene_graph.AssignRole(sg_ctx, plant.get_source_id(), gid, props, RoleAssign.kReplace)
