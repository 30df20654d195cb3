"""The hold test's report: ``summary.md`` and ``hold.png`` from ``hold.jsonl`` rows.

One section per object × planner (rows with ``status == "ok"``; broken
simulations are counted apart):

- realisation: the share of grasps touching with every planned finger on its
  planned flange, per-finger touch shares, flanges carrying load, palm
  contact, contact error (realised patch centroid vs planned contact, in O)
  p50/p90 in mm and normal error in degrees, the object's shift and rotation
  during closing;
- the share at rest at the end of closing (object speed and every contact's
  slip speed < 1 mm/s);
- the share holding 1 weight in all 14 directions (overall, among the
  standard-cone force-closure grasps and the others);
- the physical-ε distribution (min over directions of the held load, weights);
- for each of the four metrics (ε_L1 and V_GWS, standard and NC cones):
  Spearman ρ between the metric and physical ε with a bootstrap 95 %
  percentile interval (:data:`BOOTSTRAP` resamples of the grasps, seeded), and
  the ROC AUC (DeLong 95 %) of the metric for "holds in all directions";
- the AUC of the standard force-closure flag for the same label.
"""
from __future__ import annotations

import io
import math
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
from scipy.stats import rankdata

from ncgrasp.experiments.campaign.stats import roc_auc
from ncgrasp.experiments.labs.hold_goals import goals_markdown
from ncgrasp.models.fileio import write_atomic

__all__ = ["METRICS", "BOOTSTRAP", "spearman_ci", "cell_summary", "summary_markdown", "plot_hold"]

#: metric key in a row's ``metrics`` -> label
METRICS: dict[str, str] = {"standard_l1": "standard ε_L1", "standard_vgws": "standard V_GWS",
                           "nc_l1": "NC ε_L1", "nc_vgws": "NC V_GWS"}
#: bootstrap resamples of the Spearman interval, and its seed
BOOTSTRAP, BOOTSTRAP_SEED = 2000, 0


def _spearman_rows(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Spearman ρ of each row pair of (B, n) arrays (average ranks for ties); nan where a
    row is constant."""
    rx = rankdata(x, axis=-1)
    ry = rankdata(y, axis=-1)
    rx = rx - rx.mean(axis=-1, keepdims=True)
    ry = ry - ry.mean(axis=-1, keepdims=True)
    den = np.sqrt((rx ** 2).sum(axis=-1) * (ry ** 2).sum(axis=-1))
    with np.errstate(invalid="ignore", divide="ignore"):
        rho = (rx * ry).sum(axis=-1) / den
    return np.where(den > 0, rho, np.nan)


def spearman_ci(x: Sequence[float], y: Sequence[float], n_boot: int = BOOTSTRAP,
                seed: int = BOOTSTRAP_SEED) -> dict:
    """Spearman ρ of paired samples with a bootstrap 95 % percentile interval.

    Returns ``{rho, ci_low, ci_high, n, reason}``; ``rho`` None with a reason when
    n < 3 or a sample is constant; resamples with a constant side are skipped.
    """
    x, y = np.asarray(x, float), np.asarray(y, float)
    keep = np.isfinite(x) & np.isfinite(y)
    x, y = x[keep], y[keep]
    n = len(x)
    out = {"rho": None, "ci_low": None, "ci_high": None, "n": int(n), "reason": ""}
    if n < 3:
        out["reason"] = "fewer than 3 grasps"
        return out
    rho = float(_spearman_rows(x[None], y[None])[0])
    if math.isnan(rho):
        out["reason"] = "a sample is constant"
        return out
    out["rho"] = rho
    if min(len(np.unique(x)), len(np.unique(y))) < 3:
        # (a percentile bootstrap of ranks with one or two distinct values is meaningless:
        # most resamples are constant and the rest need not bracket rho)
        out["reason"] = "interval n/a: fewer than 3 distinct values"
        return out
    idx = np.random.default_rng(seed).integers(0, n, (n_boot, n))
    boots = _spearman_rows(x[idx], y[idx])
    boots = boots[np.isfinite(boots)]
    if len(boots) >= n_boot // 2:
        out["ci_low"], out["ci_high"] = (float(v) for v in np.percentile(boots, [2.5, 97.5]))
    else:
        out["reason"] = "interval n/a: most resamples constant"
    return out


def _q(values, qs=(50, 90)) -> list:
    v = np.asarray([x for x in values if x is not None], float)
    return [None if len(v) == 0 else float(np.percentile(v, q)) for q in qs]


def _share(flags) -> float | None:
    flags = list(flags)
    return None if not flags else float(np.mean(flags))


def cell_summary(rows: Sequence[Mapping[str, Any]]) -> dict:
    """The statistics of one object × planner (module docstring); JSON-ready."""
    ok = [r for r in rows if r.get("status") == "ok"]
    out: dict[str, Any] = {"n": len(rows), "n_ok": len(ok), "n_error": len(rows) - len(ok)}
    if not ok:
        return out
    real = [r["realisation"] for r in ok]
    fingers = [f for re in real for f in re["fingers"]]
    finger_ids = sorted({f["finger"] for f in fingers})
    out["all_planned_touching"] = _share(re["all_planned_touching"] for re in real)
    out["finger_touch"] = {str(k + 1): _share(f["planned_flange_touching"] for f in fingers if f["finger"] == k)
                           for k in finger_ids}
    out["flanges_touching_mean"] = float(np.mean([re["flanges_touching"] for re in real]))
    out["palm_touching"] = _share(re["palm_touching"] for re in real)
    out["contact_error_mm"] = _q(f["contact_error_mm"] for f in fingers)
    out["normal_error_deg"] = _q(f["normal_error_deg"] for f in fingers)
    out["contacts_missing"] = sum(f["contact_error_mm"] is None for f in fingers)
    out["contacts_planned"] = len(fingers)
    out["object_shift_mm"] = _q(re["object_shift_mm"] for re in real)
    out["object_rotation_deg"] = _q(re["object_rotation_deg"] for re in real)
    out["object_speed_mm_s"] = _q(re["object_speed_mm_s"] for re in real)
    out["object_com_speed_mm_s"] = _q(re["object_com_speed_mm_s"] for re in real)
    out["max_slip_speed_mm_s"] = _q(re["max_slip_speed_mm_s"] for re in real)
    out["at_rest"] = _share(re["at_rest"] for re in real)
    holds = [bool(r["holds_all"]) for r in ok]
    fc = [bool(r["metrics"]["standard_force_closure"]) for r in ok]
    out["holds_all"] = _share(holds)
    out["holds_all_fc"] = _share(h for h, f in zip(holds, fc) if f)
    out["holds_all_not_fc"] = _share(h for h, f in zip(holds, fc) if not f)
    out["n_fc"] = int(sum(fc))
    eps = np.array([r["physical_epsilon"] for r in ok], float)
    out["physical_epsilon"] = {"p10": float(np.percentile(eps, 10)), "p50": float(np.median(eps)),
                               "p90": float(np.percentile(eps, 90)), "mean": float(eps.mean()),
                               "max": float(eps.max()), "share_positive": float(np.mean(eps > 0))}
    out["direction_hold_share"] = float(np.mean([h["held_1w"] for r in ok for h in r["hold"]]))
    out["metrics"] = {}
    for key in METRICS:
        m = [r["metrics"][key] for r in ok]
        out["metrics"][key] = {"spearman": spearman_ci(m, eps), "auc_holds_all": roc_auc(m, holds).to_dict()}
    out["auc_fc_flag"] = roc_auc([float(f) for f in fc], holds).to_dict()
    out["wall_s_per_grasp"] = float(np.mean([r["wall_s"] for r in ok]))
    return out


def _pct(x) -> str:
    return "—" if x is None else f"{100 * x:.0f} %"


def _num(x, fmt="{:.1f}") -> str:
    return "—" if x is None else fmt.format(x)


def _auc(a: Mapping) -> str:
    if a["auc"] is None:
        return f"n/a ({a['reason']})"
    if a["ci_low"] is None:
        return f"{a['auc']:.2f} ({a['n_pos']}+/{a['n_neg']}−)"
    return f"{a['auc']:.2f} [{a['ci_low']:.2f}, {a['ci_high']:.2f}] ({a['n_pos']}+/{a['n_neg']}−)"


def _rho(s: Mapping) -> str:
    if s["rho"] is None:
        return f"n/a ({s['reason']})"
    if s["ci_low"] is None:
        return f"{s['rho']:+.2f} ({s['reason']})"
    return f"{s['rho']:+.2f} [{s['ci_low']:+.2f}, {s['ci_high']:+.2f}]"


def _cell_markdown(obj: str, planner: str, s: Mapping) -> list[str]:
    lines = [f"## {obj} × {planner}", ""]
    if not s.get("n_ok"):
        return lines + [f"{s['n']} grasps, none measured ({s.get('n_error', 0)} broken simulations).", ""]
    pe = s["physical_epsilon"]
    lines += [
        f"{s['n_ok']} grasps measured ({s['n_error']} broken simulations), {s['n_fc']} in standard force closure; "
        f"{s['wall_s_per_grasp']:.1f} s wall per grasp (on the run's shared machine).", "",
        "| Realisation | |", "|---|---|",
        f"| every planned finger on its planned flange | {_pct(s['all_planned_touching'])} |",
        "| per finger (1 / 2 / 3) | " + " / ".join(_pct(v) for v in s["finger_touch"].values()) + " |",
        f"| flanges carrying load (mean) | {s['flanges_touching_mean']:.1f} |",
        f"| palm touching | {_pct(s['palm_touching'])} |",
        f"| contact error p50 / p90 (mm) | {_num(s['contact_error_mm'][0])} / {_num(s['contact_error_mm'][1])} "
        f"({s['contacts_missing']} of {s['contacts_planned']} planned contacts without a patch) |",
        f"| normal error p50 / p90 (deg) | {_num(s['normal_error_deg'][0])} / {_num(s['normal_error_deg'][1])} |",
        f"| object shift during closing p50 / p90 (mm) | {_num(s['object_shift_mm'][0])} / "
        f"{_num(s['object_shift_mm'][1])} |",
        f"| object rotation during closing p50 / p90 (deg) | {_num(s['object_rotation_deg'][0])} / "
        f"{_num(s['object_rotation_deg'][1])} |",
        f"| object speed at the end of closing (bound on any point) p50 / p90 (mm/s) | {_num(s['object_speed_mm_s'][0])} / "
        f"{_num(s['object_speed_mm_s'][1])} |",
        f"| ... of its centre of mass alone p50 / p90 (mm/s) | {_num(s['object_com_speed_mm_s'][0])} / "
        f"{_num(s['object_com_speed_mm_s'][1])} |",
        f"| max contact slip speed at the end of closing p50 / p90 (mm/s) | "
        f"{_num(s['max_slip_speed_mm_s'][0])} / {_num(s['max_slip_speed_mm_s'][1])} |",
        f"| at rest (< 1 mm/s) | {_pct(s['at_rest'])} |",
        "", "| Hold | |", "|---|---|",
        f"| holds 1 weight in all 14 directions | {_pct(s['holds_all'])} |",
        f"| ... among standard force-closure grasps / the others | {_pct(s['holds_all_fc'])} / "
        f"{_pct(s['holds_all_not_fc'])} |",
        f"| directions holding 1 weight (all grasps × 14) | {_pct(s['direction_hold_share'])} |",
        f"| physical ε (weights) p10 / p50 / p90, mean, max | {pe['p10']:.2f} / {pe['p50']:.2f} / {pe['p90']:.2f}, "
        f"{pe['mean']:.2f}, {pe['max']:.2f} |",
        f"| grasps with physical ε > 0 | {_pct(pe['share_positive'])} |",
        f"| AUC of the standard force-closure flag for holding in all directions | {_auc(s['auc_fc_flag'])} |",
        "", "| Metric | Spearman ρ vs physical ε [bootstrap 95 %] | ROC AUC for holding in all directions "
        "[DeLong 95 %] |", "|---|---|---|"]
    for key, label in METRICS.items():
        m = s["metrics"][key]
        lines.append(f"| {label} | {_rho(m['spearman'])} | {_auc(m['auc_holds_all'])} |")
    return lines + [""]


def _auc_short(a: Mapping) -> str:
    return "n/a" if a["auc"] is None else f"{a['auc']:.2f}"


def overview_markdown(cells: Mapping[tuple, Mapping]) -> list[str]:
    """One row per object × planner: the issue-11 goals side by side (lines of a table)."""
    lines = ["| Cell | grasps (FC) | planned flanges | contact error p50 / p90 mm | shift p50 mm | at rest | "
             "holds 1 weight in 14 dirs: all / FC / not FC | physical ε p50 / p90 | AUC FC flag | "
             "AUC std ε_L1 / NC ε_L1 |", "|---|---|---|---|---|---|---|---|---|---|"]
    for (obj, planner), s in cells.items():
        if not s.get("n_ok"):
            lines.append(f"| {obj} / {planner} | 0 | — | — | — | — | — | — | — | — |")
            continue
        e, pe, m = s["contact_error_mm"], s["physical_epsilon"], s["metrics"]
        lines.append(
            f"| {obj} / {planner} | {s['n_ok']} ({s['n_fc']}) | {_pct(s['all_planned_touching'])} | "
            f"{_num(e[0])} / {_num(e[1])} | {_num(s['object_shift_mm'][0])} | {_pct(s['at_rest'])} | "
            f"{_pct(s['holds_all'])} / {_pct(s['holds_all_fc'])} / {_pct(s['holds_all_not_fc'])} | "
            f"{pe['p50']:.2f} / {pe['p90']:.2f} | {_auc_short(s['auc_fc_flag'])} | "
            f"{_auc_short(m['standard_l1']['auc_holds_all'])} / {_auc_short(m['nc_l1']['auc_holds_all'])} |")
    return lines


def summary_markdown(cells: Mapping[tuple, Mapping], header: Sequence[str] = (), title: bool = True) -> str:
    """``summary.md``: a title (unless ``title`` is False: the docs-sync copy sits under
    a page's own headings), ``header`` lines, then one section per ``(object, planner)``
    cell (``###`` headings without the title, ``##`` with it)."""
    lines = (["# Hold test", ""] if title else []) + ([*header, ""] if header else [])
    lines += [*overview_markdown(cells), ""]
    lines += ["Fidelity goals (free space, perfect perception):", "", *goals_markdown(cells), ""]
    for (obj, planner), s in cells.items():
        cell = _cell_markdown(obj, planner, s)
        if not title:
            cell[0] = "#" + cell[0]
        lines += cell
    return "\n".join(lines).rstrip() + "\n"


def plot_hold(rows: Sequence[Mapping[str, Any]], path: Path) -> None:
    """``hold.png``: physical ε against each of the four metrics, one colour per planner
    (markers per object), written atomically."""
    import matplotlib  # slow to import: only the figure needs it

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = [r for r in rows if r.get("status") == "ok"]
    colors = {"nc": "#1565c0", "random": "#ef6c00"}
    markers = dict(zip(sorted({r["object"] for r in ok}), "os^Dv<>"))
    fig, axes = plt.subplots(1, len(METRICS), figsize=(4.0 * len(METRICS), 3.8), sharey=True)
    for ax, (key, label) in zip(np.atleast_1d(axes), METRICS.items()):
        for (planner, obj) in sorted({(r["planner"], r["object"]) for r in ok}):
            sel = [r for r in ok if r["planner"] == planner and r["object"] == obj]
            ax.scatter([r["metrics"][key] for r in sel], [r["physical_epsilon"] for r in sel], s=18,
                       alpha=0.7, color=colors.get(planner, "gray"), marker=markers[obj],
                       label=f"{obj} / {planner}")
        ax.set_xlabel(label)
        ax.grid(alpha=0.3)
    np.atleast_1d(axes)[0].set_ylabel("physical ε (weights held in the worst direction)")
    np.atleast_1d(axes)[0].legend(fontsize=7)
    fig.suptitle("Hold test: physical ε vs the planned grasp's metrics")
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    write_atomic(path, buf.getvalue())
