"""``table2.png``: stacked outcome bars per cell (ours and the paper's side by
side) with the Wilson interval of total success."""
from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

from ncgrasp.experiments.campaign.report import ROW_LABELS, cell_key
from ncgrasp.experiments.campaign.rows import OUTCOMES
from ncgrasp.models.fileio import savefig_atomic

COLORS = {"success": "#2e7d32", "success_sliding": "#9ccc65", "fail_sliding": "#ef6c00",
          "fail_motion_planning": "#c62828", "fail_perception": "#7b1fa2", "error": "#616161"}


def plot_table2(summary: Mapping[str, Any], path: Path) -> None:
    """Write the figure to *path* (PNG, written atomically)."""
    import matplotlib  # slow to import: only the figure needs it

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    objs, pls = summary["objects"], summary["planners"]
    keys = [cell_key(o, p) for o in objs for p in pls]
    fig, ax = plt.subplots(figsize=(1.6 * len(keys) + 2.5, 4.8))
    width = 0.38
    for i, k in enumerate(keys):
        cell = summary["cells"][k]
        for off, src, alpha, hatch in ((-width / 2, cell, 1.0, None),
                                       (width / 2, cell["paper"], 0.45, "//")):
            if src is None or src["n"] == 0:
                continue
            bottom = 0.0
            for o in OUTCOMES:
                rate = src["outcomes"][o]["rate"] or 0.0
                ax.bar(i + off, rate, width, bottom=bottom, color=COLORS[o], alpha=alpha,
                       hatch=hatch, edgecolor="white", linewidth=0.5,
                       label=ROW_LABELS[o] if (i == 0 and off < 0) else None)
                bottom += rate
            ts = src["total_success"]
            ax.errorbar(i + off, ts["rate"], yerr=[[ts["rate"] - ts["ci_low"]], [ts["ci_high"] - ts["rate"]]],
                        fmt="_", color="black", capsize=4, markersize=10, linewidth=1.2)
    ax.set_xticks(range(len(keys)))
    ax.set_xticklabels([k.replace("/", "\n") for k in keys])
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("fraction of trials")
    c = summary["campaign"]
    ax.set_title(f"Table II: simulation (left bar, N={c.get('n_trials')}/cell) vs paper "
                 "(right, hatched, N=10)\nblack: total success with Wilson 95% interval")
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8)
    fig.tight_layout()
    savefig_atomic(fig, path, dpi=110, format="png")
    plt.close(fig)
