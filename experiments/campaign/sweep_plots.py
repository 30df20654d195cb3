"""The sweep's PNG plots (from :func:`~ncgrasp.experiments.campaign.sweep_summary.summarize_sweep`).

1-D sweep: ``sweep_success.png`` (per object: total success with Wilson
intervals, and success without sliding, against the varied value, one line
per planner) and ``sweep_difference.png`` (NC − baseline with its paired
interval, per object and pooled, zero line).  2-D sweep: ``sweep_heatmap.png``
(total success rate per object × planner over the grid) and
``sweep_difference.png`` (NC − baseline per object over the grid).
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ncgrasp.models.fileio import replace_atomic

PLANNER_COLORS = {"nc": "#1565c0", "random": "#ef6c00", "random_topk": "#8e24aa"}
GROUP_COLORS = ("#1565c0", "#2e7d32", "#c62828", "#6d4c41", "#00838f")


def _plt():
    import matplotlib  # slow to import: only the figures need it

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> Path:
    replace_atomic(path, lambda tmp: fig.savefig(tmp, dpi=100, format="png"))
    _plt().close(fig)
    return path


def _series(summary, cell: str, kind: str):
    xs, ys, lo, hi = [], [], [], []
    for p in summary["points"]:
        s = p["summary"]
        prop = None if s is None else s["cells"].get(cell, {}).get(kind)
        if prop and prop["n"]:
            xs.append(p["values"][0])
            ys.append(prop["rate"])
            lo.append(prop["rate"] - prop["ci_low"])
            hi.append(prop["ci_high"] - prop["rate"])
    return xs, ys, [lo, hi]


def success_plot(summary: Mapping[str, Any], path: Path) -> Path:
    plt = _plt()
    objs, key = summary["objects"], summary["axes"][0]["key"]
    fig, axes = plt.subplots(1, len(objs), figsize=(4.2 * len(objs) + 0.8, 3.8), squeeze=False)
    for ax, obj in zip(axes[0], objs):
        for pl in summary["planners"]:
            color = PLANNER_COLORS.get(pl, "#444")
            xs, ys, err = _series(summary, f"{obj}/{pl}", "total_success")
            ax.errorbar(xs, ys, yerr=err, color=color, marker="o", capsize=3, label=f"{pl} total")
            xs, ys, _ = _series(summary, f"{obj}/{pl}", "success_no_sliding")
            ax.plot(xs, ys, color=color, linestyle="--", marker="x", label=f"{pl} no sliding")
        ax.set_title(obj)
        ax.set_xlabel(key)
        ax.set_ylim(-0.02, 1.02)
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("success rate (Wilson 95%)")
    axes[0][-1].legend(fontsize=8, loc="best")
    fig.tight_layout()
    return _save(fig, path)


def difference_plot(summary: Mapping[str, Any], path: Path) -> Path:
    plt = _plt()
    key = summary["axes"][0]["key"]
    groups = list(next((p["summary"]["paired"] for p in summary["points"] if p["summary"]), {}))
    vals = summary["axes"][0]["values"]
    span = (max(vals) - min(vals)) or 1.0
    fig, ax = plt.subplots(figsize=(7.5, 4.0))
    for gi, g in enumerate(groups):
        xs, ys, lo, hi = [], [], [], []
        for p in summary["points"]:
            d = (p["summary"] or {}).get("paired", {}).get(g)
            if d and d["diff"] is not None:
                xs.append(p["values"][0] + (gi - (len(groups) - 1) / 2) * 0.012 * span)
                ys.append(d["diff"])
                lo.append(d["diff"] - d["ci_low"])
                hi.append(d["ci_high"] - d["diff"])
        ax.errorbar(xs, ys, yerr=[lo, hi], marker="o", capsize=3, color=GROUP_COLORS[gi % len(GROUP_COLORS)],
                    label=g, linewidth=2.2 if g == "all objects" else 1.2)
    ax.axhline(0.0, color="black", linewidth=0.8)
    ax.set_xlabel(key)
    ax.set_ylabel(f"NC − {summary['baseline']} total success (paired 95%)")
    ax.set_ylim(-1.02, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return _save(fig, path)


def _grid(summary, value_of) -> np.ndarray:
    a, b = summary["axes"]
    by = {tuple(p["values"]): p["summary"] for p in summary["points"]}
    m = np.full((len(a["values"]), len(b["values"])), np.nan)
    for i, va in enumerate(a["values"]):
        for j, vb in enumerate(b["values"]):
            s = by.get((va, vb))
            v = None if s is None else value_of(s)
            m[i, j] = np.nan if v is None else v
    return m


def _heat(ax, m, summary, title, vmin, vmax, cmap):
    a, b = summary["axes"]
    im = ax.imshow(m, vmin=vmin, vmax=vmax, cmap=cmap, origin="lower", aspect="auto")
    for (i, j), v in np.ndenumerate(m):
        r, g, b_, _ = im.cmap(im.norm(0.0 if np.isnan(v) else v))
        ink = "white" if 0.299 * r + 0.587 * g + 0.114 * b_ < 0.5 else "black"  # legible on dark cells
        ax.text(j, i, "–" if np.isnan(v) else f"{100 * v:.0f}", ha="center", va="center", fontsize=8, color=ink)
    ax.set_xticks(range(len(b["values"])), [f"{v:g}" for v in b["values"]])
    ax.set_yticks(range(len(a["values"])), [f"{v:g}" for v in a["values"]])
    ax.set_xlabel(b["key"])
    ax.set_ylabel(a["key"])
    ax.set_title(title, fontsize=9)
    return im


def heatmap_figure(summary: Mapping[str, Any]):
    """The 2-D sweep's total success per object × planner over the grid (a matplotlib figure)."""
    plt = _plt()
    objs, pls = summary["objects"], summary["planners"]
    fig, axes = plt.subplots(len(pls), len(objs), figsize=(3.8 * len(objs) + 1.2, 3.2 * len(pls)), squeeze=False,
                             layout="constrained")
    for i, pl in enumerate(pls):
        for j, obj in enumerate(objs):
            cell = f"{obj}/{pl}"
            m = _grid(summary, lambda s: s["cells"][cell]["total_success"]["rate"])
            im = _heat(axes[i][j], m, summary, f"{cell}: total success %", 0.0, 1.0, "viridis")
    fig.colorbar(im, ax=axes, shrink=0.8, label="total success rate")
    return fig


def heatmap_plot(summary: Mapping[str, Any], path: Path) -> Path:
    return _save(heatmap_figure(summary), path)


def difference_heatmap_figure(summary: Mapping[str, Any]):
    """The 2-D sweep's NC − baseline per object (and pooled) over the grid (a matplotlib figure)."""
    plt = _plt()
    groups = list(next((p["summary"]["paired"] for p in summary["points"] if p["summary"]), {}))
    fig, axes = plt.subplots(1, len(groups), figsize=(3.8 * len(groups) + 1.2, 3.4), squeeze=False,
                             layout="constrained")
    for j, g in enumerate(groups):
        m = _grid(summary, lambda s: s["paired"][g]["diff"])
        im = _heat(axes[0][j], m, summary, f"{g}: NC − {summary['baseline']} (pp)", -1.0, 1.0, "RdBu")
    fig.colorbar(im, ax=axes, shrink=0.8, label=f"NC − {summary['baseline']} total success")
    return fig


def difference_heatmap(summary: Mapping[str, Any], path: Path) -> Path:
    return _save(difference_heatmap_figure(summary), path)


def write_plots(out: Path, summary: Mapping[str, Any]) -> list[Path]:
    """Write the plots of a 1-D or 2-D sweep into ``out``; returns their paths (none if no point ran)."""
    if not any(p["summary"] for p in summary["points"]):
        return []
    paired = bool(summary["sign_changes"])
    if len(summary["axes"]) == 1:
        paths = [success_plot(summary, out / "sweep_success.png")]
        return paths + ([difference_plot(summary, out / "sweep_difference.png")] if paired else [])
    paths = [heatmap_plot(summary, out / "sweep_heatmap.png")]
    return paths + ([difference_heatmap(summary, out / "sweep_difference.png")] if paired else [])
