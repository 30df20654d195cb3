"""The hand-alone workcell probe and its use as a pre-filter of grasp IK."""
from pathlib import Path

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw

from ncgrasp.models.hand_names import HAND_JOINTS
from ncgrasp.station.hand_probe import HandProbe

DB_DIR = Path(__file__).resolve().parent / "golden" / "regression_dbs"
#: the bin's inner floor centre in W (models/workcell/workcell.dmd.yaml); the palm
#: frame's origin is the centre of the mount flange's back face, the hand extends along +z
BIN_FLOOR = np.array([0.75, 0.0, 0.40])


@pytest.fixture(scope="module")
def probe():
    return HandProbe(HAND_JOINTS)


@pytest.mark.parametrize("depth", [0.004, 0.01, 0.02])
def test_palm_sunk_into_the_bin_floor_by_a_known_depth(probe, depth):
    # palm facing up, its back face `depth` below the floor's top: penetration = depth
    d = probe.deepest_penetration(RigidTransform(BIN_FLOOR - [0, 0, depth]), np.zeros(len(HAND_JOINTS)))
    assert d == pytest.approx(-depth, abs=1e-9)


def test_hand_in_free_space_and_fingers_on_the_floor_are_not_blocked(probe):
    q = np.zeros(len(HAND_JOINTS))
    assert probe.deepest_penetration(RigidTransform(BIN_FLOOR + [0, 0, 0.5]), q) == 0.0
    # palm looking down, straight fingers (tips 0.233 m from the palm frame along the approach): tips
    # 1.7 cm above the floor, then sunk 1.3 cm into the (2 cm) floor plate -- fingers vs the floor
    # plate are filtered (as in the station's planning context) -- then 5.3 cm down, through the
    # plate into the bin's stand below it, which counts
    def palm_down(height):
        return RigidTransform(RollPitchYaw(np.pi, 0, 0), BIN_FLOOR + [0, 0, height])

    assert probe.deepest_penetration(palm_down(0.25), q) == 0.0
    assert probe.deepest_penetration(palm_down(0.22), q) == 0.0
    assert probe.deepest_penetration(palm_down(0.18), q) < -0.01


#: the duck's random-planner Table II trial whose pick the probe shortens (3 grasp-IK solves it
#: skips on the pinned database; trial 0 has none since the random planner's reach rule)
PROBED_TRIAL = 3


def _planned_pick(probe: str):
    """One duck/random trial run up to its pick plan, with the hand probe on or off
    (:func:`ncgrasp.station.ik_diagnosis.plan_trial`): (the planner's PickPlan or None, its
    rejection counts). Everything after the plan is the same simulation of
    the same plan."""
    from ncgrasp.experiments.campaign.specs import trial_seed
    from ncgrasp.station.ik_diagnosis import plan_trial
    from ncgrasp.station.scenario import load_scenario
    from ncgrasp.station.trial.rig import get_rig

    # retrieval's check refuses what the probe would (issue 23); a lax tolerance lets
    # grasps through to the IK so that the probe has work to do
    scenario = load_scenario(None, ["object_name=duck", "planner=random", f"ik.hand_probe={probe}",
                                    "retrieval.max_overlap=0.02", f"grasp_db={DB_DIR / 'duck-random.json'}"])
    _, captured = plan_trial(scenario, trial_seed(0, "duck", PROBED_TRIAL), get_rig(scenario))
    return captured["plan"], captured["rejections"]


def _plan_summary(plan) -> dict:
    """A PickPlan's decisions: the grasp, the configurations and the trajectories' samples."""
    if plan is None:
        return {}
    out = {"grasp_id": plan.candidate.grasp_id, "tried": plan.tried}
    for name in ("q_pregrasp", "q_grasp", "q_lift", "q_drop", "base_q_start", "base_q_drop"):
        value = getattr(plan, name)
        out[name] = None if value is None else np.asarray(value).tolist()
    for name in ("to_pregrasp", "approach", "lift", "base_turn", "transport"):
        traj = getattr(plan, name)
        out[name] = [traj.times.tolist(), traj.q.tolist(), traj.v.tolist(), traj.a.tolist()]
    return out


def test_the_probe_changes_no_decision_of_a_trial():
    """The same trial planned with and without the pre-filter: the same pick plan (grasp,
    configurations, trajectories) and the same number of rejections, but for the label of a
    rejection (the skipped IK solves would have been rejected; the random stream is kept). The
    execution of equal plans is the same simulation (tests/test_trial.py checks its determinism)."""
    (plan0, rej0), (plan1, rej1) = _planned_pick("false"), _planned_pick("true")
    assert rej0.get("grasp_ik_ee_collision", 0) > 0, "the seed must exercise the probe"
    assert plan0 is not None, "the seed must plan a pick"
    assert _plan_summary(plan0) == _plan_summary(plan1)
    assert sum(rej0.values()) == sum(rej1.values())
    # a skipped solve counts as ee_collision even where the full IK would have stopped earlier
    # with no_solution (with the real hand: 1 of 60 candidates at this seed)
    moved = {k: rej1.get(k, 0) - rej0.get(k, 0) for k in set(rej0) | set(rej1)}
    assert all(v >= 0 for k, v in moved.items() if k == "grasp_ik_ee_collision")
