"""Constructive geometry of the five test objects (manifold3d CSG).

Each builder returns a :class:`manifold3d.Manifold` in the object frame O
(metres; origin at the centre of the footprint on the resting face, +z up),
the concavity probe points of the object and, where the construction gives
them, its *convex parts*: convex solids whose union is exactly the object
(the primitives a CSG union was made of, or slabs of a solid of revolution
cut at its concave creases). A probe lies in a concave region: outside the
solid but inside its convex hull, so a collision geometry that "fills" the
concavity (like the convex hull would) contains it.

Only :mod:`ncgrasp.models.objects.generate` imports this module (it needs the
``models`` extra: manifold3d).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from manifold3d import CrossSection, Manifold

#: Circular segments of a full circle (controls the triangle count).
SEGMENTS = 48


@dataclass(frozen=True)
class Shape:
    """A solid and its concavity probes.

    Attributes
    ----------
    solid : Manifold
        The object, in O [m].
    probes : tuple of (3,) tuples
        Points p_OP in the concavities [m] (empty for convex objects).
    concave : bool
        Whether the object is meant to have negative-curvature regions.
    parts : tuple of Manifold
        Convex solids whose union is ``solid`` (its constructive convex
        decomposition, checked by :mod:`ncgrasp.models.objects.generate`); empty for
        a convex solid (its hull is its one piece) and when the construction
        gives none (the generator then runs CoACD).
    """

    solid: Manifold
    probes: tuple[tuple[float, float, float], ...]
    concave: bool
    parts: tuple[Manifold, ...] = ()


def _ellipsoid(center, semi_axes, segments: int = SEGMENTS) -> Manifold:
    return Manifold.sphere(1.0, segments).scale(tuple(semi_axes)).translate(tuple(center))


def duck() -> Shape:
    """A rubber-duck shape: ellipsoid body (flat bottom), neck, head, beak, tail.

    Concavity: the neck, a 1 cm tall waist (radius 12 mm) between the body
    (top at z ~ 45 mm) and the head (sphere r = 21 mm centred at z = 72 mm).
    Convex parts: the five primitives, each cut at z = 0.
    """
    body_c = (0.0, 0.0, 0.021)
    body = _ellipsoid(body_c, (0.045, 0.032, 0.027), 64)
    neck = Manifold.cylinder(0.030, 0.012, 0.012, SEGMENTS).translate((0.022, 0.0, 0.035))
    head = _ellipsoid((0.024, 0.0, 0.072), (0.021, 0.021, 0.021), SEGMENTS)
    beak = _ellipsoid((0.046, 0.0, 0.067), (0.014, 0.010, 0.005), 32)
    tail = _ellipsoid((-0.042, 0.0, 0.033), (0.012, 0.009, 0.009), 32)
    primitives = [body, neck, head, beak, tail]
    solid = Manifold.batch_boolean(primitives, _union())
    solid = solid.trim_by_plane((0.0, 0.0, 1.0), 0.0)  # flat bottom at z = 0
    parts = tuple(p.trim_by_plane((0.0, 0.0, 1.0), 0.0) for p in primitives)
    probes = ((0.022, 0.0165, 0.050), (0.022, -0.0165, 0.050))
    return Shape(solid, probes, True, parts)


def bottle() -> Shape:
    """A bottle: cylinder body, rounded shoulder, neck (r = 12 mm) and a cap ring (r = 16 mm).

    Concavity: the neck between the shoulder (z < 88 mm) and the cap ring
    (z > 102 mm). Convex parts: the slabs below the neck, of the neck and of
    the cap ring (cut at the concave creases z = 88 mm and z = 102 mm; the
    profile's radius is a concave function of z within each slab).
    """
    r_body, r_neck, r_cap = 0.030, 0.012, 0.016
    z_shoulder, z_neck, z_cap0, z_cap1 = 0.064, 0.088, 0.102, 0.114
    profile = [(0.0, 0.0), (r_body - 0.003, 0.0), (r_body, 0.003), (r_body, z_shoulder)]
    for t in np.linspace(0.0, np.pi / 2, 9)[1:]:
        profile.append((r_neck + (r_body - r_neck) * np.cos(t), z_shoulder + (z_neck - z_shoulder) * np.sin(t)))
    profile += [(r_neck, z_cap0), (r_cap, z_cap0 + 0.001), (r_cap, z_cap1 - 0.001),
                (r_cap - 0.001, z_cap1), (0.0, z_cap1)]
    xsec = CrossSection([[(float(r), float(z)) for r, z in profile]])
    # revolve() sweeps the cross-section's (x, y) = (r, z) about the y axis and
    # puts it along z; it yields the solid of revolution about z.
    solid = Manifold.revolve(xsec, 64)
    cuts = (z_neck, z_cap0)
    parts = tuple(_slab(solid, lo, hi) for lo, hi in zip((None, *cuts), (*cuts, None)))
    probes = ((0.0165, 0.0, 0.095), (-0.0165, 0.0, 0.095), (0.0, 0.0165, 0.095))
    return Shape(solid, probes, True, parts)


#: DoraLogo dimensions [m]: an eight (two overlapping discs) with a rim around its middle
DORALOGO = {"body_radius": 0.027, "rim_radius": 0.032, "lobe_offset": 0.020,
            "height": 0.036, "rim_bottom": 0.014, "rim_top": 0.022}


def _eight(radius: float, offset: float) -> CrossSection:
    """Two discs of ``radius`` centred at x = -offset and x = +offset (96 segments each)."""
    return CrossSection.circle(radius, 96).translate((-offset, 0.0)) + CrossSection.circle(radius, 96).translate((offset, 0.0))


def doralogo() -> Shape:
    """The DoraLogo: an eight-shaped block 36 mm thick with a rim around its middle.

    The paper's logo was picked from a bin by the real hand 9 times in 10, so it is
    thick enough for a grasp from above and its concave regions are reachable from
    above.  Here: two overlapping discs (r = 27 mm, centres 40 mm apart) extruded
    36 mm, and a 5 mm rim (r = 32 mm) at mid-height (z = 14 ... 22 mm), the same on
    either face, so the logo offers the same from whichever face it lands on.

    Concavities (negative curvature): the step where the rim's top meets the upper
    body (a horizontal inner corner all around, open upwards; the one under the rim
    opens downwards), and the vertical inner corners at the waist (x = 0) of the
    upper body, the rim and the lower body. Convex parts: per lobe, its disc of the
    body and its disc of the rim (four cylinders).
    """
    d = DORALOGO
    body = Manifold.extrude(_eight(d["body_radius"], d["lobe_offset"]), d["height"])
    rim = Manifold.extrude(_eight(d["rim_radius"], d["lobe_offset"]), d["rim_top"] - d["rim_bottom"])
    solid = (body + rim.translate((0.0, 0.0, d["rim_bottom"]))).refine_to_length(0.010)
    parts = tuple(Manifold.extrude(CrossSection.circle(r, 96).translate((x, 0.0)), h).translate((0.0, 0.0, z0))
                  for r, h, z0 in ((d["body_radius"], d["height"], 0.0),
                                   (d["rim_radius"], d["rim_top"] - d["rim_bottom"], d["rim_bottom"]))
                  for x in (-d["lobe_offset"], d["lobe_offset"]))
    waist = float(np.sqrt(d["body_radius"] ** 2 - d["lobe_offset"] ** 2))   # half-width at x = 0
    z_up = 0.5 * (d["rim_top"] + d["height"])
    probes = ((0.0, waist + 0.004, z_up), (0.0, -waist - 0.004, z_up),
              (-d["lobe_offset"] - d["body_radius"] - 0.002, 0.0, d["rim_top"] + 0.001),
              (d["lobe_offset"] + d["body_radius"] + 0.002, 0.0, d["rim_bottom"] - 0.001))
    return Shape(solid, probes, True, parts)


def box() -> Shape:
    """A box 80 x 60 x 50 mm (convex control object), faces refined to <= 8 mm edges."""
    solid = Manifold.cube((0.080, 0.060, 0.050), True).translate((0.0, 0.0, 0.025))
    return Shape(solid.refine_to_length(0.008), (), False)


def cylinder() -> Shape:
    """A cylinder r = 30 mm, height 90 mm (convex control object)."""
    solid = Manifold.cylinder(0.090, 0.030, 0.030, 64).refine_to_length(0.010)
    return Shape(solid, (), False)


def _slab(solid: Manifold, z_lo: float | None, z_hi: float | None) -> Manifold:
    """The part of ``solid`` with z_lo <= z <= z_hi (None = unbounded)."""
    if z_lo is not None:
        solid = solid.trim_by_plane((0.0, 0.0, 1.0), z_lo)
    if z_hi is not None:
        solid = solid.trim_by_plane((0.0, 0.0, -1.0), -z_hi)
    return solid


def _union():
    from manifold3d import OpType  # optional dependency (the models extra): only to regenerate the shipped objects
    return OpType.Add


BUILDERS = {"duck": duck, "bottle": bottle, "doralogo": doralogo, "box": box, "cylinder": cylinder}

#: Stated densities [kg/m^3] the masses come from: a rubber duck (hollow
#: vinyl, effective solid density), a partly filled plastic bottle, a 3D-printed
#: PLA logo (~50 % infill), a cardboard box of goods, a solid wooden cylinder.
DENSITIES = {"duck": 250.0, "bottle": 600.0, "doralogo": 650.0, "box": 300.0, "cylinder": 600.0}
