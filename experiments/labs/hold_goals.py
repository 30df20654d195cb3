"""The execution-fidelity goals checked on a hold-test run's cell summaries.

The goals (at mu = 0.5, perfect perception, free space; :mod:`ncgrasp.experiments.labs.hold_report`
computes the statistics per object x planner cell):

- >= 95 % of grasps touch with every planned finger on its planned flange;
- contact error median <= 2 mm and p90 <= 5 mm;
- >= 95 % of grasps are at rest at the end of closing;
- grasps planned in force closure (standard cone) hold 1 weight in all 14 directions in >= 90 %;
- the ROC AUC of the standard force-closure flag for "holds in all 14 directions" >= 0.8.

:func:`goals_markdown` writes one table row per goal: the range measured over the cells and
the cells that meet it, so a results page shows the goals from the command's own output.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Mapping

__all__ = ["Goal", "GOALS", "goal_values", "goals_markdown"]


@dataclass(frozen=True)
class Goal:
    """One fidelity goal: ``value(cell summary)`` compared with ``threshold``.

    ``at_least`` True: met when value >= threshold; False: met when value <= threshold.
    ``value`` returns None where the cell has no defined value (no force-closure grasp, an
    undefined AUC); such a cell does not meet the goal.
    """

    text: str
    value: Callable[[Mapping[str, Any]], float | None]
    threshold: float
    at_least: bool
    unit: str  # "%" (shares shown x 100), "mm" or "" (a plain number)

    def met(self, v: float | None) -> bool:
        if v is None:
            return False
        return v >= self.threshold if self.at_least else v <= self.threshold

    def fmt(self, v: float | None) -> str:
        if v is None:
            return "n/a"
        if self.unit == "%":
            return f"{100 * v:.0f} %"
        if self.unit == "mm":
            return f"{v:.1f} mm"
        return f"{v:.2f}"


GOALS: tuple[Goal, ...] = (
    Goal("every planned finger on its planned flange ≥ 95 %", lambda s: s.get("all_planned_touching"), 0.95,
         True, "%"),
    Goal("contact error median ≤ 2 mm", lambda s: s["contact_error_mm"][0], 2.0, False, "mm"),
    Goal("contact error p90 ≤ 5 mm", lambda s: s["contact_error_mm"][1], 5.0, False, "mm"),
    Goal("at rest at the end of closing ≥ 95 %", lambda s: s.get("at_rest"), 0.95, True, "%"),
    Goal("force-closure grasps hold 1 weight in all 14 directions ≥ 90 %", lambda s: s.get("holds_all_fc"), 0.90,
         True, "%"),
    Goal("AUC of the standard force-closure flag ≥ 0.8", lambda s: s["auc_fc_flag"]["auc"], 0.8, True, ""),
)


def goal_values(cells: Mapping[tuple, Mapping[str, Any]], goal: Goal) -> dict[tuple, float | None]:
    """``goal``'s value per cell that has measured grasps (cells without any are left out)."""
    return {key: goal.value(s) for key, s in cells.items() if s.get("n_ok")}


def goals_markdown(cells: Mapping[tuple, Mapping[str, Any]]) -> list[str]:
    """Lines of a Markdown table: goal | measured over the cells (min – max) | cells meeting it."""
    lines = ["| goal | measured over the cells (min – max) | cells meeting it |", "|---|---|---|"]
    for goal in GOALS:
        values = goal_values(cells, goal)
        defined = [v for v in values.values() if v is not None]
        if defined:
            lo, hi = min(defined), max(defined)
            measured = goal.fmt(lo) if lo == hi else f"{goal.fmt(lo)} – {goal.fmt(hi)}"
            undefined = len(values) - len(defined)
            if undefined:
                measured += f" (n/a in {undefined})"
        else:
            measured = "n/a"
        meeting = [f"{o}/{p}" for (o, p), v in values.items() if goal.met(v)]
        who = f" ({', '.join(meeting)})" if meeting and len(meeting) < len(values) else ""
        lines.append(f"| {goal.text} | {measured} | {len(meeting)} of {len(values)}{who} |")
    return lines

