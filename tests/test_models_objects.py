"""Tests of the test objects (models/objects): meshes, convex pieces, SDFs, regeneration."""
from __future__ import annotations

import hashlib
import importlib.util
import json
import shutil

import numpy as np
import pytest
import trimesh
from scipy.spatial import ConvexHull

from ncgrasp import models
import ncgrasp.models.objects as objects

NAMES = objects.names()
CONCAVE = ["duck", "bottle", "doralogo"]
CONVEX = ["box", "cylinder"]


def _load(name) -> trimesh.Trimesh:
    return trimesh.load(objects.mesh_path(name), process=False, force="mesh")


def _pieces(name) -> list[ConvexHull]:
    return [ConvexHull(trimesh.load(p, process=False, force="mesh").vertices) for p in objects.collision_paths(name)]


def _winding_numbers(mesh: trimesh.Trimesh, points: np.ndarray) -> np.ndarray:
    """Generalized winding number of each point (1 inside, 0 outside a closed outward-wound mesh)."""
    tri = mesh.triangles
    out = np.empty(len(points))
    for k, p in enumerate(points):
        a, b, c = tri[:, 0] - p, tri[:, 1] - p, tri[:, 2] - p
        la, lb, lc = (np.linalg.norm(x, axis=1) for x in (a, b, c))
        num = np.einsum("ij,ij->i", a, np.cross(b, c))
        den = (la * lb * lc + np.einsum("ij,ij->i", a, b) * lc + np.einsum("ij,ij->i", b, c) * la
               + np.einsum("ij,ij->i", c, a) * lb)
        out[k] = np.sum(2 * np.arctan2(num, den)) / (4 * np.pi)
    return out


def _inside_hull(hull: ConvexHull, points: np.ndarray, margin: float = 0.0) -> np.ndarray:
    return np.all(points @ hull.equations[:, :3].T + hull.equations[:, 3] < -margin, axis=1)


def test_names_are_the_five_objects():
    assert NAMES == ["duck", "bottle", "doralogo", "box", "cylinder"]
    with pytest.raises(ValueError, match="unknown object"):
        objects.mesh_path("teapot")


@pytest.mark.parametrize("name", NAMES)
def test_mesh_is_watertight_wound_sized_and_matches_info(name):
    mesh = _load(name)
    info = objects.info(name)
    assert mesh.is_watertight and mesh.is_winding_consistent
    assert mesh.volume > 0  # outward winding
    assert mesh.volume == pytest.approx(info.volume, rel=1e-9)
    assert 0.06 - 1e-6 <= max(mesh.extents) <= 0.12
    assert np.allclose(mesh.extents, info.extents, atol=1e-9)
    assert 500 <= len(mesh.faces) <= 8000 and len(mesh.faces) == info.n_faces
    assert info.mass == pytest.approx(info.density * info.volume, rel=1e-9)
    assert np.allclose(mesh.center_mass, info.com, atol=1e-9)
    # The object rests on its bottom face: O at the footprint centre, z up.
    assert mesh.bounds[0][2] == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("name", NAMES)
def test_convex_pieces_cover_the_mesh(name):
    """Union of the pieces within 10 % of the mesh volume, by a fixed-seed Monte Carlo estimate."""
    mesh, pieces = _load(name), _pieces(name)
    info = objects.info(name)
    assert len(pieces) == info.n_pieces >= 1
    assert info.pieces_union_volume == pytest.approx(mesh.volume, rel=0.10)
    rng = np.random.default_rng(7)
    lo, hi = mesh.bounds
    pts = rng.uniform(lo - 0.002, hi + 0.002, size=(1200, 3))
    in_mesh = _winding_numbers(mesh, pts) > 0.5
    in_pieces = np.any([_inside_hull(h, pts) for h in pieces], axis=0)
    box_volume = np.prod(hi - lo + 0.004)
    mismatch = np.count_nonzero(in_mesh != in_pieces) / len(pts) * box_volume
    assert mismatch < 0.10 * mesh.volume, (name, mismatch / mesh.volume)


@pytest.mark.parametrize("name", CONCAVE)
def test_concavities_are_kept_by_the_decomposition(name):
    """Each probe in a concavity is outside the mesh, inside its hull, and outside every piece."""
    mesh, pieces = _load(name), _pieces(name)
    probes = np.array(objects.info(name).concavity_probes)
    assert objects.info(name).concave and len(probes) >= 2
    assert np.all(np.abs(_winding_numbers(mesh, probes)) < 1e-6)
    hull = ConvexHull(mesh.vertices)
    assert np.all(_inside_hull(hull, probes, margin=0.002))
    for piece in pieces:
        assert not np.any(_inside_hull(piece, probes))


def test_the_convex_hull_would_fill_the_concavities():
    """Negative control: the probe test detects geometry that fills a concavity."""
    for name in CONCAVE:
        hull = ConvexHull(_load(name).vertices)
        assert np.all(_inside_hull(hull, np.array(objects.info(name).concavity_probes)))


#: the pieces' union must lie within this of the mesh at every concave-edge point (m)
FILL_TOLERANCE = 0.0005
#: spacing of the points checked along each concave edge (m)
EDGE_POINT_SPACING = 0.0005


def _concave_edge_points(mesh) -> np.ndarray:
    """Points every <= EDGE_POINT_SPACING along the concave edges the NC planner finds, (n, 3)."""
    from ncgrasp.planning.metric import curvature
    from ncgrasp.planning.grasp.nc_planner import NCParams

    edges = curvature.concave_edges(mesh, NCParams().concave_angle)
    pts = [a + np.linspace(0.0, 1.0, max(2, int(np.ceil(np.linalg.norm(b - a) / EDGE_POINT_SPACING)) + 1))[:, None]
           * (b - a) for a, b in edges.points]
    return np.vstack(pts) if pts else np.zeros((0, 3))


def _union_fill(hulls: list[ConvexHull], points: np.ndarray) -> np.ndarray:
    """Signed depth of points in the union of convex pieces, (n,) m.

    Inside: the largest depth inside one piece (the smallest distance to that
    piece's facet planes, exact for a convex piece), > 0: how far the pieces
    fill space beyond a surface point. Outside every piece: minus the exact
    distance to the nearest piece (the pieces fall short of the surface).
    """
    from ncgrasp.planning.grasp.mesh_geometry import closest_points

    depth = np.max([-(points @ h.equations[:, :3].T + h.equations[:, 3]).max(axis=1) for h in hulls], axis=0)
    out = np.flatnonzero(depth < 0)
    if len(out):
        dist = [closest_points(trimesh.Trimesh(h.points, h.simplices, process=False), points[out])[1]
                for h in hulls]
        depth[out] = -np.min(dist, axis=0)
    return depth


@pytest.mark.parametrize("name", NAMES)
def test_pieces_lie_on_the_mesh_at_every_concave_edge(name):
    """Collision pieces keep the concavities where the NC planner places finger 1.

    At every point of every concave edge (the planner's ConcaveEdges, points
    0.5 mm apart) the union of the convex pieces neither fills the concavity
    (depth inside <= FILL_TOLERANCE) nor falls short of the surface (distance
    outside <= FILL_TOLERANCE). An object without concave edges must be one
    the models call convex.
    """
    mesh = _load(name)
    points = _concave_edge_points(mesh)
    if len(points) == 0:
        assert not objects.info(name).concave, f"{name}: concave object without concave edges"
        return
    fill = _union_fill(_pieces(name), points)
    worst = int(np.argmax(np.abs(fill)))
    assert np.all(np.abs(fill) <= FILL_TOLERANCE), (
        f"{name}: pieces {1000 * fill[worst]:+.2f} mm at concave-edge point {points[worst]} "
        f"({np.count_nonzero(np.abs(fill) > FILL_TOLERANCE)} of {len(points)} points beyond "
        f"{1000 * FILL_TOLERANCE} mm)")


@pytest.mark.parametrize("name", CONCAVE)
def test_fill_check_catches_a_filled_concavity(name):
    """Negative control: the convex hull as the only piece fills the concave edges by millimetres."""
    mesh = _load(name)
    fill = _union_fill([ConvexHull(mesh.vertices)], _concave_edge_points(mesh))
    assert fill.max() > 2 * FILL_TOLERANCE, name


@pytest.mark.parametrize("name", CONVEX)
def test_convex_controls_are_one_piece_without_probes(name):
    info = objects.info(name)
    assert not info.concave and info.concavity_probes == () and info.n_pieces == 1
    mesh = _load(name)
    assert mesh.volume == pytest.approx(mesh.convex_hull.volume, rel=1e-6)


def test_concave_edges_found_only_on_the_concave_objects():
    from ncgrasp.planning.metric import curvature

    for name in NAMES:
        mesh = _load(name)
        edges = curvature.concave_edges(mesh, np.deg2rad(5.0))
        if name in CONCAVE:
            assert len(edges) > 0, name
            # ...and they are where the concavity is: near a probe.
            pts = np.asarray(edges.points).reshape(-1, 3)
            for probe in objects.info(name).concavity_probes:
                assert np.min(np.linalg.norm(pts - probe, axis=1)) < 0.015, name
        else:
            assert len(edges) == 0, name


def test_sdfs_parse_with_mesh_mass_properties_and_convex_collision():
    pydrake = pytest.importorskip("pydrake", reason="pydrake is required to parse the SDFs")
    from pydrake.geometry import Role
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
    from pydrake.systems.framework import DiagramBuilder

    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.001)
    parser = Parser(plant)
    models.register_package(parser)
    for name in NAMES:
        parser.AddModels(url=objects.sdf_url(name))
    plant.Finalize()
    inspector = scene_graph.model_inspector()
    for name in NAMES:
        info = objects.info(name)
        body = plant.GetBodyByName(info.body_name, plant.GetModelInstanceByName(info.model_name))
        M = body.default_spatial_inertia()
        assert M.IsPhysicallyValid()
        assert M.get_mass() == pytest.approx(info.mass, rel=1e-9)
        assert np.allclose(M.get_com(), info.com, atol=1e-9)
        I_com = M.Shift(M.get_com()).CalcRotationalInertia().CopyToFullMatrix3()
        assert np.allclose(I_com, np.array(info.inertia), rtol=1e-6, atol=1e-12)
        geoms = plant.GetCollisionGeometriesForBody(body)
        assert len(geoms) == info.n_pieces
        assert all(inspector.GetShape(g).__class__.__name__ == "Convex" for g in geoms)
        assert all(inspector.GetProximityProperties(g).HasProperty("material", "coulomb_friction") for g in geoms)
        visuals = inspector.GetGeometries(plant.GetBodyFrameIdOrThrow(body.index()), Role.kIllustration)
        assert [inspector.GetShape(g).__class__.__name__ for g in visuals] == ["Mesh"]
    del pydrake


def _sha(path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_committed_files_match_the_manifest():
    root = models.package_root() / "objects"
    manifest = json.loads((root / "MANIFEST.json").read_text())
    assert manifest["objects.json"] == _sha(root / "objects.json")
    on_disk = {f"{n}/{p.name}" for n in NAMES for p in (root / n).iterdir() if p.is_file()}
    assert on_disk == set(manifest["files"])
    for rel, digest in manifest["files"].items():
        assert _sha(root / rel) == digest, rel


_HAS_GENERATOR_DEPS = all(importlib.util.find_spec(m) for m in ("manifold3d", "coacd"))
_NEEDS_EXTRA = pytest.mark.skipif(not _HAS_GENERATOR_DEPS,
                                  reason="regenerating the objects needs the models extra (manifold3d, coacd)")


def _same_tool_versions() -> bool:
    """Whether the tools that wrote the committed files are the installed versions: manifold3d,
    coacd and trimesh (stages 1-2), scipy and drake (the thinning's least squares and hulls)."""
    from importlib.metadata import version

    manifest = json.loads((models.package_root() / "objects" / "MANIFEST.json").read_text())
    return all(version(tool) == manifest[f"{tool}_version"]
               for tool in ("manifold3d", "coacd", "trimesh", "scipy", "drake"))


def _assert_same_mesh_geometry(a, b, what):
    ma = trimesh.load(a, process=False, force="mesh")
    mb = trimesh.load(b, process=False, force="mesh")
    assert ma.volume == pytest.approx(mb.volume, rel=1e-6), what
    assert np.allclose(ma.bounds, mb.bounds, atol=1e-6), what


@_NEEDS_EXTRA
def test_regeneration_reproduces_meshes_sdfs_and_info(tmp_path):
    """Stages 1 (mesh) and 3 (SDF, objects.json) from the committed pieces.

    Bit-identical with the tool versions recorded in MANIFEST.json; with other
    versions of manifold3d/trimesh the meshes must agree in volume and bounds.
    """
    from ncgrasp.models.objects import generate

    root = models.package_root() / "objects"
    generate.generate(tmp_path, reuse_pieces_from=root)
    exact = _same_tool_versions()
    if exact:
        assert (tmp_path / "objects.json").read_bytes() == (root / "objects.json").read_bytes()
    for name in NAMES:
        for p in sorted((root / name).iterdir()):
            new = tmp_path / name / p.name
            if exact:
                assert new.read_bytes() == p.read_bytes(), f"{name}/{p.name}"
            elif p.suffix == ".obj":
                _assert_same_mesh_geometry(new, p, f"{name}/{p.name}")


@_NEEDS_EXTRA
@pytest.mark.slow
def test_coacd_decomposition_reproduces_the_committed_pieces(tmp_path):
    """Stage 2 (CoACD, fixed seed) on every object: the committed pieces come back.

    With the tool versions recorded in MANIFEST.json the pieces are
    bit-identical (CoACD was bit-reproducible on the development machine);
    with other versions they must still match in total volume (1 %),
    which is what the coverage/concavity tests rely on.
    """
    from ncgrasp.models.objects import generate

    root = models.package_root() / "objects"
    shutil.copy(root / "objects.json", tmp_path / "objects.json")
    shutil.copy(root / "MANIFEST.json", tmp_path / "MANIFEST.json")
    names = NAMES
    generate.generate(tmp_path, only=names)
    exact = _same_tool_versions()
    for name in names:
        new = sorted((tmp_path / name).glob("collision_*.obj"))
        old = sorted((root / name).glob("collision_*.obj"))
        if exact:  # bit-reproducible with the recorded versions
            assert [p.read_bytes() for p in new] == [p.read_bytes() for p in old], name
        v_new = sum(ConvexHull(generate.read_obj(p)[0]).volume for p in new)
        v_old = sum(ConvexHull(generate.read_obj(p)[0]).volume for p in old)
        assert v_new == pytest.approx(v_old, rel=0.01), name
        _assert_same_mesh_geometry(tmp_path / name / f"{name}.obj", root / name / f"{name}.obj", name)


def _fill_at(points: np.ndarray, pieces) -> np.ndarray:
    """Depth of each point inside the union of the convex pieces (m; < 0 outside all of them):
    max over pieces of the min over a piece's facet planes of the distance inside."""
    return np.max([np.min(-(points @ h.equations[:, :3].T + h.equations[:, 3]), axis=1) for h in pieces], axis=0)


def test_doralogo_is_watertight_with_concave_edges_at_the_rim_steps_and_the_waist():
    """The DoraLogo (models/objects/shapes.py): an eight 36 mm thick with a rim at mid-height.  Its
    concave edges are exactly the two rim steps (horizontal, at z = 14 and 22 mm, on the body's
    outline, a right angle) and the vertical inner corners of the waist (x = 0)."""
    from ncgrasp.planning.metric import curvature
    from ncgrasp.models.objects.shapes import DORALOGO as d

    mesh = _load("doralogo")
    assert mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0
    np.testing.assert_allclose(mesh.extents, [2 * (d["lobe_offset"] + d["rim_radius"]), 2 * d["rim_radius"],
                                              d["height"]], atol=1e-6)
    e = curvature.concave_edges(mesh)
    p = e.points                                                   # (E, 2, 3)
    horizontal = np.abs(p[:, 0, 2] - p[:, 1, 2]) < 1e-9
    at_step = np.isclose(p[:, 0, 2], d["rim_top"], atol=1e-9) | np.isclose(p[:, 0, 2], d["rim_bottom"], atol=1e-9)
    r_lobe = np.minimum(np.linalg.norm(p[..., :2] - [-d["lobe_offset"], 0.0], axis=2),
                        np.linalg.norm(p[..., :2] - [d["lobe_offset"], 0.0], axis=2))
    on_body = np.all(np.abs(r_lobe - d["body_radius"]) < 2e-4, axis=1)   # the 96-gon's vertices and edges
    waist = np.all(np.abs(p[..., 0]) < 1e-9, axis=1) & ~horizontal
    steps = horizontal & at_step & on_body
    assert np.all(steps | waist), "a concave edge away from the rim steps and the waist"
    assert np.allclose(np.rad2deg(e.dihedral_angles[steps]), 90.0, atol=0.5)
    for z in (d["rim_bottom"], d["rim_top"]):   # each step runs all around the body's outline
        k = steps & np.isclose(p[:, 0, 2], z, atol=1e-9)
        assert e.lengths[k].sum() == pytest.approx(_eight_perimeter(d["body_radius"], d["lobe_offset"]), rel=0.01)
    assert e.lengths[waist].sum() == pytest.approx(2 * d["height"], rel=1e-6)   # both sides of the waist, full height


def _eight_perimeter(r: float, offset: float) -> float:
    """Outline length of two discs of radius r, centres 2 offset apart (each loses the arc inside the other)."""
    half = np.arccos(offset / r)          # half-angle of the arc inside the other disc
    return 2 * r * (2 * np.pi - 2 * half)


@pytest.mark.parametrize("name", ["doralogo"])
def test_convex_pieces_lie_within_half_a_mm_of_the_mesh_at_concave_edges(name):
    """Collision geometry keeps the concavity the planner targets: every concave-edge point (both ends
    and the midpoint of every edge) is at most 0.5 mm inside the union of the convex pieces."""
    from ncgrasp.planning.metric import curvature

    e = curvature.concave_edges(_load(name))
    pts = np.vstack([e.points.reshape(-1, 3), e.points.mean(axis=1)])
    assert len(pts) > 100
    assert _fill_at(pts, _pieces(name)).max() <= 0.5e-3
