"""The objects' convex pieces thinned by vertex removal (models/objects/simplify.py): bounded inward
error, never outward, seams kept; and the committed pieces against the parts they came from."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from ncgrasp.models.objects import simplify
from ncgrasp.models.real_hand_hull import MAX_DROP

#: m, a point this far outside a hull counts as inside it (the OBJ's 9-12 significant digits)
ROUNDING = 1e-9


def _cylinder(radius: float, z0: float, z1: float, segments: int = 64) -> np.ndarray:
    """(2 segments, 3) [m]: the rim vertices of a tessellated cylinder about z."""
    a = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    ring = np.stack([radius * np.cos(a), radius * np.sin(a)], axis=1)
    return np.vstack([np.column_stack([ring, np.full(segments, z)]) for z in (z0, z1)])


def _sphere(radius: float, n: int = 600) -> np.ndarray:
    """(n, 3) [m]: a Fibonacci sphere's points (all of them hull vertices)."""
    k = np.arange(n) + 0.5
    polar, azimuth = np.arccos(1 - 2 * k / n), np.pi * (1 + 5 ** 0.5) * k
    return radius * np.column_stack([np.sin(polar) * np.cos(azimuth), np.sin(polar) * np.sin(azimuth),
                                     np.cos(polar)])


def _inside(points: np.ndarray, hull_points: np.ndarray) -> np.ndarray:
    """(n,) [m]: how far each point lies outside the hull's facet planes (<= 0: inside)."""
    planes = ConvexHull(hull_points).equations
    return (points @ planes[:, :3].T + planes[:, 3]).max(axis=1)


def test_a_sphere_loses_vertices_within_the_tolerance_and_never_grows():
    """A 30 mm sphere of 600 points at 0.5 mm: far fewer vertices; every original point within the
    tolerance (plus sliver_free's MAX_DROP) of the new hull; the new hull inside the old one; and the
    error is not far below the tolerance (the simplifier uses its budget)."""
    original = _sphere(0.03)
    thinned = simplify.simplify_piece(original, simplify.PIECE_TOLERANCE)
    assert len(thinned) < 0.5 * len(original)
    error = simplify.deviation(original, thinned)
    assert error.max() <= simplify.PIECE_TOLERANCE + MAX_DROP
    assert error.max() > 0.5 * simplify.PIECE_TOLERANCE
    assert _inside(thinned, original).max() <= ROUNDING


def test_a_tighter_tolerance_keeps_more_vertices():
    original = _sphere(0.03)
    loose = simplify.simplify_piece(original, 0.5e-3)
    tight = simplify.simplify_piece(original, 0.3e-3)
    assert len(loose) < len(tight) < len(original)
    assert simplify.deviation(original, tight).max() <= 0.3e-3 + MAX_DROP


def test_deviation_is_the_exact_distance_outside_a_hull():
    """A unit-cube hull [m]: a point 2 mm beyond a face is 2 mm out, one beyond an edge by (3, 4) mm
    is 5 mm out, an inside point 0."""
    cube = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
    points = np.array([[0.5, 0.5, 1.002], [0.5, 1.003, 1.004], [0.5, 0.5, 0.5]])
    assert simplify.deviation(points, cube) == pytest.approx([0.002, 0.005, 0.0], abs=1e-9)


def test_a_neck_on_a_body_keeps_its_seam_ring():
    """A bottle-like pair: a 20 mm neck (64 segments) standing on a 40 mm body. The neck's bottom ring
    lies on the body's top face: those 64 vertices are seam vertices and survive, while its top ring,
    on nothing, is thinned. Negative control: thinned without its seam, the bottom ring loses vertices
    too (a gap between neck and body)."""
    body, neck = _cylinder(0.04, 0.0, 0.05), _cylinder(0.02, 0.05, 0.08)
    seam = simplify.seam_vertices(neck, [body])
    assert seam.sum() == 64 and np.all(np.isclose(neck[seam, 2], 0.05))
    assert not simplify.seam_vertices(body, [neck]).any()
    thinned_body, thinned_neck = simplify.simplify_pieces([body, neck])
    bottom = np.isclose(thinned_neck[:, 2], 0.05)
    assert bottom.sum() == 64
    assert (~bottom).sum() < 64
    assert len(thinned_body) < len(body)
    alone = simplify.simplify_piece(neck, simplify.PIECE_TOLERANCE)
    assert np.isclose(alone[:, 2], 0.05).sum() < 64


def test_invalid_arguments_are_refused():
    with pytest.raises(ValueError, match="tolerance must be positive"):
        simplify.simplify_piece(_sphere(0.01, 50), 0.0)
    with pytest.raises(ValueError, match="fixed has shape"):
        simplify.simplify_piece(_sphere(0.01, 50), 1e-3, fixed=np.zeros(3, bool))


def _committed_and_original_pieces():
    """{name: (committed pieces, the decomposition's pieces before thinning)}, vertex arrays [m]."""
    from ncgrasp import models
    from ncgrasp.models.objects import generate, names

    root = models.package_root() / "objects"
    out = {}
    for name in names():
        mesh, shape = generate.build_mesh(name)
        original = [v for v, _ in generate.decompose(name, mesh, shape)]
        committed = [generate.read_obj(p)[0] for p in sorted((root / name).glob("collision_*.obj"))]
        out[name] = committed, original
    return out


def test_committed_pieces_lie_within_the_tolerance_inside_their_parts():
    """Every shipped object's pieces against the decomposition's pieces before thinning: inside them
    (never overfilling), every original vertex within PIECE_TOLERANCE + MAX_DROP, and the vertices an
    original piece shares with another piece all kept."""
    pytest.importorskip("manifold3d", reason="rebuilding the unthinned pieces needs the models extra")
    pytest.importorskip("coacd", reason="rebuilding the unthinned pieces needs the models extra")
    for name, (committed, original) in _committed_and_original_pieces().items():
        assert len(committed) == len(original), name
        hulls = [simplify.hull_vertices(o) for o in original]
        for k, (new, old) in enumerate(zip(committed, hulls)):
            assert _inside(new, old).max() <= ROUNDING, f"{name} piece {k} grows"
            error = simplify.deviation(old, new).max()
            assert error <= simplify.PIECE_TOLERANCE + MAX_DROP, f"{name} piece {k}: {error * 1e3:.3f} mm"
            seam = old[simplify.seam_vertices(old, hulls[:k] + hulls[k + 1:])]
            if len(seam):
                gap = np.min(np.linalg.norm(seam[:, None, :] - new[None, :, :], axis=2), axis=1)
                assert gap.max() <= ROUNDING * 10, f"{name} piece {k} lost a seam vertex"
