"""Best-of-K selection: the best of several configurations of one grasp, found exactly and cheaply.

The NC planner samples K finger-1 joint configurations at each concave-edge
point (the paper: "the joint space of the finger is sampled to determine a set
of end-effector poses ... the grasp with the highest value for the grasping
metric is returned").  Every admissible configuration is closed; each one that
yields three contacts is *scored*: κ at its contacts and the NC metric's
ranking key, (NC Ferrari–Canny L1 ε, NC V_GWS) — the database's ranking, ties
kept in draw order.  Only the winner gets the full evaluation (the standard
cone, and the exact L∞ facet enumeration of both cones).

Exactness: the key is the NC cone's L1 hull (:func:`ncgrasp.planning.metric.quality.ranking_hull`),
the very qhull call :func:`ncgrasp.planning.metric.quality.evaluate` makes for that cone, and
the winner's evaluation reuses it, so the selected grasp and its metrics are
bit for bit those of evaluating every configuration fully and taking the
maximum (``tests/test_selection.py`` checks this by brute force).

Screening (:func:`screened_best`): ε is the smallest support value
``h(c) = max_i c . w_i`` over unit directions c, so any direction bounds ε from
above.  The configurations are hulled in order of their bound (the 2D signed
axes first, then the facet normals of every hull already built, which fit the
other configurations of the same point closely since they share finger 1);
once some configuration is in force closure with ε*, every one whose bound lies
below ε* (by a safety margin far above round-off) cannot win and is not hulled.
Its ε is then known only to lie below the winner's: the record counts it as
screened, and the spread is over the hulled configurations.

The first bound of a configuration also uses the direction from its hull's
point nearest the origin (a non-negative least-squares fit, 0.05 ms against
about 2 ms for a 6-D qhull): for a grasp not in force closure the support value
there is negative, which certifies ε = 0, so such configurations never need a
hull once a configuration in force closure is known.

Only numpy and scipy are imported (and :mod:`ncgrasp.planning.metric.quality`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import nnls

from ncgrasp.planning.metric import wrench_space
from ncgrasp.planning.metric.quality import ranking_hull_of_sets, ranking_sets

__all__ = ["SELECTIONS", "SelectionRecord", "best_index", "screened_best"]

#: a configuration is screened out only if its bound is below the best ε by more than this
#: (times its largest wrench norm): far above round-off (1e-15), far below any ε of interest
SCREEN_MARGIN = 1e-10

#: per-point selection rules of the NC planner: the best scored configuration, or the first admissible one
SELECTIONS = ("best", "first")


def best_index(keys) -> int:
    """Index of the largest key (tuples compared lexicographically); the first one among equals.

    Parameters
    ----------
    keys : sequence of tuples of float — one ranking key per configuration, in draw order
    """
    if len(keys) == 0:
        raise ValueError("best_index of no keys")
    best = 0
    for i in range(1, len(keys)):
        if tuple(keys[i]) > tuple(keys[best]):
            best = i
    return best


def _separating_direction(wrenches: np.ndarray) -> np.ndarray:
    """A unit direction pointing from the wrench hull's point nearest the origin back to the origin.

    The nearest point of conv(wrenches) to the origin, from a non-negative least-squares
    fit of convex weights (the weights' sum held at 1 by a heavily weighted row); when the
    origin is outside the hull, the support value along the returned direction is
    about minus that distance (< 0: a certificate that the grasp is not in force closure).
    Any direction gives a valid bound, so the fit's accuracy never affects exactness.
    """
    rho = 10.0 * float(np.max(np.linalg.norm(wrenches, axis=1)))
    A = np.vstack([wrenches.T, np.full(len(wrenches), rho)])
    b = np.zeros(A.shape[0])
    b[-1] = rho
    try:
        lam, _ = nnls(A, b)
    except (RuntimeError, ValueError):   # no solution within nnls's iteration limit: no certificate
        return np.zeros(wrenches.shape[1])
    p = wrenches.T @ (lam / max(float(lam.sum()), 1e-300))
    norm = float(np.linalg.norm(p))
    return -p / norm if norm > 0 else np.zeros(wrenches.shape[1])


def screened_best(grasps, params) -> tuple:
    """The best of several grasps by the NC ranking key, hulling as few as exactness allows.

    Parameters
    ----------
    grasps : sequence of n >= 1 :class:`ncgrasp.planning.metric.quality.Grasp` — the configurations, in draw order
    params : :class:`ncgrasp.planning.metric.quality.MetricParams`

    Returns
    -------
    best : int — index of the winner: the first among the largest keys, as :func:`best_index`
        of the full keys would give
    keys : list of n (ε, V) tuples or None — exact keys; None for screened-out configurations
        (their ε is below the winner's)
    hull : ConeHull — the winner's ranking hull (finish it with ``evaluate(..., ranking=hull)``)
    """
    n = len(grasps)
    if n == 0:
        raise ValueError("screened_best of no grasps")
    sets = [ranking_sets(g, params) for g in grasps]
    unions = [np.vstack([v[1:] for v in st[1]]) if st[1] else None for st in sets]
    bound = np.full(n, np.inf)
    margin = np.zeros(n)
    for i, u in enumerate(unions):
        if u is not None:
            d = u.shape[1]
            bound[i] = min(wrench_space.support_bound(u, np.vstack([np.eye(d), -np.eye(d)])),
                           wrench_space.support_bound(u, _separating_direction(u)[None, :]))
            margin[i] = SCREEN_MARGIN * float(np.max(np.linalg.norm(u, axis=1)))
    keys: list = [None] * n
    hulls: list = [None] * n
    todo = list(range(n))
    best_eps = 0.0
    while todo:
        i = max(todo, key=lambda j: (bound[j], -j))
        if best_eps > 0.0 and bound[i] + margin[i] < best_eps:
            break                     # this and every other remaining bound: cannot win
        todo.remove(i)
        hulls[i] = ranking_hull_of_sets(grasps[i], params, sets[i], with_normals=True)
        keys[i] = hulls[i].key()
        best_eps = max(best_eps, keys[i][0])
        normals = hulls[i].l1.facet_normals if hulls[i].l1 is not None else None
        if normals is not None:
            for j in todo:
                if unions[j] is not None and unions[j].shape[1] == normals.shape[1]:
                    bound[j] = min(bound[j], wrench_space.support_bound(unions[j], normals))
    exact = [i for i in range(n) if keys[i] is not None]
    best = exact[best_index([keys[i] for i in exact])]
    return best, keys, hulls[best]


@dataclass(frozen=True)
class SelectionRecord:
    """How one stored grasp was selected among its point's configurations.

    Attributes
    ----------
    n_tries : int — finger-1 configurations sampled at the point (K)
    n_admissible : int — of them admissible, i.e. closed
    n_evaluated : int — of them scored (three contacts, κ computed): the pool of the selection
    n_screened : int — of the scored ones, ruled out by their ε bound without a hull
    chosen : int — index (0..K-1, in draw order) of the selected configuration
    epsilon : (float, float) — min and max of the NC Ferrari–Canny L1 ε over the hulled
        configurations (n_evaluated - n_screened; the max is the chosen grasp's)
    volume : (float, float) — min and max of the NC V_GWS over them
    """

    n_tries: int
    n_admissible: int
    n_evaluated: int
    n_screened: int
    chosen: int
    epsilon: tuple
    volume: tuple

    @classmethod
    def from_keys(cls, keys, tries, n_tries: int, n_admissible: int, chosen: int) -> "SelectionRecord":
        """From the scored configurations' keys (each (ε, V), or None if screened out), their try
        indices, and the index of the chosen one among them."""
        exact = np.array([k for k in keys if k is not None], dtype=float).reshape(-1, 2)
        return cls(n_tries=int(n_tries), n_admissible=int(n_admissible), n_evaluated=len(keys),
                   n_screened=len(keys) - len(exact), chosen=int(tries[chosen]),
                   epsilon=(float(exact[:, 0].min()), float(exact[:, 0].max())),
                   volume=(float(exact[:, 1].min()), float(exact[:, 1].max())))

    def to_dict(self) -> dict:
        return {"n_tries": self.n_tries, "n_admissible": self.n_admissible, "n_evaluated": self.n_evaluated,
                "n_screened": self.n_screened, "chosen": self.chosen,
                "epsilon": list(self.epsilon), "volume": list(self.volume)}

    @classmethod
    def from_dict(cls, d: dict) -> "SelectionRecord":
        eps, vol = d["epsilon"], d["volume"]
        if len(eps) != 2 or len(vol) != 2:
            raise ValueError("selection: epsilon and volume must be [min, max]")
        rec = cls(n_tries=int(d["n_tries"]), n_admissible=int(d["n_admissible"]),
                  n_evaluated=int(d["n_evaluated"]), n_screened=int(d["n_screened"]), chosen=int(d["chosen"]),
                  epsilon=(float(eps[0]), float(eps[1])), volume=(float(vol[0]), float(vol[1])))
        if not (1 <= rec.n_evaluated <= rec.n_admissible <= rec.n_tries and 0 <= rec.chosen < rec.n_tries
                and 0 <= rec.n_screened < rec.n_evaluated):
            raise ValueError(f"selection: inconsistent counts {rec.to_dict()}")
        if not all(np.isfinite(rec.epsilon + rec.volume)) or rec.epsilon[0] > rec.epsilon[1] \
                or rec.volume[0] > rec.volume[1]:
            raise ValueError(f"selection: bad ranges {rec.to_dict()}")
        return rec
