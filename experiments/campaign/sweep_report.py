"""The sweep report: ``OUT/sweep.md`` (with its docs-sync sidecar), ``OUT/sweep_summary.json``,
the PNG plots (:mod:`~ncgrasp.experiments.campaign.sweep_plots`) and ``OUT/sweep.html``
(:mod:`~ncgrasp.experiments.campaign.sweep_html`), from the points' rows
(numbers: :mod:`~ncgrasp.experiments.campaign.sweep_summary`; their text and
tables, shared by both pages: :mod:`~ncgrasp.experiments.campaign.sweep_format`).
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping, Sequence

from ncgrasp.experiments.campaign.config import CampaignConfig
from ncgrasp.experiments.campaign.sweep_format import (AUC_LEGEND, FAILURE_LEGEND, PAIRED_LEGEND, SUCCESS_LEGEND,
                                                       auc_table, cells_of, change_text, coupling_table,
                                                       failure_table, heat_rates, intro_text, paired_table, pct,
                                                       success_table)
from ncgrasp.experiments.campaign.sweep_grid import SweepPlan
from ncgrasp.experiments.campaign.sweep_html import write_sweep_html
from ncgrasp.experiments.campaign.sweep_plots import write_plots
from ncgrasp.experiments.campaign.sweep_summary import summarize_sweep
from ncgrasp.experiments.results_md import markdown_table, write_results
from ncgrasp.models.fileio import write_json

def _md(table: tuple[list[str], list[list[str]]], align: str | None = None) -> list[str]:
    return [markdown_table(*table, align=align).rstrip("\n"), ""]


def _success_lines(summary: Mapping[str, Any]) -> list[str]:
    out = ["## Success against the varied value", "", SUCCESS_LEGEND, ""]
    for kind, label in (("total_success", "Total success"), ("success_no_sliding", "Success without sliding")):
        out += [f"**{label}**", "", *_md(success_table(summary, kind))]
    if len(summary["axes"]) == 2:
        a, b = summary["axes"]
        out += [f"**Total success rate, {a['key']} (rows) × {b['key']} (columns)**", ""]
        for c in cells_of(summary):
            rows = [[f"{va:g}", *map(pct, r)] for va, r in zip(a["values"], heat_rates(summary, c))]
            out += [f"{c}:", "", *_md(([f"{a['key']} \\ {b['key']}", *(f"{v:g}" for v in b["values"])], rows))]
    return out


def _points_lines(summary: Mapping[str, Any]) -> list[str]:
    rows = [[", ".join(f"{v:g}" for v in p["values"]), "; ".join(f"`{o}`" for o in p["overrides"]),
             "not run" if p["summary"] is None else str(p["summary"]["n_rows"]),
             "–" if p["summary"] is None else f"`{p['name']}/report.html`"]
            for p in summary["points"]]
    return ["## Points", "", *_md((["point", "overrides", "trials", "report"], rows), "llrl")]


def sweep_markdown(summary: Mapping[str, Any], plan: SweepPlan, cfg: CampaignConfig,
                   plots: Sequence[str]) -> str:
    """``sweep.md``: the grid, the coupling rules, the points, success, NC − baseline, failures, AUCs, plots.

    Link-free, so that ``ncgrasp docs-sync`` can copy it into a docs page verbatim: the
    points' reports and the plots are named as paths relative to the sweep's folder;
    ``sweep.html`` links and embeds them.
    """
    title = "# Sweep: Table II over " + " × ".join(f"`{a['key']}`" for a in summary["axes"])
    out = [title, "", intro_text(summary, cfg), "", "## Coupling rules", "", *_md(coupling_table(plan), "llll")]
    out += _points_lines(summary) + _success_lines(summary)
    if summary["sign_changes"]:
        out += [f"## NC − {summary['baseline']} (paired by seed)", "", PAIRED_LEGEND, "", *_md(paired_table(summary)),
                "**Sign changes**", "", *(f"- {change_text(c)}" for c in summary["sign_changes"]), ""]
    out += ["## Failure mix", "", FAILURE_LEGEND, "", *_md(failure_table(summary))]
    header, rows = auc_table(summary)
    out += ["## Does the metric predict success? (ROC AUC per point)", "", AUC_LEGEND, "",
            *_md((header, rows), "ll" + "r" * (len(header) - 2))]
    out += ["## Plots", "", "In the sweep's folder, embedded in `sweep.html`: " + ", ".join(f"`{p}`" for p in plots) + "."]
    return "\n".join(out) + "\n"


def write_sweep_report(out: Path, plan: SweepPlan, cfg: CampaignConfig,
                       rows_per_point: Sequence[Sequence[Mapping[str, Any]] | None]) -> dict[str, Path]:
    """Write the sweep's reports into ``out``; returns ``{name: path}``."""
    summary = summarize_sweep(plan, rows_per_point, cfg.objects, cfg.planners)
    plots = write_plots(out, summary)
    paths = {"sweep.md": write_results(out, "sweep", sweep_markdown(summary, plan, cfg, [p.name for p in plots]))}
    paths["sweep_summary.json"] = write_json(out / "sweep_summary.json", summary)
    paths["sweep.html"] = write_sweep_html(out, summary, plan, cfg, plots)
    for p in plots:
        paths[p.name] = p
    return paths
