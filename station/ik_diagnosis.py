"""Why do a trial's grasp candidates have no IK solution? (diagnostic, read-only)

Runs one trial up to the planning step (drop, settle, perceive, retrieval: the
executability check of every grasp and the ranking of the executable ones), records
retrieval's verdicts (how many grasps each stage refused, :mod:`ncgrasp.station.retrieval.search`)
and the planner's own search over the ranked candidates (its rejections, IK solves and
budget), then, for every ranked candidate (the first ``max_candidates``), in the planner's
own IK context:

* ``ik``: the station's grasp IK status (``PickPlanner``'s ``ArmIk``, same
  seeds and tolerances as a trial);
* ``hand@open``, ``hand@contact``: whether the HAND ALONE, with the palm at
  the grasp pose, penetrates the bin / tray / floor (fingers against the bin
  floor plate are tolerated by the planner and not counted) -- with the
  approach pre-shape (``hand.preshape_open``) and with the grasp's own contact
  angles ``q_hand``. The hand's pose does not depend on the arm, so a
  penetration here means no arm configuration can reach the grasp: the grasp
  itself is infeasible for an object resting in the bin;
* ``unconstrained IK``: the deepest robot-vs-environment penetration of the
  IK solution found WITHOUT the distance constraint (which pair blocks it).

Nothing depends on which planner produced the database. The command line is
``ncgrasp diagnose-ik`` (:mod:`ncgrasp.experiments.tools.diagnose_ik`).
"""
from __future__ import annotations

import copy
from typing import Optional, Sequence

import numpy as np

from ncgrasp.station.scenario import load_scenario
from ncgrasp.station.pick_candidates import preshape
from ncgrasp.station.trial import run_trial
from ncgrasp.station.trial.rig import get_rig


def _hand_block(planner, q_active: np.ndarray, q_hand: np.ndarray, X_WO) -> Optional[tuple[float, str, str]]:
    """Deepest hand-vs-static penetration (m, hand geometry, static geometry) or None."""
    ee, static = planner.ik.ee_geometries, planner.ik.static_geometries
    planner.set_state(q_active, q_hand, X_WO)
    plant = planner.plant
    query = plant.get_geometry_query_input_port().Eval(planner.context)
    insp = query.inspector()
    worst = None
    for p in query.ComputeSignedDistancePairwiseClosestPoints(0.0):
        a, b = p.id_A, p.id_B
        if a in ee and b in static:
            h, s = a, b
        elif b in ee and a in static:
            h, s = b, a
        else:
            continue
        if p.distance < 0.0 and (worst is None or p.distance < worst[0]):
            worst = (p.distance, insp.GetName(h).split("::")[-1], insp.GetName(s).split("::")[-1])
    return worst


def diagnose(overrides: Sequence[str], seed: int, max_candidates: int | None = None) -> list[dict]:
    """Per-candidate diagnosis for one trial seed (see the module docstring)."""
    return diagnose_trial(overrides, seed, max_candidates)["rows"]


def diagnose_trial(overrides: Sequence[str], seed: int, max_candidates: int | None = None) -> dict:
    """One trial seed's diagnosis: ``{"retrieval": the trial's retrieval record (stage verdicts
    and the planner's search), "rejections": the planner's rejection counts, "rows": one per
    ranked candidate (the first ``max_candidates``; None = all)}``."""
    scenario = load_scenario(None, list(overrides))
    rig = get_rig(scenario)
    result, captured = plan_trial(scenario, seed, rig)
    cands = captured["candidates"][:max_candidates] if max_candidates is not None else captured["candidates"]
    rows = [_diagnose_candidate(rig.planner, scenario, captured, rank, cand, seed) for rank, cand in enumerate(cands)]
    return {"retrieval": {**(result.retrieval or {}), **captured["search"]}, "rejections": captured["rejections"],
            "rows": rows}


def plan_trial(scenario, seed: int, rig) -> tuple:
    """Run one trial of ``rig`` up to its pick plan and stop it there (the planner hands the trial
    no plan). -> (the trial's result, ``captured``: the planner's inputs ``q_start``, ``X_WO``,
    ``candidates`` and ``rng`` (the IK stream before the search), and what it decided: ``plan``
    (a PickPlan or None), ``rejections``, ``search``). Raises RuntimeError when the trial ended
    before planning."""
    planner = rig.planner
    captured = {}
    real_plan = planner.plan

    def capture(q_start, X_WO, candidates, X_WT, p_OCm, rng):
        # the real search on a copy of the stream (its verdicts), then stop the trial
        plan, rejections = real_plan(q_start, X_WO, candidates, X_WT, p_OCm, copy.deepcopy(rng))
        captured.update(q_start=np.asarray(q_start).copy(), X_WO=X_WO, candidates=list(candidates), rng=rng,
                        plan=plan, rejections=dict(rejections), search=dict(planner.last_search))
        return None, rejections

    planner.plan = capture  # this instance only; restored below
    try:
        result = run_trial(scenario, seed, rig=rig)
    finally:
        del planner.plan
    if "candidates" not in captured:
        raise RuntimeError(f"trial {seed} ended before planning: {result.outcome.value} ({result.diagnostics})")
    return result, captured


def _diagnose_candidate(planner, scenario, captured: dict, rank: int, cand, seed: int) -> dict:
    """The IK status, the hand alone at the grasp pose, and the unconstrained IK of one candidate."""
    q_start, X_WO = captured["q_start"], captured["X_WO"]
    q_open = preshape(cand.q_hand, scenario.hand.preshape_open, planner.hand_lower, planner.hand_upper)
    planner.set_state(q_start, q_open, X_WO)
    res = planner.ik.solve(planner.context, cand.X_WH, q_start, captured["rng"])
    planner.set_state(q_start, q_open, X_WO)
    free = planner.ik.solve(planner.context, cand.X_WH, q_start, np.random.default_rng(seed), collision=False)
    row = {"rank": rank, "grasp_id": cand.grasp_id,
           "approach_z": float(cand.X_WH.rotation().matrix()[2, 2]), "ik": res.status.value}
    for key, q_hand in (("hand@open", q_open), ("hand@contact", np.clip(cand.q_hand, planner.hand_lower,
                                                                         planner.hand_upper))):
        if not free.ok:
            row[key] = "unreached"
            continue
        block = _hand_block(planner, free.q_active, q_hand, X_WO)
        row[key] = "free" if block is None else f"{-1000 * block[0]:.0f}mm {block[1]}/{block[2]}"
    row["arm_at_unconstrained"] = "unreached"
    if free.ok:  # nearest pair of the IK solution found without the distance constraint
        planner.set_state(free.q_active, q_open, X_WO)
        d = planner.clearance()
        a, b = (n.split("::")[-1] for n in planner.last_collision)
        row["arm_at_unconstrained"] = "clear" if d >= 0.0 else f"{-1000 * d:.0f}mm {a}/{b}"
    return row


def kind(r: dict) -> str:
    """The row's class: solved, hand_blocked_at_contact, hand_blocked_preshape_only,
    hand_free_arm_fails or unreached."""
    if r["ik"] == "solved":
        return "solved"
    if r["hand@contact"] not in ("free", "unreached"):
        return "hand_blocked_at_contact"
    if r["hand@open"] not in ("free", "unreached"):
        return "hand_blocked_preshape_only"
    return "hand_free_arm_fails" if r["hand@contact"] == "free" else "unreached"
