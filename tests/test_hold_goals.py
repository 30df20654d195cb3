"""The fidelity-goals table of a hold-test summary (experiments/labs/hold_goals.py) on hand-made cells."""
from __future__ import annotations

from ncgrasp.experiments.labs.hold_goals import GOALS, goals_markdown


def _cell(touch, err50, err90, rest, fc_hold, auc):
    return {"n_ok": 10, "all_planned_touching": touch, "contact_error_mm": [err50, err90], "at_rest": rest,
            "holds_all_fc": fc_hold, "auc_fc_flag": {"auc": auc}}


def _rows(cells):
    lines = goals_markdown(cells)
    assert lines[0].startswith("| goal |") and lines[1] == "|---|---|---|"
    return {line.split(" | ")[0].lstrip("| "): line for line in lines[2:]}


def test_each_goal_counts_the_cells_meeting_it_on_the_right_side_of_its_threshold():
    cells = {("duck", "nc"): _cell(1.0, 1.5, 4.0, 0.95, 0.9, 0.8),      # meets every goal (at the thresholds)
             ("duck", "random"): _cell(0.7, 2.5, 30.0, 0.4, None, None),  # meets none; FC share and AUC undefined
             ("box", "random"): _cell(0.94, 2.0, 5.1, 1.0, 0.5, 0.79)}
    rows = _rows(cells)
    assert len(rows) == len(GOALS)
    touch, med, p90, rest, fc, auc = (rows[g.text] for g in GOALS)
    assert touch.endswith("| 70 % – 100 % | 1 of 3 (duck/nc) |")
    assert med.endswith("| 1.5 mm – 2.5 mm | 2 of 3 (duck/nc, box/random) |")
    assert p90.endswith("| 4.0 mm – 30.0 mm | 1 of 3 (duck/nc) |")
    assert rest.endswith("| 40 % – 100 % | 2 of 3 (duck/nc, box/random) |")
    assert fc.endswith("| 50 % – 90 % (n/a in 1) | 1 of 3 (duck/nc) |")
    assert auc.endswith("| 0.79 – 0.80 (n/a in 1) | 1 of 3 (duck/nc) |")


def test_all_cells_meeting_a_goal_are_not_listed_and_empty_cells_are_left_out():
    cells = {("a", "nc"): _cell(1.0, 1.0, 2.0, 1.0, 1.0, 1.0), ("b", "nc"): _cell(1.0, 1.0, 2.0, 1.0, 1.0, 1.0),
             ("c", "nc"): {"n_ok": 0}}
    rows = _rows(cells)
    assert all(line.endswith("| 2 of 2 |") for line in rows.values())
    none = _rows({("a", "nc"): _cell(0.5, 9.0, 9.0, 0.0, None, None)})
    assert none[GOALS[4].text].endswith("| n/a | 0 of 1 |")
