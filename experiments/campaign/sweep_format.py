"""Text of a sweep's numbers, shared by ``sweep.md`` and ``sweep.html``."""
from __future__ import annotations

from typing import Any, Mapping

from ncgrasp.experiments.campaign.metric_outcome import METRIC_LABELS
from ncgrasp.experiments.campaign.sweep_grid import COUPLING_RULES
from ncgrasp.experiments.campaign.sweep_summary import AUC_METRICS, FAILURE_CLASSES


#: the sections' legends (the HTML page shows the same)
SUCCESS_LEGEND = ("Total success (success + success with sliding) and success without sliding per object × "
                  "planner: count/n (rate, Wilson 95% interval).")
PAIRED_LEGEND = ("Difference of total success rates over pairs (same object and index, so the same seed) with "
                 "Newcombe's paired score interval, and the exact McNemar test on the discordant pairs "
                 "(docs/campaign.md, Sweeps); pairs with an error or a missing trial are left out.")
FAILURE_LEGEND = ("Failures per point and cell: motion planning, perception, objects lost at lift (during closing "
                  "or the lift) and in transport (base turn, transport, at the tray), by the phase of the "
                  "trial's time_of_loss (campaign/report.py loss_phase).")
AUC_LEGEND = ("ROC AUC of the executed grasp's metric for total success, DeLong 95% interval "
              "(k+/j−: successes / failures among trials with a metric).")


def intro_text(summary: Mapping[str, Any], cfg) -> str:
    axes = " × ".join(f"{a['key']} ∈ {{{', '.join(f'{v:g}' for v in a['values'])}}}" for a in summary["axes"])
    return (f"Grid {axes}; {cfg.n_trials} trials per object × planner per point, objects "
            f"{', '.join(cfg.objects)}, planners {', '.join(cfg.planners)}, master seed {cfg.master_seed}, "
            f"trial function {cfg.trial_fn}" + (f", --set {', '.join(cfg.overrides)}" if cfg.overrides else "")
            + ". Every point is an ordinary ncgrasp table2 campaign in its own directory, with the same master "
            "seed, hence the same per-trial seeds (common random numbers): the points differ only by the "
            "varied keys. A drawn (range) key is pinned at each value: low = high = v.")


def pct(x: float | None) -> str:
    return "–" if x is None else f"{100 * x:.0f}%"


def fmt_prop(p: Mapping[str, Any]) -> str:
    """``k/n (rate, low–high)``, or – for an empty cell."""
    if not p or p["n"] == 0:
        return "–"
    return f"{p['k']}/{p['n']} ({pct(p['rate'])}, {pct(p['ci_low'])}–{pct(p['ci_high'])})"


def fmt_diff(d: Mapping[str, Any] | None) -> str:
    """``+12 pp [−5, +28]``, or n/a with the reason."""
    if not d or d.get("diff") is None:
        return f"n/a ({(d or {}).get('reason') or 'not run'})"
    return f"{100 * d['diff']:+.0f} pp [{100 * d['ci_low']:+.0f}, {100 * d['ci_high']:+.0f}]"


def point_label(point: Mapping[str, Any]) -> str:
    return ", ".join(f"{v:g}" for v in point["values"])


def fmt_auc(a: Mapping[str, Any]) -> str:
    if a["auc"] is None:
        return f"n/a ({a['reason']})"
    if a["ci_low"] is None:
        return f"{a['auc']:.2f} ({a['reason']}; {a['n_pos']}+/{a['n_neg']}−)"
    return f"{a['auc']:.2f} [{a['ci_low']:.2f}, {a['ci_high']:.2f}] ({a['n_pos']}+/{a['n_neg']}−)"


# ----------------------------------------------------------------- tables: (header, rows) of text

def coupling_table(plan) -> tuple[list[str], list[list[str]]]:
    """Every coupling rule, and whether (and how) this sweep applies it."""
    applied = {c.rule.coupled: c for c in plan.couplings}
    rows = [[r.key, r.coupled, r.rule,
             ("yes: " + applied[r.coupled].statement()) if r.coupled in applied else "no (key not varied)"]
            for r in COUPLING_RULES]
    return ["varied key", "coupled key", "rule", "applied here"], rows


def cells_of(summary: Mapping[str, Any]) -> list[str]:
    return [f"{o}/{p}" for o in summary["objects"] for p in summary["planners"]]


def success_table(summary: Mapping[str, Any], kind: str) -> tuple[list[str], list[list[str]]]:
    """Rows = points, columns = cells: ``kind`` (total_success | success_no_sliding) as k/n (rate, CI)."""
    cells = cells_of(summary)
    rows = [[point_label(p), *(fmt_prop((p["summary"] or {}).get("cells", {}).get(c, {}).get(kind))
                               for c in cells)] for p in summary["points"]]
    return ["point", *cells], rows


def heat_rates(summary: Mapping[str, Any], cell: str) -> list[list[float | None]]:
    """2-D sweep: total success rate of ``cell`` [first-axis value][second-axis value] (None: not run)."""
    a, b = summary["axes"]
    by = {tuple(p["values"]): p["summary"] for p in summary["points"]}
    return [[((by.get((va, vb)) or {}).get("cells", {}).get(cell, {}).get("total_success") or {}).get("rate")
             for vb in b["values"]] for va in a["values"]]


def paired_groups(summary: Mapping[str, Any]) -> list[str]:
    return list((next((p["summary"] for p in summary["points"] if p["summary"]), None) or {}).get("paired", {}))


def paired_table(summary: Mapping[str, Any]) -> tuple[list[str], list[list[str]]]:
    base = summary["baseline"]
    rows = []
    for p in summary["points"]:
        for g in paired_groups(summary):
            d = ((p["summary"] or {}).get("paired") or {}).get(g)
            if not d:
                continue
            p_text = "–" if d["p_value"] is None else f"{d['p_value']:.3g}"
            rows.append([point_label(p), g, pct(d["rate_a"]), pct(d["rate_b"]), fmt_diff(d), p_text,
                         f"{d['n']} ({d['n12']} / {d['n21']})", str(d["unpaired_or_error"])])
    return ["point", "object", "NC", base, f"NC − {base} [95%]", "McNemar p",
            f"pairs (only NC / only {base})", "left out"], rows


def change_text(c: Mapping[str, Any]) -> str:
    """One sign-change line: where NC − baseline changes sign along one axis, or that it does not."""
    where = f" at {c['at_other']['key']} = {c['at_other']['value']:g}" if c["at_other"] else ""
    head = f"{c['group']}, along {c['axis']}{where}: "
    if not c["changes"]:
        return head + "no sign change."
    return head + "; ".join(
        f"between {ch['between'][0]:g} and {ch['between'][1]:g} ({ch['from']} → {ch['to']}; "
        + (f"zero interpolated at {ch['at']:.3g})" if ch["interpolated"] else f"difference 0 at {ch['at']:g})")
        for ch in c["changes"]) + "."


def failure_table(summary: Mapping[str, Any]) -> tuple[list[str], list[list[str]]]:
    rows = []
    for p in summary["points"]:
        for c, cell in ((p["summary"] or {}).get("cells") or {}).items():
            rows.append([point_label(p), c, str(cell["n"]), *(str(cell["failures"][k]) for k in FAILURE_CLASSES)])
    return ["point", "cell", "n", *FAILURE_CLASSES], rows


def auc_table(summary: Mapping[str, Any]) -> tuple[list[str], list[list[str]]]:
    groups = ["all", *summary["planners"]]
    rows = [[point_label(p), METRIC_LABELS[m], *(fmt_auc(p["summary"]["auc"][g][m]) for g in groups)]
            for p in summary["points"] if p["summary"] for m in AUC_METRICS]
    return ["point", "metric", *groups], rows
