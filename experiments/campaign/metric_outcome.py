"""How well each quality metric of the chosen grasp predicts success.

For each metric in :data:`~ncgrasp.experiments.campaign.rows.METRIC_KEYS` (standard
and NC Ferrari–Canny L1 and L∞, standard and NC V_GWS) the ROC AUC
of the metric for *total success* (success or success_sliding) over the
trials that executed a grasp (a metric value present: ``fail_motion_planning``
and engine errors carry none), with a DeLong 95% interval; over all trials and
per planner.  AUC 0.5 = no better than chance.  Degenerate cases (one class
only, fewer than two of a class) are reported as n/a with the reason.
"""
from __future__ import annotations

from typing import Any, Mapping, Sequence

from ncgrasp.experiments.campaign.rows import METRIC_KEYS
from ncgrasp.experiments.campaign.stats import roc_auc

METRIC_LABELS: dict[str, str] = {
    "standard_fc": "standard FC (Ferrari–Canny L1)",
    "nc_fc": "NC FC (Ferrari–Canny L1, expanded cones)",
    "standard_fc_linf": "standard FC (Ferrari–Canny L∞)",
    "nc_fc_linf": "NC FC (Ferrari–Canny L∞, expanded cones)",
    "standard_vgws": "standard V_GWS",
    "nc_vgws": "NC V_GWS",
}

SUCCESS = ("success", "success_sliding")


def metric_vs_outcome(rows: Sequence[Mapping[str, Any]], planners: Sequence[str]) -> dict[str, Any]:
    """``{group: {metric: AucResult.to_dict()}}`` for group ``"all"`` and each planner."""
    groups: dict[str, list[Mapping[str, Any]]] = {"all": list(rows)}
    for pl in planners:
        groups[pl] = [r for r in rows if r["planner"] == pl]
    out: dict[str, Any] = {}
    for g, rs in groups.items():
        labels = [r["outcome"] in SUCCESS for r in rs]
        out[g] = {m: roc_auc([(r.get("grasp_metrics") or {}).get(m) for r in rs], labels).to_dict()
                  for m in METRIC_KEYS}
    return out


def metric_vs_outcome_markdown(result: Mapping[str, Any], n_rows: int) -> str:
    lines = ["# Does the chosen grasp's quality predict success?", "",
             "ROC AUC of each metric of the executed grasp for total success "
             "(success or success (sliding)), DeLong 95% interval. Trials without an "
             "executed grasp (fail (motion planning), errors) have no metric and are "
             f"excluded; {n_rows} trials in total. AUC 0.5 = chance, 1 = perfect ranking.", ""]
    groups = list(result)
    lines.append("| Metric | " + " | ".join(groups) + " |")
    lines.append("|---|" + "---|" * len(groups))
    for m in METRIC_KEYS:
        cells = []
        for g in groups:
            a = result[g][m]
            if a["auc"] is None:
                cells.append(f"n/a ({a['reason']})")
            elif a["ci_low"] is None:
                cells.append(f"{a['auc']:.2f} ({a['reason']}; {a['n_pos']}+/{a['n_neg']}−)")
            else:
                cells.append(f"{a['auc']:.2f} [{a['ci_low']:.2f}, {a['ci_high']:.2f}] "
                             f"({a['n_pos']}+/{a['n_neg']}−)")
        lines.append(f"| {METRIC_LABELS[m]} | " + " | ".join(cells) + " |")
    lines += ["", "(k+/j−: successes / failures among the trials with a metric.)"]
    return "\n".join(lines) + "\n"
