"""The paper's Table II (Liu et al., Section V.C: "Comparison result for real
robot experiment"), 10 real-robot trials per object × planner.  The reference
the reproduced table is printed beside; never used to decide an outcome."""
from __future__ import annotations

#: (object, planner) -> counts of the four outcomes of Table II.
PAPER_TABLE2: dict[tuple[str, str], dict[str, int]] = {
    ("doralogo", "nc"): {"success": 8, "success_sliding": 1, "fail_sliding": 1, "fail_motion_planning": 0},
    ("doralogo", "random"): {"success": 4, "success_sliding": 1, "fail_sliding": 2, "fail_motion_planning": 3},
    ("bottle", "nc"): {"success": 6, "success_sliding": 2, "fail_sliding": 0, "fail_motion_planning": 2},
    ("bottle", "random"): {"success": 5, "success_sliding": 1, "fail_sliding": 1, "fail_motion_planning": 3},
    ("duck", "nc"): {"success": 7, "success_sliding": 0, "fail_sliding": 3, "fail_motion_planning": 0},
    ("duck", "random"): {"success": 4, "success_sliding": 0, "fail_sliding": 4, "fail_motion_planning": 2},
}

#: Trials per cell in the paper.
PAPER_TRIALS_PER_CELL = 10
