"""Table II summary from synthetic rows: counts, rates, intervals, Fisher
tables, the paper's column beside ours, metric-vs-outcome n/a handling."""
import pytest

from ncgrasp.experiments.campaign.metric_outcome import metric_vs_outcome, metric_vs_outcome_markdown
from ncgrasp.experiments.campaign.paper import PAPER_TABLE2
from ncgrasp.experiments.campaign.report import summarize, table2_markdown
from ncgrasp.experiments.campaign.stats import fisher_2x2, wilson


def _rows(spec):
    """spec: {(obj, planner): [outcome, ...]} -> rows with a metric = index."""
    rows = []
    for (obj, pl), outs in spec.items():
        for i, o in enumerate(outs):
            m = None if o in ("fail_motion_planning", "error") else float(i)
            rows.append({"trial_id": f"{obj}/{pl}/{i:04d}", "object_name": obj, "planner": pl,
                         "index": i, "outcome": o, "engine_error": None if o != "error" else
                         {"kind": "crash", "message": "worker died", "detail": "..."},
                         "grasp_metrics": {k: m for k in ("standard_fc", "nc_fc", "standard_vgws", "nc_vgws")}})
    return rows


def test_counts_rates_intervals_and_fisher():
    rows = _rows({("duck", "nc"): ["success"] * 6 + ["success_sliding", "fail_sliding", "error", "fail_motion_planning"],
                  ("duck", "random"): ["success"] * 3 + ["fail_sliding"] * 5 + ["fail_motion_planning"] * 2})
    s = summarize(rows, ["duck"], ["nc", "random"], {"n_trials": 10})
    nc = s["cells"]["duck/nc"]
    assert nc["n"] == 10  # the error is counted, not dropped
    assert sum(p["k"] for p in nc["outcomes"].values()) == 10
    assert sum(p["rate"] for p in nc["outcomes"].values()) == pytest.approx(1.0)
    assert nc["total_success"]["k"] == 7
    w = wilson(7, 10)
    assert (nc["total_success"]["ci_low"], nc["total_success"]["ci_high"]) == (w.low, w.high)
    f = s["fisher"]["duck"]["campaign"]
    assert f["total_success"]["table"] == [[7, 3], [3, 7]]
    assert f["total_success"]["p_value"] == pytest.approx(fisher_2x2(7, 3, 3, 7).p_value)
    assert f["fail_sliding"]["table"] == [[1, 9], [5, 5]]
    paper = s["fisher"]["duck"]["paper"]["fail_sliding"]["table"]
    assert paper == [[3, 7], [4, 6]]
    assert nc["paper"]["outcomes"]["success"]["k"] == PAPER_TABLE2["duck", "nc"]["success"]
    assert s["errors"] == [{"trial_id": "duck/nc/0008", "kind": "crash", "message": "worker died"}]
    md = table2_markdown(s)
    for label in ("Success (sliding)", "Fail (motion planning)", "Error", "Paper", "Fisher"):
        assert label in md


def test_pooled_over_objects_sums_cells_and_tests_the_sums():
    rows = _rows({("duck", "nc"): ["success"] * 4 + ["fail_sliding"] * 6,
                  ("duck", "random"): ["success"] * 2 + ["fail_motion_planning"] * 8,
                  ("bottle", "nc"): ["success_sliding"] * 5 + ["fail_motion_planning"] * 5,
                  ("bottle", "random"): ["success"] + ["fail_sliding"] * 9})
    s = summarize(rows, ["duck", "bottle"], ["nc", "random"], {"n_trials": 10})
    pooled = s["pooled"]
    assert pooled["cells"]["nc"]["total_success"]["k"] == 9 and pooled["cells"]["nc"]["n"] == 20
    assert pooled["cells"]["random"]["outcomes"]["fail_sliding"]["k"] == 9
    f = pooled["campaign"]
    assert f["total_success"]["table"] == [[9, 11], [3, 17]]
    assert f["total_success"]["p_value"] == pytest.approx(fisher_2x2(9, 11, 3, 17).p_value)
    assert f["fail_sliding"]["table"] == [[6, 14], [9, 11]]
    # the paper's pooled counts: duck + bottle, NC vs random total success
    paper_nc = sum(PAPER_TABLE2[o, "nc"]["success"] + PAPER_TABLE2[o, "nc"]["success_sliding"] for o in ("duck", "bottle"))
    paper_rand = sum(PAPER_TABLE2[o, "random"]["success"] + PAPER_TABLE2[o, "random"]["success_sliding"]
                     for o in ("duck", "bottle"))
    assert pooled["paper"]["total_success"]["table"] == [[paper_nc, 20 - paper_nc], [paper_rand, 20 - paper_rand]]
    assert "all objects (pooled)" in table2_markdown(s)


def test_grip_summary_loss_phases_and_median_slip():
    phases = {"closed": 4.0, "lifted": 6.0, "turned": 8.0, "arrive": 10.0, "end": 12.0}

    flanges = [f"finger{i}_flange{j}" for i in (1, 2, 3) for j in (1, 2, 3)]

    def row(i, outcome, t_loss=None, slip=None):
        closed = outcome != "fail_motion_planning"
        # finger 1: 1 + 2 N, finger 2: 3 N, finger 3: i N (0 for trial 0: not loaded)
        normal = [1.0, 2.0, 0.0, 0.0, 0.0, 3.0, 0.0, float(i), 0.0]
        return {"trial_id": f"duck/nc/{i:04d}", "object_name": "duck", "planner": "nc", "index": i,
                "outcome": outcome, "engine_error": None, "grasp_metrics": None,
                "result": {"time_of_loss": t_loss, "phases": phases,
                           "slip": None if slip is None else {"max_distance": slip},
                           "tactile": {"flanges": flanges, "normal_at_closed": normal} if closed else None}}

    rows = [row(0, "fail_sliding", 5.0), row(1, "fail_sliding", 6.0), row(2, "fail_sliding", 9.5),
            row(3, "success", slip=0.004), row(4, "success_sliding", slip=0.030),
            row(5, "success_sliding", slip=0.020), row(6, "fail_motion_planning")]
    g = summarize(rows, ["duck"], ["nc"], {})["grip"]["duck/nc"]
    assert g["fail_sliding_phase"] == {"lift": 2, "transport": 1}
    assert g["delivered"] == 3 and g["delivered_median_slip_m"] == pytest.approx(0.020)
    assert g["closed_grasps"] == 6 and g["closed_all_fingers_loaded"] == 5
    assert g["closed_median_finger_normal_N"] == pytest.approx([3.0, 3.0, 2.5])
    assert "lift 2, transport 1" in table2_markdown(summarize(rows, ["duck"], ["nc"], {}))


def test_grip_summary_counts_pinned_trials():
    def row(i, pinned):
        tactile = None if pinned is None else {"flanges": ["finger1_flange1"], "normal_at_closed": [1.0],
                                               "pinned": pinned}
        return {"trial_id": f"duck/nc/{i:04d}", "object_name": "duck", "planner": "nc", "index": i,
                "outcome": "success", "engine_error": None, "grasp_metrics": None,
                "result": {"time_of_loss": None, "phases": {}, "slip": {"max_distance": 0.0}, "tactile": tactile}}

    s = summarize([row(0, True), row(1, False), row(2, True), row(3, None)], ["duck"], ["nc"], {})
    assert s["grip"]["duck/nc"]["closed_pinned"] == 2 and s["grip"]["duck/nc"]["closed_grasps"] == 3
    assert "| pinned |" in table2_markdown(s) and "| 2 of 3 |" in table2_markdown(s)


def test_objects_without_paper_column_and_single_planner():
    rows = _rows({("box", "nc"): ["success", "success"]})
    s = summarize(rows, ["box"], ["nc"], {})
    assert s["cells"]["box/nc"]["paper"] is None and s["fisher"] == {}
    assert "no column" in table2_markdown(s)


def test_metric_vs_outcome_perfect_ranking_and_one_class_na():
    # success rows get high metrics (indices 2..5), failures low (0, 1): AUC 1
    rows = _rows({("duck", "nc"): ["fail_sliding", "fail_sliding", "success", "success", "success", "success"],
                  ("duck", "random"): ["success", "success_sliding", "fail_motion_planning"]})
    r = metric_vs_outcome(rows, ["nc", "random"])
    assert r["nc"]["nc_fc"]["auc"] == pytest.approx(1.0)
    assert r["random"]["nc_fc"]["status"] == "n/a" and "one class" in r["random"]["nc_fc"]["reason"]
    md = metric_vs_outcome_markdown(r, len(rows))
    assert "n/a (only one class" in md


def test_grip_summary_approach_shift():
    """Median shift over trials with a plan; > 5 mm counted with how many of those delivered."""
    def row(i, outcome, shift):
        return {"trial_id": f"duck/nc/{i:04d}", "object_name": "duck", "planner": "nc", "index": i,
                "outcome": outcome, "engine_error": None, "grasp_metrics": None,
                "result": {"time_of_loss": None, "phases": {}, "slip": None, "tactile": None,
                           "approach_shift": None if shift is None else {"distance": shift, "angle_deg": 0.0}}}

    rows = [row(0, "success", 0.001), row(1, "fail_sliding", 0.020), row(2, "success_sliding", 0.008),
            row(3, "success", 0.003), row(4, "fail_motion_planning", None)]
    s = summarize(rows, ["duck"], ["nc"], {})
    g = s["grip"]["duck/nc"]
    assert g["shift_trials"] == 4 and g["shift_median_m"] == pytest.approx(0.0055)
    assert (g["shifted"], g["shifted_delivered"], g["unshifted_delivered"]) == (2, 1, 2)
    assert "median 5.5 mm; > 5 mm in 2 of 4 (delivered 1 of 2; rest 2 of 2)" in table2_markdown(s)


def test_grip_uses_the_objects_forces_and_counts_fingers_on_the_bin():
    flanges = ["finger1_flange1", "finger1_flange2", "finger2_flange1"]

    def row(i, object_N, other_N):
        contacts = {"flanges": flanges, "at_closed": {"object_N": object_N, "other_N": other_N},
                    "finger_on_bin_N": 2.0, "finger_on_bin_at_closed": max(other_N) > 2.0}
        tactile = {"flanges": flanges, "normal_at_closed": [a + b for a, b in zip(object_N, other_N)], "pinned": False}
        return {"trial_id": f"duck/nc/{i:04d}", "object_name": "duck", "planner": "nc", "index": i,
                "outcome": "success", "engine_error": None, "grasp_metrics": None,
                "result": {"time_of_loss": None, "phases": {}, "slip": {"max_distance": 0.0}, "tactile": tactile,
                           "contacts": contacts}}

    rows = [row(0, [1.0, 2.0, 3.0], [0.0, 30.0, 0.0]), row(1, [1.0, 0.0, 1.0], [0.0, 0.0, 1.5]),
            row(2, [3.0, 0.0, 5.0], [0.0, 0.0, 0.0])]
    g = summarize(rows, ["duck"], ["nc"], {})["grip"]["duck/nc"]
    # finger 1 = flanges 1 + 2 on the object only (the tactile sum would count the 30 N on the bin)
    assert g["closed_median_finger_normal_N"] == pytest.approx([3.0, 3.0])
    assert g["closed_finger_on_bin"] == 1 and g["closed_recorded"] == 3 and g["finger_on_bin_N"] == [2.0]
    md = table2_markdown(summarize(rows, ["duck"], ["nc"], {}))
    assert "| finger on bin |" in md and "| 1 of 3 (> 2 N) |" in md


def test_grip_counts_planned_force_closure_and_the_hands_share_of_the_weight():
    """*in force closure* counts the executed grasps whose planned standard metric is in force
    closure; *hand's share of the weight* is the median of the records' shares and how many
    pressed the object into the floor (share < 0)."""
    def row(i, share, fc, capacity=None):
        contacts = {"flanges": ["f"], "at_closed": {"object_N": [1.0], "other_N": [0.0]},
                    "finger_on_bin_N": 2.0, "finger_on_bin_at_closed": False, "hand_lift_share_at_closed": share}
        return {"trial_id": f"duck/nc/{i:04d}", "object_name": "duck", "planner": "nc", "index": i,
                "outcome": "fail_sliding", "engine_error": None, "grasp_metrics": None,
                "result": {"time_of_loss": None, "phases": {}, "slip": {"max_distance": 0.1}, "contacts": contacts,
                           "grasp_metrics": {"standard": {"force_closure": fc}},
                           "closing": {"lift_capacity_N": capacity}, "drawn": {"mass": 0.1}}}

    rows = [row(0, -2.7, True, 9.81 * 0.1 * 1.5), row(1, 0.3, False, 0.0), row(2, 0.9, False),
            row(3, None, False, 9.81 * 0.1 * 0.5)]
    g = summarize(rows, ["duck"], ["nc"], {})["grip"]["duck/nc"]
    assert g["executed_force_closure"] == 1 and g["executed_with_standard"] == 4
    assert g["closed_lift_shares"] == 3 and g["closed_pressed_down"] == 1
    assert g["closed_lift_share_median"] == pytest.approx(0.3)
    assert g["executed_with_capacity"] == 3 and g["executed_liftable"] == 1
    assert g["capacity_over_weight_median"] == pytest.approx(0.5)
    md = table2_markdown(summarize(rows, ["duck"], ["nc"], {}))
    assert "| in force closure | planned lift capacity / weight | hand's share of the weight |" in md
    assert "| 1 of 4 | median 0.50; ≥ 1 in 1 of 3 | median 0.30; < 0 in 1 of 3 |" in md
