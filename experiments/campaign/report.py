"""Table II from a campaign's rows: counts, rates, Wilson intervals, Fisher
tests, the paper's table beside; written as ``summary.json``, ``table2.md``
and ``table2.csv``.

Conventions
-----------
* A cell is (object, planner); its ``n`` is the number of finished trials in
  it, ``error`` trials included, so rates of the five rows sum to 1 and an
  error is never silently dropped.
* ``fail_perception`` (no trusted pose estimate) is its own outcome; the
  paper-shaped table counts it under "Fail (motion planning)", as the paper's
  "unable to determine an appropriate grasp configuration" does, and shows
  the count apart in the row below it ("of which perception"); the CSV and
  ``summary.json`` carry both the separate outcome and the combined row
  (``fail_motion_planning_incl_perception``).
* *Total success* = ``success + success_sliding``.  Fisher exact tests
  compare NC against random per object on total success and on
  ``fail_sliding`` (two-sided), for our campaign and for the paper's counts.
"""
from __future__ import annotations

import csv
import io
import statistics
from typing import Any, Mapping, Sequence

from ncgrasp.experiments.campaign.paper import PAPER_TABLE2
from ncgrasp.experiments.campaign.rows import OUTCOMES
from ncgrasp.experiments.campaign.stats import fisher_2x2, wilson
from ncgrasp.station.closing.lift_capacity import STANDARD_GRAVITY

#: Table II's row labels.
ROW_LABELS: dict[str, str] = {
    "success": "Success",
    "success_sliding": "Success (sliding)",
    "fail_sliding": "Fail (sliding)",
    "fail_motion_planning": "Fail (motion planning)",
    "fail_perception": "… of which perception",
    "error": "Error",
}

#: the paper-shaped "Fail (motion planning)" row: motion planning and perception failures
COMBINED_PLANNING = "fail_motion_planning_incl_perception"

CONFIDENCE = 0.95


def cell_key(object_name: str, planner: str) -> str:
    return f"{object_name}/{planner}"


def _counts(rows: Sequence[Mapping[str, Any]], obj: str, planner: str) -> dict[str, int]:
    c = {o: 0 for o in OUTCOMES}
    for r in rows:
        if r["object_name"] == obj and r["planner"] == planner:
            c[r["outcome"]] += 1
    return c


def _cell(counts: Mapping[str, int]) -> dict[str, Any]:
    n = sum(counts.values())
    out = {o: wilson(counts.get(o, 0), n, CONFIDENCE).to_dict() for o in OUTCOMES}
    total = counts.get("success", 0) + counts.get("success_sliding", 0)
    planning = counts.get("fail_motion_planning", 0) + counts.get("fail_perception", 0)
    return {"n": n, "outcomes": out, "total_success": wilson(total, n, CONFIDENCE).to_dict(),
            COMBINED_PLANNING: wilson(planning, n, CONFIDENCE).to_dict()}


def _fisher(a: Mapping[str, int], b: Mapping[str, int]) -> dict[str, Any]:
    na, nb = sum(a.values()), sum(b.values())
    sa = a.get("success", 0) + a.get("success_sliding", 0)
    sb = b.get("success", 0) + b.get("success_sliding", 0)
    fa, fb = a.get("fail_sliding", 0), b.get("fail_sliding", 0)
    return {"total_success": fisher_2x2(sa, na - sa, sb, nb - sb).to_dict(),
            "fail_sliding": fisher_2x2(fa, na - fa, fb, nb - fb).to_dict()}


def summarize(rows: Sequence[Mapping[str, Any]], objects: Sequence[str], planners: Sequence[str],
              campaign: Mapping[str, Any]) -> dict[str, Any]:
    """The machine-readable summary (``summary.json``) of a campaign.

    Parameters
    ----------
    rows : results-log rows of *this* campaign's trial ids.
    objects, planners : the campaign's cells, in display order.
    campaign : provenance (seed, N, trial function, ...), copied verbatim.
    """
    cells: dict[str, Any] = {}
    counts: dict[tuple[str, str], dict[str, int]] = {}
    for obj in objects:
        for pl in planners:
            counts[obj, pl] = _counts(rows, obj, pl)
            cell = _cell(counts[obj, pl])
            paper = PAPER_TABLE2.get((obj, pl))
            cell["paper"] = _cell(paper) if paper is not None else None
            cells[cell_key(obj, pl)] = cell
    fisher: dict[str, Any] = {}
    base = baseline(planners)
    if "nc" in planners and base is not None:
        for obj in objects:
            entry = {"campaign": _fisher(counts[obj, "nc"], counts[obj, base])}
            if (obj, "nc") in PAPER_TABLE2 and base == "random":
                entry["paper"] = _fisher(PAPER_TABLE2[obj, "nc"], PAPER_TABLE2[obj, "random"])
            fisher[obj] = entry
    pooled = _pooled(counts, objects, base) if fisher else None
    grip = {cell_key(obj, pl): _grip(rows, obj, pl) for obj in objects for pl in planners}
    errors = [{"trial_id": r["trial_id"], **(r.get("engine_error") or {"kind": "trial",
               "message": "the trial reported outcome 'error'"})}
              for r in rows if r["outcome"] == "error"]
    for e in errors:
        e.pop("detail", None)
    return {"campaign": dict(campaign), "objects": list(objects), "planners": list(planners),
            "baseline": base, "confidence": CONFIDENCE, "cells": cells, "fisher": fisher, "pooled": pooled, "grip": grip,
            "errors": errors}


#: trial phases between the end of closing and the release, in order: (name, the
#: TrialResult.phases key at which the phase ends)
LOSS_PHASES = (("closing", "closed"), ("lift", "lifted"), ("base turn", "turned"),
               ("transport", "arrive"), ("at the tray", "end"))


def loss_phase(result: Mapping[str, Any]) -> str:
    """Phase of the trial in which the object was lost (from ``time_of_loss``)."""
    t, phases = result.get("time_of_loss"), result.get("phases") or {}
    if t is None:
        return "unknown"
    for name, end in LOSS_PHASES:
        if end in phases and t <= phases[end]:
            return name
    return "unknown"


def _grip(rows: Sequence[Mapping[str, Any]], obj: str, planner: str) -> dict[str, Any]:
    """How the executed grasps held: phase of each sliding failure, and the median of the
    delivered objects' maximum slip in the palm frame (m). Rows without a station
    ``result`` (other trial functions) are skipped."""
    lost: dict[str, int] = {}
    slips = []
    finger_forces: list[list[float]] = []
    pinned = 0
    thresholds: set = set()
    on_bin = [0, 0]   # closed grasps with a contact record, of them with a finger on the bin > 2 N
    shares: list[float] = []   # the hand's share of the object's weight at the end of closing
    planned_fc = [0, 0]        # executed grasps with a planned standard metric, of them in force closure
    liftable: list[float] = []  # executed grasps' planned lift capacity over the object's weight
    shifts: list[tuple[float, bool]] = []   # (approach shift m, delivered)
    for r in rows:
        res = r.get("result")
        if r["object_name"] != obj or r["planner"] != planner or not isinstance(res, Mapping):
            continue
        shift = res.get("approach_shift")
        if isinstance(shift, Mapping) and shift.get("distance") is not None:
            shifts.append((float(shift["distance"]), r["outcome"] in ("success", "success_sliding")))
        forces = closing_finger_forces(res.get("contacts"), res.get("tactile"))
        if forces is not None:
            finger_forces.append(forces)
        if isinstance(res.get("contacts"), Mapping):
            on_bin[0] += 1
            on_bin[1] += bool(res["contacts"].get("finger_on_bin_at_closed"))
            thresholds.add(res["contacts"].get("finger_on_bin_N"))
            if res["contacts"].get("hand_lift_share_at_closed") is not None:
                shares.append(float(res["contacts"]["hand_lift_share_at_closed"]))
            standard = (res.get("grasp_metrics") or {}).get("standard")
            if isinstance(standard, Mapping) and "force_closure" in standard:
                planned_fc[0] += 1
                planned_fc[1] += bool(standard["force_closure"])
            ratio = capacity_over_weight(res)
            if ratio is not None:
                liftable.append(ratio)
        if isinstance(res.get("tactile"), Mapping) and res["tactile"].get("pinned"):
            pinned += 1
        if r["outcome"] == "fail_sliding":
            k = loss_phase(res)
            lost[k] = lost.get(k, 0) + 1
        elif r["outcome"] in ("success", "success_sliding") and isinstance(res.get("slip"), Mapping):
            d = res["slip"].get("max_distance")
            if d is not None:
                slips.append(float(d))
    loaded = sum(1 for f in finger_forces if min(f) > LOADED_FINGER_N)
    finger_medians = ([statistics.median(f[i] for f in finger_forces) for i in range(len(finger_forces[0]))]
                      if finger_forces else None)
    return {"fail_sliding_phase": lost, "delivered": len(slips),
            "delivered_median_slip_m": statistics.median(slips) if slips else None,
            "closed_grasps": len(finger_forces), "closed_all_fingers_loaded": loaded,
            "closed_median_finger_normal_N": finger_medians,
            "closed_pinned": pinned,
            "closed_recorded": on_bin[0], "closed_finger_on_bin": on_bin[1],
            "finger_on_bin_N": sorted(t for t in thresholds if t is not None),
            "closed_lift_shares": len(shares),
            "closed_lift_share_median": statistics.median(shares) if shares else None,
            "closed_pressed_down": sum(1 for x in shares if x < 0.0),
            "executed_with_standard": planned_fc[0], "executed_force_closure": planned_fc[1],
            "executed_with_capacity": len(liftable), "executed_liftable": sum(1 for x in liftable if x >= 1.0),
            "capacity_over_weight_median": statistics.median(liftable) if liftable else None,
            "shift_trials": len(shifts),
            "shift_median_m": statistics.median(d for d, _ in shifts) if shifts else None,
            "shifted": sum(1 for d, _ in shifts if d > SHIFTED_M),
            "shifted_delivered": sum(1 for d, ok in shifts if d > SHIFTED_M and ok),
            "unshifted_delivered": sum(1 for d, ok in shifts if d <= SHIFTED_M and ok)}


#: m, an object counts as moved before closing (approach shift) beyond this
SHIFTED_M = 0.005


#: N, a finger counts as loaded after closing when its flanges' normal forces sum above this
LOADED_FINGER_N = 0.05


def closing_finger_forces(contacts: Any, tactile: Any = None) -> list[float] | None:
    """Per-finger force (N) ON THE OBJECT at the end of closing: the sum over the finger's
    flanges (named ``finger{i}_...``) of the contact record's ``at_closed.object_N``
    (ncgrasp.station.contact_record: the plant's contact results, the object's contacts only).
    Logs from before the contact record: the tactile ``normal_at_closed`` (every contact on
    a flange, the bin floor's too)."""
    if isinstance(contacts, Mapping) and contacts.get("flanges") and isinstance(contacts.get("at_closed"), Mapping):
        names, values = contacts["flanges"], contacts["at_closed"].get("object_N")
    elif isinstance(tactile, Mapping) and tactile.get("normal_at_closed") and tactile.get("flanges"):
        names, values = tactile["flanges"], tactile["normal_at_closed"]
    else:
        return None
    by_finger: dict[str, float] = {}
    for name, f in zip(names, values):
        finger = str(name).split("_")[0]
        by_finger[finger] = by_finger.get(finger, 0.0) + float(f)
    return [by_finger[k] for k in sorted(by_finger)]


def _sum_counts(parts: Sequence[Mapping[str, int]]) -> dict[str, int]:
    return {o: sum(int(p.get(o, 0)) for p in parts) for o in OUTCOMES}


def baseline(planners: Sequence[str]) -> str | None:
    """The planner NC is tested against: the paper's random planner, else the equal-budget
    random baseline ``random_topk`` (a sensitivity run), else None."""
    return next((pl for pl in ("random", "random_topk") if pl in planners), None)


def _pooled(counts: Mapping[tuple[str, str], Mapping[str, int]], objects: Sequence[str],
            base: str = "random") -> dict[str, Any]:
    """NC vs the baseline over all objects together: summed counts per planner, their
    Wilson intervals and the two Fisher tests (ours, and the paper's when it has
    every object and the baseline is the paper's random planner)."""
    ours = {pl: _sum_counts([counts[obj, pl] for obj in objects]) for pl in ("nc", base)}
    out: dict[str, Any] = {"objects": list(objects),
                           "cells": {pl: _cell(c) for pl, c in ours.items()},
                           "campaign": _fisher(ours["nc"], ours[base]), "paper": None}
    if base == "random" and all((obj, pl) in PAPER_TABLE2 for obj in objects for pl in ("nc", "random")):
        paper = {pl: _sum_counts([PAPER_TABLE2[obj, pl] for obj in objects]) for pl in ("nc", "random")}
        out["paper"] = _fisher(paper["nc"], paper["random"])
        out["paper_cells"] = {pl: _cell(c) for pl, c in paper.items()}
    return out


# ------------------------------------------------------------------ formatting

def _pct(x: float | None) -> str:
    return "–" if x is None else f"{100 * x:.0f}%"


def _fmt_prop(p: Mapping[str, Any]) -> str:
    if p["n"] == 0:
        return "–"
    return f"{p['k']} ({_pct(p['rate'])}, {_pct(p['ci_low'])}–{_pct(p['ci_high'])})"


def _fmt_p(f: Mapping[str, Any]) -> str:
    if f["status"] != "ok":
        return f"n/a ({f['reason']})"
    return f"p = {f['p_value']:.3g}"


def _layout_table(summary: Mapping[str, Any], source: str) -> list[str]:
    objs, pls = summary["objects"], summary["planners"]
    head = "| Object | " + " | ".join(f"{o} {p}" for o in objs for p in pls) + " |"
    lines = [head, "|" + "---|" * (1 + len(objs) * len(pls))]
    rows = list(OUTCOMES) if source == "campaign" else [o for o in OUTCOMES if o != "error"]
    for o in rows:
        vals = []
        for obj in objs:
            for pl in pls:
                cell = summary["cells"][cell_key(obj, pl)]
                cell = cell if source == "campaign" else cell["paper"]
                if cell is None or (o == "fail_perception" and source != "campaign"):
                    vals.append("–")  # the paper does not split its planning failures
                elif o == "fail_motion_planning":  # paper-shaped: perception failures included
                    vals.append(_fmt_prop(cell.get(COMBINED_PLANNING, cell["outcomes"][o])))
                else:
                    vals.append(_fmt_prop(cell["outcomes"][o]))
        lines.append(f"| {ROW_LABELS[o]} | " + " | ".join(vals) + " |")
    tot, ns = [], []
    for obj in objs:
        for pl in pls:
            cell = summary["cells"][cell_key(obj, pl)]
            cell = cell if source == "campaign" else cell["paper"]
            tot.append("–" if cell is None else _fmt_prop(cell["total_success"]))
            ns.append("–" if cell is None else str(cell["n"]))
    lines.append("| **Total success** | " + " | ".join(tot) + " |")
    lines.append("| n | " + " | ".join(ns) + " |")
    return lines


def table2_markdown(summary: Mapping[str, Any]) -> str:
    """``table2.md``: our table, the paper's beside it, Fisher tests, errors."""
    out = (_intro_lines(summary) + _outcome_tables(summary) + _fisher_lines(summary)
           + _grip_lines(summary) + _error_lines(summary))
    return "\n".join(out) + "\n"


def _intro_lines(summary: Mapping[str, Any]) -> list[str]:
    """Title, the campaign's settings, how to read a cell; partial, unreadable lines, fingerprint."""
    c = summary["campaign"]
    out = ["# Table II — bin-picking outcomes per object × planner", "",
           f"Campaign: {c.get('n_trials')} trials per cell, master seed {c.get('master_seed')}, "
           f"trial function `{c.get('trial_fn')}`"
           + (f", overrides {c.get('overrides')}" if c.get("overrides") else "") + ".",
           f"Cells: count (rate, Wilson {int(100 * summary['confidence'])}% interval); "
           "rates are over all finished trials of the cell, errors included. "
           "*Fail (motion planning)* includes the trials without a trusted pose estimate, "
           "shown again in the row *… of which perception*.", ""]
    if not c.get("complete", True):
        n_all = c.get("n_trials", 0) * len(summary["objects"]) * len(summary["planners"])
        out += [f"**Partial campaign: {c.get('n_rows')} of {n_all} trials finished** "
                "(trials run index-major, so the cells hold similar numbers; see n).", ""]
    if c.get("unreadable_lines"):
        out += [f"**Not counted: {len(c['unreadable_lines'])} unreadable line(s) of trials.jsonl** "
                f"(lines {', '.join(map(str, c['unreadable_lines']))}).", ""]
    if c.get("fingerprint"):
        out += [f"Campaign fingerprint `{c['fingerprint']}` ({c.get('fingerprint_file', 'campaign.json')}; "
                "docs/reliability.md).", ""]
    return out


def _outcome_tables(summary: Mapping[str, Any]) -> list[str]:
    """Our outcome table, then the paper's (or why there is none)."""
    out = ["## Reproduced (simulation)", ""]
    out += _layout_table(summary, "campaign")
    out += ["", "## Paper (real robot, Liu et al. Table II)", ""]
    if any(summary["cells"][k]["paper"] is not None for k in summary["cells"]):
        out += _layout_table(summary, "paper")
    else:
        out.append("The paper has no column for these objects/planners.")
    return out


def _fisher_row(label: str, ours: Mapping[str, Any], paper: Mapping[str, Any] | None) -> str:
    return (f"| {label} | {_fmt_p(ours['total_success'])} | {_fmt_p(ours['fail_sliding'])} | "
            + (f"{_fmt_p(paper['total_success'])} | {_fmt_p(paper['fail_sliding'])} |" if paper else "– | – |"))


def _fisher_lines(summary: Mapping[str, Any]) -> list[str]:
    """NC vs the baseline per object (ours and the paper's), pooled over objects when several."""
    if not summary["fisher"]:
        return []
    out = ["", f"## NC vs {summary.get('baseline') or 'random'} per object (two-sided Fisher exact test)", "",
           "| Object | Total success (ours) | Fail (sliding) (ours) | "
           "Total success (paper) | Fail (sliding) (paper) |", "|---|---|---|---|---|"]
    for obj, f in summary["fisher"].items():
        out.append(_fisher_row(obj, f["campaign"], f.get("paper")))
    pooled = summary.get("pooled")
    if pooled and len(pooled["objects"]) > 1:
        out.append(_fisher_row("all objects (pooled)", pooled["campaign"], pooled.get("paper")))
        out += ["", "Pooled over objects (ours): "
                + "; ".join(f"{pl} total success {_fmt_prop(pooled['cells'][pl]['total_success'])}, "
                            f"fail (sliding) {_fmt_prop(pooled['cells'][pl]['outcomes']['fail_sliding'])}, "
                            f"fail (motion planning) "
                            f"{_fmt_prop(pooled['cells'][pl]['outcomes']['fail_motion_planning'])}"
                            for pl in pooled["cells"]) + "."]
    return out


#: the legend of the section "How the grasps held"
_GRIP_LEGEND = (
    "Phase in which each *fail (sliding)* object was lost (from the trial's `time_of_loss`), "
    "the median over delivered objects of the maximum slip in the palm frame, and, over the "
    "trials that closed the hand, how many had every finger loaded "
    f"(> {LOADED_FINGER_N} N force on the object) at the end of closing and the median force "
    "on the object per finger (finger 1 opposes fingers 2 and 3; from the plant's contact results, "
    "the object's contacts only: station/contact_record.py); *finger on bin*: trials in which, at "
    "the end of closing, some flange pressed on something other than the object (bin, floor, tray) "
    "with more than the record's threshold (given in the cell); *in force closure*: executed grasps "
    "whose planned contacts are in force closure by the standard metric (μ of the planner); *planned lift "
    "capacity*: the heaviest object the planned contacts hold against gravity at the perceived pose within "
    "the squeeze's torque bound and friction (station/closing/lift_capacity.py), over the object's "
    "weight: the median, and in how many trials it reached 1; *hand's share "
    "of the weight*: the upward component of the hand's net contact force on the object at the end "
    "of closing over the object's weight, the median, and in how many trials it was below 0 (the "
    "fingers pressed the object into the floor; below 1 the floor still carries part of it, and the "
    "lift must hand that part over to the grasp); *pinned*: trials in which a finger carried more "
    "than 1.5 times the force its joint torques can balance (station/pinned.py: the "
    "Jacobian-transpose bound, the object's contacts only) between closing and release; *moved before closing*: how far the "
    "object's origin moved between perception and the start of closing (drift after "
    "settling, and pushes by the approaching hand), the median over trials with a plan, and "
    f"how many trials moved it more than {1000 * SHIFTED_M:.0f} mm with how many of those "
    "delivered versus the rest.")


def capacity_over_weight(res: Mapping[str, Any]) -> float | None:
    """A trial result's planned lift capacity (``closing.lift_capacity_N``) over its drawn
    object's weight (:data:`STANDARD_GRAVITY`), or None when either is missing."""
    closing, drawn = res.get("closing"), res.get("drawn")
    if not isinstance(closing, Mapping) or not isinstance(drawn, Mapping):
        return None
    cap, mass = closing.get("lift_capacity_N"), drawn.get("mass")
    if cap is None or not mass:
        return None
    return float(cap) / (STANDARD_GRAVITY * float(mass))


def _grip_lines(summary: Mapping[str, Any]) -> list[str]:
    """"How the grasps held": one row per cell, when any cell lost or delivered an object."""
    grip = summary.get("grip") or {}
    if not any(g["fail_sliding_phase"] or g["delivered"] for g in grip.values()):
        return []
    out = ["", "## How the grasps held", "", _GRIP_LEGEND, "",
           "| Cell | lost during | delivered | median slip of delivered | all fingers loaded | "
           "median finger forces on the object (N) | finger on bin | in force closure | "
           "planned lift capacity / weight | hand's share of the weight | pinned | moved before closing |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    return out + [_grip_row(key, g) for key, g in grip.items()]


def _grip_row(key: str, g: Mapping[str, Any]) -> str:
    lost = ", ".join(f"{k} {v}" for k, v in g["fail_sliding_phase"].items()) or "–"
    med = "–" if g["delivered_median_slip_m"] is None else f"{1000 * g['delivered_median_slip_m']:.1f} mm"
    fingers = ("–" if not g.get("closed_median_finger_normal_N") else
               " / ".join(f"{x:.2f}" for x in g["closed_median_finger_normal_N"]))
    loaded = f"{g.get('closed_all_fingers_loaded', 0)} of {g.get('closed_grasps', 0)}"
    moved = "–"
    if g.get("shift_trials"):
        rest = g["shift_trials"] - g["shifted"]
        moved = (f"median {1000 * g['shift_median_m']:.1f} mm; > {1000 * SHIFTED_M:.0f} mm in "
                 f"{g['shifted']} of {g['shift_trials']} (delivered {g['shifted_delivered']} of "
                 f"{g['shifted']}; rest {g['unshifted_delivered']} of {rest})")
    pinned = f"{g.get('closed_pinned', 0)} of {g.get('closed_grasps', 0)}"
    on_bin = "–"
    if g.get("closed_recorded"):
        above = "/".join(f"{t:g}" for t in g.get("finger_on_bin_N") or [])
        on_bin = f"{g['closed_finger_on_bin']} of {g['closed_recorded']} (> {above} N)"
    fc = (f"{g['executed_force_closure']} of {g['executed_with_standard']}"
          if g.get("executed_with_standard") else "–")
    capacity = "–"
    if g.get("executed_with_capacity"):
        capacity = (f"median {g['capacity_over_weight_median']:.2f}; ≥ 1 in {g['executed_liftable']} of "
                    f"{g['executed_with_capacity']}")
    share = "–"
    if g.get("closed_lift_shares"):
        share = (f"median {g['closed_lift_share_median']:.2f}; < 0 in {g['closed_pressed_down']} of "
                 f"{g['closed_lift_shares']}")
    return (f"| {key} | {lost} | {g['delivered']} | {med} | {loaded} | {fingers} | {on_bin} | {fc} | {capacity} | {share} "
            f"| {pinned} | {moved} |")


def _error_lines(summary: Mapping[str, Any]) -> list[str]:
    """The first 50 errors (the rest are in summary.json)."""
    if not summary["errors"]:
        return []
    out = ["", f"## Errors ({len(summary['errors'])})", ""]
    for e in summary["errors"][:50]:
        out.append(f"- `{e['trial_id']}`: {e.get('kind')}: {e.get('message')}")
    if len(summary["errors"]) > 50:
        out.append(f"- … {len(summary['errors']) - 50} more in summary.json")
    return out


def table2_csv(summary: Mapping[str, Any]) -> str:
    """``table2.csv``: one row per outcome (+ total success, n), per cell:
    count, rate, Wilson low/high and the paper's count."""
    objs, pls = summary["objects"], summary["planners"]
    header = ["row"]
    for obj in objs:
        for pl in pls:
            k = cell_key(obj, pl)
            header += [f"{k} count", f"{k} rate", f"{k} ci_low", f"{k} ci_high", f"{k} paper"]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)

    def num(x: float | None) -> str:
        return "" if x is None else f"{x:.4f}"

    labels = {**ROW_LABELS, "fail_perception": "Fail (perception)",
              COMBINED_PLANNING: "Fail (motion planning incl. perception)", "total_success": "Total success"}
    for o in list(OUTCOMES) + [COMBINED_PLANNING, "total_success"]:
        line = [labels[o]]
        for obj in objs:
            for pl in pls:
                cell = summary["cells"][cell_key(obj, pl)]
                p = cell[o] if o in (COMBINED_PLANNING, "total_success") else cell["outcomes"][o]
                paper = cell["paper"]
                pp = None if paper is None else (paper[o] if o in (COMBINED_PLANNING, "total_success")
                                                  else paper["outcomes"][o])
                line += [str(p["k"]), num(p["rate"]), num(p["ci_low"]), num(p["ci_high"]),
                         "" if pp is None or o == "error" else str(pp["k"])]
        w.writerow(line)
    line = ["n"]
    for obj in objs:
        for pl in pls:
            cell = summary["cells"][cell_key(obj, pl)]
            line += [str(cell["n"]), "", "", "", "" if cell["paper"] is None else str(cell["paper"]["n"])]
    w.writerow(line)
    return buf.getvalue()
