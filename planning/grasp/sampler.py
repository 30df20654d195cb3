"""The grasp sampler shared by the NC and random planners.

A planner is a :class:`GraspSampler` with ONE overridable step,
:meth:`GraspSampler.propose`, which draws a batch of candidate hand poses
(palm pose ``X_OH``, open pre-shape, which fingers close, and any contact
fixed by construction).  Everything else is common and identical for every
planner: the closing simulation, the three-finger-contact test, κ at each
contact (:func:`ncgrasp.planning.metric.curvature.mesh_kappa` along the friction pyramid's
edge directions), and the standard and NC metrics
(:func:`ncgrasp.planning.metric.quality.evaluate`).

Determinism: the candidate stream depends only on the seed (one
``numpy.random.Generator``), and grasps are kept in candidate order, so
stopping at ``n_grasps`` gives the same grasps for the same seed.  A time
budget can stop earlier (status ``TIME_BUDGET``).
"""
from __future__ import annotations

import abc
import time
from dataclasses import asdict, dataclass, field, replace

import numpy as np
import trimesh

from ncgrasp.models.hand_names import open_configuration
from ncgrasp.models.real_hand import HELD_SPIN
from ncgrasp.planning.grasp.hand import HandModel, load_hand_model
from ncgrasp.planning.grasp.batch_closing import close_batch
from ncgrasp.planning.grasp.kinematic_closing import ClosingParams, ObjectGeometry, prepare_object
from ncgrasp.planning.grasp.plan_records import CandidateBatch, PlannedGrasp, PlanResult, PlanStatus
from ncgrasp.planning.grasp.selection import SelectionRecord, best_index, screened_best
from ncgrasp.planning.grasp.support import RestingPlanes, SupportFilter, SupportParams
from ncgrasp.planning.metric import curvature, friction
from ncgrasp.planning.metric.quality import (TORQUE_SCALE_RULE, Contact, Grasp, MetricParams, evaluate,
                              object_torque_scale)

__all__ = ["PlannerParams", "PlanStatus", "CandidateBatch", "PlannedGrasp", "PlanResult",
           "GraspSampler", "contact_directions"]


@dataclass(frozen=True)
class PlannerParams:
    """Parameters common to every planner (never tuned per planner).

    Attributes
    ----------
    batch_size : int — largest number of candidates proposed and closed per batch
        (later batches shrink to what the acceptance rate so far needs)
    time_budget_s : float — stop after this wall time (s)
    max_candidates : int — stop after this many candidates
    kappa_h : float — the metric's step h (m), for κ at the contacts
    closing : ClosingParams
    metric : MetricParams
    object_torque_scale : bool — True (default): the metric's torque scale λ is the
        object's largest centre-of-mass-to-vertex distance
        (:func:`ncgrasp.planning.metric.quality.object_torque_scale`), replacing ``metric.torque_scale``;
        False: ``metric.torque_scale`` as given (1 m by default, the planners before λ was
        object-scaled)
    spin : float — held angle of the hand's two spin joints (rad; the scenario's
        ``hand.spin_angle``): 0 = left and right bend toward middle
    support : SupportParams or None — plan for an object resting on a floor
        (:mod:`ncgrasp.planning.grasp.support`): a candidate is kept only if, on at least one of
        the object's resting planes, the hand clears the floor in the pre-shape (at the grasp
        and the pregrasp), along the closing sweep and at the planned angles, approaching
        from above; batch i is tested against the planes of group ``i mod G`` (the resting
        orientations filled in turn); the same rule for every planner.  None (default): free-space planning,
        the paper's simulation (Table I, Fig. 10); the station's bin databases use it
        (``selection.database_support``)
    """

    batch_size: int = 64
    time_budget_s: float = 120.0
    max_candidates: int = 200_000
    kappa_h: float = curvature.DEFAULT_H
    closing: ClosingParams = field(default_factory=ClosingParams)
    metric: MetricParams = field(default_factory=MetricParams)
    object_torque_scale: bool = True
    spin: float = HELD_SPIN
    support: SupportParams | None = None

    def __post_init__(self):
        if self.support is not None and not isinstance(self.support, SupportParams):
            raise ValueError(f"support must be a SupportParams or None, got {type(self.support).__name__}")
        if not (np.isfinite(self.spin) and abs(self.spin) <= np.pi / 2):
            raise ValueError(f"spin must be within +-pi/2 rad, got {self.spin!r}")
        if int(self.batch_size) != self.batch_size or self.batch_size < 1:
            raise ValueError(f"batch_size must be an integer >= 1, got {self.batch_size!r}")
        if not (np.isfinite(self.time_budget_s) and self.time_budget_s > 0):
            raise ValueError(f"time_budget_s must be > 0, got {self.time_budget_s!r}")
        if int(self.max_candidates) != self.max_candidates or self.max_candidates < 1:
            raise ValueError(f"max_candidates must be an integer >= 1, got {self.max_candidates!r}")
        if not (np.isfinite(self.kappa_h) and self.kappa_h > 0):
            raise ValueError(f"kappa_h must be > 0, got {self.kappa_h!r}")

    def to_dict(self) -> dict:
        return asdict(self)


def contact_directions(normal: np.ndarray, m: int) -> tuple:
    """The contact frame and the m pyramid-edge tangent directions.

    Parameters
    ----------
    normal : (3,) — unit outward normal
    m : int — pyramid edges

    Returns
    -------
    u : (3,) — the tangent (edge 0), :func:`ncgrasp.planning.metric.friction.default_tangent`
    directions : (m, 3) — ``cos a_j u + sin a_j w``
    """
    t, u, w = friction.contact_frame(normal)
    a = friction.edge_angles(m)
    return u, np.cos(a)[:, None] * u + np.sin(a)[:, None] * w


class GraspSampler(abc.ABC):
    """Base of the planners: override :meth:`propose` only.

    Parameters
    ----------
    mesh : trimesh.Trimesh — watertight, metres, object frame O
    hand : HandModel, optional — default: the station's hand SDF
    params : PlannerParams, optional
    com : (3,) optional — centre of mass in O (torque reference); default the mesh's
    """

    #: short planner name stored in databases ("nc", "random")
    name: str = "base"

    def __init__(self, mesh: trimesh.Trimesh, hand: HandModel | None = None,
                 params: PlannerParams | None = None, com: np.ndarray | None = None):
        self.params = params if params is not None else PlannerParams()
        self.obj: ObjectGeometry = prepare_object(mesh, self.params.closing)
        self.mesh = self.obj.mesh
        self.hand = hand if hand is not None else load_hand_model()
        self.com = np.asarray(self.mesh.center_mass if com is None else com, dtype=float)
        #: the resting-plane test of every candidate (None: free-space planning)
        self.support: SupportFilter | None = None
        if self.params.support is not None:
            self.support = SupportFilter(self.hand, RestingPlanes.of(self.mesh, self.com), self.params.support)
        #: the metric parameters every grasp is evaluated with (λ resolved for this object)
        self.metric: MetricParams = self.params.metric
        if self.params.object_torque_scale:
            self.metric = replace(self.params.metric,
                                  torque_scale=object_torque_scale(self.mesh.vertices, self.com))

    def metric_config(self) -> dict:
        """The metric parameters to store in a database header (with the λ rule)."""
        d = asdict(self.metric)
        d["torque_scale_rule"] = TORQUE_SCALE_RULE if self.params.object_torque_scale else "fixed"
        return d

    def open_preshape(self) -> np.ndarray:
        """The hand's open pre-shape (n_q,), from :func:`ncgrasp.models.hand_names.open_configuration`
        (spins at ``params.spin``) for the shipped hand; all joints at 0 for a hand with other joint names."""
        oc = open_configuration(self.params.spin)
        if set(self.hand.joint_names) <= set(oc):
            return np.array([oc[n] for n in self.hand.joint_names], dtype=float)
        return np.zeros(self.hand.n_q)

    def applicable(self) -> str | None:
        """None if the planner can run on this mesh, else the reason it cannot."""
        return None

    @abc.abstractmethod
    def propose(self, rng: np.random.Generator, n: int) -> CandidateBatch:
        """Draw n candidate hand poses (the one step a planner defines)."""

    def planner_config(self) -> dict:
        """Planner-specific parameters to store in a database header."""
        return {}

    # --- common machinery -------------------------------------------------
    def _finger_contacts(self, contacts, fixed) -> tuple | None:
        """One contact per finger (its most distal touching flange), or None."""
        chosen = {}
        for c in contacts:
            if c.finger not in chosen or c.flange > chosen[c.finger].flange:
                chosen[c.finger] = c
        if fixed is not None:
            chosen[fixed.finger] = fixed
        if len(chosen) < len(self.hand.fingers):
            return None
        return tuple(chosen[i] for i in sorted(chosen))

    def contact_kappa(self, grasps) -> tuple:
        """κ at every contact of several grasps, all sections walked at once.

        Parameters
        ----------
        grasps : sequence of g tuples of k HandContact

        Returns
        -------
        kappa : (g, k, m) — κ along the pyramid-edge directions (1/m; NaN where failed)
        ok : (g,) bool — False where a contact has no mesh section (mesh_kappa would raise)
        """
        m = self.metric.edges
        cs = [c for contacts in grasps for c in contacts]
        if not cs:
            return np.zeros((len(grasps), 0, m)), np.ones(len(grasps), dtype=bool)
        dirs = np.array([self._directions(c.n_O)[1] for c in cs])
        kappa, ok = curvature.mesh_kappa_batch(self.mesh, np.array([c.p_OC for c in cs]),
                                               np.array([c.n_O for c in cs]), dirs, h=self.params.kappa_h)
        k = len(cs) // len(grasps)
        return kappa.reshape(len(grasps), k, m), ok.reshape(len(grasps), k).all(axis=1)

    #: contact_directions results per normal (pure function of the normal; bounded cache)
    _DIRECTIONS_MAX = 20_000

    def _directions(self, normal: np.ndarray) -> tuple:
        """:func:`contact_directions` of a normal for this metric's edges, memoized on its exact value."""
        cache = self.__dict__.setdefault("_directions_cache", {})
        key = np.asarray(normal, dtype=float).tobytes()
        hit = cache.get(key)
        if hit is None:
            if len(cache) >= self._DIRECTIONS_MAX:
                cache.clear()
            hit = cache[key] = contact_directions(normal, self.metric.edges)
        return hit

    def unique_contact_kappa(self, grasps) -> tuple:
        """:meth:`contact_kappa` with every distinct contact computed once.

        Best-of-K configurations of one edge point share finger 1's contact; κ of a contact
        depends on nothing else, so each distinct (point, normal) is walked once.

        Returns
        -------
        kappa : list of g (k, m) arrays; ok : (g,) bool
        """
        m = self.metric.edges
        index, uniq, rows = {}, [], []
        for contacts in grasps:
            r = []
            for c in contacts:
                key = (np.asarray(c.p_OC, float).tobytes(), np.asarray(c.n_O, float).tobytes())
                if key not in index:
                    index[key] = len(uniq)
                    uniq.append(c)
                r.append(index[key])
            rows.append(r)
        if not uniq:
            return [np.zeros((0, m)) for _ in grasps], np.ones(len(grasps), dtype=bool)
        kappa, ok = self.contact_kappa([(c,) for c in uniq])
        kappa, ok = kappa[:, 0], ok
        return [kappa[r] for r in rows], np.array([bool(ok[r].all()) for r in rows], dtype=bool)

    def quality_grasp(self, contacts, kappa: np.ndarray) -> Grasp:
        """The metric's :class:`ncgrasp.planning.metric.quality.Grasp` of hand contacts with κ (k, m)."""
        qc = []
        for c, k in zip(contacts, kappa):
            u, _ = self._directions(c.n_O)
            qc.append(Contact(point=c.p_OC, normal=c.n_O, tangent=u, curvature=k))
        return Grasp(tuple(qc), com=self.com)

    def evaluate_contacts(self, contacts, kappa: np.ndarray | None = None, reference: bool = False) -> tuple:
        """κ at each contact and both metrics: -> (kappa (k, m), GraspQuality).

        ``kappa`` (k, m), if given, is κ already computed for these contacts
        (:meth:`contact_kappa`); otherwise it is computed here (raises ValueError
        where a contact has no mesh section).  ``reference``: the metric's reference
        implementation (``evaluate(..., reference=True)``).
        """
        if kappa is None:
            kappa, ok = self.contact_kappa([tuple(contacts)])
            if not ok[0]:
                raise ValueError("mesh_kappa: the section plane does not cut the mesh near a contact")
            kappa = kappa[0]
        quality = evaluate(self.quality_grasp(contacts, kappa), self.metric, reference=reference)
        return np.asarray(kappa), quality

    #: best-of-K only: True scores every configuration with the full reference evaluation
    #: (κ per configuration, both cones, both ε, the metric's reference implementation); the
    #: selected grasps are the same either way, their metrics equal to round-off
    reference_selection: bool = False
    #: one grasp per candidate (random, NC first-admissible) only: True evaluates with the metric's
    #: reference implementation (the v3 databases of tests/test_selection.py were built with it)
    reference_metric: bool = False

    def _score(self, groups: list, evaluate_quality: bool, result: PlanResult) -> list:
        """Score the valid configurations of several groups: -> per group [(key, member, kappa, extra)].

        Fast path: κ of all distinct contacts of all the groups in one call, and per
        configuration the NC cone's L1 hull only (``extra``: the ranking key's
        :class:`ncgrasp.planning.metric.quality.ConeHull`); reference path: κ and the full
        :func:`ncgrasp.planning.metric.quality.evaluate` per configuration (``extra``: its GraspQuality).
        Configurations whose κ fails are dropped (counted in ``n_kappa_failed``).
        """
        if not evaluate_quality:   # generation timing only: no metric, keep the first (draw order)
            m = self.metric.edges
            return [[((0.0, 0.0), mem[0], np.zeros((len(mem[0][2]), m)), None)] for mem in groups]
        out = []
        if self.reference_selection:
            for members in groups:
                scored = []
                for mem in members:
                    try:
                        kappa, q = self.evaluate_contacts(mem[2], reference=True)
                    except ValueError:
                        result.n_kappa_failed += 1
                        continue
                    scored.append(((q.expanded.ferrari_canny_l1, q.expanded.gws_volume), mem, kappa, q))
                out.append(scored)
            return out
        tk = time.perf_counter()
        flat = [mem for members in groups for mem in members]
        kappas, ok = self.unique_contact_kappa([mem[2] for mem in flat])
        result.time_kappa_s += time.perf_counter() - tk
        i = 0
        for members in groups:
            good = [(mem, kappas[i + a]) for a, mem in enumerate(members) if ok[i + a]]
            result.n_kappa_failed += len(members) - len(good)
            i += len(members)
            if not good:
                out.append([])
                continue
            tr = time.perf_counter()
            grasps = [self.quality_grasp(mem[2], kappa) for mem, kappa in good]
            best, keys, hull = screened_best(grasps, self.metric)
            result.time_rank_s += time.perf_counter() - tr
            out.append([(key, mem, kappa, hull if a == best else grasps[a])
                        for a, (key, (mem, kappa)) in enumerate(zip(keys, good))])
        return out

    def _select_groups(self, batch: CandidateBatch, valid: list, base: int, result: PlanResult,
                       n_grasps: int, evaluate_quality: bool) -> None:
        """Best-of-K: keep the best scored configuration of each group, in group order."""
        groups: dict = {}
        for mem in valid:
            groups.setdefault(int(batch.group[mem[0]]), []).append(mem)
        closed = np.ones(len(batch.group), dtype=bool) if batch.no_placement is None else ~np.asarray(batch.no_placement)
        admissible = np.bincount(batch.group[closed], minlength=int(batch.group[-1]) + 1)
        order = sorted(groups)
        i = 0
        while i < len(order) and len(result.grasps) < n_grasps:
            chunk = order[i:i + n_grasps - len(result.grasps)]   # as many groups as grasps still needed
            i += len(chunk)
            for g, scored in zip(chunk, self._score([groups[g] for g in chunk], evaluate_quality, result)):
                if not scored:
                    continue
                result.n_evaluated += len(scored)
                keys = [k for k, _, _, _ in scored]
                j = best_index([k for k in keys if k is not None])
                j = [a for a, k in enumerate(keys) if k is not None][j]
                _, (b, r, contacts), kappa, extra = scored[j]
                quality, record = None, None
                if evaluate_quality:
                    quality = extra if self.reference_selection else evaluate(
                        self.quality_grasp(contacts, kappa), self.metric, ranking=extra)
                    tries = [int(batch.tries[mem[0]]) for _, mem, _, _ in scored]
                    record = SelectionRecord.from_keys(keys, tries, batch.n_tries, int(admissible[g]), j)
                result.grasps.append(PlannedGrasp(X_OH=batch.X_OH[b].copy(), q_open=batch.q_open[b].copy(),
                                                  q=r.q.copy(), contacts=contacts, kappa=np.asarray(kappa),
                                                  quality=quality, candidate=base + g // batch.groups_per_point,
                                                  selection=record))

    def plan(self, n_grasps: int, seed: int, evaluate_quality: bool = True) -> PlanResult:
        """Sample until ``n_grasps`` valid three-finger grasps (or a budget runs out).

        Each batch: :meth:`_batch_size`, :meth:`propose`, :meth:`_close_batch` (closing and
        the three-finger test), :meth:`_keep_valid` (κ and metrics, grasps kept in
        candidate order).

        Parameters
        ----------
        n_grasps : int >= 1
        seed : int — seeds the one Generator of this run
        evaluate_quality : bool — False skips κ and the metrics (timing of
            generation alone; the grasps then carry ``quality=None``)
        """
        if int(n_grasps) != n_grasps or n_grasps < 1:
            raise ValueError(f"n_grasps must be an integer >= 1, got {n_grasps!r}")
        result = PlanResult(planner=self.name, status=PlanStatus.COMPLETE, grasps=[],
                            n_requested=int(n_grasps))
        reason = self.applicable()
        if reason is not None:
            result.status = PlanStatus.NO_CONCAVE_REGION
            result.message = reason
            return result
        rng = np.random.default_rng(seed)
        t0 = time.perf_counter()
        while len(result.grasps) < n_grasps:
            stop = self._budget_exhausted(result, t0)
            if stop is not None:
                result.status = stop
                break
            tg = time.perf_counter()
            tp = time.perf_counter()
            batch = self.propose(rng, self._batch_size(result, n_grasps))
            result.time_propose_s += time.perf_counter() - tp
            base = result.n_candidates
            valid = self._close_batch(batch, result)
            result.time_generate_s += time.perf_counter() - tg
            te = time.perf_counter()
            if batch.group is not None:   # best-of-K: one grasp per group
                self._select_groups(batch, valid, base, result, n_grasps, evaluate_quality)
            else:
                self._keep_valid(valid, batch, base, n_grasps, evaluate_quality, result)
            result.time_evaluate_s += time.perf_counter() - te
        result.time_s = time.perf_counter() - t0
        if result.status is not PlanStatus.COMPLETE and not result.message:
            result.message = (f"{self.name}: found {len(result.grasps)} of {n_grasps} grasps "
                              f"({result.status.value}) after {result.n_candidates} candidates")
        return result

    def _budget_exhausted(self, result: PlanResult, t0: float) -> PlanStatus | None:
        """The status that stops the run (time budget, candidate limit), or None."""
        if time.perf_counter() - t0 > self.params.time_budget_s:
            return PlanStatus.TIME_BUDGET
        if result.n_candidates >= self.params.max_candidates:
            return PlanStatus.CANDIDATE_LIMIT
        return None

    def _batch_size(self, result: PlanResult, n_grasps: int) -> int:
        """Full at first, then about what the acceptance rate so far needs."""
        p = self.params
        if result.n_candidates == 0:
            return p.batch_size
        n_valid = len(result.grasps) + result.n_kappa_failed
        rate = max(n_valid / result.n_candidates, 1.0 / p.batch_size)
        return int(np.clip(np.ceil(1.3 * (n_grasps - len(result.grasps)) / rate), 8, p.batch_size))

    def _close_batch(self, batch: CandidateBatch, result: PlanResult) -> list:
        """:func:`ncgrasp.planning.grasp.batch_closing.close_batch` of this sampler: ->
        [(b, ClosingResult, contacts)] for the candidates with one contact per finger."""
        return close_batch(self, batch, result)

    def _keep_valid(self, valid: list, batch: CandidateBatch, base: int, n_grasps: int,
                    evaluate_quality: bool, result: PlanResult) -> None:
        """κ and both metrics of the valid closings, in candidate order, appended to
        ``result.grasps`` until ``n_grasps`` (κ of as many grasps as are still needed, in
        one batch).  ``base`` is the stream index of the batch's first candidate."""
        i = 0
        while i < len(valid) and len(result.grasps) < n_grasps:
            chunk = valid[i:i + n_grasps - len(result.grasps)]
            i += len(chunk)
            if evaluate_quality:
                tk = time.perf_counter()
                kappas, ok = self.contact_kappa([contacts for _, _, contacts in chunk])
                result.time_kappa_s += time.perf_counter() - tk
            for g, (b, r, contacts) in enumerate(chunk):
                if evaluate_quality:
                    try:
                        if not ok[g]:  # mesh_kappa found no section through a contact
                            raise ValueError("no mesh section")
                        kappa, quality = self.evaluate_contacts(contacts, kappas[g], reference=self.reference_metric)
                    except ValueError:
                        result.n_kappa_failed += 1
                        continue
                else:
                    kappa, quality = np.zeros((len(contacts), self.metric.edges)), None
                result.grasps.append(PlannedGrasp(X_OH=batch.X_OH[b].copy(), q_open=batch.q_open[b].copy(),
                                                  q=r.q.copy(), contacts=contacts, kappa=kappa,
                                                  quality=quality, candidate=base + b))
