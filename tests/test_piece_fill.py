"""ncgrasp.planning.grasp.piece_fill: depth of points inside a union of convex pieces (analytic answers)."""
import numpy as np
import pytest
import trimesh

from ncgrasp.planning.grasp.piece_fill import (concave_edge_fill, concave_edge_points, depth_in_pieces, fill_summary,
                                 object_concave_edge_fill, piece_planes)


def _box(lo, hi):
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])


def test_depth_in_one_box_is_distance_to_nearest_face():
    planes = piece_planes([_box([0, 0, 0], [1, 2, 3])])
    pts = np.array([[0.5, 1.0, 1.5], [0.1, 1.0, 1.5], [0.5, 1.9, 0.2], [1.3, 1.0, 1.5], [0.5, 1.0, -0.25]])
    np.testing.assert_allclose(depth_in_pieces(pts, planes), [0.5, 0.1, 0.1, -0.3, -0.25], atol=1e-12)


def test_union_takes_the_deepest_piece():
    planes = piece_planes([_box([0, 0, 0], [1, 1, 1]), _box([0.9, 0, 0], [3, 1, 1])])
    d = depth_in_pieces(np.array([[0.95, 0.5, 0.5], [2.0, 0.5, 0.5], [-1.0, 0.5, 0.5]]), planes)
    np.testing.assert_allclose(d, [0.05, 0.5, -1.0], atol=1e-12)


def test_l_shape_pieces_at_the_concave_edge():
    """An L-shaped solid (two boxes) has one concave edge; pieces equal to the two boxes
    meet the mesh there (depth 0); a piece covering the notch fills it by the notch depth."""
    a = trimesh.creation.box(bounds=[[0, 0, 0], [2, 1, 1]])
    b = trimesh.creation.box(bounds=[[0, 0, 1], [1, 1, 2]])
    L = trimesh.boolean.union([a, b], engine="manifold")
    pts = concave_edge_points(L, spacing=0.1)
    assert len(pts) >= 11
    np.testing.assert_allclose(pts[:, [0, 2]], np.tile([1.0, 1.0], (len(pts), 1)), atol=1e-9)
    exact = concave_edge_fill(L, piece_planes([_box([0, 0, 0], [2, 1, 1]), _box([0, 0, 1], [1, 1, 2])]), 0.1)
    np.testing.assert_allclose(exact.depth, 0.0, atol=1e-12)
    # one piece = the convex hull of the L: the concave edge (along y in [0, 1]) lies sqrt(2)/2
    # below the hull's slanted face and y, 1 - y from its end faces
    hull = concave_edge_fill(L, piece_planes([np.asarray(L.vertices)]), 0.1)
    y = hull.points[:, 1]
    np.testing.assert_allclose(hull.depth, np.minimum(np.sqrt(0.5), np.minimum(y, 1 - y)), atol=1e-9)
    s = hull.summary(over=0.25)
    assert s["n"] == len(pts) and s["share_over"] == pytest.approx(np.mean(np.minimum(y, 1 - y) > 0.25))


def test_convex_mesh_has_no_concave_edge_points():
    assert concave_edge_points(trimesh.creation.box()).shape == (0, 3)
    assert fill_summary(np.zeros(0))["median_mm"] is None


def test_shipped_objects_are_measured():
    """The measurement runs on the shipped objects (the ≤ 0.5 mm target is a geometry test
    of its own, not here); every concave object has concave-edge points."""
    for name in ("duck", "bottle", "doralogo"):
        r = object_concave_edge_fill(name)
        assert len(r.depth) > 0 and np.all(np.isfinite(r.depth))


def test_bad_input():
    with pytest.raises(ValueError):
        piece_planes([])
    with pytest.raises(ValueError):
        depth_in_pieces(np.zeros((3, 2)), piece_planes([_box([0, 0, 0], [1, 1, 1])]))


def test_piece_fill_markdown_rows():
    from ncgrasp.experiments.labs.piece_fill import markdown

    md = markdown([("duck", "concave-edge points", fill_summary(np.array([0.002, -0.001, 0.0005]))),
                   ("box", "nc contacts", fill_summary(np.zeros(0)))])
    assert "| duck | concave-edge points | +0.50 / +1.70 / +2.00 | 33 % | 3 |" in md
    assert "| box | nc contacts | — |" in md


def test_a_probe_grasp_count_plans_in_memory_not_in_the_cache(tmp_path, monkeypatch, capsys):
    """``piece-fill --grasps N`` other than the station's count is a probe: it plans the
    databases it measures in memory and leaves nothing in the user's cache (issue 27)."""
    from ncgrasp.experiments.cli import main

    cache = tmp_path / "cache"
    cache.mkdir()
    monkeypatch.setenv("NCGRASP_CACHE_DIR", str(cache))
    assert main(["piece-fill", "--objects", "box", "--planners", "random", "--grasps", "3"]) == 0
    assert "| box | random contacts (3 grasps) |" in capsys.readouterr().out
    assert list(cache.iterdir()) == []
