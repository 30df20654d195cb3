"""``ncgrasp compare-tables``: campaigns side by side from their summary.json files."""
from __future__ import annotations

import json
import subprocess
import sys


def _entry(k, n):
    return {"k": k, "n": n, "rate": k / n, "ci_low": 0.0, "ci_high": 1.0, "confidence": 0.95}


def _summary(success, sliding, fail_sliding, fail_mp, n=10, pinned=1, p_value=0.5, on_bin=None):
    cells, pooled = {}, {}
    for planner, (s, ss, fs, fm) in {"nc": (success, sliding, fail_sliding, fail_mp),
                                     "random": (5, 0, 3, 2)}.items():
        outcomes = {"success": _entry(s, n), "success_sliding": _entry(ss, n), "fail_sliding": _entry(fs, n),
                    "fail_motion_planning": _entry(fm, n), "fail_perception": _entry(0, n), "error": _entry(0, n)}
        cell = {"n": n, "outcomes": outcomes, "total_success": _entry(s + ss, n),
                "fail_motion_planning_incl_perception": _entry(fm, n)}
        cells[f"duck/{planner}"] = cell
        pooled[planner] = cell
    return {"campaign": {"overrides": ["object.friction.low=1.0"]}, "cells": cells,
            "pooled": {"cells": pooled, "campaign": {"total_success": {"p_value": p_value}}},
            "grip": {"duck/nc": {"closed_grasps": 8, "closed_pinned": pinned}, "duck/random": {"closed_grasps": 8,
                                                                                              "closed_pinned": 0}},
            "metric_vs_outcome": {"all": {"standard_fc": {"auc": 0.75}, "nc_fc": {"auc": None}}}} | (
        {} if on_bin is None else {"grip": {"duck/nc": {"closed_grasps": 8, "closed_pinned": pinned,
                                                       "closed_recorded": 8, "closed_finger_on_bin": on_bin},
                                           "duck/random": {"closed_grasps": 8, "closed_pinned": 0,
                                                           "closed_recorded": 8, "closed_finger_on_bin": 0,
                                                           "executed_with_standard": 9, "executed_force_closure": 2,
                                                           "executed_with_capacity": 9, "executed_liftable": 1}}})


def test_compare_tables_side_by_side(tmp_path):
    runs = []
    for name, summary in (("a", _summary(2, 1, 4, 3)), ("b", _summary(0, 0, 7, 3, pinned=0, p_value=0.01, on_bin=3))):
        d = tmp_path / name
        d.mkdir()
        (d / "summary.json").write_text(json.dumps(summary))
        runs.append(str(d))
    out = tmp_path / "cmp"
    res = subprocess.run([sys.executable, "-m", "ncgrasp", "compare-tables", *runs, "--out", str(out)],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    md = (out / "table2-compare.md").read_text()
    assert f"1. `{runs[0]}` (unknown; object.friction.low=1.0)" in md
    assert "| duck / nc | 3 / 10 · 4 / 10 · 3 / 10 | 0 / 10 · 7 / 10 · 3 / 10 |" in md
    assert "| run 1 | 3 / 10 | 5 / 10 | 0.5 | 1 / 8 (12 %) | 1 / 16 | – | – | – | 0.75 / – |" in md
    assert "| run 2 | 0 / 10 | 5 / 10 | 0.01 | 0 / 5 (0 %) | 0 / 16 | 3 / 16 | 2 / 9 | 1 / 9 | 0.75 / – |" in md
    assert (out / "table2-compare.md.json").is_file()
    bad = subprocess.run([sys.executable, "-m", "ncgrasp", "compare-tables", str(tmp_path), "--out",
                          str(tmp_path / "x")], capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "summary.json" in bad.stderr


def test_compare_tables_takes_a_one_planner_run(tmp_path):
    """A sensitivity run of one planner has no pooled block: its cells are summed, no p."""
    s = _summary(2, 1, 4, 3)
    s["pooled"] = None
    s["cells"] = {"duck/random_topk": s["cells"]["duck/random"]}
    s["grip"] = {"duck/random_topk": {"closed_grasps": 8, "closed_pinned": 0}}
    d = tmp_path / "one"
    d.mkdir()
    (d / "summary.json").write_text(json.dumps(s))
    res = subprocess.run([sys.executable, "-m", "ncgrasp", "compare-tables", str(d), "--out", str(tmp_path / "o")],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert "| run 1 | 5 / 10 | – | 0 / 5 (0 %) | 0 / 8 | – | – | – | 0.75 / – |" in (tmp_path / "o" / "table2-compare.md").read_text()
