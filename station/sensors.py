"""Station sensors: per-flange tactile forces from the plant's contact results.

The Dora Hand's flanges each carry a tactile sensor. :class:`TactileSensor`
reads the MultibodyPlant's ``contact_results`` and reports, for every flange
body, the sum over its contacts of the normal force magnitude ``|f . n|`` and
of the tangential force magnitude ``|f - (f . n) n|`` (N), where ``f`` is the
contact force and ``n`` the contact normal. Point contacts use the point
pair's normal; hydroelastic contacts use the contact surface's area-weighted
mean normal ``sum_f A_f n_f / |sum_f A_f n_f|`` over its faces f (a surface
whose sum is zero is skipped).

One evaluation per context (:func:`flange_forces`) serves both output ports:
the sensor's cache entry depends on its input port only. Per step it skips
the contact surfaces that touch no flange, gathers each remaining surface's
face areas and normals with one ``map`` over pydrake's per-face accessors
(pydrake 1.51 exposes no array accessor for them) and does the arithmetic
in numpy, over all faces of a surface and all contacts at once.
:func:`reference_flange_forces` is the original per-face loop, kept as the
reference the tests hold the sensor to.

The joint-angle sensors and the object's true pose are plain selections of
the plant's state (see :mod:`ncgrasp.station.build`).
"""
from __future__ import annotations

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


def _mean_normal_sum(surface) -> np.ndarray:
    """(3,) ``sum_f A_f n_f`` over the faces of a ContactSurface (W frame, m^2), summed
    in face order as the reference does."""
    mesh = surface.tri_mesh_W() if surface.is_triangle() else surface.poly_mesh_W()
    faces = range(mesh.num_elements())
    areas = np.fromiter(map(mesh.area, faces), dtype=float, count=len(faces))
    normals = np.array(list(map(mesh.face_normal, faces)), dtype=float).reshape(len(faces), 3)
    # axis-0 reduction of a C-contiguous (F, 3) array: sequential over the faces
    return (areas[:, None] * normals).sum(axis=0)


def _collect(results: ContactResults, maps: _SlotMaps):
    """Forces ``f`` (C, 3) N, unnormalised normals (C, 3), slots (C, 2) (A, B; NO_SLOT if
    not a flange) and a hydroelastic flag (C,) of the contacts that touch a flange, point
    pairs first, each in its contact order."""
    f, n, slots, hydro = [], [], [], []
    for i in range(results.num_point_pair_contacts()):
        info = results.point_pair_contact_info(i)
        pair = (maps.body.get(int(info.bodyA_index()), NO_SLOT), maps.body.get(int(info.bodyB_index()), NO_SLOT))
        if pair != (NO_SLOT, NO_SLOT):
            f.append(info.contact_force())
            n.append(info.point_pair().nhat_BA_W)
            slots.append(pair)
            hydro.append(False)
    n_hydro = results.num_hydroelastic_contacts()
    if n_hydro and maps.inspector is None:
        raise RuntimeError("TactileSensor needs the scene graph inspector for hydroelastic contact")
    for i in range(n_hydro):
        info = results.hydroelastic_contact_info(i)
        surface = info.contact_surface()
        pair = (maps.geometry_slot(surface.id_M()), maps.geometry_slot(surface.id_N()))
        if pair != (NO_SLOT, NO_SLOT):
            # force on B is -f_A; the slot sums are magnitudes, so the sign is irrelevant
            f.append(-np.asarray(info.F_Ac_W().translational()))
            n.append(_mean_normal_sum(surface))
            slots.append(pair)
            hydro.append(True)
    return f, n, slots, hydro


def flange_forces(results: ContactResults, maps: _SlotMaps) -> FlangeForces:
    """Normal and tangential force sums per slot, from one ContactResults (see the module)."""
    f, n, slots, hydro = _collect(results, maps)
    normal, tangential = np.zeros(maps.k), np.zeros(maps.k)
    if f:
        F, N = np.array(f, dtype=float).reshape(-1, 3), np.array(n, dtype=float).reshape(-1, 3)
        S, is_hydro = np.array(slots, dtype=int).reshape(-1, 2), np.array(hydro, dtype=bool)
        norm = np.sqrt((N * N).sum(axis=1))
        keep = ~is_hydro | (norm > 0.0)
        N = np.where(is_hydro[:, None], N / np.where(norm > 0.0, norm, 1.0)[:, None], N)
        F, N, S = F[keep], N[keep], S[keep]
        fn_signed = (F * N).sum(axis=1)
        T = F - fn_signed[:, None] * N
        fn, ft = np.abs(fn_signed), np.sqrt((T * T).sum(axis=1))
        # both bodies of a contact, in contact order (A then B), as the reference adds them
        flat, touched = S.ravel(), S.ravel() != NO_SLOT
        normal = np.bincount(flat[touched], weights=np.repeat(fn, 2)[touched], minlength=maps.k)
        tangential = np.bincount(flat[touched], weights=np.repeat(ft, 2)[touched], minlength=maps.k)
    normal.setflags(write=False)
    tangential.setflags(write=False)
    return FlangeForces(normal=normal, tangential=tangential)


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
