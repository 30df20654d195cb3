"""Bad input over every subcommand, generated from the CLI's own parser (issue 27).

Every option declared with a kind (``ncgrasp.experiments.options``) gets its bad values:

- a path: missing, a directory for a file, a file for a directory, empty, binary,
  truncated JSON, JSON of the wrong shape, a device, a symbolic link, a read-only
  directory -- those that apply to its role (input, output, update), node (file,
  directory) and format (:data:`SKIP` says why the others do not);
- a count: 0 (where 0 is below its bounds), -1, huge (one above its bound);
- a seed: -1, 2^32; a seed list: also one seed more than its bound;
- a list: an item given twice (a path spelled two ways);

plus issue 27's 21 reproductions, one named case each (:data:`REPROS`).  Every case runs
the real command in this process (``main(argv)``, with ``$NCGRASP_CACHE_DIR`` pointed at an
empty directory) and must give exit status 2, exactly one line on stderr naming the bad
value, no traceback, nothing on stdout, and leave nothing behind: the working directory,
the fixtures and the cache are byte for byte, mode for mode, as they were.

A subcommand listed by ``ncgrasp --help`` without cases fails the test; a new subcommand
is covered once its options declare their kinds (its base command line is derived from its
required options, or given in :data:`BASE`).
"""
from __future__ import annotations

import importlib.util
import json
import os
import re
import shutil
import stat
from pathlib import Path

import pytest
import trimesh

from bad_input_cases import (BINARY, CASE_TIMEOUT_S, CASES, COMMANDS, GRASP, IS_ROOT, PARSER, TRUNCATED, Case,
                             base_for, check_case, device, flag_of, read_only, run_main)
from ncgrasp.experiments import cli
from ncgrasp.experiments.options import iter_options, kind_of
from ncgrasp.experiments.paper.table2 import CampaignConfig, run_campaign

TESTS = Path(__file__).resolve().parent
GOLDEN_DB = TESTS / "golden" / "regression_dbs" / "duck-nc.json"


# ------------------------------------------------------------------ issue 27's 21 reproductions

def _copy(F: Path, name: str, d: Path, to: str) -> Path:
    shutil.copytree(F / name, d / to)
    return d / to


def _with_main(F, name, d, to, main, data: bytes) -> Path:
    run = _copy(F, name, d, to)
    (run / main).write_bytes(data)
    return run


def _mixed_fingerprints(F, d) -> list[str]:
    run = _copy(F, "camp", d, "mix")
    rows = [json.loads(x) for x in (run / "trials.jsonl").read_text().splitlines()]
    rows[1]["fingerprint"] = "0" * 16
    (run / "trials.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    return ["lift-test", "--from", str(run), "--out", "out", "--no-progress"]


def _other_campaign_json(F, d) -> Path:
    run = _copy(F, "camp", d, "t")
    stored = json.loads((run / "campaign.json").read_text())
    (run / "campaign.json").write_text(json.dumps(dict(stored, digest="f" * 16)))
    return run


def _sidecar(d, name: str, data: bytes | None) -> str:
    (d / f"{name}.md").write_text("| a |\n|---|\n| 1 |\n")
    if data is None:
        (d / f"{name}.md.json").mkdir()
    else:
        (d / f"{name}.md.json").write_bytes(data)
    return str(d / f"{name}.md")


def _t2_fake(out, *more) -> list[str]:
    return ["table2", "--trial-fn", "campaign_fakes:fake_trial", "--objects", "duck", "--planners", "nc", "random",
            "--trials", "2", "--workers", "1", "--no-progress", "--out", str(out), *more]


def _still(kind: str, name: str):
    """After the run: ``d/name`` is still a device / a symbolic link."""
    def check(d, F):
        mode = os.lstat(d / name).st_mode
        assert (stat.S_ISCHR(mode) if kind == "device" else stat.S_ISLNK(mode)), f"{name} was replaced"
    return check


def _hide_open3d(monkeypatch):
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "open3d" else real(name, *a))


def _symlinked_page(d, F):
    (d / "target.md").write_text("# keep me\n")
    os.symlink(d / "target.md", d / "link.md")
    return ["docs-sync", "--page", str(d / "link.md"), f"{F}/res.md"]


def _binary_results(d, F) -> str:
    (d / "bin.md").write_bytes(BINARY)
    shutil.copy(F / "res.md.json", d / "bin.md.json")
    return str(d / "bin.md")


def _repro(id_, argv, must, must_not=(), max_s=CASE_TIMEOUT_S, check=None, patch=None) -> Case:
    return Case(f"issue27-{id_}", ("repro",), "", lambda d, F: argv(d, F), must=tuple(must),
                must_not=tuple(must_not), base={"patch": patch}, max_s=max_s, check=check)


HOLD_BIN = lambda F, d, to="hb": _with_main(F, "hold", d, to, "hold.jsonl", BINARY)  # noqa: E731
LIFT = lambda F, d, data: _with_main(F, "lift", d, "lc", "lift.jsonl", data)  # noqa: E731
BAD_LOG = lambda F, d, data: _with_main(F, "camp", d, "bad", "trials.jsonl", data)  # noqa: E731
SUMMARY = lambda F, d, data: _with_main(F, "camp", d, "run", "summary.json", data)  # noqa: E731

REPROS = [
    _repro("01a-docs-sync-page-a-device", lambda d, F: ["docs-sync", "--page", device(d), f"{F}/res.md"],
           ["not a regular file"], check=_still("device", "null") if IS_ROOT else None),
    _repro("01b-docs-sync-page-a-symlink", _symlinked_page, ["link.md", "symbolic link"],
           check=_still("link", "link.md")),
    _repro("02-hold-test-report-the-same-run-twice",
           lambda d, F: ["hold-test", "--report", f"{F}/hold", f"{F}/hold", "--out", "out"], ["--report", "twice"]),
    _repro("03a-compare-runs-empty-log", lambda d, F: ["compare-runs", str(BAD_LOG(F, d, b"")), f"{F}/camp"],
           ["bad/trials.jsonl", "no readable trial row"]),
    _repro("03b-compare-runs-binary-log", lambda d, F: ["compare-runs", str(BAD_LOG(F, d, BINARY)), f"{F}/camp"],
           ["bad/trials.jsonl"]),
    _repro("03c-compare-runs-truncated-log",
           lambda d, F: ["compare-runs", str(BAD_LOG(F, d, TRUNCATED["jsonl"])), f"{F}/camp"],
           ["bad/trials.jsonl", "torn"]),
    _repro("03d-compare-runs-array-log", lambda d, F: ["compare-runs", str(BAD_LOG(F, d, b"[1,2]\n")), f"{F}/camp"],
           ["bad/trials.jsonl", "line 1"]),
    _repro("04-lift-test-from-a-log-of-two-fingerprints", lambda d, F: _mixed_fingerprints(F, d), ["mixes campaigns"]),
    _repro("05-hold-test-grasps-1e9", lambda d, F: ["hold-test", "--object", "box", "--planner", "random",
                                                     "--grasps", "1000000000", "--out", "out"], ["--grasps", "5000"]),
    _repro("06-bench-perception-seeds-0-99999999",
           lambda d, F: ["bench-perception", "--objects", "box", "--seeds", "0-99999999", "--out", "out"],
           ["--seeds", "at most 1000"]),
    _repro("07-piece-fill-grasps-1e9", lambda d, F: ["piece-fill", "--objects", "box", "--grasps", "1000000000"],
           ["--grasps", "10000"]),
    _repro("08a-compare-tables-binary-summary",
           lambda d, F: ["compare-tables", str(SUMMARY(F, d, BINARY)), "--out", "out"], ["run/summary.json"]),
    _repro("08b-compare-tables-array-summary",
           lambda d, F: ["compare-tables", str(SUMMARY(F, d, b"[]")), "--out", "out"], ["run/summary.json"]),
    _repro("08c-compare-tables-empty-object-summary",
           lambda d, F: ["compare-tables", str(SUMMARY(F, d, b"{}")), "--out", "out"], ["run/summary.json"]),
    _repro("09a-docs-sync-page-a-directory",
           lambda d, F: (d / "adir").mkdir() or ["docs-sync", "--page", str(d / "adir"), f"{F}/res.md"], ["adir"]),
    _repro("09b-docs-sync-page-in-proc", lambda d, F: ["docs-sync", "--page", "/proc/x", f"{F}/res.md"], ["/proc/x"]),
    _repro("09c-docs-sync-page-in-a-read-only-directory",
           lambda d, F: ["docs-sync", "--page", read_only(d, "page.md"), f"{F}/res.md"], ["page.md"]),
    _repro("09d-docs-sync-sidecar-an-array",
           lambda d, F: ["docs-sync", "--page", "p.md", _sidecar(d, "s", b"[1]")], ["s.md.json"]),
    _repro("09e-docs-sync-sidecar-a-directory",
           lambda d, F: ["docs-sync", "--page", "p.md", _sidecar(d, "s", None)], ["s.md.json"]),
    _repro("10a-table2-report-only-log-a-directory",
           lambda d, F: (_copy(F, "camp", d, "t") / "trials.jsonl").unlink() or (d / "t" / "trials.jsonl").mkdir()
           or _t2_fake(d / "t", "--report-only"), ["t/trials.jsonl", "directory"]),
    _repro("10b-table2-resume-log-a-directory",
           lambda d, F: (_copy(F, "camp", d, "t") / "trials.jsonl").unlink() or (d / "t" / "trials.jsonl").mkdir()
           or _t2_fake(d / "t", "--resume"), ["t/trials.jsonl", "directory"]),
    _repro("11-table2-record-with-replays-a-file",
           lambda d, F: (d / "t11").mkdir() or (d / "t11" / "replays").write_text("") or
           ["table2", "--objects", "duck", "--planners", "nc", "--trials", "1", "--workers", "1", "--no-progress",
            "--grasp-db-dir", f"{F}/dbs", "--record", "first:1", "--out", str(d / "t11")], ["t11/replays"]),
    _repro("12a-lift-test-from-a-binary-log",
           lambda d, F: ["lift-test", "--from", str(BAD_LOG(F, d, BINARY)), "--out", "out"], ["bad/trials.jsonl"]),
    _repro("12b-lift-test-compare-a-binary-lift-jsonl",
           lambda d, F: ["lift-test", "--compare", str(LIFT(F, d, BINARY)), f"{F}/lift", "--out", "out"],
           ["lc/lift.jsonl"]),
    _repro("12c-lift-test-compare-a-truncated-lift-jsonl",
           lambda d, F: ["lift-test", "--compare", str(LIFT(F, d, TRUNCATED["jsonl"])), f"{F}/lift", "--out", "out"],
           ["lc/lift.jsonl"]),
    _repro("12d-lift-test-compare-an-array-lift-jsonl",
           lambda d, F: ["lift-test", "--compare", str(LIFT(F, d, b"[1]\n")), f"{F}/lift", "--out", "out"],
           ["lc/lift.jsonl", "line 1"]),
    _repro("13-lift-test-name-dot-dot", lambda d, F: ["lift-test", "--from", f"{F}/camp", "--name", "../x",
                                                       "--out", "out"], ["--name", "../x"], max_s=10),
    _repro("14a-hold-test-report-a-binary-hold-jsonl",
           lambda d, F: ["hold-test", "--report", str(HOLD_BIN(F, d)), "--out", "out"], ["hb/hold.jsonl"]),
    _repro("14b-hold-test-compare-a-binary-hold-jsonl",
           lambda d, F: ["hold-test", "--compare", str(HOLD_BIN(F, d)), f"{F}/hold", "--out", "out"],
           ["--compare", "hb/hold.jsonl"], must_not=["--report"]),
    _repro("15-perceive-out-a-read-only-directory",
           lambda d, F: ["perceive", "--object", "box", "--out", read_only(d, "out")], ["--out"], max_s=10),
    _repro("16a-diagnose-ik-seeds-minus-1", lambda d, F: ["diagnose-ik", "--objects", "box", "--planners", "random",
                                                           "--seeds", "-1", "--out", "out"], ["--seeds", "-1"]),
    _repro("16b-diagnose-ik-set-an-unknown-key",
           lambda d, F: ["diagnose-ik", "--objects", "box", "--planners", "random", "--seeds", "1",
                         "--set", "nosuch=1", "--out", "out"], ["nosuch"]),
    _repro("16c-diagnose-ik-set-ik-num-seeds-0",
           lambda d, F: ["diagnose-ik", "--objects", "box", "--planners", "random", "--seeds", "1",
                         "--set", "ik.num_seeds=0", "--out", "out"], ["ik.num_seeds"]),
    _repro("17-bench-perception-open3d-without-the-extra",
           lambda d, F: ["bench-perception", "--objects", "box", "--seeds", "0", "--backends", "open3d",
                         "--out", "out"], ["open3d", "ncgrasp[perception-compare]"], max_s=10, patch=_hide_open3d),
    _repro("18a-trial-set-planner-against-planner",
           lambda d, F: ["trial", "--object", "duck", "--planner", "nc", "--set", "planner=random"],
           ["--set planner", "--planner"]),
    _repro("18b-trial-set-object-name-against-object",
           lambda d, F: ["trial", "--object", "duck", "--planner", "nc", "--set", "object_name=bottle"],
           ["--set object_name", "--object"]),
    _repro("19-hold-test-compare-name-summary-into-a-run",
           lambda d, F: ["hold-test", "--compare", str(_copy(F, "hold", d, "A")), str(_copy(F, "hold", d, "B")),
                         "--name", "summary", "--out", str(d / "A")], ["--name", "summary"]),
    _repro("20a-piece-fill-objects-duck-duck", lambda d, F: ["piece-fill", "--objects", "duck", "duck"],
           ["--objects", "twice"]),
    _repro("20b-diagnose-ik-seeds-1-1", lambda d, F: ["diagnose-ik", "--objects", "box", "--planners", "random",
                                                       "--seeds", "1,1", "--out", "out"], ["--seeds", "twice"]),
    _repro("20c-perceive-seed-2-to-the-32",
           lambda d, F: ["perceive", "--object", "box", "--seed", str(2 ** 32), "--out", "out"], ["--seed", "2^32"]),
    _repro("20d-diagnose-ik-seed-2-to-the-32",
           lambda d, F: ["diagnose-ik", "--objects", "box", "--planners", "random", "--seeds", str(2 ** 32),
                         "--out", "out"], ["--seeds", "2^32"]),
    _repro("20e-bench-perception-seed-2-to-the-32",
           lambda d, F: ["bench-perception", "--objects", "box", "--seeds", str(2 ** 32), "--out", "out"],
           ["--seeds", "2^32"]),
    _repro("21a-lift-test-limit-1e9-names-the-cap",
           lambda d, F: ["lift-test", "--from", f"{F}/camp", "--limit", "1000000000", "--out", "out"],
           ["--limit", "100000"], must_not=[">= 1"]),
    _repro("21b-table2-resume-another-campaigns-log-names-campaign-json-truly",
           lambda d, F: _t2_fake(_other_campaign_json(F, d), "--resume", "--seed", "7"),
           ["campaign.json holds another fingerprint", "f" * 16], must_not=["missing"]),
    _repro("21c-hold-test-compare-errors-say-compare",
           lambda d, F: (d / "nohold").mkdir() or ["hold-test", "--compare", str(d / "nohold"), f"{F}/hold",
                                                   "--out", "out"], ["--compare", "nohold/hold.jsonl"],
           must_not=["--report"]),
    _repro("21d-lift-test-compare-an-empty-lift-jsonl",
           lambda d, F: ["lift-test", "--compare", str(LIFT(F, d, b"")), f"{F}/lift", "--out", "out"],
           ["lc/lift.jsonl", "no rows"], must_not=["different trials"]),
    _repro("21e-docs-sync-decode-error-names-the-file",
           lambda d, F: ["docs-sync", "--page", "p.md", _binary_results(d, F)], ["bin.md", "UTF-8"]),
]


# ------------------------------------------------------------------ fixtures and the runner

def _hold_row(gid: int, holds: bool) -> dict:
    return {"object": "duck", "planner": "nc", "group": "top", "rank": gid, "id": gid, "status": "ok",
            "holds_all": holds, "physical_epsilon": 1.0 if holds else 0.0, "wall_s": 1.0, "hold": [{"held_1w": holds}],
            "metrics": {"standard_l1": 0.1 * gid, "standard_vgws": 0.1, "nc_l1": 0.1, "nc_vgws": 0.1,
                        "standard_force_closure": True, "nc_force_closure": True},
            "realisation": {"all_planned_touching": True, "flanges_touching": 3, "palm_touching": False,
                            "at_rest": holds, "object_shift_mm": 1.0, "object_rotation_deg": 1.0,
                            "object_speed_mm_s": 0.1, "object_com_speed_mm_s": 0.1, "max_slip_speed_mm_s": 0.1,
                            "fingers": [{"finger": 0, "planned_flange_touching": True, "contact_error_mm": 2.0,
                                         "normal_error_deg": 1.0}]}}


def _lift_row(tid: str, status: str) -> dict:
    obj, planner, _ = tid.split("/")
    return {"trial_id": tid, "object": obj, "planner": planner, "station_outcome": "success", "status": status,
            "slip": {"time_of_loss": None, "max_distance": 0.0, "max_angle_deg": 0.0, "finite": True},
            "realisation": {"at_rest": True, "all_planned_touching": True, "fingers": [{"contact_error_mm": 1.0}]},
            "cpu_s": 1.0}


@pytest.fixture(scope="module")
def F(tmp_path_factory) -> Path:
    """The valid inputs every base command line refers to (read-only for the cases)."""
    f = tmp_path_factory.mktemp("fixtures")
    (f / "grasps.jsonl").write_text(json.dumps(GRASP) + "\n")
    shutil.copy(GOLDEN_DB, f / "db.json")
    (f / "dbs").mkdir()
    shutil.copy(GOLDEN_DB, f / "dbs" / "duck-nc.json")
    trimesh.creation.box((0.08, 0.08, 0.08)).export(f / "box.stl")
    (f / "scenario.yaml").write_text("plant:\n  time_step: 0.002\n")
    (f / "page.md").write_text("# A page\n")
    (f / "res.md").write_text("| a |\n|---|\n| 1 |\n")
    (f / "res.md.json").write_text(json.dumps({"name": "res", "command": "ncgrasp x", "commit": "abc",
                                               "date": "2026-01-01"}))
    (f / "hold").mkdir()
    (f / "hold" / "hold.jsonl").write_text("".join(json.dumps(_hold_row(i, i % 2 == 0)) + "\n" for i in range(2)))
    (f / "hold" / "summary.md").write_text("# Hold test\n\nOverrides: none.\n")
    for name in ("lift", "lift2"):
        (f / name).mkdir()
        (f / name / "lift.jsonl").write_text(json.dumps(_lift_row("duck/nc/0000", "held")) + "\n")
    run_campaign(CampaignConfig(objects=("duck",), planners=("nc", "random"), n_trials=2, master_seed=0,
                                out=f / "camp", workers=1, trial_fn="campaign_fakes:fake_trial", timeout_s=120.0),
                 progress=False)
    shutil.copytree(f / "camp", f / "camp2")
    return f


# ------------------------------------------------------------------ the tests

def _help_commands() -> list[str]:
    """The subcommands ``ncgrasp --help`` lists."""
    rc, out, _, _ = run_main(["--help"])
    assert rc == 0
    section = out.split("positional arguments:", 1)[1].split("options:", 1)[0]
    return re.findall(r"^    (\S+)", section, re.M)


def test_every_subcommand_listed_by_help_has_cases():
    listed = _help_commands()
    assert set(cli.SUBCOMMANDS) <= set(listed), "ncgrasp --help lists every subcommand"
    covered = {c.cmd[0] for c in CASES}
    missing = sorted(set(listed) - covered)
    assert not missing, f"subcommands without bad-input cases (declare their options' kinds): {missing}"
    for cmd in COMMANDS:  # every command line the cases change is valid enough to be derived
        base_for(cmd)
    assert len(REPROS) >= 21 and {c.id.split("-")[1][:2] for c in REPROS} == {f"{i:02d}" for i in range(1, 22)}


#: a value-taking option not declared with a kind must not look like a path or a count
_PATHISH = re.compile(r"(^|_)(out|output|input|dir|file|db|mesh|page|json|scenario|source|report|compare|runs?|"
                      r"results?|run_[ab]|hold_dir|grasp_db_dir)($|_)")


def test_every_path_or_count_option_declares_its_kind():
    undeclared = []
    for cmd, _, a in iter_options(PARSER):
        if not cmd or a.nargs == 0 or kind_of(a) is not None or a.choices:
            continue
        metavar = str(a.metavar or "")
        if a.type is int or _PATHISH.search(a.dest) or re.search(r"DIR|FILE|\.md|\.html", metavar):
            undeclared.append(f"{' '.join(cmd)} {flag_of(a)}")
    assert not undeclared, f"declare these with ncgrasp.experiments.options: {undeclared}"


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_bad_input_is_refused_in_one_line(case, F, tmp_path, monkeypatch):
    d = tmp_path / "case"
    d.mkdir()
    check_case(case, d, F, monkeypatch)


@pytest.mark.parametrize("case", REPROS, ids=[c.id for c in REPROS])
def test_issue27_reproduction(case, F, tmp_path, monkeypatch):
    d = tmp_path / "case"
    d.mkdir()
    check_case(case, d, F, monkeypatch)


def test_issue27_21f_the_report_names_what_campaign_json_holds(F, tmp_path, monkeypatch):
    """The report says "(campaign.json)" only when campaign.json holds the rows' fingerprint."""
    monkeypatch.chdir(tmp_path)
    texts = {}
    for variant in ("same", "other", "none"):
        run = shutil.copytree(F / "camp", tmp_path / variant)
        if variant == "other":
            stored = json.loads((run / "campaign.json").read_text())
            (run / "campaign.json").write_text(json.dumps(dict(stored, digest="f" * 16)))
        if variant == "none":
            (run / "campaign.json").unlink()
        rc, _, err, _ = run_main(_t2_fake(run, "--report-only"))
        assert rc == 0, err
        texts[variant] = (run / "table2.md").read_text()
    digest = json.loads((F / "camp" / "campaign.json").read_text())["digest"]
    assert f"`{digest}` (campaign.json;" in texts["same"]
    assert f"`{digest}` (campaign.json holds another fingerprint, {'f' * 16};" in texts["other"]
    assert f"`{digest}` (no readable campaign.json;" in texts["none"]
