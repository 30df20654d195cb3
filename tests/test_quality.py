"""Grasp quality metric: analytic values, invariants, statuses, and exactness of the L-inf facets."""
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.spatial import ConvexHull

from ncgrasp.planning.metric import quality, wrench_space
from ncgrasp.planning.metric.quality import Contact, Grasp, MetricParams, QualityStatus


def antipodal_2d(c=2.0, kappa=None):
    k1 = None if kappa is None else kappa[0]
    k2 = None if kappa is None else kappa[1]
    return Grasp((Contact([-c, 0.0], [-1.0, 0.0], tangent=[0.0, 1.0], curvature=k1),
                  Contact([c, 0.0], [1.0, 0.0], tangent=[0.0, 1.0], curvature=k2)), com=[0.0, 0.0])


@pytest.mark.parametrize("mu", [0.2, 0.5, 1.0])
@pytest.mark.parametrize("c", [1.0, 2.0])
def test_hand_checked_symmetric_2d_grasp(mu, c):
    # wrenches (1, mu, -c mu), (1, -mu, c mu), (-1, mu, c mu), (-1, -mu, -c mu): a tetrahedron
    # whose facets all have normal ~ (c mu, c, 1) and offset c mu; volume 8 c mu^2 / 3
    q = quality.evaluate(antipodal_2d(c), MetricParams(mu=mu))
    s = q.standard
    assert s.status is QualityStatus.FORCE_CLOSURE and s.force_closure
    assert s.ferrari_canny_l1 == pytest.approx(c * mu / np.sqrt(c**2 * mu**2 + c**2 + 1), rel=1e-12)
    assert s.gws_volume == pytest.approx(8 * c * mu**2 / 3, rel=1e-12)
    assert s.ferrari_canny_linf >= s.ferrari_canny_l1
    assert q.expanded == q.standard  # no curvature given -> no expansion


def test_symmetric_2d_linf_matches_the_full_minkowski_hull():
    # Minkowski sum of the triangles {0, (1, mu, -c mu), (1, -mu, c mu)} and {0, (-1, mu, c mu), (-1, -mu, -c mu)}:
    # the facet enumeration must reproduce qhull on all 9 sum points
    mu, c = 0.5, 2.0
    q = quality.evaluate(antipodal_2d(c), MetricParams(mu=mu))
    vs, _ = quality.contact_sets(antipodal_2d(c), MetricParams(mu=mu), expanded=False)
    hull = ConvexHull(wrench_space.minkowski_points(vs))
    assert q.standard.ferrari_canny_linf == pytest.approx(np.min(-hull.equations[:, -1]), rel=1e-12)


def test_expanded_only_grows_concave_edges():
    g = antipodal_2d(kappa=([2.0, -5.0], [-1.0, 0.0]))
    q = quality.evaluate(g, MetricParams(mu=0.5, k=0.05))
    vs, _ = quality.contact_sets(g, MetricParams(mu=0.5, k=0.05), expanded=True)
    np.testing.assert_allclose(vs[0][1:, :2], [[1.0, 0.6], [1.0, -0.5]])
    np.testing.assert_allclose(vs[1][1:, :2], [[-1.0, 0.5], [-1.0, -0.5]])
    assert q.expanded.gws_volume > q.standard.gws_volume


def random_grasp(rng, n=3, radius=0.05, kappa_scale=30.0, edges=8):
    contacts = []
    for _ in range(n):
        nrm = rng.normal(size=3)
        nrm /= np.linalg.norm(nrm)
        contacts.append(Contact(radius * nrm + 0.005 * rng.normal(size=3), nrm,
                                curvature=kappa_scale * rng.normal(size=edges)))
    return Grasp(tuple(contacts), com=0.005 * rng.normal(size=3))


def qhull_linf(grasp, params, expanded):
    vs, _ = quality.contact_sets(grasp, params, expanded)
    hull = ConvexHull(wrench_space.minkowski_points(vs))
    return wrench_space.epsilon_from_offsets(-hull.equations[:, -1], 1.0)[1]


@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("edges", [4, 5])
def test_linf_facet_enumeration_matches_full_minkowski_hull(seed, edges):
    rng = np.random.default_rng(seed)
    g = random_grasp(rng, edges=edges)
    p = MetricParams(mu=0.6, k=0.01, edges=edges)
    q = quality.evaluate(g, p)
    for res, exp in ((q.standard, False), (q.expanded, True)):
        ref = qhull_linf(g, p, exp)
        assert res.ferrari_canny_linf == pytest.approx(ref, rel=1e-9, abs=1e-15)


@pytest.mark.parametrize("seed", [0, 1])
def test_linf_matches_full_729_point_hull_8_edges(seed):
    rng = np.random.default_rng(100 + seed)
    while True:
        g = random_grasp(rng)
        p = MetricParams(mu=0.5, k=0.01)
        q = quality.evaluate(g, p)
        if q.expanded.force_closure:
            break
    assert q.expanded.ferrari_canny_linf == pytest.approx(qhull_linf(g, p, True), rel=1e-9)


def test_degenerate_special_geometry_falls_back_to_complete_enumeration():
    # three coplanar contacts with in-plane normals on a circle: with 4 edges (one edge along z)
    # some face spans are dependent, which triggers the complete enumeration; 6 edges do not
    ang = np.deg2rad([90.0, 210.0, 330.0])
    contacts = tuple(Contact([0.05 * np.cos(a), 0.05 * np.sin(a), 0.0], [np.cos(a), np.sin(a), 0.0],
                             tangent=[0.0, 0.0, 1.0]) for a in ang)
    g = Grasp(contacts, com=[0.0, 0.0, 0.0])
    for edges in (4, 6):
        p = MetricParams(mu=0.5, edges=edges)
        q = quality.evaluate(g, p)
        assert q.standard.status is QualityStatus.FORCE_CLOSURE
        assert q.standard.ferrari_canny_linf == pytest.approx(qhull_linf(g, p, False), rel=1e-9)


def test_two_point_contacts_in_3d_are_degenerate():
    g = Grasp((Contact([0, 0, 0.05], [0, 0, 1.0]), Contact([0, 0, -0.05], [0, 0, -1.0])))
    q = quality.evaluate(g, MetricParams())
    for r in (q.standard, q.expanded):
        assert r.status is QualityStatus.DEGENERATE
        assert not r.force_closure
        assert (r.ferrari_canny_l1, r.ferrari_canny_linf, r.gws_volume) == (0.0, 0.0, 0.0)


def test_too_few_contacts():
    q = quality.evaluate(Grasp((Contact([0, 0, 0.05], [0, 0, 1.0]),)))
    assert q.standard.status is QualityStatus.TOO_FEW_CONTACTS
    assert q.expanded.status is QualityStatus.TOO_FEW_CONTACTS


def test_not_force_closure_reports_zero_with_status_and_volume():
    # three contacts on the same side of a sphere, all pushing down-ish
    cs = tuple(Contact(0.05 * n / np.linalg.norm(n), n / np.linalg.norm(n))
               for n in np.array([[0.1, 0, 1.0], [-0.1, 0.1, 1.0], [0, -0.1, 1.0]]))
    q = quality.evaluate(Grasp(cs), MetricParams(mu=0.3))
    r = q.standard
    assert r.status is QualityStatus.NOT_FORCE_CLOSURE and not r.force_closure
    assert r.ferrari_canny_l1 == 0.0 and r.ferrari_canny_linf == 0.0
    assert r.gws_volume > 0.0


def test_batch_equals_single_and_serializes():
    rng = np.random.default_rng(5)
    grasps = [random_grasp(rng, edges=4) for _ in range(6)]
    p = MetricParams(edges=4, k=0.01)
    single = [quality.evaluate(g, p) for g in grasps]
    assert quality.evaluate_batch(grasps, p) == single
    assert quality.evaluate_batch(grasps, p, workers=2, chunk_size=2) == single
    d = single[0].to_dict()
    assert set(d) == {"standard", "expanded"}
    assert set(d["standard"]) == {"ferrari_canny_l1", "ferrari_canny_linf", "gws_volume", "force_closure", "status"}
    assert isinstance(d["standard"]["status"], str)


@pytest.mark.parametrize("kwargs", [dict(mu=-0.1), dict(k=float("nan")), dict(edges=2), dict(torque_scale=0.0)])
def test_bad_params_rejected(kwargs):
    with pytest.raises(ValueError):
        MetricParams(**kwargs)


def test_bad_contacts_rejected():
    with pytest.raises(ValueError):
        Contact([0, 0, 1.0], [0, 0, 2.0])  # not unit
    with pytest.raises(ValueError):
        Contact([0, 0], [0, 0, 1.0])  # lengths differ
    with pytest.raises(ValueError):
        Contact([0, 0], [1.0, 0.0], curvature=[1.0, 2.0, 3.0])  # 2D needs 2 values
    g = Grasp((Contact([0, 0, 1.0], [0, 0, 1.0], curvature=[1.0, 2.0]), Contact([0, 0, -1.0], [0, 0, -1.0])))
    with pytest.raises(ValueError):
        quality.evaluate(g, MetricParams(edges=8))


# ------------------------------------------------------------------ properties

def _rotation(q):
    q = np.asarray(q, dtype=float)
    q = q / np.linalg.norm(q)
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _moved(g, R, t):
    cs = tuple(Contact(R @ c.point + t, R @ c.normal,
                       tangent=None if c.tangent is None else R @ c.tangent, curvature=c.curvature)
               for c in g.contacts)
    return Grasp(cs, com=R @ g.com + t)


@settings(max_examples=12, deadline=None)
@given(seed=st.integers(0, 10_000),
       quat=st.tuples(*[st.floats(-1, 1) for _ in range(4)]).filter(lambda q: np.linalg.norm(q) > 0.1),
       shift=st.tuples(*[st.floats(-1, 1) for _ in range(3)]))
def test_epsilon_invariant_under_rigid_motion(seed, quat, shift):
    rng = np.random.default_rng(seed)
    g = random_grasp(rng, edges=4)
    # tangents must move with the grasp for curvature-per-edge to keep its meaning
    g = Grasp(tuple(Contact(c.point, c.normal, tangent=quality.friction.default_tangent(c.normal),
                            curvature=c.curvature) for c in g.contacts), com=g.com)
    p = MetricParams(edges=4, k=0.01)
    a = quality.evaluate(g, p)
    b = quality.evaluate(_moved(g, _rotation(quat), np.array(shift)), p)
    for ra, rb in ((a.standard, b.standard), (a.expanded, b.expanded)):
        assert ra.status == rb.status
        assert rb.ferrari_canny_l1 == pytest.approx(ra.ferrari_canny_l1, rel=1e-7, abs=1e-12)
        assert rb.ferrari_canny_linf == pytest.approx(ra.ferrari_canny_linf, rel=1e-7, abs=1e-12)
        assert rb.gws_volume == pytest.approx(ra.gws_volume, rel=1e-7, abs=1e-15)


@settings(max_examples=12, deadline=None)
@given(seed=st.integers(0, 10_000), mu=st.floats(0.05, 1.0), dmu=st.floats(0.0, 0.5))
def test_epsilon_non_decreasing_in_mu_and_linf_contains_l1(seed, mu, dmu):
    g = random_grasp(np.random.default_rng(seed), edges=6)
    lo = quality.evaluate(g, MetricParams(mu=mu, edges=6, k=0.01))
    hi = quality.evaluate(g, MetricParams(mu=mu + dmu, edges=6, k=0.01))
    for a, b in ((lo.standard, hi.standard), (lo.expanded, hi.expanded)):
        assert b.ferrari_canny_l1 >= a.ferrari_canny_l1 - 1e-12
        assert b.ferrari_canny_linf >= a.ferrari_canny_linf - 1e-12
        assert a.ferrari_canny_linf >= a.ferrari_canny_l1 - 1e-12
        assert b.ferrari_canny_linf >= b.ferrari_canny_l1 - 1e-12
    # the expanded cone contains the standard one
    assert lo.expanded.ferrari_canny_l1 >= lo.standard.ferrari_canny_l1 - 1e-12


def test_convex_curvature_or_zero_gain_leaves_the_cone_unchanged():
    g = antipodal_2d(kappa=([-2.0, -5.0], [0.0, -1.0]))
    q = quality.evaluate(g, MetricParams(mu=0.5, k=0.05))
    assert q.expanded == q.standard
    g2 = antipodal_2d(kappa=([2.0, 5.0], [1.0, 1.0]))
    assert quality.evaluate(g2, MetricParams(mu=0.5, k=0.0)).expanded == quality.evaluate(g2, MetricParams(mu=0.5)).standard
    assert quality.evaluate(g2, MetricParams(mu=0.5, k=0.05)).expanded.ferrari_canny_l1 > q.standard.ferrari_canny_l1


def test_object_torque_scale_is_the_largest_com_vertex_distance():
    """λ of a box centred at its com is its half-diagonal; it scales with the object."""
    v = np.array([[x, y, z] for x in (-0.04, 0.04) for y in (-0.03, 0.03) for z in (0.0, 0.05)])
    com = np.array([0.0, 0.0, 0.025])
    assert quality.object_torque_scale(v, com) == pytest.approx(np.sqrt(0.04**2 + 0.03**2 + 0.025**2), rel=1e-15)
    assert quality.object_torque_scale(3.0 * v, 3.0 * com) == pytest.approx(3.0 * quality.object_torque_scale(v, com),
                                                                            rel=1e-14)
    with pytest.raises(ValueError):
        quality.object_torque_scale(v[:1], v[0])  # a single point at the com: no length


@pytest.mark.parametrize("s", [0.1, 3.7])
def test_metrics_unchanged_when_object_contacts_and_lambda_scale_together(s):
    """ε (L1 and L∞) and V_GWS are scale invariant with λ = a length of the object.

    Points, centre of mass and λ scale by s; κ (a curvature, 1/m) by 1/s and k (m) by s, so
    ζ = k κ is unchanged.  With λ fixed instead, the torques (and the metrics) would change.
    """
    rng = np.random.default_rng(12)
    n_fc = 0
    for _ in range(25):
        g = random_grasp(rng)
        lam = 0.06
        ref = quality.evaluate(g, MetricParams(torque_scale=lam, k=0.005))
        gs = Grasp(tuple(Contact(s * c.point, c.normal, curvature=c.curvature / s) for c in g.contacts),
                   com=s * g.com)
        got = quality.evaluate(gs, MetricParams(torque_scale=s * lam, k=0.005 * s))
        for a, b in ((ref.standard, got.standard), (ref.expanded, got.expanded)):
            assert a.status == b.status
            np.testing.assert_allclose([b.ferrari_canny_l1, b.ferrari_canny_linf, b.gws_volume],
                                       [a.ferrari_canny_l1, a.ferrari_canny_linf, a.gws_volume], rtol=1e-9, atol=0)
        n_fc += ref.expanded.force_closure
        fixed = quality.evaluate(gs, MetricParams(torque_scale=lam, k=0.005 * s))
        assert fixed.expanded.gws_volume != pytest.approx(ref.expanded.gws_volume, rel=1e-3)
    assert n_fc >= 3   # the invariance is checked on grasps in force closure too
