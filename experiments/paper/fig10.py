"""``ncgrasp fig10 --grasps N --out DIR``: the paper's Fig. 10.

Both planners produce the same number N of valid grasps per object (seed S,
identical hand, closing, metric parameters and contact thresholds); every
grasp is scored with the standard and the NC (expanded-cone) metric.  Writes

* ``fig10.png`` — box plots per object and planner of Ferrari–Canny L1 ε and
  V_GWS, under the standard and the NC metric (a 2 × 2 grid);
* ``fig10.md`` / ``fig10.json`` — mean, median and the fraction in force
  closure per object, planner and metric.

On box and cylinder the NC planner has no concave region: the table says so
and only the random planners' distributions are shown.  Three planners: NC
(best-of-K selection), random (the paper's baseline: one random pose, close,
evaluate), and random_topk (the equal-budget random baseline: the best N of
K·N random grasps by the NC key, K the NC planner's configurations per point),
so that an NC advantage can be told apart from selection effort.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from ncgrasp.experiments.errors import UsageError, check_object_names, check_output_dir, make_output_dir
from ncgrasp.experiments.results_md import write_results
from ncgrasp.experiments.options import MAX_GRASPS, count_option, list_option, path_option, seed_option
from ncgrasp.models.fileio import savefig_atomic, write_json
import ncgrasp.models.objects
from ncgrasp.planning.grasp.database_cache import make_planner, resolve_object

DEFAULT_OBJECTS = ncgrasp.models.objects.names()
#: the planners compared: NC, the paper's random baseline and the equal-budget random baseline
PLANNERS = ("nc", "random", "random_topk")
#: (column key, title) of the four panels: measure x metric
PANELS = [("standard", "ferrari_canny_l1", "Ferrari–Canny ε (L1), standard cone"),
          ("expanded", "ferrari_canny_l1", "Ferrari–Canny ε (L1), NC (expanded) cone"),
          ("standard", "gws_volume", "V_GWS, standard cone"),
          ("expanded", "gws_volume", "V_GWS, NC (expanded) cone")]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    count_option(parser, "--grasps", low=1, high=MAX_GRASPS, default=100,
                 help="valid grasps per planner and object (default 100)")
    seed_option(parser, "--seed", default=0, help="seed (default 0)")
    list_option(parser, "--objects", item="object", default=DEFAULT_OBJECTS)
    path_option(parser, "--out", role="output", node="dir", holds="reports", required=True, help="output directory")


def collect(objects, n_grasps: int, seed: int) -> dict:
    """{object: {planner: {"status", "message", "grasps": [{standard: {...}, expanded: {...}}]}}}."""
    data = {}
    for name in objects:
        obj = resolve_object(name)
        data[name] = {}
        for planner in PLANNERS:
            res = make_planner(planner, obj).plan(n_grasps, seed)
            data[name][planner] = {"status": res.status.value, "message": res.message,
                                   "n_candidates": res.n_candidates,
                                   "grasps": [g.quality.to_dict() for g in res.grasps]}
    return data


def _values(entry, space, measure):
    return np.array([g[space][measure] for g in entry["grasps"]], dtype=float)


#: the best grasps' summary: mean of the TOP_K highest values of each measure (what a
#: database's top of ranking offers, rather than the whole distribution)
TOP_K = 10


def summary_rows(data: dict) -> list:
    rows = []
    for name, per in data.items():
        for planner, entry in per.items():
            row = {"object": name, "planner": planner, "status": entry["status"], "n": len(entry["grasps"])}
            for space in ("standard", "expanded"):
                fc = np.array([g[space]["force_closure"] for g in entry["grasps"]], dtype=bool)
                row[f"{space}.fc_fraction"] = float(fc.mean()) if len(fc) else float("nan")
                for measure in ("ferrari_canny_l1", "gws_volume"):
                    v = _values(entry, space, measure)
                    row[f"{space}.{measure}.mean"] = float(v.mean()) if len(v) else float("nan")
                    row[f"{space}.{measure}.median"] = float(np.median(v)) if len(v) else float("nan")
                    row[f"{space}.{measure}.top_mean"] = (float(np.sort(v)[-TOP_K:].mean()) if len(v)
                                                          else float("nan"))
            rows.append(row)
    return rows


def markdown(rows: list, n_grasps: int, seed: int) -> str:
    lines = [f"N = {n_grasps} valid grasps per planner and object (seed {seed}); "
             "ε = Ferrari–Canny L1, V = V_GWS; std = standard cone, NC = expanded cone; "
             "FC = fraction in force closure.", "",
             "| object | planner | n | ε std mean | ε std median | ε NC mean | ε NC median | "
             "V std mean | V NC mean | FC std | FC NC |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if r["n"] == 0:
            lines.append(f"| {r['object']} | {r['planner']} | 0 | " + " | ".join([f"n/a ({r['status']})"] + ["—"] * 8)
                         + " |")
            continue
        lines.append(
            f"| {r['object']} | {r['planner']} | {r['n']} | {r['standard.ferrari_canny_l1.mean']:.4f} | "
            f"{r['standard.ferrari_canny_l1.median']:.4f} | {r['expanded.ferrari_canny_l1.mean']:.4f} | "
            f"{r['expanded.ferrari_canny_l1.median']:.4f} | {r['standard.gws_volume.mean']:.3g} | "
            f"{r['expanded.gws_volume.mean']:.3g} | {r['standard.fc_fraction']:.2f} | {r['expanded.fc_fraction']:.2f} |")
    lines += ["", f"The best grasps: mean of the {TOP_K} highest values of each measure per object and planner "
              "(what the top of a database offers).", "",
              "| object | planner | ε std | ε NC | V std | V NC |", "|---|---|---|---|---|---|"]
    for r in rows:
        if r["n"]:
            lines.append(f"| {r['object']} | {r['planner']} | {r['standard.ferrari_canny_l1.top_mean']:.4f} | "
                         f"{r['expanded.ferrari_canny_l1.top_mean']:.4f} | {r['standard.gws_volume.top_mean']:.3g} | "
                         f"{r['expanded.gws_volume.top_mean']:.3g} |")
    return "\n".join(lines) + "\n"


def plot(data: dict, path: Path) -> None:
    import matplotlib  # slow to import: only the figure needs it

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(data)
    fig, axes = plt.subplots(2, 2, figsize=(12, 8))
    colors = {"nc": "tab:red", "random": "tab:blue", "random_topk": "tab:green"}
    step = len(PLANNERS) + 1
    for ax, (space, measure, title) in zip(axes.ravel(), PANELS):
        pos, vals, cols = [], [], []
        for i, name in enumerate(names):
            for j, planner in enumerate(PLANNERS):
                v = _values(data[name][planner], space, measure)
                if len(v):
                    pos.append(step * i + j)
                    vals.append(v)
                    cols.append(colors[planner])
        if measure == "gws_volume":
            tiny = min((v[v > 0].min() for v in vals if np.any(v > 0)), default=1e-12) / 10
            vals = [np.maximum(v, tiny) for v in vals]
        bp = ax.boxplot(vals, positions=pos, widths=0.8, patch_artist=True, showmeans=True)
        for patch, c in zip(bp["boxes"], cols):
            patch.set_facecolor(c)
            patch.set_alpha(0.5)
        ax.set_xticks([step * i + 0.5 * (len(PLANNERS) - 1) for i in range(len(names))])
        ax.set_xticklabels(names)
        ax.set_title(title, fontsize=10)
        if measure == "gws_volume":  # log scale; a zero volume (degenerate) is drawn at the floor
            pos_vals = np.concatenate([v[v > 0] for v in vals]) if vals else np.array([1.0])
            floor = pos_vals.min() / 10 if len(pos_vals) else 1e-12
            for b in bp["fliers"]:
                b.set_ydata(np.maximum(b.get_ydata(), floor))
            ax.set_yscale("log")
            ax.set_ylim(bottom=floor)
        ax.grid(axis="y", alpha=0.3)
    handles = [plt.Rectangle((0, 0), 1, 1, color=colors[p], alpha=0.5) for p in PLANNERS]
    fig.legend(handles, ["NC planner (best-of-K)", "random planner", "random, top N of K·N"], loc="upper right")
    fig.suptitle("Grasp quality with the same number of grasps per planner (NC has no grasps on box/cylinder)")
    fig.tight_layout(rect=(0, 0, 0.92, 0.96))
    savefig_atomic(fig, path, dpi=110, format="png")
    plt.close(fig)


def run(args: argparse.Namespace) -> int:
    if args.grasps < 1:
        raise UsageError("--grasps must be >= 1")
    check_object_names(args.objects)
    check_output_dir(args.out)
    data = collect(args.objects, args.grasps, args.seed)
    rows = summary_rows(data)
    md = markdown(rows, args.grasps, args.seed)
    out = make_output_dir(args.out)
    write_results(out, "fig10", md)
    write_json(out / "fig10.json", {"grasps": args.grasps, "seed": args.seed, "summary": rows, "data": data},
               indent=1, durable=False)
    plot(data, out / "fig10.png")
    print(md)
    print(f"wrote {out / 'fig10.png'}, {out / 'fig10.md'}, {out / 'fig10.json'}")
    return 0
