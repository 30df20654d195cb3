"""Eye-in-hand RGBD perception: camera frame, render, noise, crop, symmetry, registration, trial.

Analytic oracles where there are any (sigma(z) = k z^2, the bin's documented
inner size, symmetric turns giving zero error), the real renderer otherwise.
"""
import json
import math
import subprocess
import sys

import numpy as np
import pytest

import ncgrasp.models.objects
from ncgrasp.models.real_hand import RealHandParams
from ncgrasp.models.real_hand_urdf import rpy_matrix
from ncgrasp.station.perception.config import DepthNoise
from ncgrasp.station.perception.noise import apply_depth_noise, incidence_cosine
from ncgrasp.station.perception.registration import View, estimate_pose, model_cloud, visible_model_points
from ncgrasp.station.perception.symmetry import Symmetry, detect, object_symmetry, pose_error
from ncgrasp.station.scenario import ScenarioError, load_scenario

K = np.array([[200.0, 0.0, 100.0], [0.0, 200.0, 80.0], [0.0, 0.0, 1.0]])


def _rz(deg):
    a = math.radians(deg)
    return np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1.0]])


# --------------------------------------------------------------------------- camera frame
@pytest.fixture(scope="module")
def rgbd_rig():
    from ncgrasp.station.trial import get_rig

    return get_rig(load_scenario(None, ["object_name=duck", "perception.mode=rgbd"]))


def test_camera_pose_in_station_equals_models_package(rgbd_rig):
    """The camera sits on the manufacturer's bracket (RealHandParams: in the palm body frame P =
    base_link), looking along the approach axis; the sensor and the exported pose agree."""
    params = RealHandParams()
    plant = rgbd_rig.plant
    frame = plant.GetFrameByName("camera", plant.GetModelInstanceByName("dora_hand"))
    assert frame.body().name() == "base_link"
    X = frame.GetFixedPoseInBodyFrame()
    np.testing.assert_allclose(X.translation(), params.camera_position, atol=1e-12)
    np.testing.assert_allclose(X.rotation().matrix(), rpy_matrix(params.camera_rpy), atol=1e-12)
    np.testing.assert_allclose(X.rotation().matrix()[:, 2], [1.0, 0.0, 0.0], atol=1e-12)  # optical axis = approach
    sensor = rgbd_rig.station.GetSubsystemByName("camera")
    np.testing.assert_allclose(sensor.default_X_PB().GetAsMatrix4(), X.GetAsMatrix4(), atol=1e-12)
    # and the exported camera pose is the palm frame's pose times the camera in H (the rig's X_PC)
    ctx = rgbd_rig.context
    X_WC = rgbd_rig.station.GetOutputPort("camera_pose").Eval(rgbd_rig.station.GetMyContextFromRoot(ctx))
    X_WH = rgbd_rig.palm.CalcPoseInWorld(plant.GetMyContextFromRoot(ctx))
    np.testing.assert_allclose(X_WC.GetAsMatrix4(), X_WH.GetAsMatrix4() @ rgbd_rig.perceiver.X_PC, atol=1e-12)


def test_fingers_stay_in_the_lower_image():
    """With straight fingers (the look pose's hand) every finger point in front of the camera lies more
    than 15 deg below the optical axis: the fingers occlude the image's lower band only (the upper
    half of the 58 deg vertical field of view is free)."""
    from ncgrasp.planning.grasp.hand import load_hand_model

    params = RealHandParams()
    hand = load_hand_model()
    X_HB = hand.link_poses(np.zeros(hand.n_q))
    pts_H = np.vstack([f.points[j] @ X_HB[i, j, :3, :3].T + X_HB[i, j, :3, 3]
                       for i, f in enumerate(hand.fingers) for j in range(f.n_joints)])
    R_PH = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])   # palm frame H in P
    d = (pts_H @ R_PH.T - np.array(params.camera_position)) @ rpy_matrix(params.camera_rpy)   # in C
    front = d[:, 2] > 0
    assert front.sum() > 1000
    assert np.degrees(np.arctan2(d[front, 1], d[front, 2])).min() > 15.0


def test_station_exports_camera_ports(rgbd_rig):
    from ncgrasp.station.build import OUTPUT_PORTS

    for name in ("camera_rgb", "camera_depth", "camera_label", "camera_pose"):
        assert name in OUTPUT_PORTS
        rgbd_rig.station.GetOutputPort(name)


# --------------------------------------------------------------------------- render, crop
def test_render_headless_sees_the_object_in_the_bin(rgbd_rig):
    from ncgrasp.station.trial import settle_for_perception

    scenario = load_scenario(None, ["object_name=duck", "perception.mode=rgbd"])
    rig, X_true, _ = settle_for_perception(scenario, 0, rig=rgbd_rig)
    cap = rig.perceiver.capture(rig.context, images=True)
    assert cap.depth.shape == (240, 424) and cap.rgb.shape == (240, 424, 3)
    assert rig.perceiver.object_pixels(cap.label) > 300
    # the camera is look.height above the bin floor, looking down: the centre pixel sees
    # the floor (or the object) at most that far
    centre = float(cap.depth[120, 212])
    assert 0.2 < centre <= scenario.perception.look.height + 0.01
    np.testing.assert_allclose(cap.X_WC[:3, 2], [0, 0, -1], atol=0.01)


def test_bin_interior_from_geometry_matches_the_model(rgbd_rig):
    b = rgbd_rig.perceiver.interior  # bin.sdf: inner 0.40 x 0.30 x 0.15 m, B at the floor centre
    assert (b.x_min, b.x_max, b.y_min, b.y_max) == pytest.approx((-0.20, 0.20, -0.15, 0.15), abs=1e-9)
    assert (b.floor_z, b.top_z) == pytest.approx((0.0, 0.15), abs=1e-9)


def test_empty_bin_gives_fail_perception_with_a_reason(rgbd_rig):
    from pydrake.math import RigidTransform

    from ncgrasp.station.trial import settle_for_perception

    scenario = load_scenario(None, ["object_name=duck", "perception.mode=rgbd"])
    rig, _, seed = settle_for_perception(scenario, 1, rig=rgbd_rig)
    pc = rig.plant.GetMyContextFromRoot(rig.context)
    rig.plant.SetFreeBodyPose(pc, rig.obj_body, RigidTransform([-3.0, 0.0, 0.05]))  # out of the bin
    seen = rig.perceiver.estimate(rig.perceiver.capture(rig.context), scenario.perception,
                                  np.random.default_rng(seed))
    assert seen.X_WO is None
    assert seen.record["status"] == "too_few_points"
    assert "object points in the bin" in seen.record["reason"]


def test_trial_without_trusted_estimate_is_fail_perception():
    from ncgrasp.station.trial.classify import Outcome
    from ncgrasp.station.trial import run_trial

    scenario = load_scenario(None, ["object_name=duck", "perception.mode=rgbd",
                                    "perception.registration.min_points=1000000"])
    result = run_trial(scenario, 2)
    assert result.outcome is Outcome.FAIL_PERCEPTION, result.diagnostics
    assert result.diagnostics.startswith("perception: ") and "need 1000000" in result.diagnostics
    assert result.perception["status"] == "too_few_points" and result.grasp_id is None
    assert result.wall["perception_render"] > 0


def test_unreachable_look_pose_is_fail_perception():
    from ncgrasp.station.trial.classify import Outcome
    from ncgrasp.station.trial import run_trial

    scenario = load_scenario(None, ["object_name=box", "perception.mode=rgbd", "workcell.base_x=-2.5"])
    result = run_trial(scenario, 0)
    assert result.outcome is Outcome.FAIL_PERCEPTION, result.diagnostics
    assert result.perception["status"] == "no_look_pose"
    assert result.diagnostics.startswith("perception: look pose: ")


def test_perception_is_deterministic_for_a_seed(rgbd_rig):
    from ncgrasp.station.trial import settle_for_perception

    scenario = load_scenario(None, ["object_name=duck", "perception.mode=rgbd"])
    out = []
    for seed in (3, 3, 4):
        rig, X_true, dseed = settle_for_perception(scenario, seed, rig=rgbd_rig)
        seen = rig.perceiver.estimate(rig.perceiver.capture(rig.context), scenario.perception,
                                      np.random.default_rng(dseed), X_true)
        out.append((seen.registration.X_WO.copy(), np.nan_to_num(seen.depth, nan=-1.0), seen.record))
    assert np.array_equal(out[0][0], out[1][0]) and np.array_equal(out[0][1], out[1][1])
    assert out[0][2] == out[1][2]
    assert not np.array_equal(out[0][1], out[2][1])
    assert out[0][2]["position_error"] < 0.005 and out[0][2]["rotation_error_deg"] < 5.0


# --------------------------------------------------------------------------- noise
def _plane(z, tilt_deg=0.0, shape=(160, 200)):
    """Depth image of a plane through (0, 0, z) turned by tilt about the camera's x axis."""
    h, w = shape
    v = np.arange(h)[:, None] + 0.5
    y_ray = (v - K[1, 2]) / K[1, 1]
    t = math.tan(math.radians(tilt_deg))
    return np.repeat(z / (1.0 - t * y_ray), w, axis=1)


def test_noise_none_returns_the_ideal_depth():
    d = _plane(0.5)
    d[0, 0], d[1, 1] = 0.0, np.inf  # Drake's too-close / too-far markers
    out = apply_depth_noise(d, K, DepthNoise("none", 0.005, 70.0, 85.0), np.random.default_rng(0))
    assert np.isnan(out[0, 0]) and np.isnan(out[1, 1])
    np.testing.assert_array_equal(out[2:], d[2:])


def test_noise_sigma_grows_with_z_squared():
    s = DepthNoise("stereo", 0.005, 89.0, 90.0)
    stds = []
    for z in (0.4, 0.8):
        d = _plane(z)
        out = apply_depth_noise(d, K, s, np.random.default_rng(1))
        stds.append(np.nanstd(out[5:-5, 5:-5] - d[5:-5, 5:-5]))
    assert stds[0] == pytest.approx(0.005 * 0.4 ** 2, rel=0.05)
    assert stds[1] / stds[0] == pytest.approx(4.0, rel=0.08)


def test_grazing_surfaces_drop_out():
    s = DepthNoise("stereo", 0.0, 70.0, 85.0)
    frontal = apply_depth_noise(_plane(0.5), K, s, np.random.default_rng(2))
    assert np.mean(np.isnan(frontal[2:-2, 2:-2])) < 0.01
    tilted = _plane(0.5, tilt_deg=78.0, shape=(120, 200))  # rows below the horizon only
    theta = np.degrees(np.arccos(incidence_cosine(tilted, K)))
    assert theta[80, 100] == pytest.approx(78.0, abs=0.3)  # the principal ray meets the plane at the tilt
    inner = (slice(2, -2), slice(2, -2))
    p_drop = np.clip((theta[inner] - 70.0) / 15.0, 0.0, 1.0)
    dropped = np.isnan(apply_depth_noise(tilted, K, s, np.random.default_rng(2))[inner])
    assert 0.2 < p_drop.mean() < 0.9
    assert np.mean(dropped) == pytest.approx(p_drop.mean(), abs=0.02)


# --------------------------------------------------------------------------- symmetry
def test_symmetries_detected_from_the_meshes():
    import trimesh

    cyl = trimesh.creation.cylinder(radius=0.03, height=0.09, sections=64)
    s = detect(cyl, cyl.center_mass)
    assert s.kind == "axial" and abs(abs(s.axis[2]) - 1) < 1e-6 and len(s.rotations) == 2
    box = trimesh.creation.box(extents=(0.08, 0.06, 0.05))
    assert detect(box, box.center_mass).kind == "discrete" and len(detect(box, box.center_mass).rotations) == 4
    assert object_symmetry("duck").kind == "none"
    assert object_symmetry("bottle").kind == "axial" and len(object_symmetry("bottle").rotations) == 1
    assert object_symmetry("cylinder").kind == "axial"
    assert object_symmetry("box").kind == "discrete"


def test_pose_error_is_zero_under_a_symmetry_and_exact_otherwise():
    X = np.eye(4)
    X[:3, :3] = _rz(20.0) @ np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0.0]])
    X[:3, 3] = [0.7, 0.1, 0.45]
    c = np.array([0.0, 0.0, 0.03])
    axial = Symmetry("axial", c, np.array([0.0, 0.0, 1.0]))
    Y = X.copy()
    Y[:3, :3] = X[:3, :3] @ _rz(73.0)  # turn about the object's own axis (through c)
    Y[:3, 3] = X[:3, 3] + X[:3, :3] @ (c - _rz(73.0) @ c)
    e_p, e_r = pose_error(X, Y, axial)
    assert e_p < 1e-12 and e_r < 1e-6
    e_p, e_r = pose_error(X, Y, Symmetry("none", c))
    assert e_r == pytest.approx(73.0, abs=1e-6)
    Z = X.copy()
    Z[:3, 3] += [0.003, 0.0, 0.004]
    assert pose_error(X, Z, axial)[0] == pytest.approx(0.005, abs=1e-12)


# --------------------------------------------------------------------------- registration
@pytest.mark.parametrize("name", ncgrasp.models.objects.names())
def test_synthetic_cloud_at_known_pose_is_recovered(name):
    """The model's camera-visible surface at a known resting pose (dense samples, not the
    registration's own points; depth image = those points z-buffered over the bin floor),
    no noise: recovered within 1 mm and 1 deg (modulo symmetry)."""
    settings = load_scenario().perception.registration
    model = model_cloud(name, settings.model_points)
    X_WB = np.eye(4)
    X_WB[:3, 3] = [0.75, 0.0, 0.40]
    R = _rz(37.0) @ model.resting[0]
    X = np.eye(4)
    X[:3, :3] = R
    X[:3, 3] = [0.76, -0.02, 0.40 - np.min(model.dense @ R.T, axis=0)[2] + 0.0005]
    X_WC = np.eye(4)
    X_WC[:3, :3] = np.diag([1.0, -1.0, -1.0])
    X_WC[:3, 3] = [0.75, 0.0, 0.82]
    Kc = np.array([[223.0, 0.0, 212.0], [0.0, 216.0, 120.0], [0.0, 0.0, 1.0]])
    dense = type(model)(name, model.dense, np.zeros_like(model.dense), [], model.symmetry, model.dense)
    # normals of the dense samples from the nearest registration sample
    from scipy.spatial import cKDTree

    dense.normals = model.normals[cKDTree(model.points).query(model.dense)[1]]
    view_nodepth = View(np.full((240, 424), np.nan), Kc, X_WC, X_WB, 0.0)
    scene = visible_model_points(dense, X, view_nodepth) @ R.T + X[:3, 3]
    # the depth image: the bin floor 0.42 m below the camera, the scene points z-buffered on it
    depth = np.full((240, 424), 0.42)
    p_C = (scene - X_WC[:3, 3]) @ X_WC[:3, :3]
    u = np.floor(Kc[0, 0] * p_C[:, 0] / p_C[:, 2] + Kc[0, 2]).astype(int)
    v = np.floor(Kc[1, 1] * p_C[:, 1] / p_C[:, 2] + Kc[1, 2]).astype(int)
    np.minimum.at(depth, (v, u), p_C[:, 2])
    result = estimate_pose(model, scene, View(depth, Kc, X_WC, X_WB, 0.0), settings)
    assert result.ok, result.reason
    e_p, e_r = pose_error(X, result.X_WO, model.symmetry)
    assert e_p < 1e-3 and e_r < 1.0, (e_p, e_r)


def test_registration_reports_too_few_points():
    settings = load_scenario().perception.registration
    model = model_cloud("box", settings.model_points)
    view = View(np.full((10, 10), np.nan), K, np.eye(4), np.eye(4), 0.0)
    r = estimate_pose(model, np.zeros((5, 3)), view, settings)
    assert not r.ok and r.status.value == "too_few_points" and r.X_WO is None


# --------------------------------------------------------------------------- scenario and CLI
def test_scenario_perception_section_is_strict():
    assert load_scenario(None, ["perception.mode=rgbd"]).perception.mode == "rgbd"
    with pytest.raises(ScenarioError, match="perception.mode"):
        load_scenario(None, ["perception.mode=lidar"])
    with pytest.raises(ScenarioError, match="perception.noise.model"):
        load_scenario(None, ["perception.noise.model=gauss"])
    with pytest.raises(ScenarioError, match="depth_max"):
        load_scenario(None, ["perception.camera.depth_max=0.05"])


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "ncgrasp.experiments.cli", "perceive", *args],
                          capture_output=True, text=True, timeout=300)


def test_perceive_cli_bad_input_one_line_exit_2(tmp_path):
    r = _cli("--object", "teapot", "--out", str(tmp_path / "x"))
    assert r.returncode == 2 and r.stderr.strip().count("\n") == 0 and "unknown object" in r.stderr
    f = tmp_path / "file.txt"
    f.write_text("x")
    r = _cli("--object", "duck", "--out", str(f))
    assert r.returncode == 2 and r.stderr.strip().count("\n") == 0 and "not a directory" in r.stderr


def test_perceive_cli_writes_its_outputs(tmp_path):
    out = tmp_path / "p"
    r = _cli("--object", "bottle", "--seed", "1", "--out", str(out))
    assert r.returncode == 0, r.stderr
    for name in ("rgb.png", "depth.png", "cloud.ply", "object.ply", "pose.json", "perceive.html"):
        assert (out / name).stat().st_size > 0
    assert (out / "rgb.png").read_bytes()[:4] == b"\x89PNG"
    pose = json.loads((out / "pose.json").read_text())
    assert pose["status"] == "ok" and pose["position_error"] < 0.005
    assert set(pose["wall"]) == {"render", "noise_and_cloud", "registration", "cpu"}
    assert "<html" in (out / "perceive.html").read_text()[:2000].lower()


def test_look_pose_reached_by_the_stations_ik(rgbd_rig):
    from ncgrasp.station.perception.look import look_camera_pose

    scenario = load_scenario(None, ["object_name=duck", "perception.mode=rgbd"])
    plan = rgbd_rig.look_plan(scenario)
    target = look_camera_pose(rgbd_rig.perceiver.X_WB, scenario.perception.look)
    # the palm's IK tolerances: its position within sqrt(3) x ik.position_tolerance, its rotation within
    # ik.orientation_tolerance_deg, which moves the camera (|p_HC| = 0.139 m from the palm origin) by up to
    # that angle x |p_HC|
    ik = scenario.ik
    bound = math.sqrt(3) * ik.position_tolerance + math.radians(ik.orientation_tolerance_deg) * \
        np.linalg.norm(rgbd_rig.perceiver.X_PC[:3, 3])
    assert np.linalg.norm(plan.X_WC[:3, 3] - target[:3, 3]) < bound
    cos = (np.trace(plan.X_WC[:3, :3].T @ target[:3, :3]) - 1) / 2
    assert math.degrees(math.acos(min(1.0, cos))) < 0.5
    assert plan.trajectory.times[0] == 0.0 and np.allclose(plan.trajectory.q[-1], plan.q_look)


@pytest.mark.slow
def test_rgbd_trial_is_deterministic_for_a_seed():
    from pathlib import Path

    from ncgrasp.planning.grasp.database import GraspDatabase
    from ncgrasp.station.trial import run_trial

    db = GraspDatabase.load(Path(__file__).parent / "golden" / "regression_dbs" / "bottle-nc.json")
    scenario = load_scenario(None, ["object_name=bottle", "planner=nc", "perception.mode=rgbd"])
    a = run_trial(scenario, 5, database=db)
    b = run_trial(scenario, 5, database=db)
    assert a.outcome.value != "error", a.diagnostics
    assert a.perception["status"] == "ok"
    assert a.comparable() == b.comparable()


#: the upright cylinder picked from above with the camera, under the default (guarded) closing:
#: the station's default pipeline on tests/test_trial.py's BOX_TOP (on the manufacturer's hand
#: no top grasp of the 50 mm box clears the bin at seed 0)
RGBD_TOP = ["object_name=cylinder", "planner=random", "object.drop_orientation=upright",
            "selection.max_approach_z=-0.5", "perception.mode=rgbd", "hand.closing=guarded",
            "selection.database_support=none"]


@pytest.fixture(scope="module")
def rgbd_top():
    """(scenario, result) of one RGBD_TOP trial at seed 0, shared by the tests of that trial
    (a trial is ~45 s of CPU; its determinism under rgbd + guarded closing is
    test_rgbd_trial_is_deterministic_for_a_seed's)."""
    from ncgrasp.station.trial import run_trial

    scenario = load_scenario(None, RGBD_TOP)
    return scenario, run_trial(scenario, 0)


@pytest.mark.slow
def test_rgbd_top_grasp_trial_delivers(rgbd_top):
    """A top-grasp trial with the camera: the estimate is within 2 mm / 2 deg and the object
    reaches the tray (the pick starts from the look pose, so its trajectories, and the slip,
    differ from the truth_noise trial's)."""
    from ncgrasp.station.trial.classify import Outcome

    _, r = rgbd_top
    assert r.perception["position_error"] < 0.002 and r.perception["rotation_error_deg"] < 2.0
    assert r.outcome in (Outcome.SUCCESS, Outcome.SUCCESS_SLIDING), r.to_dict()


@pytest.mark.slow
def test_guarded_trial_lifts_when_the_closing_is_done(rgbd_top):
    """A trial under ``hand.closing=guarded`` (tests/test_guarded_closing.py tests the driver):
    the closing's squeeze is recorded, within the squeeze bound, and the hand lifts when the
    driver reports done (before the timeout, re-timing the pick)."""
    sc, r = rgbd_top
    d = r.to_dict()
    assert d["outcome"] != "error", d["diagnostics"]
    assert d["closing"]["status"] in ("balanced", "unbalanced")
    assert max(abs(t) for t in d["closing"]["tau"]) <= sc.hand.guarded.squeeze_torque + 1e-9
    ph = d["phases"]
    assert ph["close"] < ph["closed"] < ph["close"] + sc.hand.guarded.timeout - 1e-6
    assert ph["closed"] < ph["lifted"] < ph["arrive"] < ph["open"] < ph["end"]
