"""The GraspIt!-style random planner, the paper's baseline (Section V.B).

Random hand poses around the object: the approach direction (the ``tcp``
frame's +z, pointing at the object) uniform on the sphere, a uniform roll
about it, an aim point jittered around the object's centre, and a random
standoff of the palm from the object's extent along the approach: by default
uniform from 0 to the open fingers' reach beyond the tcp
(:func:`open_hand_reach`), i.e. from the fingertips passing the object's near
side by their whole reach to the fingertips just meeting it.  All three
fingers close from the open pre-shape (:mod:`ncgrasp.planning.grasp.kinematic_closing`); poses where
all three fingers touch are kept and evaluated exactly like the NC planner's
(:class:`ncgrasp.planning.grasp.sampler.GraspSampler`).

:class:`RandomTopKPlanner` ("random_topk") is the equal-budget variant: the
best n of K × n such grasps by the NC ranking key, K the NC planner's
configurations per point.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from ncgrasp.planning.grasp.hand import rotation_about_axes
from ncgrasp.planning.grasp.nc_planner import NCParams
from ncgrasp.planning.grasp.sampler import CandidateBatch, GraspSampler, PlannerParams, PlanStatus
from ncgrasp.planning.metric.quality import evaluate, ranking_hull

__all__ = ["RandomParams", "RandomPlanner", "RandomTopKPlanner", "open_hand_reach", "plan"]


@dataclass(frozen=True)
class RandomParams:
    """Random-planner sampling parameters.

    Attributes
    ----------
    standoff : (float, float) or None — range of the gap between the tcp and the
        object's extent along the approach (m); None (the default): from 0 to the
        open hand's reach beyond the tcp (:func:`open_hand_reach`; 0.115 m on the
        Dora Hand 3F), the gaps from which the closing fingers can meet the object
    aim_jitter : float — aim point = centre ± this fraction of the half-extents
    """

    standoff: tuple | None = None
    aim_jitter: float = 0.5

    def __post_init__(self):
        if self.standoff is None:
            lo, hi = 0.0, 0.0
        elif len(self.standoff) != 2:
            raise ValueError(f"standoff must be a range (lo, hi) or None, got {self.standoff!r}")
        else:
            lo, hi = self.standoff
        if not (0 <= lo <= hi):
            raise ValueError(f"standoff must be a range 0 <= lo <= hi, got {self.standoff}")
        if not (0 <= self.aim_jitter <= 1):
            raise ValueError("aim_jitter must lie in [0, 1]")


def open_hand_reach(hand, q_open: np.ndarray) -> float:
    """How far the fingers reach beyond the tcp along the approach in the pre-shape ``q_open``
    (n_q,) rad: the largest z of any finger sample point in the tcp frame T (m).  A standoff up
    to it leaves the open fingertips at or past the object's near side, so closing can meet it."""
    X_HB = hand.link_poses(np.asarray(q_open, dtype=float)[None])[0]          # (F, L, 4, 4)
    z_H = max(float((X_HB[i, j, 2, :3] @ pts.T).max() + X_HB[i, j, 2, 3])
              for i, f in enumerate(hand.fingers) for j, pts in enumerate(f.points))
    p_HT, R_HT = hand.X_HT[:3, 3], hand.X_HT[:3, :3]
    if not np.allclose(R_HT[:, 2], [0.0, 0.0, 1.0]):
        raise ValueError("open_hand_reach assumes the tcp's z axis is the palm's +z")
    return z_H - float(p_HT[2])


class RandomPlanner(GraspSampler):
    """Uniform approach directions, random roll and standoff, all fingers closed."""

    name = "random"

    def __init__(self, mesh, hand=None, params: PlannerParams | None = None, com=None,
                 rand: RandomParams | None = None):
        super().__init__(mesh, hand, params, com)
        self.rand = rand if rand is not None else RandomParams()
        self._center = 0.5 * (self.mesh.bounds[0] + self.mesh.bounds[1])
        self._half = 0.5 * (self.mesh.bounds[1] - self.mesh.bounds[0])
        self._verts = np.asarray(self.mesh.convex_hull.vertices, dtype=float)
        self._q_open = self.open_preshape()
        #: (lo, hi) m, the standoff range drawn from (``rand.standoff`` or 0 .. the open reach)
        self.standoff = (tuple(float(x) for x in self.rand.standoff) if self.rand.standoff is not None
                         else (0.0, open_hand_reach(self.hand, self._q_open)))

    def planner_config(self) -> dict:
        return {"standoff": list(self.standoff), "standoff_rule": "given" if self.rand.standoff is not None
                else "open_hand_reach", "aim_jitter": self.rand.aim_jitter}

    def propose(self, rng: np.random.Generator, n: int) -> CandidateBatch:
        d = rng.normal(size=(n, 3))
        d /= np.linalg.norm(d, axis=1, keepdims=True)              # approach, uniform on S^2
        roll = rng.uniform(0.0, 2 * np.pi, n)
        aim = self._center + rng.uniform(-1, 1, (n, 3)) * self.rand.aim_jitter * self._half
        standoff = rng.uniform(*self.standoff, n)
        # extent of the object toward the hand, measured from the aim point along -d
        extent = ((self._verts[None, :, :] - aim[:, None, :]) @ (-d)[:, :, None])[..., 0].max(axis=1)
        p_OT = aim - d * (extent + standoff)[:, None]
        # tcp frame: z = d; x = any perpendicular rolled about z
        a = np.where(np.abs(d[:, :1]) < 0.9, np.array([[1.0, 0, 0]]), np.array([[0, 1.0, 0]]))
        x0 = a - np.einsum("bi,bi->b", a, d)[:, None] * d
        x0 /= np.linalg.norm(x0, axis=1, keepdims=True)
        x = np.einsum("bij,bj->bi", rotation_about_axes(d, roll), x0)
        y = np.cross(d, x)
        X_OT = np.zeros((n, 4, 4))
        X_OT[:, :3, 0], X_OT[:, :3, 1], X_OT[:, :3, 2], X_OT[:, :3, 3] = x, y, d, p_OT
        X_OT[:, 3, 3] = 1.0
        X_OH = X_OT @ np.linalg.inv(self.hand.X_HT)
        q_open = np.repeat(self._q_open[None, :], n, axis=0)
        return CandidateBatch(X_OH=X_OH, q_open=q_open, close=(0, 1, 2), fixed=(None,) * n)


def plan(mesh, n_grasps: int, seed: int, params: PlannerParams | None = None, hand=None,
         rand: RandomParams | None = None, com=None):
    """Plan ``n_grasps`` random-planner grasps on a mesh: -> :class:`ncgrasp.planning.grasp.sampler.PlanResult`."""
    return RandomPlanner(mesh, hand=hand, params=params, com=com, rand=rand).plan(n_grasps, seed)


class RandomTopKPlanner(RandomPlanner):
    """The equal-budget random baseline: the best n of ``budget`` × n random-planner grasps.

    The random planner spends one closing and one evaluation per stored grasp, the NC
    planner with best-of-K selection up to K of each.  This variant gives the random
    planner a selection effort of the same size, so that an NC advantage can be told
    apart from selection effort: it plans ``budget · n`` grasps exactly as
    :class:`RandomPlanner` does (same stream of candidates for the same seed), scores
    each by the NC ranking key (NC Ferrari–Canny L1 ε, then NC V_GWS — what the NC
    planner selects by, ties in candidate order) and keeps the best n, fully evaluated
    and stored in candidate order.  Grasps whose κ fails are not scored.

    Parameters
    ----------
    budget : int >= 1 — the selection factor; default the NC planner's K
    """

    name = "random_topk"

    #: grasps whose κ is computed per call (bounds the section walks' memory)
    _KAPPA_CHUNK = 100

    def __init__(self, mesh, hand=None, params: PlannerParams | None = None, com=None,
                 rand: RandomParams | None = None, budget: int | None = None):
        super().__init__(mesh, hand, params, com, rand)
        if budget is None:
            budget = NCParams().placement_tries
        if int(budget) != budget or budget < 1:
            raise ValueError(f"budget must be an integer >= 1, got {budget!r}")
        self.budget = int(budget)

    def planner_config(self) -> dict:
        return {**super().planner_config(), "budget": self.budget, "selection": "top_n_by_nc_key"}

    def plan(self, n_grasps: int, seed: int, evaluate_quality: bool = True):
        if int(n_grasps) != n_grasps or n_grasps < 1:
            raise ValueError(f"n_grasps must be an integer >= 1, got {n_grasps!r}")
        t0 = time.perf_counter()
        pool = super().plan(self.budget * int(n_grasps), seed, evaluate_quality=False)
        pool.planner, pool.n_requested = self.name, int(n_grasps)
        if not evaluate_quality:          # generation timing only: no metric to select by
            pool.grasps = pool.grasps[:n_grasps]
            return pool
        te = time.perf_counter()
        scored = []                       # (key, index in pool, kappa, hull)
        for c0 in range(0, len(pool.grasps), self._KAPPA_CHUNK):
            chunk = pool.grasps[c0:c0 + self._KAPPA_CHUNK]
            tk = time.perf_counter()
            kappas, ok = self.unique_contact_kappa([g.contacts for g in chunk])
            pool.time_kappa_s += time.perf_counter() - tk
            for a, (g, kappa, good) in enumerate(zip(chunk, kappas, ok)):
                if not good:
                    pool.n_kappa_failed += 1
                    continue
                hull = ranking_hull(self.quality_grasp(g.contacts, kappa), self.metric)
                scored.append((hull.key(), c0 + a, kappa, hull))
        pool.n_evaluated = len(scored)
        top = sorted(sorted(scored, key=lambda s: s[1]), key=lambda s: s[0], reverse=True)[:n_grasps]
        grasps = []
        for _, i, kappa, hull in sorted(top, key=lambda s: s[1]):   # stored in candidate order
            g = pool.grasps[i]
            q = evaluate(self.quality_grasp(g.contacts, kappa), self.metric, ranking=hull)
            grasps.append(replace(g, kappa=np.asarray(kappa), quality=q))
        pool.grasps = grasps
        if len(grasps) < n_grasps and pool.status is PlanStatus.COMPLETE:
            pool.status = PlanStatus.CANDIDATE_LIMIT
            pool.message = f"{self.name}: only {len(grasps)} of {n_grasps} grasps could be scored"
        pool.time_evaluate_s = time.perf_counter() - te
        pool.time_s = time.perf_counter() - t0
        return pool
