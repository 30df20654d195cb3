"""``coverage_of`` on hand-made checks: executable counts per pose, the score filter, the best
ratio and what blocks (the hand body and workcell box of each geometric refusal)."""
import numpy as np

from ncgrasp.station.retrieval.coverage import PoseChecks, coverage_of


def _checks() -> PoseChecks:
    # 2 poses x 4 grasps; grasp 3 has no score (retrieval cannot rank it)
    executable = np.array([[True, False, False, True], [True, True, False, False]])
    status = np.array([["executable", "blocked_preshape", "blocked_preshape", "executable"],
                       ["executable", "executable", "blocked_planned", "from_below"]], dtype=object)
    body = np.array([["", "palm", "finger_middle_front_link", ""],
                     ["", "", "palm", ""]], dtype=object)
    box = np.array([["", "bin::stand", "bin::floor", ""], ["", "", "bin::stand", ""]], dtype=object)
    return PoseChecks(executable, status, np.array([0.2, 0.4, 0.1, 0.0]), np.array([0.5, 0.7]), body, box)


def test_coverage_counts_scores_and_blockers():
    cov = coverage_of("duck", "nc", _checks())
    np.testing.assert_array_equal(cov.n_executable, [1, 2])          # grasp 3 is unrankable
    np.testing.assert_array_equal(cov.n_executable_any, [2, 2])
    np.testing.assert_allclose(cov.best_ratio, [0.2 / 0.4, 1.0])
    assert cov.statuses == {"executable": 4, "blocked_preshape": 2, "blocked_planned": 1, "from_below": 1}
    assert cov.blockers == {("blocked_preshape", "palm", "bin::stand"): 1,
                            ("blocked_preshape", "finger_middle_front_link", "bin::floor"): 1,
                            ("blocked_planned", "palm", "bin::stand"): 1}
    assert cov.top_blockers(2) == [(1, "blocked_planned", "palm", "bin::stand"),
                                   (1, "blocked_preshape", "finger_middle_front_link", "bin::floor")]
    s = cov.summary()
    assert s["min"] == 1 and s["poses_with_none"] == 0 and s["ranked_grasps"] == 3
    assert len(s["top_blockers"]) == 3


def test_coverage_of_a_prefix_counts_only_its_grasps():
    cov = coverage_of("duck", "nc", _checks(), n_grasps=2)
    np.testing.assert_array_equal(cov.n_executable, [1, 2])
    assert cov.blockers == {("blocked_preshape", "palm", "bin::stand"): 1}
    assert cov.n_grasps == 2


def test_coverage_counts_liftable_grasps_per_pose_and_in_a_prefix():
    c = _checks()
    liftable = np.array([[True, False, False, True], [False, True, False, False]])
    checks = PoseChecks(c.executable, c.status, c.score, c.cpu_s, c.hand_body, c.workcell_box, liftable)
    cov = coverage_of("duck", "nc", checks)
    np.testing.assert_array_equal(cov.n_liftable, [2, 1])    # grasp 3 counts: any score
    s = cov.summary()
    assert (s["liftable_min"], s["liftable_median"]) == (1, 1.5)
    np.testing.assert_array_equal(coverage_of("duck", "nc", checks, n_grasps=1).n_liftable, [1, 0])
    assert "liftable_min" not in coverage_of("duck", "nc", c).summary()


def test_liftable_needs_executable_and_the_nominal_weight(monkeypatch):
    """_liftable runs the lift capacity on the executable grasps only and compares it with the
    object's nominal weight at the pose (gravity along -z of W, mapped into O)."""
    from types import SimpleNamespace

    import ncgrasp.station.retrieval.coverage as coverage
    seen = []

    def fake_capacity(X_OH, q_hand, contacts, com, up_O, scenario):
        seen.append((X_OH, up_O))
        return {0: 10.0, 2: 0.01}[X_OH]
    monkeypatch.setattr(coverage, "planned_lift_capacity", fake_capacity)
    monkeypatch.setattr(coverage.objects, "info", lambda name: SimpleNamespace(mass=0.1, com=(0.0, 0.0, 0.0)))
    db = SimpleNamespace(grasps=[SimpleNamespace(X_OH=k, q_hand=None, contacts=()) for k in range(3)])
    X_WO = np.eye(4)
    X_WO[:3, :3] = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]    # O's y axis points up in W: up_O = (0, 1, 0)
    out = coverage._liftable(db, np.array([True, False, True]), X_WO, SimpleNamespace(object_name="duck"))
    np.testing.assert_array_equal(out, [True, False, False])
    assert [k for k, _ in seen] == [0, 2]
    np.testing.assert_allclose(seen[0][1], [0.0, 1.0, 0.0])
