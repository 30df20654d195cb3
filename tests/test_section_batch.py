"""The batched mesh-section kappa (ncgrasp.planning.metric.section_batch / section_post) equals the reference path.

The reference path is ncgrasp.planning.metric.mesh_section.section_kappa(...): every
direction walked on its own in Python, every re-walk from scratch.  The fast path
must give the same values (it is built to give bitwise the same; the tolerance
here is 1e-12 1/m) on all five shipped meshes, on random surface points, on mesh
vertices and on concave-edge points (where sections pass through vertices and
duplicate points are dropped), and must flag exactly the contacts where the
reference raises.
"""
import numpy as np
import pytest
import trimesh

from ncgrasp.planning.metric import curvature
from ncgrasp.planning.metric.friction import contact_frame, tangent_directions
from ncgrasp.planning.metric.mesh_section import section_kappa
from ncgrasp.planning.metric.section_batch import section_kappa_batch, section_kappa_one
from ncgrasp.planning.metric.section_post import interp_rows

H = curvature.DEFAULT_H


def _dirs(normals, m=8):
    out = []
    for n in normals:
        _, u, w = contact_frame(n)
        out.append(tangent_directions(u, w, m))
    return np.array(out)


def _contacts(mesh, rng, n_random):
    """Random surface points, some vertices and some concave-edge points, with their normals."""
    from ncgrasp.planning.grasp.mesh_geometry import closest_points

    P, _ = trimesh.sample.sample_surface(mesh, n_random, seed=int(rng.integers(1 << 30)))
    extra = [mesh.vertices[rng.integers(0, len(mesh.vertices), 3)]]
    ce = curvature.concave_edges(mesh)
    if len(ce):
        extra.append(ce.sample(rng, 4)[0])
        extra.append(ce.points[rng.integers(0, len(ce), 2), 0])   # concave-edge end vertices
    cp, _, _, nrm = closest_points(mesh, np.concatenate([P, *extra]))
    return cp, nrm


def _reference(mesh, P, N, D, window):
    out, ok = [], []
    for p, n, d in zip(P, N, D):
        try:
            out.append(section_kappa(mesh, p, n, d, H, window))
            ok.append(True)
        except ValueError:
            out.append(np.full(len(d), np.nan))
            ok.append(False)
    return np.array(out), np.array(ok)


@pytest.mark.parametrize("name", ["duck", "bottle", "doralogo", "box", "cylinder"])
def test_batch_equals_reference_on_the_shipped_meshes(name):
    from ncgrasp.planning.grasp.database_cache import resolve_object

    mesh = resolve_object(name).mesh
    rng = np.random.default_rng(sum(map(ord, name)))
    P, N = _contacts(mesh, rng, 14)
    D = _dirs(N)
    ref, ok_ref = _reference(mesh, P, N, D, None)
    kappa, ok = section_kappa_batch(mesh, P, N, D, H)
    # the same contacts fail (a point exactly on a corner of the box can have no section start)
    assert np.array_equal(ok, ok_ref)
    assert ok[:14].all()                                  # the random surface points all succeed
    assert np.all(np.isfinite(kappa[ok])) and np.all(np.isnan(kappa[~ok]))
    np.testing.assert_allclose(kappa[ok], ref[ok], rtol=0, atol=1e-12)
    # the batched path on one contact at a time, and mesh_kappa, give the same values
    for i in np.flatnonzero(ok)[::5]:
        np.testing.assert_allclose(section_kappa_one(mesh, P[i], N[i], D[i], H, None), ref[i],
                                   rtol=0, atol=1e-12)
        np.testing.assert_allclose(curvature.mesh_kappa(mesh, P[i], N[i], D[i], h=H), ref[i], rtol=0, atol=1e-12)


def test_batch_equals_reference_with_a_fixed_window_and_other_h():
    from ncgrasp.planning.grasp.database_cache import resolve_object

    mesh = resolve_object("duck").mesh
    rng = np.random.default_rng(5)
    P, N = _contacts(mesh, rng, 6)
    D = _dirs(N, m=6)
    for h, window in ((H, 0.004), (0.02, None)):
        ref = np.array([section_kappa(mesh, p, n, d, h, window) for p, n, d in zip(P, N, D)])
        kappa, ok = section_kappa_batch(mesh, P, N, D, h, window)
        assert ok.all()
        np.testing.assert_allclose(kappa, ref, rtol=0, atol=1e-12)


def test_batch_flags_exactly_the_contacts_the_reference_rejects():
    mesh = trimesh.creation.icosphere(subdivisions=3, radius=0.04)
    good_p, good_n = np.array([0.0, 0.0, 0.04]), np.array([0.0, 0.0, 1.0])
    # at (1, 0, 0) with normal +z, direction +y: the cutting plane x = 1 misses the sphere
    P = np.array([good_p, [1.0, 0.0, 0.0], good_p])
    N = np.array([good_n, [0.0, 0.0, 1.0], good_n])
    D = np.array([[[1.0, 0, 0], [0, 1.0, 0]], [[1.0, 0, 0], [0, 1.0, 0]], [[0, 1.0, 0], [-1.0, 0, 0]]])
    with pytest.raises(ValueError):  # along +x the section is far from p and degenerate; along +y none
        section_kappa(mesh, P[1], N[1], D[1], H, None)
    with pytest.raises(ValueError, match="does not cut"):
        section_kappa_one(mesh, P[1], N[1], D[1], H, None)
    with pytest.raises(ValueError):
        curvature.mesh_kappa(mesh, P[1], N[1], D[1], h=H)
    kappa, ok = section_kappa_batch(mesh, P, N, D, H)
    assert ok.tolist() == [True, False, True]
    assert np.all(np.isnan(kappa[1]))
    for i in (0, 2):
        np.testing.assert_allclose(kappa[i], section_kappa(mesh, P[i], N[i], D[i], H, None),
                                   rtol=0, atol=1e-12)
    # a sphere is convex: kappa < 0 along every direction (the values are meaningful, not only equal)
    assert np.all(kappa[[0, 2]] < 0)


def test_batch_rejects_malformed_input():
    mesh = trimesh.creation.icosphere(subdivisions=2, radius=0.04)
    p, n = [0.0, 0.0, 0.04], [0.0, 0.0, 1.0]
    with pytest.raises(ValueError, match="parallel"):
        section_kappa_batch(mesh, [p], [n], [[[0, 0, 1.0]]], H)
    with pytest.raises(ValueError, match="one entry per contact"):
        section_kappa_batch(mesh, [p, p], [n], [[[1.0, 0, 0]]], H)
    with pytest.raises(ValueError, match="same number"):
        section_kappa_batch(mesh, [p, p], [n, n], [[[1.0, 0, 0]], [[1.0, 0, 0], [0, 1.0, 0]]], H)
    with pytest.raises(ValueError, match="h"):
        section_kappa_batch(mesh, [p], [n], [[[1.0, 0, 0]]], -1.0)
    kappa, ok = section_kappa_batch(mesh, np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 8, 3)), H)
    assert kappa.shape[0] == 0 and ok.shape == (0,)


def test_interp_rows_is_np_interp_exactly():
    rng = np.random.default_rng(2)
    R, K = 300, 12
    length = rng.integers(1, K + 1, R)
    XP = np.cumsum(rng.random((R, K)), axis=1) - 2.0
    XP[:40, 3] = XP[:40, 2]                       # some rows not strictly increasing
    FP = rng.normal(size=(R, K))
    valid = np.arange(K)[None, :] < length[:, None]
    XP[~valid] = FP[~valid] = np.nan
    x = rng.uniform(-3, 6, R)
    x[:30] = XP[np.arange(30), np.minimum(2, length[:30] - 1)]   # exactly on a knot
    x[30:40] = XP[np.arange(30, 40), length[30:40] - 1]          # exactly on the last knot
    got = interp_rows(x, XP, FP, length)
    want = np.array([np.interp(x[r], XP[r, :length[r]], FP[r, :length[r]]) for r in range(R)])
    assert np.array_equal(got, want)


@pytest.mark.parametrize("planner", ["nc", "random"])
def test_planner_kappa_and_metrics_equal_the_reference_path(planner):
    """A small plan's κ (batched) and metrics equal κ from the reference path and metrics from it."""
    from ncgrasp.planning.grasp.database_cache import make_planner, resolve_object
    from ncgrasp.planning.metric.quality import Contact, Grasp, evaluate
    from ncgrasp.planning.grasp.sampler import contact_directions

    s = make_planner(planner, resolve_object("duck"))
    res = s.plan(5, 0)
    assert len(res.grasps) == 5
    for g in res.grasps:
        qc, ref = [], []
        for c, k in zip(g.contacts, g.kappa):
            u, dirs = contact_directions(c.n_O, s.metric.edges)
            r = section_kappa(s.mesh, c.p_OC, c.n_O, dirs, s.params.kappa_h, None)
            ref.append(r)
            qc.append(Contact(point=c.p_OC, normal=c.n_O, tangent=u, curvature=r))
        np.testing.assert_allclose(g.kappa, np.array(ref), rtol=0, atol=1e-12)
        q = evaluate(Grasp(tuple(qc), com=s.com), s.metric)
        for a, b in ((g.quality.standard, q.standard), (g.quality.expanded, q.expanded)):
            assert a.status == b.status
            np.testing.assert_allclose([a.ferrari_canny_l1, a.ferrari_canny_linf, a.gws_volume],
                                       [b.ferrari_canny_l1, b.ferrari_canny_linf, b.gws_volume], rtol=0, atol=1e-10)
