"""``ncgrasp fig8``: the paper's Section V.A (Fig. 8 and Fig. 9), planar objects.

Two families of planar objects, grasped at p1 = (-c, 0) and p2 = (c, 0) with
the centre of mass at the origin:

* parabola: boundaries x = -(alpha y^2 + c) and x = alpha y^2 + c, k = 0.05;
* cubic:    boundaries x = alpha y^3 - c and x = alpha y^3 + c, k = 33.33;

c = 2, mu = 0.5, h = 0.001, alpha = 0, 0.5, ..., 4. The curvature kappa along
+y and -y at each grasp point is *computed* by
:func:`ncgrasp.planning.metric.curvature.kappa_implicit` from the boundary curve written as an
implicit function (phi > 0 outside), never typed in; the metrics come from
:func:`ncgrasp.planning.metric.quality.evaluate` (standard and expanded cones side by side,
same parameters).

Outputs in ``--out DIR``: ``fig8.csv``, ``fig9.png``, ``fig8.png`` (the six
objects of the paper's Fig. 8 with the expanded cones in red) and
``fig8.md`` (alpha = 0, 2, 4), all written atomically.
"""
from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from ncgrasp.experiments.errors import check_output_dir, make_output_dir
from ncgrasp.experiments.results_md import write_results
from ncgrasp.experiments.options import path_option
from ncgrasp.models.fileio import savefig_atomic, write_atomic
from ncgrasp.planning.metric import friction
from ncgrasp.planning.metric.curvature import kappa_implicit
from ncgrasp.planning.metric.quality import Contact, Grasp, MetricParams, evaluate

C = 2.0
MU = 0.5
H = 0.001
K = {"parabola": 0.05, "cubic": 33.33}
ALPHAS = tuple(0.5 * i for i in range(9))  # 0, 0.5, ..., 4
TABLE_ALPHAS = (0.0, 2.0, 4.0)
#: half-height y0 of the drawn objects (the metric only sees the grasp points)
Y0 = 0.6
FAMILIES = ("parabola", "cubic")
CSV_COLUMNS = (
    "family", "alpha", "kappa_p1_plus", "kappa_p1_minus", "kappa_p2_plus", "kappa_p2_minus",
    "fc_standard", "fc_expanded", "vgws_standard", "vgws_expanded",
)


def boundaries(family: str, alpha: float) -> tuple[Callable, Callable]:
    """The object's left and right boundary curves x(y) (vectorized)."""
    if family == "parabola":
        return (lambda y: -(alpha * y**2 + C)), (lambda y: alpha * y**2 + C)
    if family == "cubic":
        return (lambda y: alpha * y**3 - C), (lambda y: alpha * y**3 + C)
    raise ValueError(f"unknown family {family!r}")


def implicit_boundaries(family: str, alpha: float) -> tuple[Callable, Callable]:
    """phi_1, phi_2 with phi > 0 outside the object, zero on the left/right boundary."""
    left, right = boundaries(family, alpha)
    return (lambda p: left(p[:, 1]) - p[:, 0]), (lambda p: p[:, 0] - right(p[:, 1]))


@dataclass(frozen=True)
class Fig8Row:
    """One object: curvature at both grasp points and both metrics (L1 Ferrari-Canny, V_GWS)."""

    family: str
    alpha: float
    kappa_p1: tuple[float, float]  # (+y, -y), 1/m
    kappa_p2: tuple[float, float]
    fc_standard: float
    fc_expanded: float
    vgws_standard: float
    vgws_expanded: float
    status_standard: str
    status_expanded: str


def compute_row(family: str, alpha: float, h: float = H):
    """Evaluate one object; returns (Fig8Row, Grasp, MetricParams)."""
    phi1, phi2 = implicit_boundaries(family, alpha)
    plus_minus_y = np.array([[0.0, 1.0], [0.0, -1.0]])
    p1, p2 = np.array([-C, 0.0]), np.array([C, 0.0])
    k1 = kappa_implicit(phi1, p1, plus_minus_y, h=h)
    k2 = kappa_implicit(phi2, p2, plus_minus_y, h=h)
    # tangent u = +y at both points, so edge 0 is +y and edge 1 is -y (the curvature order)
    grasp = Grasp((Contact(p1, [-1.0, 0.0], tangent=[0.0, 1.0], curvature=k1),
                   Contact(p2, [1.0, 0.0], tangent=[0.0, 1.0], curvature=k2)), com=[0.0, 0.0])
    params = MetricParams(mu=MU, k=K[family])
    q = evaluate(grasp, params)
    row = Fig8Row(family, float(alpha), (float(k1[0]), float(k1[1])), (float(k2[0]), float(k2[1])),
                  q.standard.ferrari_canny_l1, q.expanded.ferrari_canny_l1,
                  q.standard.gws_volume, q.expanded.gws_volume,
                  q.standard.status.value, q.expanded.status.value)
    return row, grasp, params


def compute(h: float = H) -> list[Fig8Row]:
    """All rows, parabola family first, alpha ascending."""
    return [compute_row(f, a, h)[0] for f in FAMILIES for a in ALPHAS]


def csv_text(rows: list[Fig8Row]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    for r in rows:
        w.writerow([r.family, f"{r.alpha:g}", *(repr(x) for x in (*r.kappa_p1, *r.kappa_p2)),
                    repr(r.fc_standard), repr(r.fc_expanded), repr(r.vgws_standard), repr(r.vgws_expanded)])
    return buf.getvalue()


def markdown_table(rows: list[Fig8Row], alphas=TABLE_ALPHAS) -> str:
    lines = [
        "| family | α | κ(p1) +y / −y | κ(p2) +y / −y | FC standard | FC expanded | V_GWS standard | V_GWS expanded |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        if r.alpha not in alphas:
            continue
        lines.append(
            f"| {r.family} | {r.alpha:g} | {r.kappa_p1[0]:.4g} / {r.kappa_p1[1]:.4g} | "
            f"{r.kappa_p2[0]:.4g} / {r.kappa_p2[1]:.4g} | {r.fc_standard:.4f} | {r.fc_expanded:.4f} | "
            f"{r.vgws_standard:.4f} | {r.vgws_expanded:.4f} |"
        )
    return "\n".join(lines) + "\n"


def plot_fig9(rows: list[Fig8Row], path: Path) -> None:
    """Ferrari-Canny and V_GWS vs alpha, standard and expanded, both families."""
    import matplotlib  # slow to import: only the figure needs it
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(9, 6.5), sharex=True)
    for i, fam in enumerate(FAMILIES):
        rs = [r for r in rows if r.family == fam]
        a = [r.alpha for r in rs]
        for j, (name, std, exp) in enumerate((
            ("Ferrari-Canny ε (L1)", [r.fc_standard for r in rs], [r.fc_expanded for r in rs]),
            ("V_GWS", [r.vgws_standard for r in rs], [r.vgws_expanded for r in rs]),
        )):
            ax = axes[i, j]
            ax.plot(a, std, "o--", color="0.4", label="standard cone")
            ax.plot(a, exp, "s-", color="tab:red", label="expanded cone (NC)")
            ax.set_title(f"{fam} (k = {K[fam]:g}): {name}", fontsize=10)
            ax.set_ylabel(name)
            ax.grid(alpha=0.3)
            if i == 1:
                ax.set_xlabel("α")
            if i == 0 and j == 0:
                ax.legend(fontsize=8)
    fig.suptitle(f"Grasp quality vs curvature (c = {C:g}, μ = {MU:g}, h = {H:g})")
    fig.tight_layout()
    savefig_atomic(fig, path, dpi=110, format="png")
    plt.close(fig)


def _draw_cone(ax, point, edges, color, ls, length):
    for f in edges:
        d = f / np.linalg.norm(f)
        ax.plot([point[0], point[0] + length * d[0]], [point[1], point[1] + length * d[1]],
                color=color, ls=ls, lw=1.6)


def plot_fig8(path: Path, h: float = H) -> None:
    """The six objects (parabola / cubic, alpha = 0, 2, 4) with standard (grey) and expanded (red) cones."""
    import matplotlib  # slow to import: only the figure needs it
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 3, figsize=(10, 5.6))
    y = np.linspace(-Y0, Y0, 200)
    for i, fam in enumerate(FAMILIES):
        for j, alpha in enumerate(TABLE_ALPHAS):
            ax = axes[i, j]
            row, grasp, params = compute_row(fam, alpha, h)
            left, right = boundaries(fam, alpha)
            xl, xr = left(y), right(y)
            outline_x = np.concatenate([xl, xr[::-1], xl[:1]])
            outline_y = np.concatenate([y, y[::-1], y[:1]])
            ax.fill(outline_x, outline_y, color="0.9")
            ax.plot(outline_x, outline_y, color="k", lw=1.2)
            ax.plot(0, 0, "k+", ms=8)
            for expanded, color, ls in ((False, "0.35", "--"), (True, "tab:red", "-")):
                for contact in grasp.contacts:
                    t, u, w = friction.contact_frame(contact.normal, contact.tangent)
                    z = friction.zeta(contact.curvature, params.k) if expanded else np.zeros(2)
                    _draw_cone(ax, contact.point, friction.edge_directions(t, u, w, params.mu, z), color, ls, 1.3)
            for contact in grasp.contacts:
                ax.plot(*contact.point, "ko", ms=4)
            ax.set_aspect("equal")
            ax.set_xlim(-C - 2.2, C + 2.2)
            ax.set_ylim(-Y0 - 1.0, Y0 + 1.0)
            ax.set_xticks([])
            ax.set_yticks([])
            eq = f"x = ±(α y² + {C:g})" if fam == "parabola" else f"x = α y³ ± {C:g}"
            ax.set_title(f"{fam}, α = {alpha:g}\n{eq}", fontsize=9)
            ax.set_xlabel(f"FC = {row.fc_expanded:.3f} (std {row.fc_standard:.3f})\n"
                          f"V_GWS = {row.vgws_expanded:.3f} (std {row.vgws_standard:.3f})", fontsize=8)
    fig.suptitle("Fig. 8: expanded friction cones (red), standard cones (grey dashed)")
    fig.tight_layout()
    savefig_atomic(fig, path, dpi=110, format="png")
    plt.close(fig)


def add_arguments(parser) -> None:
    path_option(parser, "--out", role="output", node="dir", holds="reports", required=True, metavar="DIR",
                        help="output directory (created if missing): fig8.csv, fig9.png, fig8.png, fig8.md")


def run(args) -> int:
    check_output_dir(args.out)
    rows = compute()
    out = make_output_dir(args.out)
    write_atomic(out / "fig8.csv", csv_text(rows))
    table = markdown_table(rows)
    write_results(out, "fig8", table)
    plot_fig9(rows, out / "fig9.png")
    plot_fig8(out / "fig8.png")
    print(table, end="")
    print(f"wrote {out / 'fig8.csv'}, {out / 'fig9.png'}, {out / 'fig8.png'}, {out / 'fig8.md'}")
    return 0
