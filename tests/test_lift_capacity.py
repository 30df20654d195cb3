"""ncgrasp.station.closing.lift_capacity: the heaviest object a grasp's contacts carry within a torque budget.

Analytic cases on synthetic contacts: a two-finger pinch across a box (capacity 2 mu N_max,
N_max = tau_max / lever, because the joint sees only the normal push), contacts on the top
face only (no upward force at any torque: 0), and the programme's scaling with the budget.
One case on a planned grasp of the shipped databases checks the trial's frame handling.
"""
from __future__ import annotations

import numpy as np
import pytest

from ncgrasp.station.closing.lift_capacity import lift_capacity
from ncgrasp.station.closing.squeeze import PlannedContact

LEVER = 0.08   # m, the finger joint's lever arm on the normal push


def _pinch(half_width=0.03, height=0.0):
    """Two one-joint fingers pushing on the faces x = +-half_width of a box centred at 0:
    each joint's torque is LEVER x the inward push (J^T f = -+LEVER f_x), friction along y, z
    costs no torque (the finger's structure takes it)."""
    right = PlannedContact(0, 0, np.array([half_width, 0.0, height]), np.array([1.0, 0.0, 0.0]),
                           np.array([[-LEVER], [0.0], [0.0]]))
    left = PlannedContact(1, 0, np.array([-half_width, 0.0, height]), np.array([-1.0, 0.0, 0.0]),
                          np.array([[LEVER], [0.0], [0.0]]))
    return [right, left]


@pytest.mark.parametrize("mu", [0.3, 0.5, 1.0])
@pytest.mark.parametrize("tau_max", [0.1, 0.2, 0.6])
def test_pinch_carries_twice_mu_times_the_largest_normal_force(mu, tau_max):
    cap = lift_capacity(_pinch(), (1, 1), np.zeros(3), np.array([0.0, 0.0, 1.0]), mu, tau_max)
    assert cap == pytest.approx(2.0 * mu * tau_max / LEVER, rel=1e-7)


def test_the_direction_of_gravity_is_normalised_and_the_pyramid_bounds_friction_between_edges():
    """Across the pinch axis, friction must point along up_H exactly (the torque balance makes
    the two tangential forces equal), so the capacity is 2 mu N_max times the octagon's radius
    in that direction: 1 along an edge, cos(pi/8) / cos(pi/8 - phi) at phi from the nearest edge.
    Both contacts' pyramids have edges at multiples of 45 degrees in the (y, z) plane."""
    full = 2.0 * 0.5 * 0.2 / LEVER
    along_edge = lift_capacity(_pinch(), (1, 1), np.zeros(3), 5.0 * np.array([0.0, 1.0, 1.0]) / np.sqrt(2.0), 0.5, 0.2)
    assert along_edge == pytest.approx(full, rel=1e-7)
    phi = np.arctan2(4.0, 3.0) - np.pi / 4.0          # (0, 3, 4): 8.13 degrees past the 45-degree edge
    between = lift_capacity(_pinch(), (1, 1), np.zeros(3), np.array([0.0, 3.0, 4.0]), 0.5, 0.2)
    assert between == pytest.approx(full * np.cos(np.pi / 8.0) / np.cos(np.pi / 8.0 - phi), rel=1e-7)


def test_contacts_on_the_top_face_only_carry_nothing():
    """Both fingers press down on the top face (outward normal +z): friction is horizontal, so
    no upward force exists at any torque."""
    J = np.array([[0.0], [0.0], [LEVER]])
    top = [PlannedContact(0, 0, np.array([0.02, 0.0, 0.03]), np.array([0.0, 0.0, 1.0]), J),
           PlannedContact(1, 0, np.array([-0.02, 0.0, 0.03]), np.array([0.0, 0.0, 1.0]), J)]
    assert lift_capacity(top, (1, 1), np.zeros(3), np.array([0.0, 0.0, 1.0]), 0.8, 5.0) == 0.0


def test_an_off_centre_weight_needs_the_torque_balance_too():
    """The same pinch with the centre of mass off the contact line: the weight then makes a
    torque the two contacts must balance, so the capacity can only fall, and it is still
    linear in the budget."""
    centred = lift_capacity(_pinch(), (1, 1), np.zeros(3), np.array([0.0, 0.0, 1.0]), 0.5, 0.2)
    off = lift_capacity(_pinch(), (1, 1), np.array([0.0, 0.02, 0.0]), np.array([0.0, 0.0, 1.0]), 0.5, 0.2)
    off2 = lift_capacity(_pinch(), (1, 1), np.array([0.0, 0.02, 0.0]), np.array([0.0, 0.0, 1.0]), 0.5, 0.4)
    assert off < centred
    assert off2 == pytest.approx(2.0 * off, rel=1e-6)


def test_no_contacts_or_no_budget_is_zero_and_bad_arguments_raise():
    assert lift_capacity([], (1, 1), np.zeros(3), np.array([0, 0, 1.0]), 0.5, 0.2) == 0.0
    assert lift_capacity(_pinch(), (1, 1), np.zeros(3), np.array([0, 0, 1.0]), 0.5, 0.0) == 0.0
    with pytest.raises(ValueError):
        lift_capacity(_pinch(), (1, 1), np.zeros(3), np.array([0, 0, 1.0]), 0.0, 0.2)
    with pytest.raises(ValueError):
        lift_capacity(_pinch(), (1, 1), np.zeros(3), np.zeros(3), 0.5, 0.2)


def test_planned_capacity_is_the_hand_frame_programme_of_the_grasp():
    """planned_lift_capacity on a real planned grasp equals lift_capacity on its contacts in H
    with the centre of mass and gravity mapped by hand, and turning the object upside down
    (gravity along +z of O instead of -z) changes it."""
    pytest.importorskip("pydrake", reason="the hand's Jacobians need Drake")
    from pathlib import Path

    from ncgrasp import models
    from ncgrasp.planning.grasp.database import GraspDatabase
    from ncgrasp.station.closing.command import _FINGER_JOINTS, planned_contacts, planned_lift_capacity
    from ncgrasp.station.scenario import load_scenario

    scenario = load_scenario(None, ["object_name=duck"])
    db = GraspDatabase.load(Path(__file__).parent / "golden" / "regression_dbs" / "duck-nc.json")
    g = next(g for g in db.grasps if g.standard.force_closure)
    com = np.asarray(models.objects.info("duck").com)
    X_OH = np.asarray(g.X_OH)
    R_HO = X_OH[:3, :3].T
    up_O = np.array([0.0, 0.0, 1.0])
    expected = lift_capacity(planned_contacts(X_OH, g.q_hand, g.contacts), _FINGER_JOINTS,
                             R_HO @ (com - X_OH[:3, 3]), R_HO @ up_O,
                             min(scenario.hand.guarded.squeeze_friction, scenario.object.friction.low),
                             scenario.hand.guarded.squeeze_torque)
    got = planned_lift_capacity(X_OH, g.q_hand, g.contacts, com, up_O, scenario)
    assert got == pytest.approx(expected, rel=1e-12)
    assert got != pytest.approx(planned_lift_capacity(X_OH, g.q_hand, g.contacts, com, -up_O, scenario), rel=1e-3)


def test_no_capacity_is_a_positive_zero():
    """The solver may return -0.0 for lam; the record then reads 0.0, not -0.0."""
    J = np.array([[0.0], [0.0], [LEVER]])
    top = [PlannedContact(0, 0, np.array([0.02, 0.0, 0.03]), np.array([0.0, 0.0, 1.0]), J),
           PlannedContact(1, 0, np.array([-0.02, 0.0, 0.03]), np.array([0.0, 0.0, 1.0]), J)]
    cap = lift_capacity(top, (1, 1), np.zeros(3), np.array([0.0, 0.0, 1.0]), 0.8, 5.0)
    assert cap == 0.0 and np.copysign(1.0, cap) == 1.0


def test_standard_gravity_is_the_station_plants():
    """The weight coverage and the report divide by uses the station plant's own gravity."""
    from ncgrasp.station.build import plant_config
    from ncgrasp.station.closing.lift_capacity import STANDARD_GRAVITY
    from ncgrasp.station.scenario import load_scenario
    from pydrake.multibody.plant import AddMultibodyPlant
    from pydrake.systems.framework import DiagramBuilder

    plant, _ = AddMultibodyPlant(plant_config(load_scenario(None, [])), DiagramBuilder())
    assert np.linalg.norm(plant.gravity_field().gravity_vector()) == pytest.approx(STANDARD_GRAVITY, abs=1e-12)


def test_the_closing_command_records_the_same_capacity_and_squeeze():
    """closing_command(..., lift=(com, up)) computes the planned contacts once for both the
    squeeze and the capacity: the same values as planned_squeeze and planned_lift_capacity; the
    PD closing and a guarded closing without ``lift`` record no capacity."""
    pytest.importorskip("pydrake", reason="the hand's Jacobians need Drake")
    from pathlib import Path

    from ncgrasp import models
    from ncgrasp.planning.grasp.database import GraspDatabase
    from ncgrasp.station.closing.command import closing_command, planned_lift_capacity, planned_squeeze
    from ncgrasp.station.scenario import load_scenario

    scenario = load_scenario(None, ["object_name=duck", "hand.closing=guarded"])
    db = GraspDatabase.load(Path(__file__).parent / "golden" / "regression_dbs" / "duck-nc.json")
    g = next(g for g in db.grasps if g.standard.force_closure)
    com, up_O, X_OH = np.asarray(models.objects.info("duck").com), np.array([0.0, 0.3, 0.9]), np.asarray(g.X_OH)
    lo, hi = np.full(len(g.q_hand), -np.pi), np.full(len(g.q_hand), np.pi)
    cmd = closing_command(g.q_hand, 1.0, scenario, lo, hi, 0.25, X_OH=X_OH, contacts=g.contacts, lift=(com, up_O))
    assert cmd.lift_capacity_N == planned_lift_capacity(X_OH, g.q_hand, g.contacts, com, up_O, scenario)
    np.testing.assert_array_equal(cmd.squeeze.tau, planned_squeeze(X_OH, g.q_hand, g.contacts, scenario).tau)
    assert cmd.to_dict()["lift_capacity_N"] == cmd.lift_capacity_N
    bare = closing_command(g.q_hand, 1.0, scenario, lo, hi, 0.25, X_OH=X_OH, contacts=g.contacts)
    assert bare.lift_capacity_N is None and "lift_capacity_N" not in bare.to_dict()
    pd = closing_command(g.q_hand, 1.0, load_scenario(None, ["object_name=duck", "hand.closing=pd"]), lo, hi, 0.25)
    assert pd.lift_capacity_N is None and pd.to_dict() is None
