"""``OUT/sweep.html``: the sweep report as one self-contained page.

Inline CSS and a one-line script (it only marks the page as rendered); the
plots are embedded as base64 PNG; the only links are the relative ones to
each point's ``report.html`` (``<point>/report.html``), so ``OUT`` can be
copied or served as it is.  Same sections and numbers as ``sweep.md``
(:mod:`~ncgrasp.experiments.campaign.sweep_format`), with a coloured
heat-map table per object × planner for a 2-D sweep.
"""
from __future__ import annotations

import base64
import html
from pathlib import Path
from typing import Any, Mapping, Sequence
from urllib.parse import quote

from ncgrasp.experiments.campaign.sweep_format import (AUC_LEGEND, FAILURE_LEGEND, PAIRED_LEGEND, SUCCESS_LEGEND,
                                                       auc_table, cells_of, change_text, coupling_table,
                                                       failure_table, heat_rates, intro_text, paired_table, pct,
                                                       point_label, success_table)
from ncgrasp.experiments.campaign.sweep_grid import SweepPlan
from ncgrasp.models.fileio import write_atomic

_CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;margin:1.5em auto;max-width:1250px;
color:#1a1a1a;padding:0 1em;line-height:1.4}
h1{font-size:1.5em}h2{font-size:1.2em;margin-top:1.8em;border-bottom:1px solid #ddd}
table{border-collapse:collapse;margin:.6em 0;font-size:.86em}
th,td{border:1px solid #d0d0d0;padding:.25em .5em;text-align:right;vertical-align:top}
th{background:#f3f3f3}td.l,th.l{text-align:left}.muted{color:#555;font-size:.9em}
img{max-width:100%;height:auto;border:1px solid #eee;margin:.4em 0}td.heat{min-width:3.5em;text-align:center}
"""

_JS = "document.documentElement.setAttribute('data-report-ready','1');"


def e(x: Any) -> str:
    return html.escape(str(x), quote=True)


def table(header: Sequence[str], rows: Sequence[Sequence[str]], raw: bool = False, left: int = 1) -> str:
    """An HTML table of text cells (escaped; ``raw``: cells are HTML already); the first ``left``
    columns are text (left-aligned), the others numbers."""
    cell = (lambda x: x) if raw else e
    cls = lambda i: ' class="l"' if i < left else ""  # noqa: E731
    head = "".join(f"<th{cls(i)}>{e(h)}</th>" for i, h in enumerate(header))
    body = "".join("<tr>" + "".join(f"<td{cls(i)}>{cell(c)}</td>" for i, c in enumerate(r)) + "</tr>"
                   for r in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def point_href(name: str) -> str:
    """The relative link to a point's report.html."""
    return quote(name, safe="=,.-_") + "/report.html"


def _points(summary: Mapping[str, Any]) -> str:
    rows = []
    for p in summary["points"]:
        run = p["summary"] is not None
        link = f'<a href="{e(point_href(p["name"]))}">{e(p["name"])}/report.html</a>' if run else "not run"
        rows.append([e(point_label(p)), "<br>".join(f"<code>{e(o)}</code>" for o in p["overrides"]),
                     e(p["summary"]["n_rows"]) if run else "–", link])
    return table(["point", "overrides", "trials", "report"], rows, raw=True, left=2)


def _heat_color(rate: float | None) -> str:
    if rate is None:
        return "#eeeeee"
    return f"hsl({int(120 * rate)},60%,{int(88 - 30 * rate)}%)"


def _heatmaps(summary: Mapping[str, Any]) -> str:
    a, b = summary["axes"]
    out = [f"<h3>Total success rate, {e(a['key'])} (rows) × {e(b['key'])} (columns)</h3>"]
    for c in cells_of(summary):
        head = "".join(f"<th>{v:g}</th>" for v in b["values"])
        body = "".join(f"<tr><th>{va:g}</th>" + "".join(
            f'<td class="heat" style="background:{_heat_color(r)}">{e(pct(r))}</td>' for r in row) + "</tr>"
            for va, row in zip(a["values"], heat_rates(summary, c)))
        out.append(f"<p><b>{e(c)}</b></p><table><thead><tr><th>{e(a['key'])} \\ {e(b['key'])}</th>{head}</tr>"
                   f"</thead><tbody>{body}</tbody></table>")
    return "".join(out)


def _img(path: Path) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return f'<img alt="{e(path.name)}" src="data:image/png;base64,{data}">'


def sweep_page(summary: Mapping[str, Any], plan: SweepPlan, cfg, plots: Sequence[Path]) -> str:
    """The page's HTML text."""
    title = "Sweep: Table II over " + " × ".join(a["key"] for a in summary["axes"])
    parts = [f"<h1>{e(title)}</h1>", f"<p>{e(intro_text(summary, cfg))}</p>",
             "<h2>Coupling rules</h2>", table(*coupling_table(plan), left=4), "<h2>Points</h2>", _points(summary),
             "<h2>Success against the varied value</h2>", f'<p class="muted">{e(SUCCESS_LEGEND)}</p>',
             "<h3>Total success</h3>", table(*success_table(summary, "total_success")),
             "<h3>Success without sliding</h3>", table(*success_table(summary, "success_no_sliding"))]
    if len(summary["axes"]) == 2:
        parts.append(_heatmaps(summary))
    if summary["sign_changes"]:
        parts += [f"<h2>NC − {e(summary['baseline'])} (paired by seed)</h2>", f'<p class="muted">{e(PAIRED_LEGEND)}</p>',
                  table(*paired_table(summary), left=2), "<h3>Sign changes</h3><ul>",
                  *(f"<li>{e(change_text(c))}</li>" for c in summary["sign_changes"]), "</ul>"]
    parts += ["<h2>Failure mix</h2>", f'<p class="muted">{e(FAILURE_LEGEND)}</p>', table(*failure_table(summary), left=2),
              "<h2>Does the metric predict success? (ROC AUC per point)</h2>", f'<p class="muted">{e(AUC_LEGEND)}</p>',
              table(*auc_table(summary), left=2), "<h2>Plots</h2>", *(_img(p) for p in plots)]
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{e(title)}</title><style>{_CSS}</style></head><body>" + "\n".join(parts)
            + f"<script>{_JS}</script></body></html>\n")


def write_sweep_html(out: Path, summary: Mapping[str, Any], plan: SweepPlan, cfg, plots: Sequence[Path]) -> Path:
    """Write ``out/sweep.html`` (atomically); returns its path."""
    path = Path(out) / "sweep.html"
    write_atomic(path, sweep_page(summary, plan, cfg, plots))
    return path
