"""The figures of ``report.html`` as inline SVG strings (matplotlib, Agg).

Each function takes the campaign's ``summary`` (:func:`ncgrasp.experiments.campaign.report.summarize`)
and/or its rows and returns one ``<svg ...>`` element (text glyphs drawn as
paths, so the page needs no font; element ids salted per figure, so several
figures can share one page).

* :func:`outcome_bars_svg` — per object, every outcome's rate per planner
  with its Wilson interval, the paper's rate as a diamond;
* :func:`slip_svg` — slip in the palm frame (max displacement and rotation
  of the object relative to the hand between the end of closing and the
  release), one dot per trial that closed the hand, per object and planner;
* :func:`roc_svg` — ROC curves of four metrics of the executed grasp for
  total success, per planner and pooled.
"""
from __future__ import annotations

import io
import math
from typing import Any, Mapping, Sequence

import numpy as np

from ncgrasp.experiments.campaign.metric_outcome import METRIC_LABELS, SUCCESS
from ncgrasp.experiments.campaign.report import ROW_LABELS, cell_key

#: colours of the outcomes (shared with table2.png where they overlap)
OUTCOME_COLORS = {"success": "#2e7d32", "success_sliding": "#9ccc65", "fail_sliding": "#ef6c00",
                  "fail_motion_planning": "#c62828", "fail_perception": "#ad1457", "error": "#616161"}
PLANNER_COLORS = {"nc": "#1565c0", "random": "#8d6e63", "all": "#212121"}

#: the four metrics of the ROC figure: Ferrari–Canny L1 ε and V_GWS, standard and NC
ROC_METRICS = ("standard_fc", "nc_fc", "standard_vgws", "nc_vgws")


def _pyplot():
    import matplotlib  # slow to import: only the figure needs it

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _svg(fig, salt: str) -> str:
    """The figure as one ``<svg>`` element (no XML prolog / doctype)."""
    import matplotlib  # slow to import: only the figure needs it

    plt = _pyplot()
    buf = io.StringIO()
    with matplotlib.rc_context({"svg.hashsalt": f"ncgrasp-{salt}", "svg.fonttype": "path"}):
        fig.savefig(buf, format="svg", bbox_inches="tight", metadata={"Date": None})
    plt.close(fig)
    text = buf.getvalue()
    start = text.find("<svg")
    return text[start:].strip()


def _outcomes_of(summary: Mapping[str, Any]) -> list[str]:
    first = next(iter(summary["cells"].values()))
    return list(first["outcomes"])


def outcome_bars_svg(summary: Mapping[str, Any]) -> str:
    """Rates of every outcome per cell with Wilson intervals; the paper's rates as diamonds."""
    plt = _pyplot()
    objs, pls = summary["objects"], summary["planners"]
    outcomes = _outcomes_of(summary)
    fig, axes = plt.subplots(1, len(objs), figsize=(3.4 * len(objs) + 0.6, 3.4), sharey=True, squeeze=False)
    width = 0.8 / max(1, len(pls))
    x = np.arange(len(outcomes))
    for ax, obj in zip(axes[0], objs):
        for j, pl in enumerate(pls):
            cell = summary["cells"][cell_key(obj, pl)]
            off = (j - (len(pls) - 1) / 2) * width
            rates = np.array([cell["outcomes"][o]["rate"] or 0.0 for o in outcomes])
            lo = np.array([cell["outcomes"][o]["ci_low"] or 0.0 for o in outcomes])
            hi = np.array([cell["outcomes"][o]["ci_high"] or 0.0 for o in outcomes])
            ax.bar(x + off, rates, width * 0.92, color=[OUTCOME_COLORS.get(o, "#999") for o in outcomes],
                   edgecolor=PLANNER_COLORS.get(pl, "black"), linewidth=1.6,
                   hatch="" if j == 0 else "//", label=f"{pl} (N={cell['n']})")
            ax.errorbar(x + off, rates, yerr=[rates - lo, hi - rates], fmt="none", ecolor="black",
                        capsize=2.5, linewidth=0.9)
            paper = cell.get("paper")
            if paper is not None and paper["n"]:
                pr = [paper["outcomes"][o]["rate"] if o in paper["outcomes"] and o != "error" else None
                      for o in outcomes]
                px = [x[i] + off for i, r in enumerate(pr) if r is not None]
                ax.scatter(px, [r for r in pr if r is not None], marker="D", s=22, facecolor="white",
                           edgecolor="black", zorder=5, label="paper" if j == len(pls) - 1 else None)
        ax.set_title(obj)
        ax.set_xticks(x)
        ax.set_xticklabels([ROW_LABELS.get(o, o).replace(" (", "\n(") for o in outcomes], fontsize=7,
                           rotation=35, ha="right")
        ax.set_ylim(0, 1.02)
        ax.grid(axis="y", alpha=0.3)
    axes[0][0].set_ylabel("fraction of the cell's trials")
    handles, labels = axes[0][-1].get_legend_handles_labels()
    axes[0][-1].legend(handles, labels, fontsize=7, loc="upper right")
    fig.tight_layout()
    return _svg(fig, "bars")


def slip_values(rows: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per trial with a closed grasp (``result.slip`` present): cell, outcome,
    max slip distance (mm) and angle (deg)."""
    out = []
    for r in rows:
        res = r.get("result")
        slip = res.get("slip") if isinstance(res, Mapping) else None
        if not isinstance(slip, Mapping) or slip.get("max_distance") is None:
            continue
        out.append({"cell": cell_key(r["object_name"], r["planner"]), "outcome": r["outcome"],
                    "distance_mm": 1000.0 * float(slip["max_distance"]),
                    "angle_deg": float(slip.get("max_angle_deg") or 0.0), "trial_id": r["trial_id"]})
    return out


def slip_svg(summary: Mapping[str, Any], rows: Sequence[Mapping[str, Any]]) -> str | None:
    """Slip in the palm per cell (dots coloured by outcome, median bar); None without data."""
    vals = slip_values(rows)
    if not vals:
        return None
    plt = _pyplot()
    keys = [cell_key(o, p) for o in summary["objects"] for p in summary["planners"]]
    fig, axes = plt.subplots(1, 2, figsize=(max(6.5, 1.2 * len(keys) * 2), 3.4), squeeze=False)
    rng = np.random.default_rng(0)  # jitter only; fixed so the page is reproducible
    for ax, field, label, floor in ((axes[0][0], "distance_mm", "max slip distance in the palm (mm)", 0.01),
                                    (axes[0][1], "angle_deg", "max slip rotation in the palm (deg)", 0.01)):
        seen = set()
        for i, k in enumerate(keys):
            pts = [v for v in vals if v["cell"] == k]
            if not pts:
                continue
            y = np.array([max(v[field], floor) for v in pts])
            xj = i + rng.uniform(-0.18, 0.18, len(pts))
            for o in dict.fromkeys(v["outcome"] for v in pts):
                m = np.array([v["outcome"] == o for v in pts])
                ax.scatter(xj[m], y[m], s=14, color=OUTCOME_COLORS.get(o, "#999"), alpha=0.85,
                           label=ROW_LABELS.get(o, o) if o not in seen else None, zorder=3)
                seen.add(o)
            ax.hlines(np.median(y), i - 0.3, i + 0.3, color="black", linewidth=1.5, zorder=4)
        ax.set_yscale("log")
        ax.set_xticks(range(len(keys)))
        ax.set_xticklabels([k.replace("/", "\n") for k in keys], fontsize=7)
        ax.set_ylabel(label, fontsize=8)
        ax.grid(axis="y", alpha=0.3, which="both")
    axes[0][1].legend(fontsize=7, loc="best")
    fig.suptitle("one dot per trial that closed the hand; bar: median (values below 0.01 drawn at 0.01)",
                 fontsize=8)
    fig.tight_layout()
    return _svg(fig, "slip")


def roc_points(scores: Sequence[float | None], labels: Sequence[bool]) -> tuple[np.ndarray, np.ndarray] | None:
    """ROC curve (false-positive rate, true-positive rate), thresholds from
    high to low, tied scores taken together; None if a class is empty.
    Missing (None / nan) scores are excluded."""
    s = np.array([math.nan if v is None else float(v) for v in scores], dtype=float)
    y = np.asarray(labels, dtype=bool)
    keep = np.isfinite(s)
    s, y = s[keep], y[keep]
    n_pos, n_neg = int(y.sum()), int((~y).sum())
    if n_pos == 0 or n_neg == 0:
        return None
    order = np.argsort(-s, kind="mergesort")
    s, y = s[order], y[order]
    last = np.r_[np.nonzero(np.diff(s))[0], len(s) - 1]  # last index of each run of equal scores
    tp = np.cumsum(y)[last]
    fp = np.cumsum(~y)[last]
    return np.r_[0.0, fp / n_neg], np.r_[0.0, tp / n_pos]


def roc_svg(summary: Mapping[str, Any], rows: Sequence[Mapping[str, Any]]) -> str | None:
    """ROC curves of :data:`ROC_METRICS` for total success; None if no metric has both classes."""
    plt = _pyplot()
    groups = {"all": list(rows), **{pl: [r for r in rows if r["planner"] == pl] for pl in summary["planners"]}}
    mvo = summary.get("metric_vs_outcome") or {}
    fig, axes = plt.subplots(1, len(ROC_METRICS), figsize=(3.0 * len(ROC_METRICS), 3.2), squeeze=False)
    drawn = 0
    for ax, m in zip(axes[0], ROC_METRICS):
        for g, rs in groups.items():
            pts = roc_points([(r.get("grasp_metrics") or {}).get(m) for r in rs],
                             [r["outcome"] in SUCCESS for r in rs])
            if pts is None:
                continue
            auc = (mvo.get(g) or {}).get(m, {}).get("auc")
            ax.step(pts[0], pts[1], where="post", color=PLANNER_COLORS.get(g, "#555"),
                    linewidth=2.0 if g == "all" else 1.3, linestyle="-" if g == "all" else "--",
                    label=f"{g}" + ("" if auc is None else f" AUC {auc:.2f}"))
            drawn += 1
        ax.plot([0, 1], [0, 1], color="#bbb", linewidth=0.8)
        ax.set_title(METRIC_LABELS[m].replace(" (", "\n("), fontsize=8)
        ax.set_xlabel("false-positive rate", fontsize=8)
        ax.set_xlim(0, 1)
        ax.set_ylim(0, 1.01)
        ax.set_aspect("equal")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, loc="lower right")
    axes[0][0].set_ylabel("true-positive rate (success)", fontsize=8)
    if not drawn:
        plt.close(fig)
        return None
    fig.tight_layout()
    return _svg(fig, "roc")
