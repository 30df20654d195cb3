"""Resting planes and the planners' floor test (planning/grasp/support.py)."""
from __future__ import annotations

import numpy as np
import pytest
import trimesh

from ncgrasp.planning.grasp.hand import load_hand_model, transform_points
from ncgrasp.planning.grasp.random_planner import RandomPlanner
from ncgrasp.planning.grasp.sampler import PlannerParams
from ncgrasp.planning.grasp.support import RestingPlanes, SupportFilter, SupportParams, census

HALF = np.array([0.03, 0.025, 0.02])


@pytest.fixture(scope="module")
def box():
    return trimesh.creation.box(extents=2 * HALF)


@pytest.fixture(scope="module")
def hand():
    return load_hand_model()


def _brute_depth(hand, planes, X_OH, q):
    """Deepest hand sample point below each floor, over ALL points: (K,)."""
    p_O = transform_points(X_OH, hand.all_points_H(q))
    return -planes.height(p_O).min(axis=0)


def _brute_clear(hand, planes, sup, g):
    """(K,) bool: the planes grasp ``g`` clears by brute force over every stage (open hand at the
    grasp and at the pregrasp, the closing sweep at quarters, the planned angles) and whose
    approach direction it allows."""
    approach = g.X_OH[:3, 2]
    X_pre = g.X_OH.copy()
    X_pre[:3, 3] -= sup.approach_distance * approach
    depths = [_brute_depth(hand, planes, g.X_OH, g.q_open), _brute_depth(hand, planes, X_pre, g.q_open),
              _brute_depth(hand, planes, g.X_OH, g.q)]
    depths += [_brute_depth(hand, planes, g.X_OH, g.q_open + s * (g.q - g.q_open)) for s in (0.25, 0.5, 0.75)]
    return (np.max(depths, axis=0) <= sup.max_overlap + 1e-12) & (-(planes.normals @ approach) <= sup.max_approach_up)


def test_box_rests_on_its_six_faces(box):
    planes = RestingPlanes.of(box, np.zeros(3))
    assert len(planes) == 6
    for n, o in zip(planes.normals, planes.offsets):
        axis = int(np.argmax(np.abs(n)))
        assert np.allclose(np.abs(n), np.eye(3)[axis], atol=1e-12)
        assert o == pytest.approx(HALF[axis], abs=1e-12)
    # a point on the bottom face is at height 0 on the plane with normal -z, 2 hz on the top one
    h = planes.height(np.array([0.0, 0.0, -HALF[2]]))
    down = int(np.argmin(planes.normals[:, 2]))
    up = int(np.argmax(planes.normals[:, 2]))
    assert h[down] == pytest.approx(0.0, abs=1e-12) and h[up] == pytest.approx(2 * HALF[2], abs=1e-12)


def test_off_centre_mass_removes_faces(box):
    """A centre of mass beyond a face's support polygon: the box cannot rest on the faces it overhangs."""
    planes = RestingPlanes.of(box, np.array([0.0, 0.0, 0.0199]))
    assert len(planes) == 6   # still inside every face's projection
    with pytest.raises(ValueError):
        RestingPlanes.of(box, np.array([0.1, 0.1, 0.1]))


def _top_pose(hand, height, approach_sign=-1.0, yaw=0.3):
    """Palm pose whose approach axis points along approach_sign * z, the tcp ``height`` above O."""
    z = np.array([0.0, 0.0, approach_sign])
    x = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    X_OT = np.eye(4)
    X_OT[:3, 0], X_OT[:3, 1], X_OT[:3, 2] = x, np.cross(z, x), z
    X_OT[:3, 3] = -z * height
    return X_OT @ np.linalg.inv(hand.X_HT)


def test_depth_is_the_lowest_sample_point(box, hand):
    """The hull-vertex reduction gives the deepest point of all samples, on every plane."""
    planes = RestingPlanes.of(box, np.zeros(3))
    filt = SupportFilter(hand, planes, SupportParams())
    rng = np.random.default_rng(3)
    q_open = RandomPlanner(box).open_preshape()
    X = np.stack([_top_pose(hand, h, s, y) for h, s, y in zip(rng.uniform(0.0, 0.1, 6), [-1, 1] * 3,
                                                                rng.uniform(0, 6, 6))])
    q = np.clip(q_open + rng.uniform(-0.5, 1.0, (6, hand.n_q)), hand.lower, hand.upper)
    got = filt._depth(X, q)
    want = np.stack([_brute_depth(hand, planes, X[b], q[b]) for b in range(6)])
    assert np.allclose(got, want, atol=1e-12)


def test_top_grasp_clears_only_the_floor_it_approaches(box, hand):
    planes = RestingPlanes.of(box, np.zeros(3))
    filt = SupportFilter(hand, planes, SupportParams(approach_distance=0.0))
    q_open = RandomPlanner(box).open_preshape()
    X = _top_pose(hand, 0.12)[None]            # from above, the open fingertips clear of the floor
    ok = filt.preshape_planes(X, q_open[None])[0]
    down = int(np.argmin(planes.normals[:, 2]))   # resting on the bottom face
    assert ok[down]
    up = int(np.argmax(planes.normals[:, 2]))     # resting on the top face: the hand comes from below
    assert not ok[up]
    # a stand-off that puts the open fingers below the bottom face's floor is refused there
    deep = _top_pose(hand, -0.2)[None]
    assert not filt.preshape_planes(deep, q_open[None])[0, down]


def test_supported_planner_keeps_only_clear_grasps(hand):
    """Every grasp of a resting-plane database clears some floor at the pre-shape, the pregrasp,
    the sweep and the planned angles; free-space planning keeps grasps that clear none.  (An
    80 x 60 x 100 mm box: the real hand's open fingers reach about 95 mm past the tcp, so on a
    box 40 mm tall no grasp from above closes before its fingertips meet the floor.)"""
    box = trimesh.creation.box(extents=(0.08, 0.06, 0.10))
    sup = SupportParams()
    planes = RestingPlanes.of(box, np.zeros(3))
    res = RandomPlanner(box, params=PlannerParams(support=sup, time_budget_s=300)).plan(8, seed=5,
                                                                                      evaluate_quality=False)
    assert len(res.grasps) == 8 and res.n_support_refused > 0
    for g in res.grasps:
        assert _brute_clear(hand, planes, sup, g).any()
    free = RandomPlanner(box).plan(40, seed=5, evaluate_quality=False)
    assert free.n_support_refused == 0
    filt = SupportFilter(hand, planes, sup)
    X = np.stack([g.X_OH for g in free.grasps])
    qo, qc = np.stack([g.q_open for g in free.grasps]), np.stack([g.q for g in free.grasps])
    kept = (filt.preshape_planes(X, qo) & filt.closed_planes(X, qo, qc)).any(axis=1)
    assert not kept.all()   # the test is not vacuous: free space has grasps no floor allows


def test_census_counts_the_grasps_each_group_allows(hand):
    """``census``: per group, the grasps that clear one of its planes (checked against the
    brute-force lowest points of every stage), and those of them flagged in force closure."""
    box = trimesh.creation.box(extents=(0.08, 0.06, 0.10))
    sup = SupportParams()
    planes = RestingPlanes.of(box, np.zeros(3))
    grasps = RandomPlanner(box).plan(24, seed=11, evaluate_quality=False).grasps
    filt = SupportFilter(hand, planes, sup)
    X = np.stack([g.X_OH for g in grasps])
    qo, qc = np.stack([g.q_open for g in grasps]), np.stack([g.q for g in grasps])
    brute = np.zeros((len(grasps), len(planes)), dtype=bool)
    for i, g in enumerate(grasps):
        brute[i] = _brute_clear(hand, planes, sup, g)
    np.testing.assert_array_equal(filt.clear_planes(X, qo, qc), brute)
    fc_s = np.arange(len(grasps)) % 2 == 0
    fc_e = np.arange(len(grasps)) % 3 == 0
    groups = census(filt, X, qo, qc, fc_s, fc_e)
    assert len(groups) == len(filt.groups)
    assert sum(c.n_planes for c in groups) == len(planes)
    for c, member in zip(groups, filt.groups):
        clear = brute[:, member].any(axis=1)
        assert (c.n_clear, c.n_force_closure_standard, c.n_force_closure_expanded) == (
            clear.sum(), (clear & fc_s).sum(), (clear & fc_e).sum())
    assert 0 < sum(c.n_clear for c in groups)   # not vacuous


def test_params_validate():
    for bad in ({"max_overlap": -1e-3}, {"max_approach_up": 1.5}, {"approach_distance": -0.1},
                {"sweep_samples": 1.5}):
        with pytest.raises(ValueError):
            SupportParams(**bad)
    with pytest.raises(ValueError):
        PlannerParams(support={"max_overlap": 0.003})


def test_groups_partition_the_planes_by_direction(box):
    planes = RestingPlanes.of(box, np.zeros(3))
    assert planes.groups(20.0).sum(axis=0).tolist() == [1] * 6 and len(planes.groups(20.0)) == 6
    wide = planes.groups(90.0)      # a face and its four neighbours at 90 deg: two groups at most
    assert (wide.sum(axis=0) == 1).all() and len(wide) == 2
    cyl = trimesh.creation.cylinder(radius=0.03, height=0.09, sections=36)
    cp = RestingPlanes.of(cyl, np.zeros(3))
    g = cp.groups(20.0)
    assert (g.sum(axis=0) == 1).all()                 # a partition
    for member in g:                                  # within 20 deg of the group's largest face
        seed = np.flatnonzero(member)[np.argmax(cp.areas[member])]
        assert (cp.normals[member] @ cp.normals[seed] >= np.cos(np.radians(20.0)) - 1e-12).all()
    assert 2 + 36 // 4 <= len(g) <= 2 + 36 // 2      # two caps + the side facets in 20 deg groups


def test_batches_fill_the_groups_in_turn(hand):
    """Batch i is tested against group i mod G only: a grasp kept from batch i clears a plane
    of that group."""
    box = trimesh.creation.box(extents=(0.08, 0.06, 0.10))
    sup = SupportParams()
    planner = RandomPlanner(box, params=PlannerParams(support=sup, time_budget_s=300, batch_size=16))
    filt = planner.support
    G = len(filt.groups)
    kept = []
    orig = planner._close_batch

    def spy(batch, result):
        i = result.n_support_batches
        valid = orig(batch, result)
        kept.extend((i % G, batch.X_OH[b], batch.q_open[b], r.q) for b, r, _ in valid)
        return valid
    planner._close_batch = spy
    res = planner.plan(10, seed=2, evaluate_quality=False)
    assert res.n_support_batches >= G and kept
    for g, X, qo, q in kept:
        ok = filt.preshape_planes(X[None], qo[None])[0] & filt.closed_planes(X[None], qo[None], q[None])[0]
        assert (ok & filt.groups[g]).any()
