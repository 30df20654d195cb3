"""A sweep's numbers from its points' rows (``OUT/sweep.json``'s ``summary``; the reports' source).

Per point and object × planner: total success and success without sliding
with Wilson intervals (:func:`~ncgrasp.experiments.campaign.stats.wilson`) and
the failure mix; per point and object (and pooled over objects): the paired
NC − baseline difference in total success
(:func:`~ncgrasp.experiments.campaign.paired.paired_difference`, pairs = same
object and index, so the same seed); per point: the metrics' ROC AUC for total
success (:func:`~ncgrasp.experiments.campaign.metric_outcome.metric_vs_outcome`);
along each axis: where the difference's sign changes (:func:`sign_changes`).
"""
from __future__ import annotations

from typing import Any, Mapping, Sequence

from ncgrasp.experiments.campaign.metric_outcome import SUCCESS, metric_vs_outcome
from ncgrasp.experiments.campaign.paired import paired_difference
from ncgrasp.experiments.campaign.report import baseline, cell_key, loss_phase
from ncgrasp.experiments.campaign.stats import wilson
from ncgrasp.experiments.campaign.sweep_grid import SweepPlan

CONFIDENCE = 0.95
#: the failure mix's classes, in order
FAILURE_CLASSES = ("motion planning", "perception", "lost at lift", "lost in transport", "lost (phase unknown)",
                   "error")
#: loss phases (campaign/report.py LOSS_PHASES) -> failure class
_PHASE_CLASS = {"closing": "lost at lift", "lift": "lost at lift", "base turn": "lost in transport",
                "transport": "lost in transport", "at the tray": "lost in transport"}
#: the metrics whose AUC the sweep reports
AUC_METRICS = ("nc_fc", "standard_fc")
POOLED = "all objects"


def failure_class(row: Mapping[str, Any]) -> str | None:
    """The failure class of a row (None for a delivered object)."""
    o = row["outcome"]
    if o in SUCCESS:
        return None
    if o == "fail_sliding":
        res = row.get("result")
        return _PHASE_CLASS.get(loss_phase(res) if isinstance(res, Mapping) else "unknown", "lost (phase unknown)")
    return {"fail_motion_planning": "motion planning", "fail_perception": "perception"}.get(o, "error")


def _cell(rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    n = len(rows)
    mix = {k: 0 for k in FAILURE_CLASSES}
    for r in rows:
        k = failure_class(r)
        if k is not None:
            mix[k] += 1
    total = sum(r["outcome"] in SUCCESS for r in rows)
    clean = sum(r["outcome"] == "success" for r in rows)
    return {"n": n, "total_success": wilson(total, n, CONFIDENCE).to_dict(),
            "success_no_sliding": wilson(clean, n, CONFIDENCE).to_dict(), "failures": mix}


def paired_rows(rows: Sequence[Mapping[str, Any]], objects: Sequence[str], a: str, b: str) -> tuple[list[bool], list[bool], int]:
    """Paired total-success outcomes of planners ``a`` and ``b`` on ``objects`` (pairs: same object and
    index); pairs where either trial is an error or missing are left out (their count is returned)."""
    by = {(r["object_name"], r["planner"], r["index"]): r for r in rows}
    xa, xb, dropped = [], [], 0
    keys = sorted({(o, i) for (o, p, i) in by if o in objects and p in (a, b)})
    for obj, i in keys:
        ra, rb = by.get((obj, a, i)), by.get((obj, b, i))
        if ra is None or rb is None or "error" in (ra["outcome"], rb["outcome"]):
            dropped += 1
            continue
        xa.append(ra["outcome"] in SUCCESS)
        xb.append(rb["outcome"] in SUCCESS)
    return xa, xb, dropped


def _paired(rows, objects, base) -> dict[str, Any]:
    out = {}
    for name, objs in [*((o, [o]) for o in objects), *([(POOLED, list(objects))] if len(objects) > 1 else [])]:
        xa, xb, dropped = paired_rows(rows, objs, "nc", base)
        out[name] = {**paired_difference(xa, xb, CONFIDENCE).to_dict(), "unpaired_or_error": dropped}
    return out


def point_summary(rows: Sequence[Mapping[str, Any]], objects: Sequence[str], planners: Sequence[str]) -> dict[str, Any]:
    """One point's cells, paired differences and AUCs."""
    cells = {cell_key(o, p): _cell([r for r in rows if r["object_name"] == o and r["planner"] == p])
             for o in objects for p in planners}
    base = baseline(planners)
    paired = _paired(rows, objects, base) if "nc" in planners and base is not None else {}
    mvo = metric_vs_outcome(rows, planners)
    auc = {g: {m: mvo[g][m] for m in AUC_METRICS} for g in mvo}
    return {"n_rows": len(rows), "cells": cells, "paired": paired, "auc": auc}


def sign_changes(values: Sequence[float], diffs: Sequence[float | None]) -> list[dict[str, Any]]:
    """Where ``diffs`` (one per value, None = n/a) changes sign along ascending ``values``.

    Between consecutive non-zero differences of opposite sign at ``a < b``: ``at`` is the
    linear interpolation of the zero, or, when points between them have difference 0,
    the first of those values (``interpolated`` False).
    """
    pts = sorted((v, d) for v, d in zip(values, diffs) if d is not None)
    out = []
    last = None  # (value, diff) of the last non-zero difference
    zeros: list[float] = []
    for v, d in pts:
        if d == 0:
            zeros.append(v)
            continue
        if last is not None and (last[1] < 0) != (d < 0):
            a, da = last
            at, interp = (zeros[0], False) if zeros else (a + (v - a) * da / (da - d), True)
            out.append({"between": [a, v], "at": at, "interpolated": interp,
                        "from": "NC ahead" if da > 0 else "NC behind", "to": "NC ahead" if d > 0 else "NC behind"})
        last, zeros = (v, d), []
    return out


def _crossings(plan: SweepPlan, points: Sequence[dict | None], groups: Sequence[str]) -> list[dict[str, Any]]:
    """Sign changes of NC − baseline along each axis (for 2-D: along each axis at each value of the other)."""
    out = []
    axes = plan.axes
    for ax_i, ax in enumerate(axes):
        others = [(None, None)] if len(axes) == 1 else [(1 - ax_i, v) for v in axes[1 - ax_i].values]
        for other_i, other_v in others:
            idx = [i for i, p in enumerate(plan.points) if other_i is None or p.values[other_i] == other_v]
            for g in groups:
                diffs = [(points[i] or {}).get("paired", {}).get(g, {}).get("diff") for i in idx]
                ch = sign_changes([plan.points[i].values[ax_i] for i in idx], diffs)
                out.append({"axis": ax.key, "at_other": None if other_i is None else
                            {"key": axes[other_i].key, "value": other_v}, "group": g, "changes": ch})
    return out


def summarize_sweep(plan: SweepPlan, rows_per_point: Sequence[Sequence[Mapping[str, Any]] | None],
                    objects: Sequence[str], planners: Sequence[str]) -> dict[str, Any]:
    """The sweep's summary: per point (None: not run) and the sign changes."""
    points = [None if rows is None else point_summary(rows, objects, planners) for rows in rows_per_point]
    groups = [*objects, *([POOLED] if len(objects) > 1 else [])]
    base = baseline(planners)
    return {"objects": list(objects), "planners": list(planners), "baseline": base, "confidence": CONFIDENCE,
            "axes": [{"key": a.key, "values": list(a.values)} for a in plan.axes],
            "couplings": [c.statement() for c in plan.couplings],
            "points": [{"name": p.name, "values": list(p.values), "overrides": list(p.overrides), "summary": s}
                       for p, s in zip(plan.points, points)],
            "sign_changes": _crossings(plan, points, groups) if "nc" in planners and base else []}
