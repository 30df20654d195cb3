"""The lift rig (ncgrasp.station.hold.lift, ncgrasp lift-test): analytic checks and a CLI run.

- The carriage follows the station's lift: the palm rises ``trajectory.lift_height``.
- A hand that closes on air (its palm 0.2 m above the grasp pose) lifts nothing: the
  object stays on the bin floor and counts as lost when the palm has risen
  ``thresholds.loss_distance`` (the time the lift trajectory says).
- ``ncgrasp lift-test`` replays a campaign row and writes ``lift.jsonl`` and ``lift.md``.
"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pydrake", reason="the lift rig needs Drake")

from cli_helpers import compare_runs, compared_markdown, run_ncgrasp  # noqa: E402
from ncgrasp.experiments.cli import main as ncgrasp_main  # noqa: E402
from ncgrasp.station.scenario import load_scenario  # noqa: E402

GOLDEN_DBS = Path(__file__).resolve().parent / "golden" / "regression_dbs"
#: bin::bin_origin (the bin's inner floor centre) in W, models/workcell/workcell.dmd.yaml
BIN_FLOOR_W = np.array([0.75, 0.0, 0.40])


def _scenario(*extra):
    return load_scenario(None, ["object_name=bottle", "planner=random",
                                f"grasp_db={GOLDEN_DBS / 'bottle-random.json'}", *extra])


def _top_down_grasp(db, R_WO):
    """The grasp whose palm approach axis (+z of H) points most nearly down for R_WO."""
    def down(rec):
        return -(R_WO @ np.asarray(rec.X_OH, float)[:3, 2])[2]
    return max(db.grasps, key=down)


@pytest.fixture(scope="module")
def open_hand_run():
    """The bottle dropped into the bin with the hand far above, then the closing and lift
    of the top-down grasp of its resting pose with the palm 0.2 m too high (on air)."""
    from pydrake.math import RigidTransform, RotationMatrix

    from ncgrasp.station.hold.lift import LiftSetup, lift_grasp, lift_trajectory
    from ncgrasp.station.hold.setup import HoldLab
    from ncgrasp.station.trial import load_database

    sc = _scenario()
    lab = HoldLab(sc, lift=True)
    db = load_database(sc)
    rec = db.grasps[0]
    # settle: the bottle lying 3 cm above the bin floor, the palm 0.4 m higher, 1.5 s
    X_WO0 = RigidTransform(RotationMatrix.MakeXRotation(np.pi / 2), BIN_FLOOR_W + [0.0, 0.0, 0.06])
    X_WH_far = RigidTransform(BIN_FLOOR_W + [0.0, 0.0, 0.45])
    lab.reset(rec, X_WH=X_WH_far, X_WO=X_WO0, physics=lab.physics)
    lab.simulator.Initialize()
    lab.simulator.AdvanceTo(1.5)
    X_WO = lab.plant.EvalBodyPoseInWorld(lab.plant_context, lab.obj_body)
    grasp = _top_down_grasp(db, X_WO.rotation().matrix())
    X_WH = RigidTransform([0.0, 0.0, 0.2]).multiply(X_WO.multiply(RigidTransform(np.asarray(grasp.X_OH, float))))
    setup = LiftSetup(X_WO, X_WH, lab.physics)
    row = lift_grasp(lab, grasp, setup)
    X_WO_end = lab.plant.EvalBodyPoseInWorld(lab.plant_context, lab.obj_body)
    X_WH_end = lab.palm_frame.CalcPoseInWorld(lab.plant_context)
    return {"sc": sc, "row": row, "X_WO": X_WO, "X_WO_end": X_WO_end, "X_WH": X_WH, "X_WH_end": X_WH_end,
            "lift": lift_trajectory(sc.trajectory)}


def test_settled_object_rests_on_the_bin_floor(open_hand_run):
    z = open_hand_run["X_WO"].translation()[2]
    assert BIN_FLOOR_W[2] < z < BIN_FLOOR_W[2] + 0.06


def test_a_hand_closing_on_air_lifts_nothing(open_hand_run):
    run = open_hand_run
    row, sc = run["row"], run["sc"]
    assert row["status"] == "lost", row["diagnostics"]
    assert row["realisation"]["flanges_touching"] == 0
    # the object stays on the bin floor (it may roll a little: a lying bottle rocks for
    # seconds, rolling loses no energy in the contact model) ...
    assert abs(run["X_WO_end"].translation()[2] - run["X_WO"].translation()[2]) < 0.002
    # ... and counts as lost when the palm has risen loss_distance: the lift's own timing
    lift = run["lift"]
    t_expected = float(np.interp(sc.thresholds.loss_distance, lift.q[:, 0], lift.times))
    assert row["slip"]["time_of_loss"] == pytest.approx(t_expected, abs=0.03)


def test_carriage_follows_the_lift(open_hand_run):
    """The sample loop stops at the loss; the palm has then risen as the lift says."""
    run = open_hand_run
    rise = run["X_WH_end"].translation()[2] - run["X_WH"].translation()[2]
    lift = run["lift"]
    expected = float(np.interp(run["row"]["slip"]["time_of_loss"], lift.times, lift.q[:, 0]))
    assert rise == pytest.approx(expected, abs=0.002)
    assert lift.q[-1, 0] == pytest.approx(run["sc"].trajectory.lift_height)


def test_welded_lab_refuses_a_palm_pose():
    from pydrake.math import RigidTransform

    from ncgrasp.station.hold.setup import HoldLab
    from ncgrasp.station.trial import load_database

    sc = _scenario()
    lab = HoldLab(sc)
    rec = load_database(sc).grasps[0]
    with pytest.raises(ValueError, match="lift rig"):
        lab.reset(rec, X_WH=RigidTransform([0.0, 0.0, 0.1]))
    with pytest.raises(ValueError, match="lift joint"):
        lab.play_lift(None)


def test_lift_test_cli_replays_a_campaign_row(open_hand_run, tmp_path):
    """A one-row campaign replayed by the command: its files and table. The row is the
    fixture's settled pose and top-down grasp, perceived 0.2 m too high, so the replay
    closes on air as the fixture does (the grasp at the true pose would put the palm deep
    into the bottle and the bin: tens of contact surfaces, minutes of simulation)."""
    run = open_hand_run
    X_WO = run["X_WO"]
    q = X_WO.rotation().ToQuaternion()
    pose = [q.w(), q.x(), q.y(), q.z(), *X_WO.translation()]
    perceived = pose[:6] + [pose[6] + 0.2]
    row = {"trial_id": "bottle/random/0000", "object_name": "bottle", "planner": "random", "index": 0,
           "seed": 1, "master_seed": 0, "outcome": "fail_sliding",
           "result": {"grasp_id": run["row"]["id"], "phases": {"closed": 5.0}, "time_of_loss": 5.4,
                      "perception": {"true_pose": pose, "estimated_pose": perceived},
                      "drawn": {"friction": 0.5, "mass": 0.15, "finger_torque_limit": 0.3}}}
    src = tmp_path / "run"
    src.mkdir()
    (src / "trials.jsonl").write_text(json.dumps(row) + "\n")
    db = ["--set", f"grasp_db={GOLDEN_DBS / 'bottle-random.json'}"]

    def lift_test(out, *extra):
        """In this process (the hand model's caches are warm): the command's exit code."""
        return ncgrasp_main(["lift-test", "--from", str(src), "--out", str(out), "--no-progress", *db, *extra])

    out = tmp_path / "lift"
    assert lift_test(out) == 0
    rows = [json.loads(x) for x in (out / "lift.jsonl").read_text().splitlines()]
    assert len(rows) == 1 and rows[0]["trial_id"] == "bottle/random/0000"
    assert rows[0]["status"] == "lost" and rows[0]["realisation"]["flanges_touching"] == 0
    assert rows[0]["station_loss_after_closed"] == pytest.approx(0.4)
    md = (out / "lift.md").read_text()
    assert "| bottle | random | 1 |" in md and (out / "lift.md.json").is_file()
    # the process pool (a fresh process; each worker gets its source row with its job):
    # the same rows, timings aside
    pool = subprocess.run([sys.executable, "-m", "ncgrasp", "lift-test", "--from", str(src), "--out",
                           str(tmp_path / "pool"), "--no-progress", *db, "--workers", "2"],
                          capture_output=True, text=True, timeout=600)
    assert pool.returncode == 0, pool.stderr

    def untimed(d):
        return [{k: v for k, v in json.loads(x).items() if not k.startswith(("wall", "cpu"))}
                for x in (d / "lift.jsonl").read_text().splitlines()]
    assert untimed(tmp_path / "pool") == untimed(out)
    assert rows[0]["physics"]["torque_limit"] == 0.3 and rows[0]["physics"]["friction"] == 0.5
    # an override that fixes a drawn value replaces the trial's draw (and only that one)
    assert lift_test(tmp_path / "fixed", "--set", "hand.finger_torque_limit.low=0.6",
                     "--set", "hand.finger_torque_limit.high=0.6") == 0
    (frow,) = [json.loads(x) for x in (tmp_path / "fixed" / "lift.jsonl").read_text().splitlines()]
    assert frow["physics"]["torque_limit"] == 0.6 and frow["physics"]["friction"] == 0.5
    assert "drawn torque limit replaced by 0.6" in (tmp_path / "fixed" / "lift.md").read_text()
    # a campaign whose recorded database is not the one the replay would load: refused
    (src / "campaign.json").write_text(json.dumps({"fingerprint": {"databases": {
        "bottle/random": {"payload_sha256": "0" * 64}}}}))
    other = run_ncgrasp("lift-test", "--from", src, "--out", tmp_path / "other", "--no-progress", *db)
    assert other.returncode == 2 and "differs from the campaign's" in other.stderr
    # a run directory without trials.jsonl: one line, exit 2
    bad = run_ncgrasp("lift-test", "--from", tmp_path, "--out", tmp_path / "x")
    assert bad.returncode == 2 and "trials.jsonl" in bad.stderr


def test_drawn_overrides_fix_one_value_or_are_refused():
    from ncgrasp.experiments.errors import UsageError
    from ncgrasp.experiments.labs.lift_test import drawn_overrides

    assert drawn_overrides([]) == {}
    assert drawn_overrides(["hand.guarded.squeeze_hold_kp=0"]) == {}
    assert drawn_overrides(["object.friction.low=0.8", "object.friction.high=0.8"]) == {"friction": 0.8}
    assert drawn_overrides(["hand.finger_torque_limit={low: 0.9, high: 0.9}"]) == {"torque_limit": 0.9}
    with pytest.raises(UsageError, match="low = high"):
        drawn_overrides(["hand.finger_torque_limit.high=0.6"])
    with pytest.raises(UsageError, match="drawn mass"):
        drawn_overrides(["object.mass_scale.low=1.0"])


def _fake_row(tid, status, station="fail_sliding"):
    obj, planner, _ = tid.split("/")
    return {"trial_id": tid, "object": obj, "planner": planner, "station_outcome": station, "status": status,
            "slip": {"time_of_loss": 0.4 if status == "lost" else None, "max_distance": 0.0,
                     "max_angle_deg": 0.0, "finite": True},
            "realisation": {"at_rest": status == "held", "all_planned_touching": True,
                            "fingers": [{"contact_error_mm": 1.0}]}, "cpu_s": 1.0}


def test_compare_puts_runs_side_by_side(tmp_path):
    """Two runs of the same trials: counts per cell and totals, labelled by their --set."""
    ids = ["duck/nc/0000", "duck/nc/0001", "duck/random/0000"]
    runs = {"a": ["lost", "lost", "held"], "b": ["held", "held_sliding", "lost"]}
    dirs = []
    for name, statuses in runs.items():
        d = tmp_path / name
        d.mkdir()
        (d / "lift.jsonl").write_text("".join(json.dumps(_fake_row(t, s)) + "\n" for t, s in zip(ids, statuses)))
        cmd = "ncgrasp lift-test --from R --out X" + (" --set hand.guarded.squeeze_hold_kp=0" if name == "b" else "")
        (d / "lift.md.json").write_text(json.dumps({"name": "lift", "command": cmd, "commit": "x", "date": "d"}))
        dirs.append(str(d))
    md = compared_markdown("lift-test", dirs, tmp_path / "cmp", "lift-compare")
    assert "| default (at x) | 0 / 0 / 2 | 1 / 1 / 1 | 1 / 3 | 1 / 3 |" in md
    assert "| hand.guarded.squeeze_hold_kp=0 (at x) | 2 / 1 / 2 | 0 / 0 / 1 | 2 / 3 | 1 / 3 |" in md
    # runs of different trials cannot be compared
    (tmp_path / "a" / "lift.jsonl").write_text(json.dumps(_fake_row("duck/nc/0005", "held")) + "\n")
    bad = compare_runs("lift-test", dirs, tmp_path / "cmp2")
    assert bad.returncode == 2 and "different trials" in bad.stderr
