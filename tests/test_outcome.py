"""Outcome classification on synthetic object-in-hand trajectories, at each threshold."""
import math

import numpy as np
import pytest

from ncgrasp.station.trial.classify import DeliveryRegion, Outcome, classify, rotation_angle, slip_summary

SLIP_D, SLIP_A, LOSS = 0.01, 10.0, 0.05
EPS = 1e-4


def _rot_z(angle):
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def _trace(final_offset=0.0, final_angle_deg=0.0, n=50):
    """Object starts at p_HO = (0, 0, 0.1) and moves linearly by final_offset along x."""
    t = np.linspace(1.0, 3.0, n)
    f = np.linspace(0, 1, n)
    p = np.column_stack([0.02 + final_offset * f, np.zeros(n), 0.1 * np.ones(n)])
    R = np.stack([_rot_z(math.radians(final_angle_deg) * fi) @ _rot_z(0.3) for fi in f])
    return t, p, R


REGION = DeliveryRegion(X_WT=np.eye(4), half_x=0.2, half_y=0.15, max_height=0.15)
IN_TRAY = np.array([0.0, 0.0, 0.03])


def _classify(slip, p_final=IN_TRAY, planned=True, diverged=False):
    return classify(planned=planned, diverged=diverged, slip=slip, p_WO_final=p_final,
                    delivery=REGION, slip_distance=SLIP_D, slip_angle_deg=SLIP_A)


def test_outcome_values_are_strings():
    assert Outcome("success") is Outcome.SUCCESS
    assert [o.value for o in Outcome] == ["success", "success_sliding", "fail_sliding",
                                         "fail_motion_planning", "fail_perception", "error"]
    assert f"{Outcome.FAIL_SLIDING}" == "fail_sliding"


def test_rotation_angle_analytic():
    for a in (0.0, 0.1, 1.0, math.pi - 1e-6):
        assert rotation_angle(_rot_z(a)) == pytest.approx(a, abs=1e-6)


@pytest.mark.parametrize("offset, expected", [
    (SLIP_D - EPS, Outcome.SUCCESS), (SLIP_D + EPS, Outcome.SUCCESS_SLIDING)])
def test_slip_distance_threshold(offset, expected):
    slip = slip_summary(*_trace(final_offset=offset), loss_distance=LOSS)
    assert slip.max_distance == pytest.approx(offset)
    assert _classify(slip) is expected


@pytest.mark.parametrize("angle, expected", [
    (SLIP_A - 0.01, Outcome.SUCCESS), (SLIP_A + 0.01, Outcome.SUCCESS_SLIDING)])
def test_slip_angle_threshold(angle, expected):
    slip = slip_summary(*_trace(final_angle_deg=angle), loss_distance=LOSS)
    assert slip.max_angle_deg == pytest.approx(angle, abs=1e-6)
    assert _classify(slip) is expected


def test_loss_distance_sets_time_of_loss():
    t, p, R = _trace(final_offset=2 * LOSS)
    slip = slip_summary(t, p, R, loss_distance=LOSS)
    d = np.linalg.norm(p - p[0], axis=1)
    assert slip.time_of_loss == pytest.approx(t[np.argmax(d >= LOSS)])
    just_below = slip_summary(*_trace(final_offset=LOSS - EPS), loss_distance=LOSS)
    assert just_below.time_of_loss is None


def test_not_delivered_is_fail_sliding_even_without_slip():
    slip = slip_summary(*_trace(), loss_distance=LOSS)
    assert _classify(slip, p_final=np.array([0.5, 0.0, 0.03])) is Outcome.FAIL_SLIDING


@pytest.mark.parametrize("p, inside", [
    ((0.2 - EPS, 0.0, 0.05), True), ((0.2 + EPS, 0.0, 0.05), False),
    ((0.0, 0.15 - EPS, 0.05), True), ((0.0, -0.15 - EPS, 0.05), False),
    ((0.0, 0.0, 0.15 - EPS), True), ((0.0, 0.0, 0.15 + EPS), False)])
def test_delivery_region_edges(p, inside):
    assert REGION.contains(np.array(p)) is inside


def test_delivery_region_in_tray_frame():
    X = np.eye(4)
    X[:3, :3] = _rot_z(math.pi / 2)
    X[:3, 3] = [1.0, 2.0, 0.5]
    region = DeliveryRegion(X_WT=X, half_x=0.2, half_y=0.05, max_height=0.1)
    assert region.contains(np.array([1.0, 2.19, 0.55]))   # along tray x (= world y)
    assert not region.contains(np.array([1.19, 2.0, 0.55]))


def test_lost_but_landed_in_tray_is_sliding_success():
    slip = slip_summary(*_trace(final_offset=2 * LOSS), loss_distance=LOSS)
    assert _classify(slip) is Outcome.SUCCESS_SLIDING


def test_error_and_motion_planning_take_precedence():
    slip = slip_summary(*_trace(), loss_distance=LOSS)
    assert _classify(slip, diverged=True) is Outcome.ERROR
    assert _classify(None, p_final=None, planned=False) is Outcome.FAIL_MOTION_PLANNING
    t, p, R = _trace()
    p[10, 0] = np.nan
    bad = slip_summary(t, p, R, loss_distance=LOSS)
    assert not bad.finite and _classify(bad) is Outcome.ERROR
    assert _classify(slip, p_final=np.array([np.nan, 0, 0])) is Outcome.ERROR


def test_shape_validation():
    t, p, R = _trace()
    with pytest.raises(ValueError, match="shapes"):
        slip_summary(t, p[:, :2], R, loss_distance=LOSS)
