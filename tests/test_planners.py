"""NC and random planners: construction invariants, determinism, bad meshes, convex objects."""
import numpy as np
import pytest
import trimesh

from ncgrasp.planning.grasp.database_cache import make_planner, resolve_object
from ncgrasp.planning.grasp.mesh_checks import MeshError, load_mesh, validate_mesh
from ncgrasp.planning.grasp.mesh_geometry import closest_points, signed_distance
from ncgrasp.planning.grasp.nc_planner import NCPlanner
from ncgrasp.planning.grasp.random_planner import RandomPlanner
from ncgrasp.planning.grasp.sampler import PlanStatus, PlannerParams


@pytest.fixture(scope="module")
def bottle():
    return resolve_object("bottle")


@pytest.fixture(scope="module")
def nc_run(bottle):
    planner = make_planner("nc", bottle)
    return planner, planner.plan(12, seed=5, evaluate_quality=False)


@pytest.fixture(scope="module")
def random_run(bottle):
    planner = make_planner("random", bottle)
    return planner, planner.plan(12, seed=5, evaluate_quality=False)


def _segment_distance(p, a, b):
    ab = b - a
    t = np.clip(((p - a) @ ab.T).diagonal() if p.ndim > 1 else (p - a) @ ab.T / 1, 0, 1)
    return t


def _distance_to_edges(p, seg):
    a, b = seg[:, 0], seg[:, 1]
    ab = b - a
    t = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.einsum("ij,ij->i", ab, ab), 0.0, 1.0)
    return np.linalg.norm(a + t[:, None] * ab - p, axis=1).min()


def test_nc_finger1_contact_on_a_concave_edge(nc_run):
    planner, res = nc_run
    assert res.status is PlanStatus.COMPLETE and len(res.grasps) == 12
    seg = planner.edges.points
    for g in res.grasps:
        c1 = [c for c in g.contacts if c.finger == 0]
        assert len(c1) == 1
        assert _distance_to_edges(c1[0].p_OC, seg) < 1e-9
        # and the hand really touches there: finger 1's fingertip point, carried by the
        # palm pose and finger 1's joints, is at the contact, facing into the object
        # (one of its touch features: the fingertip line's middle or a pad side edge near the tip)
        chain = planner.hand.fingers[0]
        X_OB = g.X_OH @ chain.link_poses(g.q[planner.hand.finger_slice(0)])[c1[0].flange]
        gaps = [np.linalg.norm(X_OB[:3, :3] @ p + X_OB[:3, 3] - c1[0].p_OC) for p in planner.touch_points]
        f = int(np.argmin(gaps))
        assert gaps[f] < 1e-9
        p_tip = X_OB[:3, :3] @ planner.touch_points[f] + X_OB[:3, 3]
        pad_n_O = X_OB[:3, :3] @ planner._pad_n
        n2_O = X_OB[:3, :3] @ planner._features[f][2]
        # the touch normal (a mix of the pad normal and the feature's second normal) is -n: both
        # point into the object
        assert pad_n_O @ c1[0].n_O <= 1e-9 and n2_O @ c1[0].n_O <= 1e-9
        assert abs(planner.obj.sdf(p_tip[None])[0]) < 1e-3


@pytest.mark.parametrize("which", ["nc", "random"])
def test_three_fingers_on_the_surface_without_penetration(which, nc_run, random_run):
    planner, res = nc_run if which == "nc" else random_run
    tol = planner.params.closing.penetration_tol
    mesh = planner.mesh
    for g in res.grasps[:6]:
        assert sorted(c.finger for c in g.contacts) == [0, 1, 2]
        pts = np.array([c.p_OC for c in g.contacts])
        _, dist, _, _ = closest_points(mesh, pts)
        assert dist.max() < 1e-9                      # stored contacts lie on the mesh surface
        for c in g.contacts:
            assert np.isclose(np.linalg.norm(c.n_O), 1.0)
        P = planner.hand.all_points_H(g.q) @ g.X_OH[:3, :3].T + g.X_OH[:3, 3]
        near = np.abs(planner.obj.sdf(P)) < 0.005
        # nothing penetrates beyond tolerance; the planners test it on the object's signed-distance grid,
        # exact to 0.6 mm near the surface (tests/test_hand.py::test_sdf_grid_close_to_exact_near_the_surface)
        assert signed_distance(mesh, P[near]).min() >= -tol - 6e-4


@pytest.mark.parametrize("cls", [NCPlanner, RandomPlanner])
def test_same_seed_same_grasps(cls, bottle):
    a = cls(bottle.mesh, com=bottle.com).plan(4, seed=11, evaluate_quality=False)
    b = cls(bottle.mesh, com=bottle.com).plan(4, seed=11, evaluate_quality=False)
    c = cls(bottle.mesh, com=bottle.com).plan(4, seed=12, evaluate_quality=False)
    assert [g.candidate for g in a.grasps] == [g.candidate for g in b.grasps]
    for ga, gb in zip(a.grasps, b.grasps):
        assert np.array_equal(ga.X_OH, gb.X_OH) and np.array_equal(ga.q, gb.q)
    assert not np.array_equal(a.grasps[0].X_OH, c.grasps[0].X_OH)


def test_both_metrics_reported_with_kappa(bottle):
    res = make_planner("nc", bottle).plan(3, seed=2)
    for g in res.grasps:
        assert g.kappa.shape == (3, 8) and np.all(np.isfinite(g.kappa))
        assert g.quality.standard.status is not None and g.quality.expanded.status is not None
        # the expanded cone only grows: its hull volume is at least the standard one
        assert g.quality.expanded.gws_volume >= g.quality.standard.gws_volume - 1e-15
    # finger 1 sits on a concavity: some of its edge directions must read positive curvature
    assert max(g.kappa[0].max() for g in res.grasps) > 0


def test_nc_on_a_convex_object_reports_no_concave_region():
    box = trimesh.creation.box([0.06, 0.05, 0.08])
    res = NCPlanner(box).plan(5, seed=0)
    assert res.status is PlanStatus.NO_CONCAVE_REGION
    assert res.grasps == [] and "no concave edges" in res.message


def test_random_planner_works_on_a_convex_object():
    box = trimesh.creation.box([0.05, 0.05, 0.07])
    res = RandomPlanner(box).plan(3, seed=0, evaluate_quality=False)
    assert res.status is PlanStatus.COMPLETE and len(res.grasps) == 3


def test_time_budget_stops_the_search(bottle):
    params = PlannerParams(time_budget_s=1e-6)
    res = make_planner("random", bottle, params).plan(1000, seed=0, evaluate_quality=False)
    assert res.status is PlanStatus.TIME_BUDGET and len(res.grasps) < 1000 and res.message


def _union_of_spheres():
    a = trimesh.creation.icosphere(subdivisions=3, radius=0.025)
    b = a.copy()
    b.apply_translation([0, 0, 0.04])
    return trimesh.boolean.union([a, b], engine="manifold")


def test_planners_work_on_a_user_mesh():
    """Any watertight mesh works: a 'waist' made of two overlapping spheres."""
    mesh = _union_of_spheres()
    validate_mesh(mesh)
    res = NCPlanner(mesh).plan(3, seed=1, evaluate_quality=False)
    assert res.status is PlanStatus.COMPLETE
    waist_z = 0.02  # the two spheres meet in a circle at z = 0.02
    for g in res.grasps:
        assert abs(g.contacts[0].p_OC[2] - waist_z) < 0.006


@pytest.mark.parametrize("make, why", [
    (lambda: trimesh.Trimesh(np.zeros((0, 3)), np.zeros((0, 3), dtype=int)), "empty"),
    (lambda: trimesh.Trimesh(trimesh.creation.box().vertices * np.array([1, 1, np.nan]),
                             trimesh.creation.box().faces, process=False), "NaN"),
    (lambda: trimesh.Trimesh(trimesh.creation.box([0.05] * 3).vertices,
                             trimesh.creation.box([0.05] * 3).faces[:-2]), "not watertight"),
    (lambda: trimesh.Trimesh(trimesh.creation.box([0.05, 0.05, 1e-9]).vertices,
                             trimesh.creation.box([0.05, 0.05, 1e-9]).faces, process=False), "degenerate"),
    (lambda: trimesh.Trimesh(trimesh.creation.box([0.05] * 3).vertices,
                             trimesh.creation.box([0.05] * 3).faces[:, ::-1]), "non-positive volume"),
])
def test_bad_meshes_are_refused_with_a_clear_error(make, why):
    with pytest.raises(MeshError, match=why):
        validate_mesh(make())
    with pytest.raises(MeshError):
        NCPlanner(make())


def test_bad_mesh_file(tmp_path):
    p = tmp_path / "open.stl"
    trimesh.Trimesh(trimesh.creation.box([0.05] * 3).vertices,
                    trimesh.creation.box([0.05] * 3).faces[:-2]).export(p)
    with pytest.raises(MeshError, match="not watertight"):
        load_mesh(p)
    with pytest.raises(MeshError, match="no such mesh file"):
        load_mesh(tmp_path / "missing.obj")


def test_nc_placement_limits_clear_the_edge_wedge(nc_run):
    """β interval [b/2, 90° - b/2] (45° beyond b = 90°); the roll keeps the line's ends within tol / 2."""
    planner, _ = nc_run
    bend = np.deg2rad(np.array([0.0, 40.0, 90.0, 120.0]))
    lo, hi, roll = planner.placement_limits(bend)
    np.testing.assert_allclose(lo, np.deg2rad([0.0, 20.0, 45.0, 45.0]), atol=1e-12)
    np.testing.assert_allclose(hi, np.deg2rad([90.0, 70.0, 45.0, 45.0]), atol=1e-12)
    assert roll[0] == pytest.approx(planner.nc.roll_jitter)          # flat: no dip, the jitter bound
    dip = planner._half_width * np.sin(roll[1:]) * np.tan(bend[1:] / 2)
    assert np.all(dip <= 0.5 * planner.params.closing.penetration_tol + 1e-12)
    assert np.all(np.diff(roll[1:]) < 0)                              # sharper edge -> less roll


def test_nc_must_touch_is_sufficient(nc_run):
    """Every proposed NC candidate is sure to touch with fingers 2 and 3, and the closing's sweep
    then stops both by a touch before their limits."""
    from ncgrasp.planning.grasp.kinematic_closing import close_fingers

    planner, _ = nc_run
    batch = planner.propose(np.random.default_rng(3), 64)
    kept = np.flatnonzero(~batch.no_placement)
    assert 0 < len(kept)
    res = close_fingers(planner.hand, planner.obj, batch.X_OH[kept], batch.q_open[kept], (1, 2),
                        planner.params.closing, skip_clearance_finger=0)
    for i in (1, 2):
        sure = planner._must_touch(i, batch.X_OH[kept], batch.q_open[kept, planner.hand.finger_slice(i)])
        assert sure.all()
        f = planner.hand.fingers[i]
        for r in res:   # the closing's sweep stopped the finger by a touch before its limits
            assert np.any(r.q[planner.hand.finger_slice(i)] < f.upper - 1e-12)


def _brute_force_picks(planner, seed: int, n: int):
    """Replays propose()'s draws and checks every try: the index of each point's first admissible try."""
    rng = np.random.default_rng(seed)
    weights = None
    if planner.nc.edge_weighting == "adaptive":
        from ncgrasp.planning.grasp.nc_planner import EdgeStats
        weights = planner.edges.lengths * EdgeStats(len(planner.edges), planner.nc.prior_points).rates()
    p_OE, e_idx = planner.edges.sample(rng, n, weights=weights)
    K = planner.nc.placement_tries
    X_OH, q_open = planner.placement_tries(rng, p_OE, e_idx)
    ok = planner.admissible(X_OH, q_open).reshape(n, K)
    pick = np.where(ok.any(axis=1), np.argmax(ok, axis=1), -1)
    return pick, X_OH.reshape(n, K, 4, 4)


@pytest.mark.parametrize("name", ["bottle", "doralogo"])
def test_nc_proposes_each_points_first_admissible_try(name):
    """The lazy, round-by-round checks pick what checking all tries would: the first admissible
    try of each edge point (draw order), and no candidate where none is admissible."""
    from ncgrasp.planning.grasp.nc_planner import NCParams

    planner = make_planner("nc", resolve_object(name), nc=NCParams(selection="first", touch=("tip",)))
    pick, X_all = _brute_force_picks(planner, seed=11, n=48)
    batch = planner.propose(np.random.default_rng(11), 48)
    np.testing.assert_array_equal(batch.no_placement, pick < 0)
    for b in np.flatnonzero(pick >= 0):
        np.testing.assert_array_equal(batch.X_OH[b], X_all[b, pick[b]])
        assert batch.fixed[b] is not None and batch.fixed[b].finger == 0
    assert all(batch.fixed[b] is None for b in np.flatnonzero(pick < 0))


def test_edge_stats_rates():
    """(s_e + a r) / (t_e + a) with r = (S + 1) / (T + 2): analytic values, never 0."""
    from ncgrasp.planning.grasp.nc_planner import EdgeStats

    st = EdgeStats(3, prior_points=2.0)
    np.testing.assert_allclose(st.rates(), [0.5, 0.5, 0.5])
    st.record(np.array([0, 0, 0, 1]), np.array([True, True, False, False]))
    r = (2 + 1) / (4 + 2)
    np.testing.assert_allclose(st.rates(), [(2 + 2 * r) / (3 + 2), (0 + 2 * r) / (1 + 2), r])
    assert np.all(st.rates() > 0)


def test_length_weighting_is_the_papers_uniform_rule(bottle):
    """edge_weighting='length' draws exactly what uniform-by-length sampling draws."""
    from ncgrasp.planning.grasp.nc_planner import NCPlanner, NCParams

    planner = NCPlanner(bottle.mesh, com=bottle.com, nc=NCParams(edge_weighting="length"))
    a = planner.edges.sample(np.random.default_rng(4), 32)
    b = planner.edges.sample(np.random.default_rng(4), 32, weights=planner.edges.lengths)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    with pytest.raises(ValueError, match="weights"):
        planner.edges.sample(np.random.default_rng(4), 3, weights=np.zeros(len(planner.edges)))


def test_adaptive_weighting_draws_fewer_points_without_a_placement():
    """On the DoraLogo (a third of its concave edge points admit no placement of the real hand with
    the fingertip line) learning the edges' rates wastes fewer edge points than the paper's uniform
    rule, for the same number of grasps. (The slab-shaped logo of tests/data/doralogo_slab_v1.obj,
    used before, admits the manufacturer's hand on none of its edges: 0 of 6592 candidates.)"""
    from ncgrasp.planning.grasp.nc_planner import NCPlanner, NCParams

    obj = resolve_object("doralogo")
    runs = {w: NCPlanner(obj.mesh, com=obj.com, nc=NCParams(edge_weighting=w, selection="first", touch=("tip",)))
            .plan(60, 0, evaluate_quality=False) for w in ("length", "adaptive")}
    for r in runs.values():
        assert len(r.grasps) == 60
    frac = {w: r.n_no_placement / r.n_candidates for w, r in runs.items()}
    assert frac["adaptive"] < frac["length"]


def test_nc_params_validation():
    from ncgrasp.planning.grasp.nc_planner import NCParams

    with pytest.raises(ValueError, match="placement_tries"):
        NCParams(placement_tries=0)
    with pytest.raises(ValueError, match="max_tilt"):
        NCParams(max_tilt=2.0)


def test_random_standoff_spans_the_open_fingers_reach(bottle):
    """The default standoff range ends at the open hand's reach beyond the tcp, so every
    candidate's open fingers reach the object's near side (the hull's lowest point along the
    approach), and the draws come to within a millimetre of just meeting it."""
    from ncgrasp.planning.grasp.random_planner import RandomParams, open_hand_reach
    from ncgrasp.planning.grasp.hand import transform_points

    mesh = bottle.mesh
    planner = RandomPlanner(mesh, com=bottle.com)
    reach = open_hand_reach(planner.hand, planner._q_open)
    assert planner.standoff == (0.0, reach) and 0.05 < reach < 0.3
    batch = planner.propose(np.random.default_rng(3), 4000)
    d = batch.X_OH[:, :3, 2]                                             # approach in O
    X_HB = planner.hand.link_poses(planner._q_open[None])[0]
    tip = np.full(len(d), -np.inf)
    for i, f in enumerate(planner.hand.fingers):
        for j, pts in enumerate(f.points):
            p_O = transform_points(batch.X_OH @ X_HB[i, j], pts)          # (B, P, 3)
            tip = np.maximum(tip, np.einsum("bpi,bi->bp", p_O, d).max(axis=1))
    near = (np.asarray(mesh.convex_hull.vertices) @ d.T).min(axis=0)  # (B,)
    past = tip - near                                                    # m beyond the near side
    assert past.min() >= -1e-9 and past.min() < 1e-3 and past.max() <= reach + 1e-9
    # a given range is used as given
    assert RandomPlanner(mesh, com=bottle.com, rand=RandomParams(standoff=(0.0, 0.06))).standoff == (0.0, 0.06)
    with pytest.raises(ValueError):
        RandomParams(standoff=(0.1, 0.05))
