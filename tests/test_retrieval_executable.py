"""The fast executability check (station/retrieval): analytic cases and agreement with
the full hand-alone checks (Drake signed distances; the station's hand probe)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ncgrasp.models.hand_names import HELD_MASK, JOINT_FINGER
from ncgrasp.station.retrieval.agreement import agreement, perturbed_samples, table
from ncgrasp.station.retrieval.executable import ExecStatus, ExecutableCheck, ExecutableConfig
from ncgrasp.station.retrieval.reach import ReachSphere
from ncgrasp.station.retrieval.reference import ExactHandCheck

#: the pinned 400-grasp databases (tests/test_regression_trials.py): the station's own
#: 3000-grasp databases take 10-20 min each to build on a fresh cache
PINNED_DBS = Path(__file__).resolve().parent / "golden" / "regression_dbs"

#: the flexion joints of fingers 2 and 3 (the spins stay at 0)
FLEX_23 = [k for k, f in enumerate(JOINT_FINGER) if f > 0 and not HELD_MASK[k]]

#: palm +z (the approach axis, along which straight fingers point) straight down
R_DOWN = np.diag([1.0, -1.0, -1.0])


@pytest.fixture(scope="module")
def check() -> ExecutableCheck:
    return ExecutableCheck(ExecutableConfig(approach_distance=0.0))


@pytest.fixture(scope="module")
def exact(check) -> ExactHandCheck:
    return ExactHandCheck(check.joint_names)


def _floor_top(check) -> np.ndarray:
    """The bin floor plate's top centre in W, from the workcell boxes."""
    b = check.boxes
    k = b.names.index("bin::floor_plate_collision")
    return b.p_WB[k] + b.R_WB[k] @ np.array([0.0, 0.0, b.half[k][2]])


def _palm_at(check, height: float, R=R_DOWN) -> np.ndarray:
    X = np.eye(4)
    X[:3, :3] = R
    X[:3, 3] = _floor_top(check) + np.array([0.0, 0.0, height])
    return X


def _lowest(check, q) -> float:
    """m, the largest extent of the hand along palm +z at joint angles q (dense points)."""
    return float(check.hand.model.all_points_H(np.asarray(q, dtype=float))[:, 2].max())


def _one(check, X_WH, q_plan, q_pre=None, reach=None):
    q_pre = q_plan if q_pre is None else q_pre
    rep = check.check(X_WH[None], np.asarray(q_plan)[None], np.asarray(q_pre)[None], np.eye(4), reach)
    return rep.checks()[0]


def test_palm_far_above_the_bin_is_clear(check):
    q = np.zeros(check.hand.model.n_q)
    X = _palm_at(check, 0.30)
    res = _one(check, X, q)
    assert res.status is ExecStatus.EXECUTABLE and res.depth == 0.0
    far = ReachSphere(center_W=X[:3, 3] + np.array([2.0, 0.0, 0.0]), radius=1.05)
    assert _one(check, X, q, reach=far).status is ExecStatus.UNREACHABLE


def test_hand_pushed_into_the_floor_is_refused_at_preshape(check, exact):
    q = np.zeros(check.hand.model.n_q)
    X = _palm_at(check, _lowest(check, q) - 0.010)          # straight fingertips 10 mm into the floor
    res = _one(check, X, q)
    assert res.status is ExecStatus.PRESHAPE
    assert res.workcell_geometry == "bin::floor_plate_collision" and res.hand_body.endswith("_front_link")
    # the reported depth is the deepest sample's, or a certain lower bound on it
    assert check.static_limit < res.depth <= -exact.deepest(X, q)[0] + 1e-9


def test_planned_fingers_10mm_in_the_floor_are_refused_at_planned_angles(check, exact):
    """Finger 1 straight down at the planned angles, swung out by 0.5 rad in the
    pre-shape by 0.7 rad (its tip then ~20 mm higher); fingers 2 and 3 curled out of the way."""
    n_q = check.hand.model.n_q
    q_plan = np.zeros(n_q)
    q_plan[FLEX_23] = 0.8
    q_pre = q_plan.copy()
    q_pre[0] = -0.7
    X = _palm_at(check, _lowest(check, q_plan) - 0.010)
    assert exact.deepest(X, q_pre)[0] > -0.001, "precondition: the pre-shape clears the floor"
    assert exact.deepest(X, q_plan)[0] == pytest.approx(-0.010, abs=5e-4)
    res = _one(check, X, q_plan, q_pre)
    assert res.status is ExecStatus.PLANNED and res.hand_body.startswith("finger_middle_")   # finger 1


def test_a_sweep_through_the_floor_is_refused_at_the_sweep(check, exact):
    """Finger 1 swings from -0.5 to +0.5 rad through straight down, 6 mm into the floor
    there; both ends clear the floor."""
    n_q = check.hand.model.n_q
    q_mid = np.zeros(n_q)
    q_mid[FLEX_23] = 0.8
    q_pre, q_plan = q_mid.copy(), q_mid.copy()
    q_pre[0], q_plan[0] = -0.5, 0.5
    X = _palm_at(check, _lowest(check, q_mid) - 0.006)
    assert max(exact.deepest(X, q_pre)[0], exact.deepest(X, q_plan)[0]) > -0.001, "precondition"
    assert exact.deepest(X, q_mid)[0] < -0.005
    assert _one(check, X, q_plan, q_pre).status is ExecStatus.SWEEP


@pytest.mark.parametrize("into", [-0.002, 0.0005, 0.0010])
def test_small_overlaps_within_the_tolerance_are_accepted(check, exact, into):
    """Straight fingertips' flat faces on the floor: overlaps up to max_overlap - h are
    accepted (h = the points' covering radius; vertices are sampled exactly here)."""
    assert into < check.static_limit
    q = np.zeros(check.hand.model.n_q)
    X = _palm_at(check, _lowest(check, q) - into)
    assert _one(check, X, q).status is ExecStatus.EXECUTABLE
    assert -exact.deepest(X, q)[0] <= check.config.max_overlap


@pytest.mark.parametrize("into", [0.0031, 0.005])
def test_overlaps_beyond_the_tolerance_are_refused(check, into):
    q = np.zeros(check.hand.model.n_q)
    X = _palm_at(check, _lowest(check, q) - into)
    assert _one(check, X, q).status is ExecStatus.PRESHAPE


def test_the_tolerance_must_exceed_the_sampling_error():
    with pytest.raises(ValueError, match="covering radius"):
        ExecutableCheck(ExecutableConfig(max_overlap=0.001))


def test_all_stages_gives_the_same_statuses(check):
    rng = np.random.default_rng(5)
    samples = perturbed_samples("duck", 2, 20, check, rng, grasp_db=PINNED_DBS / "duck-nc.json")
    for s in samples:
        a = check.check(s.X_OH, s.q_plan, s.q_pre, s.X_WO)
        b = check.check(s.X_OH, s.q_plan, s.q_pre, s.X_WO, all_stages=True)
        assert a.status == b.status


def test_agreement_with_the_full_checks():
    """No grasp the fast check calls clear may be refused by the exact reference or by
    the station's hand probe (100 perturbed palm poses of duck and bottle grasps)."""
    check = ExecutableCheck(ExecutableConfig(max_approach_z=1.0))
    rng = np.random.default_rng(2323)
    samples = [s for name in ("duck", "bottle")
               for s in perturbed_samples(name, 5, 10, check, rng, grasp_db=PINNED_DBS / f"{name}-nc.json")]
    result = agreement(samples, check, sweep_samples=20, approach_samples=8)
    print("\n" + table(result))
    for name in ("exact", "probe"):
        assert result[name].get(("clear", "refused"), 0) == 0, name
        assert result[name].get(("clear", "clear"), 0) >= 10, f"too few clear samples to test {name}"
        assert result[name].get(("refused", "refused"), 0) >= 10, f"too few refused samples to test {name}"


def test_the_compiled_check_equals_the_numpy_reference(check):
    """The default check (box-frame poses, compiled loops) and the numpy reference in W give
    the same statuses, bodies and stage sample counts, and gaps and points equal to 1e-12 m,
    on every stage of perturbed duck and bottle grasps (all stages evaluated)."""
    reference = ExecutableCheck(check.config, boxes=check.boxes, hand=check.hand, reference=True)
    rng = np.random.default_rng(11)
    samples = [s for name in ("duck", "bottle")
               for s in perturbed_samples(name, 2, 40, check, rng, grasp_db=PINNED_DBS / f"{name}-nc.json")]
    refused = 0
    for s in samples:
        a = reference.check(s.X_OH, s.q_plan, s.q_pre, s.X_WO, all_stages=True)
        b = check.check(s.X_OH, s.q_plan, s.q_pre, s.X_WO, all_stages=True)
        assert a.status == b.status
        for stage, ra in a.stages.items():
            rb = b.stages[stage]
            assert ra.samples == rb.samples and ra.limit == rb.limit
            np.testing.assert_array_equal(ra.body, rb.body)
            np.testing.assert_allclose(rb.gap, ra.gap, rtol=0.0, atol=1e-12)
            np.testing.assert_allclose(rb.point_W, ra.point_W, rtol=0.0, atol=1e-12)
            refused += int(ra.refused.sum())
    assert refused >= 10, "too few refusals to compare the attaining points"


def test_the_compiled_loops_equal_the_box_distance_on_random_points(check):
    """cell_bounds and closest_samples against WorkcellBoxes.box_distance (itself checked
    analytically in tests/test_workcell_boxes.py) on random cells and poses about a box."""
    from ncgrasp.planning.grasp.hand import PointCells
    from ncgrasp.station.retrieval.box_kernels import cell_bounds, closest_samples
    from ncgrasp.station.retrieval.workcell_boxes import WorkcellBoxes

    rng = np.random.default_rng(3)
    box = WorkcellBoxes(("b",), np.eye(3)[None], np.zeros((1, 3)), np.array([[0.05, 0.03, 0.01]]))
    cells = PointCells.build(rng.normal(scale=0.03, size=(300, 3)), cell_size=0.012)
    X = np.tile(np.eye(4), (50, 1, 1))
    X[:, :3, :3] = np.linalg.qr(rng.normal(size=(50, 3, 3)))[0]
    X[:, :3, 3] = rng.normal(scale=0.04, size=(50, 3))
    k_up, upper, lower = cell_bounds(cells.centers, cells.radii, X, box.half[0])
    d = box.box_distance(0, np.einsum("nij,cj->nci", X[:, :3, :3], cells.centers) + X[:, None, :3, 3])
    np.testing.assert_array_equal(k_up, (d + cells.radii).argmin(axis=1))
    np.testing.assert_allclose(upper, (d + cells.radii).min(axis=1), atol=1e-15)
    np.testing.assert_allclose(lower, (d - cells.radii).min(axis=1), atol=1e-15)
    for threshold in (-0.01, 0.0, 0.02):
        gap, point = closest_samples(cells.points, cells.members, cells.centers, cells.radii, X, box.half[0],
                                     threshold)
        ref_gap, ref_point = cells.closest_sample(lambda P: box.box_distance(0, P), X, threshold=threshold)
        np.testing.assert_allclose(gap, ref_gap, atol=1e-15)
        np.testing.assert_allclose(point, ref_point, atol=1e-15)
        assert np.isnan(point).any(axis=1).sum() == np.isnan(ref_point).any(axis=1).sum()
