"""The hold-test lab (ncgrasp.station.hold, ncgrasp hold-test): analytic checks and a small real run.

- Coulomb check: two compliant pads (the hand's hydroelastic properties) pinch a
  rigid box (an object's) under the station's plant settings; loaded along the
  tangent by the lab's own protocol, the box holds 2 mu N (N = the measured
  normal force per pad) within 15 %.
- An open hand (torque limit 0) holds in 0 of the 14 directions.
- The grasp selection, the summary statistics and the output files.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pydrake", reason="the hold-test lab needs Drake")

from ncgrasp.experiments.labs.hold_report import cell_summary, spearman_ci  # noqa: E402
from ncgrasp.station.scenario import load_scenario  # noqa: E402

GOLDEN_DBS = Path(__file__).resolve().parent / "golden" / "regression_dbs"


# --------------------------------------------------------------------------- Coulomb check
class PinchRig:
    """A rigid box (0.05 kg, 20 mm cube) between two welded compliant pads, no gravity,
    the station's plant config and hydroelastic properties; the members
    :func:`ncgrasp.station.hold.protocol.hold_direction` needs."""

    def __init__(self, scenario, friction: float, squeeze: float):
        from pydrake.geometry import Box, ProximityProperties
        from pydrake.math import RigidTransform
        from pydrake.multibody.plant import AddMultibodyPlant, CoulombFriction
        from pydrake.multibody.tree import SpatialInertia, UnitInertia
        from pydrake.systems.analysis import Simulator
        from pydrake.systems.framework import DiagramBuilder

        from ncgrasp.station.build import configure_instance_contact, plant_config
        from ncgrasp.station.hold.push import ObjectPush, PushProfile
        from ncgrasp.station.trial.physics import object_friction

        builder = DiagramBuilder()
        plant, sg = AddMultibodyPlant(plant_config(scenario), builder)
        mu_pad = 0.9
        mu_obj = object_friction(friction, mu_pad)

        def props(mu):
            p = ProximityProperties()
            p.AddProperty("material", "coulomb_friction", CoulombFriction(mu, mu))
            return p

        pads = plant.AddModelInstance("pads")
        obj = plant.AddModelInstance("object")
        half, thick = 0.01, 0.01
        self.body = plant.AddRigidBody("box", obj, SpatialInertia(0.05, np.zeros(3), UnitInertia.SolidBox(
            2 * half, 2 * half, 2 * half)))
        plant.RegisterCollisionGeometry(self.body, RigidTransform(), Box(2 * half, 2 * half, 2 * half), "box",
                                        props(mu_obj))
        for k, sign in enumerate((1.0, -1.0)):
            pad = plant.AddRigidBody(f"pad{k}", pads, SpatialInertia(0.05, np.zeros(3), UnitInertia.SolidBox(
                thick, 0.06, 0.06)))
            plant.RegisterCollisionGeometry(pad, RigidTransform(), Box(thick, 0.06, 0.06), f"pad{k}", props(mu_pad))
            plant.WeldFrames(plant.world_frame(), pad.body_frame(),
                             RigidTransform([sign * (half + thick / 2 - squeeze), 0.0, 0.0]))
        plant.mutable_gravity_field().set_gravity_vector(np.zeros(3))
        configure_instance_contact(plant, sg, scenario, obj, compliant=False)
        configure_instance_contact(plant, sg, scenario, pads, compliant=True)
        plant.Finalize()
        self.push = builder.AddSystem(ObjectPush(self.body.index(), np.zeros(3)))
        builder.Connect(self.push.get_output_port(), plant.get_applied_spatial_force_input_port())
        self.diagram = builder.Build()
        self.plant = plant
        self.context = self.diagram.CreateDefaultContext()
        self.simulator = Simulator(self.diagram, self.context)
        self.physics = type("Physics", (), {"weight": 1.0})()
        self.set_push(PushProfile.none())

    def R_WH(self):
        return np.eye(3)

    def set_push(self, profile):
        self.push.set_profile(self.push.GetMyContextFromRoot(self.context), profile)

    def p_WOcm(self):
        return self.plant.EvalBodyPoseInWorld(self.plant.GetMyContextFromRoot(self.context), self.body).translation()

    def normal_forces(self) -> list[float]:
        pc = self.plant.GetMyContextFromRoot(self.context)
        res = self.plant.get_contact_results_output_port().Eval(pc)
        return [abs(float(res.hydroelastic_contact_info(i).F_Ac_W().translational()[0]))
                for i in range(res.num_hydroelastic_contacts())]


@pytest.mark.parametrize("friction", [0.5, 0.8])
def test_coulomb_pinch_holds_two_mu_n(friction):
    from ncgrasp.station.hold.protocol import hold_direction

    scenario = load_scenario()
    rig = PinchRig(scenario, friction, squeeze=2e-5)   # a few newtons, as a fingertip squeezes
    rig.simulator.Initialize()
    rig.simulator.AdvanceTo(0.2)                     # settle (symmetric: the box stays centred)
    normals = rig.normal_forces()
    assert len(normals) == 2 and 1.0 < min(normals) <= max(normals) < 30.0
    N = float(np.mean(normals))
    capacity = 2.0 * friction * N
    rig.physics.weight = capacity / 3.0              # so the slip falls on the ramp, near 3 "weights"
    closed = rig.context.Clone()
    for d in ([0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [0.0, math.sqrt(0.5), math.sqrt(0.5)]):
        r = hold_direction(rig, closed, np.array(d))
        held = r["score"] * rig.physics.weight
        assert r["held_1w"] and r["t_slip"] is not None
        print(f"mu {friction}: N = {N:.2f} N per pad, held {held:.3f} N = {held / capacity:.3f} x 2 mu N")
        assert held == pytest.approx(capacity, rel=0.15), (d, held, capacity, N)


# --------------------------------------------------------------------------- the lab on real grasps
def _db_override(obj: str, planner: str) -> str:
    return f"grasp_db={GOLDEN_DBS / f'{obj}-{planner}.json'}"


def test_open_hand_holds_in_no_direction():
    from ncgrasp.station.hold.protocol import DIRECTIONS_H, measure_grasp
    from ncgrasp.station.hold.setup import HoldLab
    from ncgrasp.station.trial import load_database

    sc = load_scenario(None, ["object_name=bottle", "planner=random", _db_override("bottle", "random"),
                              "hand.finger_torque_limit={low: 0.0, high: 0.0}"])
    lab = HoldLab(sc)
    rec = load_database(sc).grasps[0]
    row = measure_grasp(lab, rec)
    assert row["status"] == "ok"
    assert len(row["hold"]) == len(DIRECTIONS_H) == 14
    assert [h["held_1w"] for h in row["hold"]] == [False] * 14
    assert row["physical_epsilon"] == 0.0 and row["holds_all"] is False
    # no torque: the fingers stay at the pre-shape, nothing touches the floating object
    assert row["realisation"]["flanges_touching"] == 0
    # ... and a free object under 1 weight (a = g) leaves the 5 mm ball in ~32 ms
    for h in row["hold"]:
        assert h["t_slip"] == pytest.approx(math.sqrt(2 * 0.005 / 9.81), abs=0.012)


def test_guarded_closing_runs_in_the_lab():
    """The lab closes with whatever ``hand.closing`` says, through the trial's run_closing:
    the guarded closing ends when its driver reports done, and each joint's motion after
    its flanges first touched is recorded."""
    from ncgrasp.station.hold.protocol import close, measure_grasp
    from ncgrasp.station.hold.setup import HoldLab
    from ncgrasp.station.trial import load_database

    sc = load_scenario(None, ["object_name=bottle", "planner=nc", _db_override("bottle", "nc"),
                              "hand.closing=guarded"])
    lab = HoldLab(sc)
    rec = load_database(sc).grasps[0]
    closed = close(lab, rec)
    assert closed["closing"].guarded and 0.0 < closed["t_closed"] <= sc.hand.guarded.timeout + 1e-9
    assert closed["t_closed"] == pytest.approx(closed["closing"].t_end)
    touched = [x for x in closed["joint_motion_after_touch"] if not math.isnan(x)]
    assert touched and all(x >= 0.0 for x in touched)
    row = measure_grasp(lab, rec, directions_H=np.array([[0.0, 0.0, 1.0]]))
    assert row["closing"]["guarded"] and row["closing"]["squeeze"]["status"]
    assert row["closing"]["duration"] == pytest.approx(closed["t_closed"])


def test_directions_are_the_axes_and_diagonals():
    from ncgrasp.station.hold.protocol import DIRECTIONS_H

    np.testing.assert_allclose(np.linalg.norm(DIRECTIONS_H, axis=1), 1.0)
    assert len({tuple(np.round(d, 9)) for d in DIRECTIONS_H}) == 14
    assert sum(np.count_nonzero(d) == 1 for d in DIRECTIONS_H) == 6
    assert sum(np.count_nonzero(d) == 3 for d in DIRECTIONS_H) == 8


def test_push_profile():
    from ncgrasp.station.hold.push import PushProfile

    p = PushProfile((1.0, 0.0, 0.0), 2.0, t_start=0.5)
    assert [p.weights(t) for t in (0.4, 0.5, 1.49, 1.5, 2.0, 6.0, 9.0)] == [0, 1, 1, 1, 2, 10, 10]
    assert p.t_cap == pytest.approx(0.5 + 1.0 + 4.5)


def test_select_grasps_top_then_seeded_random():
    from ncgrasp.station.hold.setup import select_grasps
    from ncgrasp.station.pick_candidates import RANKING
    from ncgrasp.station.trial import load_database

    sc = load_scenario(None, ["object_name=duck", "planner=nc", _db_override("duck", "nc")])
    db = load_database(sc)
    sel = select_grasps(db, sc, 5, seed=3)
    top = [r for g, _, r in sel if g == "top"]
    rand = [r for g, _, r in sel if g == "random"]
    assert len(top) == 5 and len(rand) == 5
    score = RANKING[sc.selection.ranking_metric]
    best = sorted(db.grasps, key=lambda r: (-score(r), r.id))[:5]
    assert [r.id for r in top] == [r.id for r in best]
    assert not {r.id for r in rand} & {r.id for r in top}
    assert [r.id for _, _, r in select_grasps(db, sc, 5, seed=3)] == [r.id for _, _, r in sel]
    assert [r.id for _, _, r in select_grasps(db, sc, 5, seed=4)] != [r.id for _, _, r in sel]


# --------------------------------------------------------------------------- statistics
def test_spearman_ci_matches_scipy_and_brackets():
    from scipy.stats import spearmanr

    rng = np.random.default_rng(0)
    x = rng.normal(size=40)
    y = x + rng.normal(scale=0.5, size=40)
    s = spearman_ci(x, y)
    assert s["rho"] == pytest.approx(spearmanr(x, y).statistic)
    assert s["ci_low"] < s["rho"] < s["ci_high"]
    assert spearman_ci(x, np.zeros(40))["rho"] is None


def _fake_row(i: int, metric: float, eps: float, fc: bool) -> dict:
    holds = eps >= 1.0
    fingers = [{"finger": k, "planned_flange": 2, "touching_flanges": [2] if holds else [],
                "planned_flange_touching": holds, "normal_force": 1.0,
                "contact_error_mm": float(i) if holds else None, "normal_error_deg": 1.0 if holds else None}
               for k in range(3)]
    real = {"fingers": fingers, "all_planned_touching": holds, "flanges_touching": 3 if holds else 0,
            "palm_touching": False, "object_shift_mm": 1.0, "object_rotation_deg": 1.0, "peak_shift_mm": 1.0,
            "object_speed_mm_s": 0.5, "object_com_speed_mm_s": 0.2, "max_slip_speed_mm_s": 0.1, "at_rest": holds}
    return {"id": i, "object": "duck", "planner": "nc", "group": "top", "rank": i, "status": "ok",
            "metrics": {"standard_l1": metric, "standard_vgws": metric ** 2, "nc_l1": -metric, "nc_vgws": 1.0,
                        "standard_force_closure": fc, "nc_force_closure": fc},
            "realisation": real, "hold": [{"held_1w": holds, "score": eps}] * 14,
            "physical_epsilon": eps, "holds_all": holds, "wall_s": 1.0}


def test_cell_summary_analytic():
    rows = [_fake_row(i, metric=float(i), eps=float(i) / 2.0, fc=i >= 5) for i in range(10)]
    s = cell_summary(rows)
    assert s["n_ok"] == 10 and s["holds_all"] == pytest.approx(0.8)       # eps >= 1 for i >= 2
    assert s["all_planned_touching"] == pytest.approx(0.8) and s["at_rest"] == pytest.approx(0.8)
    assert s["metrics"]["standard_l1"]["spearman"]["rho"] == pytest.approx(1.0)
    assert s["metrics"]["standard_vgws"]["spearman"]["rho"] == pytest.approx(1.0)
    assert s["metrics"]["nc_l1"]["spearman"]["rho"] == pytest.approx(-1.0)
    assert s["metrics"]["standard_l1"]["auc_holds_all"]["auc"] == pytest.approx(1.0)
    assert s["metrics"]["nc_l1"]["auc_holds_all"]["auc"] == pytest.approx(0.0)
    assert s["metrics"]["nc_vgws"]["auc_holds_all"]["auc"] == pytest.approx(0.5)   # constant: all ties
    # FC flag: holders are i = 2..9, FC is i >= 5: P(FC holder > non-holder) = (5 + 0.5 * 3) / 8
    assert s["auc_fc_flag"]["auc"] == pytest.approx((5 * 2 * 1.0 + 3 * 2 * 0.5) / 16)
    assert s["holds_all_fc"] == 1.0 and s["holds_all_not_fc"] == pytest.approx(3 / 5)
    assert s["contact_error_mm"][0] == pytest.approx(np.median(np.arange(2, 10)))
    assert s["contacts_missing"] == 6


# --------------------------------------------------------------------------- the command
def test_cli_small_run_outputs(tmp_path, capsys):
    from ncgrasp.experiments.cli import main

    out = tmp_path / "hold"
    # the DoraLogo's NC grasps at seed 0: both slip within 4 simulated s, so the run costs ~30 s
    # of CPU (bottle/random at seed 1, the earlier choice, ~70 s); what holds is other tests' matter
    rc = main(["hold-test", "--object", "doralogo", "--planner", "nc", "--grasps", "1", "--seed", "0",
               "--out", str(out), "--set", _db_override("doralogo", "nc"), "--set", "hand.closing=pd",
               "--no-progress", "--bench",
               "--name", "hold-smoke"])
    assert rc == 0
    rows = [json.loads(line) for line in (out / "hold.jsonl").read_text().splitlines()]
    assert [r["group"] for r in rows] == ["top", "random"]
    for r in rows:
        assert r["planner"] == "nc" and r["object"] == "doralogo" and r["status"] == "ok"
        assert set(r["metrics"]) >= {"standard_l1", "standard_vgws", "nc_l1", "nc_vgws", "standard_force_closure"}
        assert len(r["hold"]) == 14 and r["physical_epsilon"] == min(h["score"] for h in r["hold"])
        assert {"fingers", "all_planned_touching", "object_shift_mm", "at_rest"} <= set(r["realisation"])
        assert r["closing"]["guarded"] is False and r["closing"]["duration"] == pytest.approx(0.5)
    md = (out / "summary.md").read_text()
    assert "## doralogo × nc" in md and "holds 1 weight in all 14 directions" in md
    assert "| doralogo / nc | 2 (" in md
    for label in ("standard ε_L1", "standard V_GWS", "NC ε_L1", "NC V_GWS"):
        assert f"| {label} |" in md
    assert (out / "hold.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not (out / "hold.partial.jsonl").exists()
    assert (out / "hold-smoke.md").read_text().startswith("Command: `ncgrasp hold-test")
    assert json.loads((out / "hold-smoke.md.json").read_text())["name"] == "hold-smoke"
    text = capsys.readouterr().out
    assert "mean wall" in text and "load average" in text


@pytest.mark.parametrize("argv, message", [
    (["--object", "teapot", "--planner", "nc"], "unknown object"),
    (["--object", "box", "--planner", "nc"], "holds no grasps"),
    (["--object", "box", "--planner", "random", "--grasps", "0"], "--grasps"),
    (["--object", "box", "--planner", "random", "--set", "plant.nope=1"], "plant.nope"),
])
def test_cli_bad_input_exits_2(tmp_path, capsys, argv, message, monkeypatch):
    from ncgrasp.experiments.cli import main

    if "nc" in argv and "box" in argv:   # an empty NC database of a convex object, without a cache build
        monkeypatch.setenv("NCGRASP_CACHE_DIR", str(tmp_path / "cache"))
    rc = main(["hold-test", *argv, "--out", str(tmp_path / "o"), "--no-progress"])
    assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()   # (a cache build may log before it)
    assert err[-1].startswith("ncgrasp hold-test: error: ") and message in err[-1]


# --------------------------------------------------------------------------- the pinned diagnostic
def test_pinned_bound_in_free_space():
    """In the lab (no arm, no bin) only the fingers' torques squeeze the object: every loaded
    finger whose joints are off their limits sits at (or below) its Jacobian-transpose bound, none
    is pinned (a joint resting on its limit adds the limit's reaction); a doubled torque
    limit lowers every ratio; without motor torque only the joints' damping is left, far
    below the forces. The guarded closing commands each joint its balanced-squeeze torque, often
    far below the torque limit (a finger the balance needs little from: 0.04 of 0.25 N m), so
    the force's lower bound is taken against the bound of the finger's largest commanded squeeze
    torque: it is of that order (> 0.3 of it), i.e. the force comes from the finger's torque."""
    from ncgrasp.station.hold.protocol import close
    from ncgrasp.station.hold.setup import HoldLab
    from ncgrasp.models.hand_names import FINGER_JOINTS, HAND_JOINTS
    from ncgrasp.station.pinned import PINNED_FACTOR, PinnedProbe
    from ncgrasp.station.trial import load_database

    sc = load_scenario(None, ["object_name=bottle", "planner=nc", _db_override("bottle", "nc")])
    lab = HoldLab(sc)
    probe = PinnedProbe(lab.plant, lab.scene_graph, lab.hand)
    checked = 0

    def off_limits(finger: int) -> bool:
        """No joint of the finger rests on a joint limit (whose reaction, not a torque, would add force)."""
        for name in FINGER_JOINTS[finger]:
            joint = lab.plant.GetJointByName(name, lab.hand)
            q = joint.GetOnePosition(lab.plant_context)
            if min(q - joint.position_lower_limits()[0], joint.position_upper_limits()[0] - q) < 0.02:
                return False
        return True

    for rec in load_database(sc).grasps[:12]:  # a softer hold loads fewer fingers above 1 N per grasp
        if checked >= 3:
            break
        squeeze = close(lab, rec)["closing"].squeeze.tau             # (8,) N m, HAND_JOINTS order
        tau = lab.physics.torque_limit
        rows = probe.evaluate(lab.plant_context, tau)
        doubled = probe.evaluate(lab.plant_context, 2 * tau)
        no_motor = probe.evaluate(lab.plant_context, 0.0)
        for finger, (r, r2, r0) in enumerate(zip(rows, doubled, no_motor)):
            if r["force"] > 1.0 and off_limits(finger):
                checked += 1
                tau_sq = max(abs(squeeze[HAND_JOINTS.index(j)]) for j in FINGER_JOINTS[finger])
                commanded = probe.evaluate(lab.plant_context, tau_sq)[finger]
                assert r["ratio"] < PINNED_FACTOR, rows
                assert 0.3 < commanded["ratio"], (finger, tau_sq, commanded)
                assert r2["ratio"] < 0.8 * r["ratio"]
                assert r["bound"] == pytest.approx(r["force"] / r["ratio"])
                assert r0["ratio"] > 2 * PINNED_FACTOR
    assert checked >= 3


def test_report_merges_earlier_runs(tmp_path):
    from ncgrasp.experiments.cli import main

    runs = []
    for k, planner in enumerate(("nc", "random")):
        d = tmp_path / f"run{k}"
        d.mkdir()
        rows = [dict(_fake_row(i, metric=float(i), eps=float(i) / 2.0, fc=i >= 5), planner=planner) for i in range(6)]
        (d / "hold.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
        (d / "summary.md").write_text("# Hold test\n\nCommand: `ncgrasp hold-test --object duck`\nOverrides: none.\n")
        runs.append(str(d))
    out = tmp_path / "merged"
    assert main(["hold-test", "--report", *runs, "--out", str(out), "--name", "merged"]) == 0
    md = (out / "summary.md").read_text()
    assert "## duck × nc" in md and "## duck × random" in md and "Command: `ncgrasp hold-test --object duck`" in md
    assert "### duck × nc" in (out / "merged.md").read_text()
    assert len((out / "hold.jsonl").read_text().splitlines()) == 12
    assert main(["hold-test", "--report", str(tmp_path / "nope"), "--out", str(out)]) == 2
    assert main(["hold-test", "--out", str(out)]) == 2


def test_spearman_interval_needs_three_distinct_values():
    s = spearman_ci([0, 0, 0, 0, 1.0], [1, 2, 3, 4, 5])
    assert s["rho"] is not None and s["ci_low"] is None and "distinct" in s["reason"]


@pytest.mark.slow
def test_pool_rows_equal_in_process_rows(tmp_path):
    """--workers runs the grasps in the campaign engine's process pool: same rows (timings aside).
    Under the bodex protocol, which takes the same pool path (a TrialSpec per grasp, the
    protocol's trial function) at a fraction of the 14-direction protocol's cost on the real
    hand (about 70 s of CPU per grasp)."""
    from ncgrasp.experiments.cli import main

    base = ["hold-test", "--object", "bottle", "--planner", "random", "--grasps", "1", "--seed", "0",
            "--set", _db_override("bottle", "random"), "--no-progress", "--protocol", "bodex"]
    assert main(base + ["--out", str(tmp_path / "one")]) == 0
    assert main(base + ["--out", str(tmp_path / "pool"), "--workers", "2"]) == 0

    def rows(d):
        out = []
        for line in (tmp_path / d / "hold.jsonl").read_text().splitlines():
            r = json.loads(line)
            out.append({k: v for k, v in r.items() if not k.startswith(("wall", "cpu"))})
        return out

    assert rows("one") == rows("pool")


def _fake_hold_row(obj, planner, gid, holds, at_rest, fc=True):
    return {"object": obj, "planner": planner, "group": "top", "rank": gid, "id": gid, "status": "ok",
            "holds_all": holds, "physical_epsilon": 1.0 if holds else 0.0, "wall_s": 1.0,
            "hold": [{"held_1w": holds}],
            "metrics": {"standard_l1": 0.1, "standard_vgws": 0.1, "nc_l1": 0.1, "nc_vgws": 0.1,
                        "standard_force_closure": fc, "nc_force_closure": fc},
            "realisation": {"all_planned_touching": True, "flanges_touching": 3, "palm_touching": False,
                            "at_rest": at_rest, "object_shift_mm": 1.0, "object_rotation_deg": 1.0,
                            "object_speed_mm_s": 0.1, "object_com_speed_mm_s": 0.1, "max_slip_speed_mm_s": 0.1,
                            "fingers": [{"finger": 0, "planned_flange_touching": True, "contact_error_mm": 2.0,
                                         "normal_error_deg": 1.0}]}}


def test_hold_compare_puts_runs_side_by_side(tmp_path):
    """Two runs of the same grasps: one row per cell and run, and the totals."""
    from cli_helpers import compare_runs, compared_markdown, run_ncgrasp

    dirs = []
    for name, flags in (("a", [(True, True), (False, True)]), ("b", [(False, False), (False, False)])):
        d = tmp_path / name
        d.mkdir()
        rows = [_fake_hold_row("duck", "nc", i, h, r) for i, (h, r) in enumerate(flags)]
        (d / "hold.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
        (d / "summary.md").write_text(f"  - Overrides: hand.guarded.squeeze_hold_kp={name}.\n")
        dirs.append(str(d))
    md = compared_markdown("hold-test", dirs, tmp_path / "cmp", "hold-compare")
    assert f"| `{dirs[0]}`: hand.guarded.squeeze_hold_kp=a | 1 / 2 | 2 / 2 |" in md
    assert f"| `{dirs[1]}`: hand.guarded.squeeze_hold_kp=b | 0 / 2 | 0 / 2 |" in md
    assert md.count("| duck / nc |") == 2
    # different grasps cannot be compared
    (tmp_path / "b" / "hold.jsonl").write_text(json.dumps(_fake_hold_row("duck", "nc", 7, True, True)) + "\n")
    bad = compare_runs("hold-test", dirs, tmp_path / "cmp2")
    assert bad.returncode == 2 and "different grasps" in bad.stderr
    # ... unless asked for (databases of another hand): as many grasps of the same cells
    (tmp_path / "b" / "hold.jsonl").write_text("".join(
        json.dumps(_fake_hold_row("duck", "nc", i, False, True)) + "\n" for i in (7, 8)))
    other = run_ncgrasp("hold-test", "--compare", *dirs, "--different-grasps", "--out", tmp_path / "cmp3")
    assert other.returncode == 0, other.stderr
    md3 = (tmp_path / "cmp3" / "hold-compare.md").read_text()
    assert md3.startswith("The runs measured different grasps") and f"`{dirs[1]}`: hand.guarded.squeeze_hold_kp=b | 0 / 2 | 2 / 2 |" in md3
    (tmp_path / "b" / "hold.jsonl").write_text(json.dumps(_fake_hold_row("duck", "nc", 7, True, True)) + "\n")
    fewer = run_ncgrasp("hold-test", "--compare", *dirs, "--different-grasps", "--out", tmp_path / "cmp4")
    assert fewer.returncode == 2 and "different cells or numbers" in fewer.stderr
    alone = run_ncgrasp("hold-test", "--report", dirs[0], "--different-grasps", "--out", tmp_path / "cmp5")
    assert alone.returncode == 2 and "goes with --compare" in alone.stderr


def _finger_overlaps(lab) -> np.ndarray:
    """(3,) m, per finger the deepest overlap (<= 0) between the object and the links its flexion
    joints move, from Drake's signed distances in the lab's current context (independent of the
    pre-shape code)."""
    from ncgrasp.models.hand_names import CHAIN_LINKS, HELD_JOINTS, FINGER_JOINTS

    plant, pc, inspector = lab.plant, lab.plant_context, lab.scene_graph.model_inspector()
    finger_of = {int(plant.GetBodyByName(link, lab.hand).index()): f
                 for f, (joints, links) in enumerate(zip(FINGER_JOINTS, CHAIN_LINKS))
                 for j, link in zip(joints, links) if j not in HELD_JOINTS}
    obj = int(lab.obj_body.index())
    out = np.zeros(len(CHAIN_LINKS))
    query = plant.get_geometry_query_input_port().Eval(pc)
    for pair in query.ComputeSignedDistancePairwiseClosestPoints(0.0):
        bodies = [int(plant.GetBodyFromFrameId(inspector.GetFrameId(g)).index()) for g in (pair.id_A, pair.id_B)]
        if obj in bodies:
            for b in bodies:
                if b in finger_of:
                    out[finger_of[b]] = min(out[finger_of[b]], float(pair.distance))
    return out


def _set_hand(lab, q) -> None:
    for joint, angle in zip(lab.joints, q):
        joint.set_angle(lab.plant_context, float(angle))


@pytest.fixture(scope="module")
def bottle_nc_lab():
    """The hold lab on the pinned bottle x NC database, and per grasp of its first 60 whether the full
    approach pre-shape overlaps the object (by more than 1 mm, some finger) or is clear all along the
    straight path to the planned angles."""
    from ncgrasp.station.closing.command import approach_preshape
    from ncgrasp.station.hold.setup import HoldLab
    from ncgrasp.station.trial import load_database

    sc = load_scenario(None, ["object_name=bottle", "planner=nc", _db_override("bottle", "nc")])
    lab = HoldLab(sc)
    hooked, clear = [], []
    for rec in load_database(sc).grasps[:60]:
        lab.reset(rec)        # puts the object at its planned pose
        q_hand = np.asarray(rec.q_hand)
        q_app = approach_preshape(q_hand, sc, lab.lower, lab.upper)
        worst = []
        for u in np.linspace(0.0, 0.95, 12):
            _set_hand(lab, q_app + u * (q_hand - q_app))
            worst.append(_finger_overlaps(lab).min())
        if worst[0] < -1e-3:
            hooked.append(rec)
        elif min(worst) >= 0.0:
            clear.append(rec)
    return sc, lab, hooked, clear


def test_lab_starts_with_the_fingers_clear_of_the_object(bottle_nc_lab):
    """An NC finger 1 hooked on a concave edge swings its front link into the object when it opens
    (bottle x NC: 6.7 mm deep for one grasp), and the free object left the lab at 152 mm/s in the
    first 16 ms, before the closing began. The lab opens a finger only as far as it stays clear: on
    every grasp of the database's first 60 whose full pre-shape overlaps the object, each finger it
    opens at all is clear of the object, and the object is still at rest after 0.1 s; a grasp whose
    pre-shape is clear keeps it as is."""
    from ncgrasp.station.closing.command import approach_preshape

    sc, lab, hooked, clear = bottle_nc_lab
    assert hooked and clear, (len(hooked), len(clear))      # the scan found both kinds
    for rec in hooked[:4]:
        lab.reset(rec)
        opened = np.asarray(lab.open_fraction) > 0.0
        assert (np.asarray(lab.open_fraction) < 1.0).any(), rec.id
        assert (_finger_overlaps(lab)[opened] >= 0.0).all(), (rec.id, lab.open_fraction)
    lab.reset(hooked[0])
    lab.simulator.Initialize()
    lab.simulator.AdvanceTo(0.1)
    v = lab.plant.EvalBodySpatialVelocityInWorld(lab.plant_context, lab.obj_body).translational()
    assert np.linalg.norm(v) < 1e-3
    rec = clear[0]
    lab.reset(rec)
    np.testing.assert_allclose(lab.hand_q(), approach_preshape(np.asarray(rec.q_hand), sc, lab.lower, lab.upper))
    assert list(lab.open_fraction) == [1.0, 1.0, 1.0]


def test_lab_start_has_a_clear_path_to_the_planned_angles(bottle_nc_lab):
    """From the full approach pre-shape an NC finger 1 touched the bottle 0.26 rad before its planned
    angles (below the latch threshold) and set it drifting at 5 mm/s. From the lab's start, the
    straight joint-space path to the planned angles is clear of the object at 20 points short of the
    end, for every finger the lab opens (Drake signed distances), on the hooked grasps."""
    sc, lab, hooked, _ = bottle_nc_lab
    for rec in hooked[:4]:
        lab.reset(rec)
        q0, q_hand = lab.hand_q(), np.asarray(rec.q_hand)
        opened = np.asarray(lab.open_fraction) > 0.0
        for u in np.linspace(0.0, 0.95, 20):
            _set_hand(lab, q0 + u * (q_hand - q0))
            assert (_finger_overlaps(lab)[opened] >= 0.0).all(), (rec.id, u)
