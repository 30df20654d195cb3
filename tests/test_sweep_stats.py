"""The sweep report's numbers on hand-made rows: Wilson intervals, the paired NC − random
difference (exact McNemar, Newcombe's paired interval), the sign change, the failure
mix and the AUC equal their analytic values (no campaign is run)."""
import json
import math

import pytest
from scipy import stats as st

from ncgrasp.experiments.campaign.paired import mcnemar_exact, newcombe_interval, paired_difference
from ncgrasp.experiments.campaign.sweep_grid import plan_sweep
from ncgrasp.experiments.campaign.sweep_report import write_sweep_report
from ncgrasp.experiments.campaign.sweep_summary import sign_changes
from ncgrasp.experiments.paper.table2 import CampaignConfig

from campaign_fakes import PHASES


def _wilson(k, n, z=1.959963984540054):
    """Wilson score interval, written out here independently of campaign/stats.py."""
    p = k / n
    c = (p + z * z / (2 * n)) / (1 + z * z / n)
    h = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return c - h, c + h


def _newcombe(n11, n12, n21, n22):
    """Newcombe (1998) method 10 with his adjusted phi, written out from the paper's definition."""
    n = n11 + n12 + n21 + n22
    p1, p2 = (n11 + n12) / n, (n11 + n21) / n
    (l1, u1), (l2, u2) = _wilson(n11 + n12, n), _wilson(n11 + n21, n)
    a = n11 * n22 - n12 * n21
    c = a - n / 2 if a > n / 2 else (a if a < 0 else 0.0)
    phi = c / math.sqrt((n11 + n12) * (n21 + n22) * (n11 + n21) * (n12 + n22))
    d = p1 - p2
    return (d - math.sqrt((p1 - l1) ** 2 - 2 * phi * (p1 - l1) * (u2 - p2) + (u2 - p2) ** 2),
            d + math.sqrt((u1 - p1) ** 2 - 2 * phi * (u1 - p1) * (p2 - l2) + (p2 - l2) ** 2))


def test_mcnemar_exact_is_the_doubled_binomial_tail():
    assert mcnemar_exact(4, 1) == pytest.approx(2 * (1 + 5) / 32)        # 0.375
    assert mcnemar_exact(1, 7) == pytest.approx(2 * (1 + 8) / 256)       # 0.0703
    assert mcnemar_exact(3, 3) == 1.0 and mcnemar_exact(0, 0) == 1.0
    assert mcnemar_exact(0, 10) == pytest.approx(2 * 0.5 ** 10)
    assert mcnemar_exact(2, 9) == pytest.approx(st.binomtest(2, 11, 0.5).pvalue)


@pytest.mark.parametrize("table", [(3, 4, 1, 2), (1, 1, 7, 12), (59, 6, 16, 80), (0, 5, 0, 5), (10, 0, 0, 0)])
def test_newcombe_interval_matches_its_definition(table):
    low, high = newcombe_interval(*table)
    if 0 in ((table[0] + table[1]) * (table[2] + table[3]) * (table[0] + table[2]) * (table[1] + table[3]),):
        # an empty margin: phi = 0, the interval of two independent Wilson intervals
        n = sum(table)
        p1, p2 = (table[0] + table[1]) / n, (table[0] + table[2]) / n
        (l1, u1), (l2, u2) = _wilson(table[0] + table[1], n), _wilson(table[0] + table[2], n)
        expect = (p1 - p2 - math.hypot(p1 - l1, u2 - p2), p1 - p2 + math.hypot(u1 - p1, p2 - l2))
    else:
        expect = _newcombe(*table)
    assert (low, high) == pytest.approx(expect, abs=1e-9)
    assert -1 <= low <= high <= 1


def test_newcombe_with_correlated_pairs_is_narrower_than_unpaired():
    # strongly concordant pairs (phi > 0 after Newcombe's adjustment): narrower than phi = 0
    low, high = newcombe_interval(59, 6, 16, 80)
    n = 161
    (l1, u1), (l2, u2) = _wilson(65, n), _wilson(75, n)
    d = 65 / n - 75 / n
    assert high - low < (d + math.hypot(u1 - 65 / n, 75 / n - l2)) - (d - math.hypot(65 / n - l1, u2 - 75 / n))


def test_paired_difference_counts_and_no_pairs():
    d = paired_difference([True, True, False, False, True], [True, False, True, False, False])
    assert (d.n11, d.n12, d.n21, d.n22) == (1, 2, 1, 1) and d.diff == pytest.approx(0.2)
    assert paired_difference([], []).to_dict()["status"] == "n/a"


@pytest.mark.parametrize("values,diffs,expect", [
    ([0.3, 0.6, 0.9], [-0.2, 0.1, 0.3], [((0.3, 0.6), 0.5, True)]),
    ([0.3, 0.6, 0.9], [0.2, 0.0, -0.1], [((0.3, 0.9), 0.6, False)]),       # the zero lies on a point
    ([0.3, 0.6, 0.9, 1.2], [0.1, -0.1, -0.3, 0.3], [((0.3, 0.6), 0.45, True), ((0.9, 1.2), 1.05, True)]),
    ([0.3, 0.6], [0.1, 0.2], []),
    ([0.3, 0.6, 0.9], [-0.1, None, 0.1], [((0.3, 0.9), 0.6, True)]),       # a point without pairs
])
def test_sign_changes(values, diffs, expect):
    got = [(tuple(c["between"]), c["at"], c["interpolated"]) for c in sign_changes(values, diffs)]
    assert [(b, pytest.approx(a), i) for b, a, i in expect] == got


# ---------------------------------------------------------------- the whole report on fake rows

#: per index: (NC outcome, random outcome); 10 pairs: n11 = 3, n12 = 4, n21 = 1, n22 = 2
PAIRS_A = ([("success", "success")] * 2 + [("success_sliding", "success")] + [("success", "fail_sliding")] * 3
           + [("success_sliding", "fail_motion_planning")] + [("fail_sliding", "success_sliding")]
           + [("fail_motion_planning", "fail_sliding"), ("fail_sliding", "fail_sliding")])
LOSS_LIFT, LOSS_TRANSPORT = 6.0, 9.0   # s: before "lifted" (7.0) / before "arrive" (10.0) in PHASES


def _row(obj, planner, index, outcome, loss=None, metric=None):
    result = {"phases": dict(PHASES), "time_of_loss": loss if outcome == "fail_sliding" else None}
    return {"trial_id": f"{obj}/{planner}/{index:04d}", "object_name": obj, "planner": planner, "index": index,
            "seed": 1000 + index, "master_seed": 0, "outcome": outcome, "result": result,
            "grasp_metrics": {"nc_fc": metric, "standard_fc": metric}}


def _point_rows(pairs, nc_scores=None):
    rows = []
    for i, (a, b) in enumerate(pairs):
        # random's fail_sliding: lost in transport for even indices, at lift for odd ones
        rows.append(_row("duck", "nc", i, a, LOSS_LIFT, None if nc_scores is None else nc_scores[i]))
        rows.append(_row("duck", "random", i, b, LOSS_TRANSPORT if i % 2 == 0 else LOSS_LIFT))
    return rows


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("rep")
    plan = plan_sweep(["hand.finger_torque_limit=0.3,0.6,0.9"], [])
    flip = [(b, a) for a, b in PAIRS_A]        # NC and random swapped: the difference is -0.3
    # NC metric: successes 0.9, 0.8, 0.7, ... ; for the AUC point: 3 successes and 2 failures with a score
    scores = [0.9, 0.8, 0.7, None, None, None, None, 0.75, None, 0.1]
    rows = [_point_rows(flip), _point_rows(PAIRS_A, scores), None]
    cfg = CampaignConfig(objects=("duck",), planners=("nc", "random"), n_trials=10, out=out)
    paths = write_sweep_report(out, plan, cfg, rows)
    return out, paths, json.loads((out / "sweep_summary.json").read_text())


def test_report_wilson_and_paired_numbers_are_analytic(report):
    _, _, s = report
    point = s["points"][1]["summary"]
    nc, rnd = point["cells"]["duck/nc"], point["cells"]["duck/random"]
    # textbook Wilson 95% intervals: 7/10 -> [0.3968, 0.8922], 4/10 -> [0.1682, 0.6873]
    assert (nc["total_success"]["k"], nc["total_success"]["n"]) == (7, 10)
    assert (nc["total_success"]["ci_low"], nc["total_success"]["ci_high"]) == pytest.approx((0.3968, 0.8922), abs=1e-4)
    assert (rnd["total_success"]["ci_low"], rnd["total_success"]["ci_high"]) == pytest.approx((0.1682, 0.6873), abs=1e-4)
    assert nc["success_no_sliding"]["k"] == 5 and rnd["success_no_sliding"]["k"] == 3
    d = point["paired"]["duck"]
    assert (d["n11"], d["n12"], d["n21"], d["n22"]) == (3, 4, 1, 2)
    assert d["diff"] == pytest.approx(0.3) and d["p_value"] == pytest.approx(0.375)
    # A = 3*2 - 4*1 = 2 <= n/2: phi = 0, so the interval squares and adds the textbook Wilson margins
    assert (d["ci_low"], d["ci_high"]) == pytest.approx(
        (0.3 - math.hypot(0.7 - 0.3968, 0.6873 - 0.4), 0.3 + math.hypot(0.8922 - 0.7, 0.4 - 0.1682)), abs=2e-4)
    assert s["points"][0]["summary"]["paired"]["duck"]["diff"] == pytest.approx(-0.3)
    assert s["points"][2]["summary"] is None


def test_report_sign_change_failure_mix_and_auc(report):
    out, paths, s = report
    (change,) = [c for c in s["sign_changes"] if c["group"] == "duck"]
    (ch,) = change["changes"]
    assert ch["between"] == [0.3, 0.6] and ch["at"] == pytest.approx(0.45) and ch["from"] == "NC behind"
    md = (out / "sweep.md").read_text()
    assert "between 0.3 and 0.6 (NC behind → NC ahead; zero interpolated at 0.45)" in md
    assert "| 0.6 | duck | 70% | 40% | +30 pp [" in md and "| 0.375 | 10 (4 / 1) | 0 |" in md
    # failure mix at 0.6: random fails by sliding at indices 3, 5, 9 (odd: at lift) and 4, 8 (even: in
    # transport), by motion planning at 6; NC by sliding at 7 and 9 (at lift), by motion planning at 8
    mix = s["points"][1]["summary"]["cells"]["duck/random"]["failures"]
    assert mix == {"motion planning": 1, "perception": 0, "lost at lift": 3, "lost in transport": 2,
                   "lost (phase unknown)": 0, "error": 0}
    assert s["points"][1]["summary"]["cells"]["duck/nc"]["failures"]["lost at lift"] == 2
    # AUC of NC's metric: successes {0.9, 0.8, 0.7} vs failures {0.75, 0.1}: 5 of 6 pairs ranked right
    auc = s["points"][1]["summary"]["auc"]["nc"]["nc_fc"]
    assert auc["auc"] == pytest.approx(5 / 6) and (auc["n_pos"], auc["n_neg"]) == (3, 2)
    assert "not run" in md and set(paths) >= {"sweep.md", "sweep.html", "sweep_success.png", "sweep_difference.png"}
    assert (out / "sweep_success.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # docs-sync copies sweep.md verbatim into docs/results/: no link that would point nowhere there
    assert "](" not in md and "`sweep_success.png`" in md


def test_2d_report_heat_maps_and_changes_along_both_axes(tmp_path):
    """2 × 2 grid: NC − random is -0.3 only at (0.3, 0.4), +0.3 elsewhere; NC's rate is
    0.4 there and 0.7 elsewhere (from PAIRS_A and its flip)."""
    plan = plan_sweep(["hand.finger_torque_limit=0.3,0.9", "object.friction=0.4,1.0"], [])
    flip = [(b, a) for a, b in PAIRS_A]
    rows = [_point_rows(flip), _point_rows(PAIRS_A), _point_rows(PAIRS_A), _point_rows(PAIRS_A)]
    cfg = CampaignConfig(objects=("duck",), planners=("nc", "random"), n_trials=10, out=tmp_path)
    paths = write_sweep_report(tmp_path, plan, cfg, rows)
    assert {"sweep_heatmap.png", "sweep_difference.png"} <= set(paths)
    md = (tmp_path / "sweep.md").read_text()
    assert "| hand.finger_torque_limit \\ object.friction | 0.4 | 1 |\n|:---|---:|---:|\n| 0.3 | 40% | 70% |\n" \
           "| 0.9 | 70% | 70% |" in md
    assert ("duck, along hand.finger_torque_limit at object.friction = 0.4: between 0.3 and 0.9 "
            "(NC behind → NC ahead; zero interpolated at 0.6).") in md
    assert "duck, along hand.finger_torque_limit at object.friction = 1: no sign change." in md
    assert ("duck, along object.friction at hand.finger_torque_limit = 0.3: between 0.4 and 1 "
            "(NC behind → NC ahead; zero interpolated at 0.7).") in md
    page = (tmp_path / "sweep.html").read_text()
    assert page.count('<td class="heat"') == 2 * 4 and page.count("data:image/png;base64,") == 2


def test_2d_figures_keep_every_label_on_the_canvas_and_apart(tmp_path):
    """The heat maps' titles, axis and tick labels and colour-bar label lie inside the figure,
    and no row's x label runs into the title of the row below it (a 2 x 2 grid, 2 planners)."""
    import matplotlib.pyplot as plt  # imported here: the other tests need no figures
    import matplotlib.text

    from ncgrasp.experiments.campaign.sweep_plots import difference_heatmap_figure, heatmap_figure

    plan = plan_sweep(["hand.finger_torque_limit=0.3,0.9", "object.friction=0.4,1.0"], [])
    rows = [_point_rows(PAIRS_A)] * 4
    cfg = CampaignConfig(objects=("duck",), planners=("nc", "random"), n_trials=10, out=tmp_path)
    write_sweep_report(tmp_path, plan, cfg, rows)
    summary = json.loads((tmp_path / "sweep_summary.json").read_text())
    for make in (heatmap_figure, difference_heatmap_figure):
        fig = make(summary)
        fig.canvas.draw()
        renderer, canvas = fig.canvas.get_renderer(), fig.bbox
        for t in fig.findobj(matplotlib.text.Text):
            if not t.get_visible() or not t.get_text().strip():
                continue
            b = t.get_window_extent(renderer)
            assert (b.x0 >= canvas.x0 - 1 and b.y0 >= canvas.y0 - 1 and b.x1 <= canvas.x1 + 1
                    and b.y1 <= canvas.y1 + 1), f"{make.__name__}: {t.get_text()!r} leaves the figure"
        axes = [ax for ax in fig.axes if ax.get_title()]
        for upper in axes:
            for lower in axes:
                if lower.get_position().y1 < upper.get_position().y0:
                    xl = upper.xaxis.label.get_window_extent(renderer)
                    title = lower.title.get_window_extent(renderer)
                    assert not xl.overlaps(title), f"{make.__name__}: x label over the title below"
        plt.close(fig)
