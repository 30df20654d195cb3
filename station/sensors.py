"""Station sensors: per-flange tactile forces from the plant's contact results.

The Dora Hand's flanges each carry a tactile sensor. :class:`TactileSensor`
reads the MultibodyPlant's ``contact_results`` and reports, for every flange
body, the sum over its contacts of the normal force magnitude ``|f . n|`` and
of the tangential force magnitude ``|f - (f . n) n|`` (N), where ``f`` is the
contact force and ``n`` the contact normal. Point contacts use the point
pair's normal; hydroelastic contacts use the contact surface's area-weighted
mean normal ``sum_f A_f n_f / |sum_f A_f n_f|`` over its faces f (a surface
whose sum is zero is skipped).

One evaluation per context (:func:`flange_forces`) serves both output ports
and :meth:`TactileSensor.forces`: the sensor's cache entry depends on its
input port only. Per step it skips the contacts that touch no flange (two
geometry-id look-ups each), gathers each remaining surface's face areas and
normals with one ``map`` over pydrake's per-face accessors into numpy arrays
and sums ``A_f n_f`` in one numpy reduction (pydrake 1.51 has no array accessor
for a surface mesh's areas, normals or vertices: ``PolygonSurfaceMesh`` offers
``face_data()`` and per-index ``area(f)``, ``face_normal(f)``, ``vertex(v)``;
``HydroelasticContactInfo`` only ``F_Ac_W`` and the surface). The sums keep
the reference's order: on the tests' recorded contact states the readings are
bitwise those of :func:`reference_flange_forces`, the original per-face loop,
kept as the reference the tests hold the sensor to within 1e-9 relative
(``TactileSensor(reference=True)`` computes with it).

The joint-angle sensors and the object's true pose are plain selections of
the plant's state (see :mod:`ncgrasp.station.build`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import Role
from pydrake.multibody.plant import ContactResults
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

__all__ = ["FlangeForces", "TactileSensor", "flange_forces", "reference_flange_forces"]

#: slot value of a geometry or body that carries no tactile sensor
NO_SLOT = -1


@dataclass(frozen=True)
class FlangeForces:
    """Tactile forces per slot: ``normal`` (k,) and ``tangential`` (k,), N (read-only arrays)."""

    normal: np.ndarray
    tangential: np.ndarray


@dataclass(frozen=True)
class _SlotMaps:
    """The sensor's fixed lookups: ``body`` (int body index -> slot), ``geometry``
    (GeometryId -> slot or NO_SLOT, every proximity geometry registered when the sensor
    was built), ``k`` slots; ``plant`` and ``inspector`` resolve a geometry registered later."""

    body: Mapping[int, int]
    geometry: Mapping[object, int]
    k: int
    plant: object
    inspector: object

    def geometry_slot(self, geometry_id) -> int:
        slot = self.geometry.get(geometry_id)
        if slot is None:
            body = self.plant.GetBodyFromFrameId(self.inspector.GetFrameId(geometry_id))
            slot = NO_SLOT if body is None else self.body.get(int(body.index()), NO_SLOT)
        return slot


def _slot_maps(plant, flange_body_indices: Sequence, inspector) -> _SlotMaps:
    body = {int(b): i for i, b in enumerate(flange_body_indices)}
    geometry = {}
    if inspector is not None:
        for gid in inspector.GetAllGeometryIds(Role.kProximity):
            b = plant.GetBodyFromFrameId(inspector.GetFrameId(gid))
            geometry[gid] = NO_SLOT if b is None else body.get(int(b.index()), NO_SLOT)
    return _SlotMaps(body=body, geometry=geometry, k=len(body), plant=plant, inspector=inspector)


def _mean_normal_sum(surface) -> list[float]:
    """``sum_f A_f n_f`` (3 floats, W frame, m^2) over the faces of a ContactSurface, in
    one pass over its faces, summed in face order as the reference does."""
    mesh = surface.tri_mesh_W() if surface.is_triangle() else surface.poly_mesh_W()
    faces = range(mesh.num_elements())
    areas = np.fromiter(map(mesh.area, faces), dtype=float, count=len(faces))
    normals = np.array(list(map(mesh.face_normal, faces)), dtype=float).reshape(len(faces), 3)
    # axis-0 reduction of a C-contiguous (F, 3) array: sequential over the faces
    return (areas[:, None] * normals).sum(axis=0).tolist()


def _add(normal: list, tangential: list, slots: tuple, f, n) -> None:
    """Add contact force ``f`` (3 floats, N) with unit normal ``n`` (3 floats) to both
    ``slots`` (A, B; NO_SLOT: not a flange): ``|f . n|`` and ``|f - (f . n) n|``."""
    fn = f[0] * n[0] + f[1] * n[1] + f[2] * n[2]
    t0, t1, t2 = f[0] - fn * n[0], f[1] - fn * n[1], f[2] - fn * n[2]
    ft = math.sqrt(t0 * t0 + t1 * t1 + t2 * t2)
    for slot in slots:
        if slot != NO_SLOT:
            normal[slot] += abs(fn)
            tangential[slot] += ft


def _hydroelastic_slots(surface, maps: _SlotMaps) -> tuple[int, int]:
    get = maps.geometry.get
    a, b = surface.id_M(), surface.id_N()
    slot_a, slot_b = get(a), get(b)
    return (maps.geometry_slot(a) if slot_a is None else slot_a,
            maps.geometry_slot(b) if slot_b is None else slot_b)


def flange_forces(results: ContactResults, maps: _SlotMaps) -> FlangeForces:
    """Normal and tangential force sums per slot, from one ContactResults (see the module).

    Per contact that touches a flange: the force, the normal (a hydroelastic surface's
    :func:`_mean_normal_sum`, normalised; skipped if zero) and a few flops; contacts
    between other bodies cost two id look-ups. Point pairs first, then the hydroelastic
    contacts, each in contact order (A then B), as the reference adds them."""
    normal, tangential = [0.0] * maps.k, [0.0] * maps.k
    for i in range(results.num_point_pair_contacts()):
        info = results.point_pair_contact_info(i)
        slots = (maps.body.get(int(info.bodyA_index()), NO_SLOT), maps.body.get(int(info.bodyB_index()), NO_SLOT))
        if slots != (NO_SLOT, NO_SLOT):
            _add(normal, tangential, slots, info.contact_force().tolist(), info.point_pair().nhat_BA_W.tolist())
    n_hydro = results.num_hydroelastic_contacts()
    if n_hydro and maps.inspector is None:
        raise RuntimeError("TactileSensor needs the scene graph inspector for hydroelastic contact")
    for i in range(n_hydro):
        info = results.hydroelastic_contact_info(i)
        surface = info.contact_surface()
        slots = _hydroelastic_slots(surface, maps)
        if slots == (NO_SLOT, NO_SLOT):
            continue
        x, y, z = _mean_normal_sum(surface)
        norm = math.sqrt(x * x + y * y + z * z)
        if norm == 0.0:
            continue
        # force on B is -f_A; the slot sums are magnitudes, so the sign is irrelevant
        f = (-info.F_Ac_W().translational()).tolist()
        _add(normal, tangential, slots, f, (x / norm, y / norm, z / norm))
    return FlangeForces(normal=_frozen(normal), tangential=_frozen(tangential))


def _frozen(values: list) -> np.ndarray:
    array = np.array(values, dtype=float)
    array.setflags(write=False)
    return array


def reference_flange_forces(results: ContactResults, maps: _SlotMaps) -> FlangeForces:
    """The original per-face loop (the reference of :func:`flange_forces`; slow: two
    pydrake calls and numpy arithmetic per face in Python)."""
    normal, tangential = np.zeros(maps.k), np.zeros(maps.k)

    def add(body_a, body_b, f, n):
        fn = float(abs(np.dot(f, n)))
        ft = float(np.linalg.norm(f - np.dot(f, n) * n))
        for body in (int(body_a), int(body_b)):
            slot = maps.body.get(body)
            if slot is not None:
                normal[slot] += fn
                tangential[slot] += ft

    for i in range(results.num_point_pair_contacts()):
        info = results.point_pair_contact_info(i)
        add(info.bodyA_index(), info.bodyB_index(), np.asarray(info.contact_force()),
            np.asarray(info.point_pair().nhat_BA_W))
    for i in range(results.num_hydroelastic_contacts()):
        info = results.hydroelastic_contact_info(i)
        surface = info.contact_surface()
        n = np.zeros(3)
        for face in range(surface.num_faces()):
            n += surface.area(face) * np.asarray(surface.face_normal(face))
        norm = np.linalg.norm(n)
        if norm == 0.0:
            continue
        n /= norm
        if maps.inspector is None:
            raise RuntimeError("TactileSensor needs the scene graph inspector for hydroelastic contact")
        body_a = maps.plant.GetBodyFromFrameId(maps.inspector.GetFrameId(surface.id_M()))
        body_b = maps.plant.GetBodyFromFrameId(maps.inspector.GetFrameId(surface.id_N()))
        add(body_a.index(), body_b.index(), -np.asarray(info.F_Ac_W().translational()), n)
    return FlangeForces(normal=normal, tangential=tangential)


class TactileSensor(LeafSystem):
    """Normal and tangential contact force per flange body.

    Parameters
    ----------
    plant : MultibodyPlant
        The (finalized) plant whose contact results are read.
    flange_body_indices : sequence of BodyIndex
        One body per tactile slot, in output order.
    inspector : SceneGraphInspector, optional
        Maps hydroelastic geometry ids to bodies (needed only with
        hydroelastic contact).
    reference : bool
        Compute with :func:`reference_flange_forces` (the per-face loop) instead of
        :func:`flange_forces`, e.g. to benchmark the two side by side.

    Ports
    -----
    input ``contact_results`` (abstract ContactResults);
    outputs ``tactile_normal`` (k,) and ``tactile_tangential`` (k,), N, both read
    from one cache entry (a :class:`FlangeForces`) that depends on the input only.
    """

    def __init__(self, plant, flange_body_indices: Sequence, inspector=None, reference: bool = False):
        super().__init__()
        self._maps = _slot_maps(plant, flange_body_indices, inspector)
        self._reference = bool(reference)
        k = self._maps.k
        port = self.DeclareAbstractInputPort("contact_results", AbstractValue.Make(ContactResults()))
        empty = FlangeForces(np.zeros(k), np.zeros(k))
        self._cache = self.DeclareCacheEntry(
            "tactile flange forces", ValueProducer(allocate=lambda: AbstractValue.Make(empty),
                                                   calc=self._calc_forces), {port.ticket()})
        prerequisites = {self._cache.ticket()}
        self.DeclareVectorOutputPort("tactile_normal", k, self._calc_normal, prerequisites)
        self.DeclareVectorOutputPort("tactile_tangential", k, self._calc_tangential, prerequisites)

    def forces(self, context) -> tuple[np.ndarray, np.ndarray]:
        """(normal, tangential) force sums per slot, each (k,), N (copies)."""
        value = self._cache.Eval(context)
        return value.normal.copy(), value.tangential.copy()

    def _calc_forces(self, context, value) -> None:
        results = self.get_input_port(0).Eval(context)
        compute = reference_flange_forces if self._reference else flange_forces
        value.set_value(compute(results, self._maps))

    def _calc_normal(self, context, output: BasicVector) -> None:
        output.SetFromVector(self._cache.Eval(context).normal)

    def _calc_tangential(self, context, output: BasicVector) -> None:
        output.SetFromVector(self._cache.Eval(context).tangential)
