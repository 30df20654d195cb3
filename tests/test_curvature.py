"""kappa (the paper's nabla g'_v) against analytic values, and concave-edge detection.

Stated mesh tolerance: |kappa_mesh - kappa_analytic| <= 6 % of |kappa_analytic|
(or 6 % of 1/R where the analytic value is 0), on a coarse and a fine
tessellation of each shape, with h = 0.01 m.
"""
import numpy as np
import pytest
import trimesh

from ncgrasp.planning.metric import curvature
from ncgrasp.planning.metric.friction import contact_frame, tangent_directions

MESH_RTOL = 0.06
H = 0.01


@pytest.mark.parametrize("alpha", [0.0, 0.5, 2.0, 4.0])
def test_parabola_height_function_gives_2alpha(alpha):
    k = curvature.kappa_height_function(lambda x: alpha * x[:, 0] ** 2, [1.0, -1.0], h=0.001)
    np.testing.assert_allclose(k, [2 * alpha, 2 * alpha], rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("alpha", [0.5, 2.0, 4.0])
def test_cubic_height_function_gives_pm_3alpha_h(alpha):
    h = 0.001
    k = curvature.kappa_height_function(lambda x: alpha * x[:, 0] ** 3, [1.0, -1.0], h=h)
    np.testing.assert_allclose(k, [3 * alpha * h, -3 * alpha * h], rtol=1e-6)


@pytest.mark.parametrize("alpha", [0.5, 2.0, 4.0])
def test_implicit_curves_match_the_paper(alpha):
    c, h = 2.0, 0.001
    v = np.array([[0.0, 1.0], [0.0, -1.0]])
    # right boundary of the parabola object, x = alpha y^2 + c; outside is phi > 0
    k = curvature.kappa_implicit(lambda p: p[:, 0] - (alpha * p[:, 1] ** 2 + c), [c, 0.0], v, h=h)
    np.testing.assert_allclose(k, [2 * alpha, 2 * alpha], rtol=1e-6)
    # left boundary of the cubic object, x = alpha y^3 - c, outward normal -x
    k = curvature.kappa_implicit(lambda p: (alpha * p[:, 1] ** 3 - c) - p[:, 0], [-c, 0.0], v, h=h)
    np.testing.assert_allclose(k, [-3 * alpha * h, 3 * alpha * h], rtol=1e-5)


def test_implicit_sphere_and_cylinder_are_convex():
    R = 0.05
    rng = np.random.default_rng(3)
    for _ in range(5):
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        _, u, w = contact_frame(n)
        V = tangent_directions(u, w, 8)
        k = curvature.kappa_implicit(lambda p: np.linalg.norm(p, axis=1) - R, R * n, V, h=H)
        assert np.all(k <= 0)
        np.testing.assert_allclose(k, -1 / np.sqrt(R**2 - H**2), rtol=5e-3)  # O(delta^2) difference error
        kc = curvature.kappa_implicit(lambda p: np.linalg.norm(p[:, :2], axis=1) - R,
                                      R * np.array([n[0], n[1], 0]) / np.linalg.norm(n[:2]), V, h=H)
        assert np.all(kc <= 1e-9)


def _directions(n, m=8):
    _, u, w = contact_frame(n)
    return tangent_directions(u, w, m)


@pytest.mark.parametrize("subdivisions", [3, 5])
def test_mesh_sphere_matches_analytic(subdivisions):
    R = 0.05
    mesh = trimesh.creation.icosphere(subdivisions, radius=R)
    expected = -1 / np.sqrt(R**2 - H**2)  # g = -(R - sqrt(R^2 - s^2)), g'(h) = -h / sqrt(R^2 - h^2)
    rng = np.random.default_rng(subdivisions)
    for _ in range(3):
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        p, _, _ = trimesh.proximity.closest_point_naive(mesh, [R * n])
        k = curvature.mesh_kappa(mesh, p[0], n, _directions(n), h=H)
        assert np.all(k <= 0)
        np.testing.assert_allclose(k, expected, rtol=MESH_RTOL)


@pytest.mark.parametrize("sections", [32, 128])
def test_mesh_cylinder_matches_analytic(sections):
    R = 0.03
    mesh = trimesh.creation.cylinder(radius=R, height=0.2, sections=sections)
    phi = 0.3
    n = np.array([np.cos(phi), np.sin(phi), 0.0])
    p, _, _ = trimesh.proximity.closest_point_naive(mesh, [R * n])
    V = np.array([[0, 0, 1.0], [-np.sin(phi), np.cos(phi), 0], [0, 0, -1.0], [np.sin(phi), -np.cos(phi), 0]])
    k = curvature.mesh_kappa(mesh, p[0], n, V, h=H)
    around = -1 / np.sqrt(R**2 - H**2)
    np.testing.assert_allclose(k[[1, 3]], around, rtol=MESH_RTOL)
    assert np.all(np.abs(k[[0, 2]]) <= MESH_RTOL / R)
    assert np.all(k <= MESH_RTOL / R)


@pytest.mark.parametrize("sections", [(32, 16), (128, 64)])
def test_mesh_torus_inner_side_is_concave_around_the_axis(sections):
    R, r = 0.06, 0.02
    mesh = trimesh.creation.torus(R, r, major_sections=sections[0], minor_sections=sections[1])
    p = np.array([R - r, 0.0, 0.0])
    n = np.array([-1.0, 0.0, 0.0])  # outward normal of the inner equator points to the axis
    V = np.array([[0, 1.0, 0], [0, 0, 1.0], [0, -1.0, 0], [0, 0, -1.0]])
    k = curvature.mesh_kappa(mesh, p, n, V, h=H)
    rho = R - r
    np.testing.assert_allclose(k[[0, 2]], 1 / np.sqrt(rho**2 - H**2), rtol=MESH_RTOL)  # concave: > 0
    np.testing.assert_allclose(k[[1, 3]], -1 / np.sqrt(r**2 - H**2), rtol=MESH_RTOL)   # convex tube


@pytest.mark.parametrize("nz", [31, 121])
def test_mesh_waist_is_concave_along_the_axis(nz):
    # surface of revolution r(z) = r0 + b z^2: along z the height is g = b s^2, kappa = 2b
    r0, b = 0.02, 20.0
    z = np.linspace(-0.03, 0.03, nz)
    profile = np.vstack([[0, z[0]], np.column_stack([r0 + b * z**2, z]), [0, z[-1]]])
    mesh = trimesh.creation.revolve(profile, sections=64)
    k = curvature.mesh_kappa(mesh, [r0, 0, 0], [1.0, 0, 0], [[0, 0, 1.0], [0, 0, -1.0]], h=H)
    np.testing.assert_allclose(k, 2 * b, rtol=MESH_RTOL)


def test_mesh_kappa_rejects_bad_input():
    mesh = trimesh.creation.icosphere(2, radius=0.05)
    with pytest.raises(ValueError):
        curvature.mesh_kappa(mesh, [0, 0, 0.05], [0, 0, 1.0], [[0, 0, 1.0]], h=H)  # direction = normal
    with pytest.raises(ValueError):
        curvature.mesh_kappa(mesh, [0, 0, 0.05], [0, 0, 1.0], [[1.0, 0, 0]], h=-1.0)


# ---------------------------------------------------------------- concave edges

def _l_shape():
    """Extruded L polygon (0,0)(2,0)(2,1)(1,1)(1,2)(0,2), height 1; inner corner at (1, 1)."""
    P = np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]], dtype=float)
    V = np.vstack([np.column_stack([P, np.zeros(6)]), np.column_stack([P, np.ones(6)])])
    cap = [(0, 1, 2), (0, 2, 3), (0, 3, 4), (0, 4, 5)]
    F = [(a + 6, b + 6, c + 6) for a, b, c in cap] + [(a, c, b) for a, b, c in cap]
    for i in range(6):
        j = (i + 1) % 6
        F += [(i, j, j + 6), (i, j + 6, i + 6)]
    mesh = trimesh.Trimesh(V, np.array(F))
    assert mesh.is_volume
    return mesh


@pytest.mark.parametrize("mesh", [trimesh.creation.box((0.1, 0.2, 0.3)),
                                  trimesh.creation.icosphere(3, radius=0.05),
                                  trimesh.creation.cylinder(0.03, 0.1, sections=32)])
def test_no_concave_edges_on_convex_shapes(mesh):
    assert len(curvature.concave_edges(mesh)) == 0


def test_l_shape_inner_corner_is_the_only_concave_edge():
    ce = curvature.concave_edges(_l_shape())
    assert len(ce) == 1
    np.testing.assert_allclose(ce.points[0][:, :2], [[1, 1], [1, 1]])
    np.testing.assert_allclose(sorted(ce.points[0][:, 2]), [0, 1])
    np.testing.assert_allclose(ce.dihedral_angles, [np.pi / 2])
    # the two face normals are the walls' outward normals -y (wall (2,1)-(1,1)) and -x (wall (1,1)-(1,2))
    got = sorted(map(tuple, np.round(ce.face_normals[0], 12)))
    assert got == sorted([(0.0, 1.0, 0.0), (1.0, 0.0, 0.0)])


def test_annulus_concave_edges_are_the_inner_wall():
    mesh = trimesh.creation.annulus(r_min=0.02, r_max=0.04, height=0.02, sections=24)
    ce = curvature.concave_edges(mesh)
    assert len(ce) == 24
    np.testing.assert_allclose(np.linalg.norm(ce.points[..., :2], axis=2), 0.02, rtol=1e-9)
    np.testing.assert_allclose(ce.dihedral_angles, 2 * np.pi / 24, rtol=1e-6)
    # threshold above the bending angle: none
    assert len(curvature.concave_edges(mesh, angle_threshold=np.deg2rad(20))) == 0
    # sampling stays on the inner wall and is reproducible
    pts, idx = ce.sample(np.random.default_rng(7), size=50)
    np.testing.assert_allclose(np.linalg.norm(pts[:, :2], axis=1), 0.02, rtol=0.02)
    pts2, _ = ce.sample(np.random.default_rng(7), size=50)
    np.testing.assert_array_equal(pts, pts2)


def test_figure_eight_has_concave_edges_at_the_waist():
    # two overlapping cylinders' union outline ("eight") extruded: concave where the circles meet
    n = 64
    th = np.linspace(0, 2 * np.pi, n, endpoint=False)
    c1 = np.column_stack([-0.015 + 0.02 * np.cos(th), 0.02 * np.sin(th)])
    c2 = np.column_stack([0.015 + 0.02 * np.cos(th), 0.02 * np.sin(th)])
    outline = np.vstack([c1[np.linalg.norm(c1 - [0.015, 0], axis=1) > 0.02],
                         c2[np.linalg.norm(c2 - [-0.015, 0], axis=1) > 0.02]])
    ang = np.arctan2(outline[:, 1], outline[:, 0])
    outline = outline[np.argsort(ang)]
    k = outline.shape[0]
    V = np.vstack([np.column_stack([outline, np.zeros(k)]), np.column_stack([outline, np.full(k, 0.01)]),
                   [[0, 0, 0], [0, 0, 0.01]]])
    F = []
    for i in range(k):
        j = (i + 1) % k
        F += [(i, j, j + k), (i, j + k, i + k), (2 * k, j, i), (2 * k + 1, i + k, j + k)]
    mesh = trimesh.Trimesh(V, np.array(F))
    assert mesh.is_volume
    ce = curvature.concave_edges(mesh)
    assert len(ce) >= 2
    # all concave edges are vertical lines at the two waists: x ~ 0, |y| ~ the circles' intersection
    np.testing.assert_allclose(ce.points[:, 0, :2], ce.points[:, 1, :2])
    np.testing.assert_allclose(ce.points[:, :, 0], 0.0, atol=0.004)
    np.testing.assert_allclose(np.abs(ce.points[:, :, 1]), np.sqrt(0.02**2 - 0.015**2), atol=0.002)
    assert np.any(ce.points[:, 0, 1] > 0) and np.any(ce.points[:, 0, 1] < 0)


def test_mesh_kappa_near_the_end_of_long_thin_faces():
    # the side triangles of this cylinder span its whole height; near the top their centroids are far
    # from p while the cap's are close, and the horizontal section must still start on the side
    R = 0.03
    mesh = trimesh.creation.cylinder(radius=R, height=0.2, sections=32)
    n = np.array([np.cos(0.1), np.sin(0.1), 0.0])
    p, _, _ = trimesh.proximity.closest_point_naive(mesh, [R * n + [0, 0, 0.09]])
    k = curvature.mesh_kappa(mesh, p[0], n, [[-np.sin(0.1), np.cos(0.1), 0.0], [0, 0, -1.0]], h=H)
    assert k[0] == pytest.approx(-1 / np.sqrt(R**2 - H**2), rel=MESH_RTOL)
    assert abs(k[1]) <= MESH_RTOL / R


def test_height_function_saddle_3d():
    a, b = 3.0, 5.0
    d = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [np.sqrt(0.5), np.sqrt(0.5)]])
    k = curvature.kappa_height_function(lambda x: a * x[:, 0] ** 2 - b * x[:, 1] ** 2, d, h=H)
    np.testing.assert_allclose(k, [2 * a, -2 * b, 2 * a, a - b], rtol=1e-9)


def test_implicit_torus_inner_side_3d():
    R, r = 0.06, 0.02
    phi = lambda p: (np.linalg.norm(p[:, :2], axis=1) - R) ** 2 + p[:, 2] ** 2 - r**2  # noqa: E731
    # a small difference step: h / r = 0.5 makes the default delta = h / 4 visibly inexact here
    k = curvature.kappa_implicit(phi, [R - r, 0.0, 0.0], [[0, 1.0, 0], [0, 0, 1.0]], h=H, delta=H / 50)
    assert k[0] == pytest.approx(1 / np.sqrt((R - r) ** 2 - H**2), rel=5e-3)   # concave around the axis
    assert k[1] == pytest.approx(-1 / np.sqrt(r**2 - H**2), rel=5e-3)         # convex tube


def _surface_points(mesh, n, seed):
    from ncgrasp.planning.grasp.mesh_geometry import closest_points

    P, _ = trimesh.sample.sample_surface(mesh, n, seed=seed)
    cp, _, _, nrm = closest_points(mesh, P)
    return cp, nrm


def test_mesh_kappa_fast_path_equals_the_reference_path():
    """The default (ncgrasp.planning.metric.section_batch: lockstep walks, padded post-processing) gives the reference values."""
    from ncgrasp.planning.metric.mesh_section import section_kappa
    from ncgrasp.planning.metric.section_batch import section_kappa_one

    rng = np.random.default_rng(11)
    meshes = [trimesh.creation.icosphere(subdivisions=3, radius=0.04),
              trimesh.creation.torus(major_radius=0.05, minor_radius=0.02, major_sections=48, minor_sections=24)]
    for mesh in meshes:
        P, N = _surface_points(mesh, 12, seed=int(rng.integers(1 << 30)))
        for p, n in zip(P, N):
            _, u, w = contact_frame(n)
            dirs = tangent_directions(u, w, 8)
            for win in (None, 0.004):
                ref = section_kappa(mesh, p, n, dirs, H, win)
                fast = section_kappa_one(mesh, p, n, dirs, H, win)
                np.testing.assert_allclose(fast, ref, rtol=0, atol=1e-12)


def test_mesh_kappa_on_the_bottles_vertices_and_edges():
    """Points exactly on the bottle's vertices and on its long side edges get a section in every direction.

    (The reported "section plane does not cut the mesh" on the bottle's long faces does not
    reproduce since the start-face search by distance lower bound, ffc3ac9; this guards it.)"""
    from ncgrasp.planning.grasp.database_cache import resolve_object
    from ncgrasp.planning.grasp.mesh_geometry import closest_points

    mesh = resolve_object("bottle").mesh
    rng = np.random.default_rng(4)
    long_edges = np.flatnonzero(mesh.edges_unique_length > 0.03)
    assert len(long_edges) > 0
    E = mesh.edges_unique[rng.choice(long_edges, 12)]
    t = rng.random(12)[:, None]
    P = np.concatenate([mesh.vertices[E[:, 0]] * (1 - t) + mesh.vertices[E[:, 1]] * t,
                        mesh.vertices[rng.integers(0, len(mesh.vertices), 8)]])
    cp, _, _, nrm = closest_points(mesh, P)
    for p, n in zip(cp, nrm):
        _, u, w = contact_frame(n)
        k = curvature.mesh_kappa(mesh, p, n, tangent_directions(u, w, 8), h=H)
        assert k.shape == (8,) and np.all(np.isfinite(k))
