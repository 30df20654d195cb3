"""One bin-picking trial end to end: outcomes decided by physics, determinism, CLI, recording."""
import json
import subprocess

import numpy as np
import pytest

from ncgrasp.experiments import cli
from ncgrasp.station.trial.classify import Outcome
from ncgrasp.station.scenario import load_scenario
from ncgrasp.station.trial import run_trial
from headless_chromium import find_chromium

#: the cylinder, dropped upright, picked from above (approach axis within 60 deg of straight
#: down); these tests are about the pick's physics and the trial's machinery, so the perceived
#: pose is the truth plus noise and the arm starts parked (the rgbd pipeline:
#: tests/test_perception.py, whose test_rgbd_top_grasp_trial_delivers runs this trial with the
#: camera). The 50 mm box of the earlier hand has no top grasp that clears the bin on the
#: manufacturer's hand at seed 0 (retrieval: 750 of 751 refused in the pre-shape).
#: Its database is the free-space one (``selection.database_support=none``): the resting-plane
#: database of the cylinder (14 groups of resting planes, 1 of them upright) did not finish
#: building in 18 min on the loaded 2 cores, too long for CI, and these tests do not measure it.
BOX_TOP = ["object_name=cylinder", "planner=random", "object.drop_orientation=upright",
           "selection.max_approach_z=-0.5", "perception.mode=truth_noise", "selection.database_support=none"]


@pytest.fixture(scope="module")
def box_result():
    return run_trial(load_scenario(None, BOX_TOP), 0)


@pytest.mark.slow
def test_top_grasp_delivers(box_result):
    """The top grasp delivers the cylinder, and the outcome says whether it slid by the slip the
    trial measured (at seed 0 it turns by 10.7 deg in the hand, past the 10 deg threshold)."""
    r = box_result
    assert r.outcome in (Outcome.SUCCESS, Outcome.SUCCESS_SLIDING), r.to_dict()
    d = json.loads(json.dumps(r.to_dict()))
    assert d["grasp_id"] is not None
    assert d["grasp_metrics"]["expanded"]["force_closure"] is True
    ph = d["phases"]
    assert ph["settled"] < ph["close"] < ph["closed"] < ph["lifted"] < ph["arrive"] < ph["open"] < ph["end"]
    th = load_scenario(None, BOX_TOP).thresholds
    slid = d["slip"]["max_distance"] > th.slip_distance or d["slip"]["max_angle_deg"] > th.slip_angle_deg
    assert (d["outcome"] == "success_sliding") is slid, d["slip"]
    assert d["slip"]["max_distance"] < th.loss_distance and d["time_of_loss"] is None
    assert d["tactile"]["flanges_in_contact_at_closed"] >= 2
    # the pinned diagnostic: a top grasp of a box on the bin floor, held by the torque-limited fingers
    t = d["tactile"]
    assert len(t["finger_force_at_closed"]) == len(t["finger_bound_at_closed"]) == len(t["finger_bound_ratio_max"]) == 3
    assert t["pinned"] is (max(x for x in t["finger_bound_ratio_max"] if x is not None) > t["pinned_factor"])
    assert 0.0 < d["sim_time"] < 20.0
    # a box resting on the bin floor, grasped from the top: the approach barely moves it
    assert 0.0 <= d["approach_shift"]["distance"] < 0.005 and 0.0 <= d["approach_shift"]["angle_deg"] < 5.0


@pytest.mark.slow
def test_same_seed_same_result(box_result):
    again = run_trial(load_scenario(None, BOX_TOP), 0)
    assert again.comparable() == box_result.comparable()


@pytest.mark.slow
def test_zero_finger_torque_fails_by_sliding():
    s = load_scenario(None, BOX_TOP + ["hand.finger_torque_limit={low: 0.0, high: 0.0}"])
    r = run_trial(s, 0)
    assert r.outcome is Outcome.FAIL_SLIDING, r.to_dict()
    assert r.time_of_loss is not None  # the hand left without it
    assert np.linalg.norm(np.array(r.final_object_position[:2]) - [0.45, -0.52]) > 0.2  # not at the tray


def test_unreachable_object_is_motion_planning_failure():
    # (with the camera the look pose is out of reach too: fail_perception,
    # tests/test_perception.py::test_unreachable_look_pose_is_fail_perception)
    s = load_scenario(None, BOX_TOP + ["workcell.base_x=-2.5"])
    r = run_trial(s, 0)
    assert r.outcome is Outcome.FAIL_MOTION_PLANNING, r.to_dict()
    # retrieval's reach stage (the IK's own reach sphere) refuses every grasp from above
    assert r.grasp_id is None and r.candidates == 0 and r.rejections == {}
    st = r.retrieval["statuses"]
    assert st["unreachable"] > 0 and st["executable"] == 0
    assert st["unreachable"] + st["from_below"] == r.retrieval["grasps"]


def test_broken_simulation_is_error_not_exception():
    s = load_scenario(None, BOX_TOP + ["thresholds.max_speed=1e-9"])  # any motion counts as divergence
    r = run_trial(s, 0)
    assert r.outcome is Outcome.ERROR
    assert "diverged" in r.diagnostics


def test_cli_bad_override_is_usage_error(capsys):
    assert cli.main(["trial", "--object", "box", "--set", "plant.nope=1"]) == 2
    err = capsys.readouterr().err
    assert "plant.nope" in err and "Traceback" not in err


def test_recorded_html_shows_the_robot(tmp_path, capsys):
    exe = find_chromium()
    if exe is None:
        pytest.skip(reason="chromium is not installed and could not be installed with apt-get")
    out = tmp_path / "trial.html"
    # a short trial (unreachable: settle only) is enough to show the whole station
    settings = [o for o in BOX_TOP if not o.startswith(("object_name=", "planner="))] + ["workcell.base_x=-2.5"]
    assert cli.main(["trial", "--object", "cylinder", "--planner", "random", "--seed", "0", "--record", str(out)]
                    + sum((["--set", o] for o in settings), [])) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["outcome"] == "fail_motion_planning"
    assert out.stat().st_size > 10_000
    shot = tmp_path / "shot.png"
    subprocess.run([exe, "--headless", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                    "--window-size=800,600", "--virtual-time-budget=10000", f"--screenshot={shot}",
                    out.as_uri()], capture_output=True, timeout=180)
    assert shot.exists(), "chromium wrote no screenshot"
    import matplotlib.image

    img = matplotlib.image.imread(str(shot))[..., :3]
    colors = np.unique((img * 255).astype(np.uint8).reshape(-1, 3), axis=0)
    assert img.std() > 0.03 and len(colors) > 50, "blank page"
    # the robot's grey links are in the middle of the picture, not just the floor/sky gradient
    centre = img[200:400, 300:500]
    assert centre.std() > 0.05
    # the camera frames the bin (ncgrasp.station.replay), not the whole floor: the bin's blue
    # (diffuse 0.2 0.45 0.7) covers ~0.4 % of Meshcat's default view, several % framed
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    assert ((b > r + 0.25) & (b > g + 0.08)).mean() > 0.02
