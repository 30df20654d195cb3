"""The sensor-guarded closing: balanced squeeze (analytic), the latch at contact, determinism."""
import numpy as np
import pytest
from pydrake.geometry import Box
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlant, CoulombFriction, MultibodyPlantConfig
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from ncgrasp import models
from ncgrasp.models.hand_names import HAND_JOINTS, HELD_MASK, JOINT_FINGER, joint_guard

#: the proximal flexion joints (finger_<f>_middle_joint) in HAND_JOINTS
PROXIMAL = [HAND_JOINTS.index(f"finger_{f}_middle_joint") for f in ("middle", "left", "right")]
from ncgrasp.station.build import add_hand_drive, add_tactile_sensor
from ncgrasp.station.closing.squeeze import PlannedContact, SqueezeStatus, balanced_squeeze
from ncgrasp.station.scenario import ScenarioError, load_scenario


def _contact(finger, p, n, J):
    return PlannedContact(finger, 0, np.asarray(p, float), np.asarray(n, float) / np.linalg.norm(n),
                          np.asarray(J, float))


def test_antipodal_pinch_is_balanced_within_the_budget():
    """Two opposing point contacts, joint torque = lever 0.1 m x normal force: the optimum
    pushes both with tau_max / 0.1 N, equal and opposite, no tangential force."""
    J = np.array([[0.1], [0.0], [0.0]])     # dp/dq along +x for finger 0 ...
    c0 = _contact(0, [-0.02, 0, 0], [-1, 0, 0], J)        # object surface normal -x: finger pushes +x
    c1 = _contact(1, [0.02, 0, 0], [1, 0, 0], -J)         # finger 1 pushes -x as its joint closes
    sq = balanced_squeeze([c0, c1], (1, 1), mu=0.5, tau_max=0.2)
    assert sq.status is SqueezeStatus.BALANCED
    np.testing.assert_allclose(sq.forces_H.sum(axis=0), 0.0, atol=1e-9)
    np.testing.assert_allclose(sq.forces_H, [[2.0, 0, 0], [-2.0, 0, 0]], atol=1e-6)
    np.testing.assert_allclose(sq.tau, [0.2, 0.2], atol=1e-9)
    assert sq.min_normal == pytest.approx(2.0, rel=1e-6)
    assert sq.friction_used < 0.1      # a pure pinch needs (almost) no friction


def test_three_fingers_balance_torques_not_forces():
    """Finger 0 opposes fingers 1 and 2 (a planar T): finger 0 must push twice as hard, so
    equal torques would not balance; the squeeze gives finger 0 the full budget."""
    J = np.array([[0.1], [0.0], [0.0]])
    c0 = _contact(0, [-0.02, 0.0, 0], [-1, 0, 0], J)
    c1 = _contact(1, [0.02, 0.02, 0], [1, 0, 0], -J)
    c2 = _contact(2, [0.02, -0.02, 0], [1, 0, 0], -J)
    sq = balanced_squeeze([c0, c1, c2], (1, 1, 1), mu=0.5, tau_max=0.2)
    assert sq.status is SqueezeStatus.BALANCED
    np.testing.assert_allclose(sq.forces_H.sum(axis=0), 0.0, atol=1e-9)
    torque = sum(np.cross(c.p_HC, f) for c, f in zip([c0, c1, c2], sq.forces_H))
    np.testing.assert_allclose(torque, 0.0, atol=1e-9)
    np.testing.assert_allclose(sq.tau, [0.2, 0.1, 0.1], atol=1e-6)
    assert np.all(np.abs(sq.tau) <= 0.2 + 1e-9)


def test_one_sided_contacts_are_unbalanced():
    J = np.array([[0.1], [0.0], [0.0]])
    cs = [_contact(i, [-0.02, 0.01 * i, 0], [-1, 0, 0], J) for i in range(3)]
    sq = balanced_squeeze(cs, (1, 1, 1), mu=0.5, tau_max=0.2)
    assert sq.status is SqueezeStatus.UNBALANCED
    assert np.all(np.abs(sq.tau) <= 0.2 + 1e-9)


def test_closing_mode_is_validated():
    with pytest.raises(ScenarioError, match="hand.closing"):
        load_scenario(None, ["hand.closing=fast"])
    with pytest.raises(ScenarioError, match="creep_speed"):
        load_scenario(None, ["hand.guarded.creep_speed=5.0"])


def _close_on_block(scenario, t_end=3.0):
    """The hand (palm down, welded) closes guarded on a welded block between its fingers.

    Returns (times, q (T, 8), tactile normal (T, 9), status at the end)."""
    builder = DiagramBuilder()
    plant, sg = AddMultibodyPlant(MultibodyPlantConfig(time_step=scenario.plant.time_step,
                                                       discrete_contact_approximation="lagged"), builder)
    parser = Parser(plant)
    models.register_package(parser)
    (hand,) = parser.AddModels(str(models.hand_sdf_path()))
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("palm", hand),
                     RigidTransform(RollPitchYaw(np.pi, 0, 0), [0, 0, 0.3]))
    # the block between the pads (73 mm apart), 140 to 220 mm out along the approach axis, wide
    # enough across the pair (their links' inner edges are 50 mm apart) to meet their pads
    plant.RegisterCollisionGeometry(plant.world_body(), RigidTransform([0, 0, 0.3 - 0.18]),
                                    Box(0.06, 0.12, 0.08), "block", CoulombFriction(0.5, 0.5))
    plant.Finalize()
    driver, hand_u = add_hand_drive(builder, plant, hand, scenario)
    tactile = add_tactile_sensor(builder, plant, sg, hand, driver)
    builder.Connect(hand_u, plant.get_actuation_input_port())
    diagram = builder.Build()
    ctx = diagram.CreateDefaultContext()
    dc = driver.GetMyContextFromRoot(ctx)
    goal = np.zeros(8)
    goal[PROXIMAL] = 0.3           # the planned angles; the block is met before them
    driver.GetInputPort("hand_desired_state").FixValue(dc, np.concatenate([goal, np.zeros(8)]))
    driver.GetInputPort("torque_limit").FixValue(dc, np.full(8, 0.25))
    squeeze = np.zeros(8)
    squeeze[PROXIMAL] = [0.1, 0.05, 0.05]    # finger 1 opposes fingers 2 and 3
    driver.GetInputPort("closing_command").FixValue(dc, np.concatenate([[1.0], squeeze]))
    pc = plant.GetMyContextFromRoot(ctx)
    joints = [plant.GetJointByName(n, hand) for n in HAND_JOINTS]
    for k in PROXIMAL:
        joints[k].set_angle(pc, -0.15)  # pre-shape: proximal flexion joints opened 0.15 rad
    sim = Simulator(diagram, ctx)
    sim.Initialize()
    tc = tactile.GetMyContextFromRoot(ctx)
    ts, qs, ns = [], [], []
    while ctx.get_time() < t_end - 1e-9:
        sim.AdvanceTo(ctx.get_time() + scenario.plant.time_step)
        ts.append(ctx.get_time())
        qs.append([j.get_angle(pc) for j in joints])
        ns.append(tactile.GetOutputPort("tactile_normal").Eval(tc).copy())
    return np.array(ts), np.array(qs), np.array(ns), driver.GetOutputPort("closing_status").Eval(dc).copy()


@pytest.fixture(scope="module")
def block_run():
    return _close_on_block(load_scenario(None, ["hand.closing=guarded"]))


def test_guarded_closing_stops_each_joint_at_contact(block_run):
    """No joint moves more than 0.02 rad after its flange (or a more distal one of its finger)
    first reports contact; every finger touches the block and the closing reports done."""
    ts, qs, ns, status = block_run
    thr = load_scenario().hand.guarded.contact_threshold
    guard = joint_guard()
    touched_fingers = set()
    # the squeeze starts once every finger touches; from then on the latched joints yield to the
    # test's (unbalanced: proximal-only) squeeze by design (hand.guarded.squeeze_hold_kp)
    finger_hit = [np.flatnonzero((ns[:, [l for l in range(9) if l // 3 == i]] > thr).any(axis=1)) for i in range(3)]
    squeeze = max(h[0] for h in finger_hit if len(h)) + 1
    for j in np.flatnonzero(~HELD_MASK):
        hit = np.flatnonzero((ns[:, guard[j]] > thr).any(axis=1))
        if len(hit) == 0:
            continue
        touched_fingers.add(JOINT_FINGER[j])
        moved = np.max(np.abs(qs[hit[0]:max(squeeze, hit[0] + 1), j] - qs[hit[0], j]))
        assert moved <= 0.02, f"{HAND_JOINTS[j]} moved {moved:.4f} rad after contact"
        assert np.max(np.abs(qs[hit[0]:, j] - qs[hit[0], j])) <= 0.05   # and yields little under the squeeze
    assert touched_fingers == {0, 1, 2}
    assert np.max(np.abs(qs[:, HELD_MASK])) <= 0.02    # the spins are held at 0 throughout
    assert status[1] == 1.0 and status[2] < 3.0        # done, before the 3 s timeout
    # the joints did close before contact (the test would notice a hand that never moves)
    assert np.max(qs[-1, PROXIMAL] - qs[0, PROXIMAL]) > 0.1


def test_guarded_closing_squeezes_the_block(block_run):
    ts, qs, ns, status = block_run
    assert ns[-1].sum() > 0.5
    # the fingers are not slamming: the flange forces never exceed 10x the final squeeze
    assert ns.max() < 10 * ns[-1].max()


def test_guarded_closing_is_deterministic(block_run):
    again = _close_on_block(load_scenario(None, ["hand.closing=guarded"]))
    np.testing.assert_array_equal(block_run[1], again[1])
    np.testing.assert_array_equal(block_run[2], again[2])


@pytest.mark.slow
def test_pd_trial_closes_for_close_time():
    """The PD closing (no longer the default) still runs a trial: no squeeze, the lift
    starts ``hand.close_time`` after the closing started. (The upright cylinder: on the
    manufacturer's hand no top grasp of the 50 mm box clears the bin at seed 0.)"""
    from ncgrasp.station.trial import run_trial

    sc = load_scenario(None, ["object_name=cylinder", "planner=random", "object.drop_orientation=upright",
                              "selection.max_approach_z=-0.5", "hand.closing=pd",
                              "selection.database_support=none"])   # as tests/test_trial.py's BOX_TOP
    d = run_trial(sc, 0).to_dict()
    assert d["outcome"] != "error", d["diagnostics"]
    assert d["closing"] is None
    assert d["phases"]["closed"] - d["phases"]["close"] == pytest.approx(sc.hand.close_time, abs=1e-9)


# A station trial under the guarded closing: tests/test_perception.py's
# test_guarded_trial_lifts_when_the_closing_is_done (it shares that file's top-grasp trial).
