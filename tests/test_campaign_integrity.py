"""Campaign integrity (docs/reliability.md): the fingerprint every row carries,
``--resume`` refusing another campaign, the retry rule for error rows,
unreadable log lines kept in ``trials.rejected.jsonl``, and an interrupted
(SIGINT) campaign resumed to exactly the uninterrupted result set."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import pytest

from ncgrasp.experiments.campaign import fingerprint as fpm
from ncgrasp.experiments.campaign.resume import check_fingerprints
from ncgrasp.experiments.campaign.rows import rerun_on_resume, row_key
from ncgrasp.experiments.errors import UsageError
from ncgrasp.experiments.campaign.results_log import read_rows
from ncgrasp.experiments.paper.table2 import CampaignConfig, run_campaign

TESTS = Path(__file__).resolve().parent
REPO = TESTS.parent
ENV = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), str(TESTS)]))


def _cfg(out, **kw):
    base = dict(objects=("duck", "bottle"), planners=("nc", "random"), n_trials=3, master_seed=5,
                out=Path(out), workers=2, trial_fn="campaign_fakes:fake_trial", timeout_s=60.0)
    return CampaignConfig(**(base | kw))


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("reference")
    run = run_campaign(_cfg(out), progress=False)
    return out, {row_key(r) for r in run.rows}


def _table2(*args, **kw):
    return subprocess.run([sys.executable, "-m", "ncgrasp.experiments.cli", "table2", "--no-progress", *args],
                          env=kw.pop("env", ENV), capture_output=True, text=True, timeout=300, **kw)


def test_every_row_carries_the_fingerprint_stored_in_campaign_json(reference):
    out, _ = reference
    stored = json.loads((out / "campaign.json").read_text())
    assert stored["digest"] == fpm.digest(stored["fingerprint"])
    rows = read_rows(out / "trials.jsonl")
    assert len(rows) == 12 and {r["fingerprint"] for r in rows} == {stored["digest"]}
    fp = stored["fingerprint"]
    assert fp["master_seed"] == 5 and fp["trial_function"]["path"] == "campaign_fakes:fake_trial"
    assert fp["scenario"]["object"]["friction"] == {"low": 0.5, "high": 0.7}  # the resolved defaults
    assert "object_name" not in fp["scenario"] and fp["databases"] == {}
    assert fp["code"]["version"] and "git_commit" in fp["code"]
    assert json.loads((out / "summary.json").read_text())["campaign"]["fingerprint"] == stored["digest"]


def test_code_version_names_the_git_commit_in_a_checkout():
    import ncgrasp.experiments

    head = subprocess.run(["git", "-C", str(REPO), "rev-parse", "HEAD"], capture_output=True, text=True)
    if head.returncode != 0:
        pytest.skip(f"{REPO} is not a git checkout (git rev-parse: {head.stderr.strip()})")
    installed = Path(ncgrasp.experiments.__file__).resolve()
    if REPO / "experiments" not in installed.parents:  # e.g. .ci/run's non-editable install
        assert fpm.code_part()["git_commit"] is None  # an installed copy is not the checkout's commit
        return
    assert fpm.code_part()["git_commit"] == head.stdout.strip()


def test_fingerprint_differences_name_the_keys():
    a = {"scenario": {"object": {"friction": {"low": 0.5, "high": 0.7}}}, "master_seed": 1}
    b = {"scenario": {"object": {"friction": {"low": 1.0, "high": 0.7}}}, "master_seed": 2}
    assert fpm.differences(a, b) == ["master_seed (1 -> 2)", "scenario.object.friction.low (0.5 -> 1.0)"]
    assert fpm.describe_differences(a, b, limit=1) == "master_seed (1 -> 2) and 1 more"
    assert fpm.digest(a) != fpm.digest(b) and fpm.digest(a) == fpm.digest(json.loads(json.dumps(a)))


def _fp_with_cells(*cells, seed=0, n_grasps=10):
    dbs = {c: {"object": c.split("/")[0], "planner": c.split("/")[1], "n_grasps": n_grasps} for c in cells}
    return fpm.make_fingerprint({"object": {"mass": 0.1}}, {"path": "m:f", "source_sha256": "s"}, dbs,
                                {"package": "ncgrasp", "source_sha256": "c", "git_commit": "x"}, seed)


def test_a_resume_over_other_cells_is_refused_saying_so(tmp_path):
    """The databases part holds every cell, so resuming a 3-object folder with one object is
    another campaign; the refusal says it is the cells, not a changed setting."""
    whole = _fp_with_cells("duck/nc", "doralogo/nc", "doralogo/random")
    part = _fp_with_cells("doralogo/nc", "doralogo/random")
    said = fpm.cell_mismatch(whole, part)
    assert said is not None and "--objects and --planners" in said
    assert "duck/nc" in said.split("this campaign's")[0] and "duck/nc" not in said.split("this campaign's")[1]
    assert fpm.cell_mismatch(whole, whole) is None  # the same cells: nothing to say
    assert fpm.cell_mismatch(whole, _fp_with_cells("doralogo/nc", seed=1)) is None  # another seed too
    assert fpm.cell_mismatch(whole, _fp_with_cells("doralogo/nc", n_grasps=11)) is None  # another database
    log = tmp_path / "trials.jsonl"
    log.write_text(json.dumps({"trial_id": "duck/nc/0000", "fingerprint": fpm.digest(whole)}) + "\n")
    (tmp_path / fpm.FINGERPRINT_FILE).write_text(json.dumps({"digest": fpm.digest(whole), "fingerprint": whole}))
    with pytest.raises(UsageError, match="resume with the same --objects and --planners"):
        check_fingerprints(read_rows(log), log, SimpleNamespace(digest=fpm.digest(part), fingerprint=part))
    check_fingerprints(read_rows(log), log, SimpleNamespace(digest=fpm.digest(whole), fingerprint=whole))


def test_resume_with_a_changed_override_is_refused_naming_it(tmp_path):
    out = tmp_path / "o"
    first = _table2("--trial-fn", "campaign_fakes:fake_trial", "--objects", "duck", "--trials", "1",
                    "--workers", "1", "--out", str(out))
    assert first.returncode == 0, first.stderr
    log = (out / "trials.jsonl").read_bytes()
    again = _table2("--trial-fn", "campaign_fakes:fake_trial", "--objects", "duck", "--trials", "2",
                    "--workers", "1", "--out", str(out), "--resume",
                    "--set", "object.friction.low=1.0", "--set", "object.friction.high=1.0")
    assert again.returncode == 2
    lines = again.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in again.stderr, again.stderr
    assert "scenario.object.friction.high (0.7 -> 1.0)" in lines[0]
    assert "scenario.object.friction.low (0.5 -> 1.0)" in lines[0]
    assert (out / "trials.jsonl").read_bytes() == log  # nothing appended, nothing repaired


def test_resume_of_a_log_without_fingerprints_is_refused(reference, tmp_path):
    out, _ = reference
    rows = [json.loads(l) for l in (out / "trials.jsonl").read_text().splitlines()]
    (tmp_path / "trials.jsonl").write_text("".join(json.dumps({k: v for k, v in r.items() if k != "fingerprint"})
                                                   + "\n" for r in rows))
    with pytest.raises(UsageError, match="carries no campaign fingerprint"):
        run_campaign(_cfg(tmp_path, resume=True), progress=False)


def test_resume_after_a_configuration_error_reruns_those_trials(reference, monkeypatch, tmp_path):
    _, ref_keys = reference
    cfg = _cfg(tmp_path, trial_fn="campaign_fakes:env_broken_trial")
    monkeypatch.setenv("NCGRASP_FAKE_BROKEN", "1")  # index 1 of every cell cannot find its file
    broken = run_campaign(cfg, progress=False)
    errors = [r for r in broken.rows if r["outcome"] == "error"]
    assert len(errors) == 4 and all(r["engine_error"]["kind"] == "exception" for r in errors)
    assert all(rerun_on_resume(r) for r in errors)
    monkeypatch.delenv("NCGRASP_FAKE_BROKEN")  # the configuration is fixed
    fixed = run_campaign(dataclass_replace(cfg, resume=True), progress=False)
    assert fixed.new_rows == 4 and fixed.rerun == 4 and fixed.skipped == 8
    assert {row_key(r) for r in fixed.rows} == ref_keys  # = the campaign that never broke
    assert len(read_rows(tmp_path / "trials.jsonl")) == 12
    retried = [json.loads(l) for l in (tmp_path / "trials.retried.jsonl").read_text().splitlines()]
    assert sorted(r["trial_id"] for r in retried) == sorted(r["trial_id"] for r in errors)
    again = run_campaign(dataclass_replace(cfg, resume=True), progress=False)
    assert again.new_rows == 0 and again.rerun == 0  # nothing left to retry


def test_a_physics_divergence_is_kept_unless_retry_errors(monkeypatch, tmp_path):
    cfg = _cfg(tmp_path, trial_fn="campaign_fakes:env_diverging_trial", objects=("duck",))
    monkeypatch.setenv("NCGRASP_FAKE_DIVERGE", "2")
    first = run_campaign(cfg, progress=False)
    diverged = [r for r in first.rows if r["outcome"] == "error"]
    assert len(diverged) == 2 and all(r["trial_error"]["kind"] == "diverged" for r in diverged)
    assert not any(rerun_on_resume(r) for r in diverged) and all(rerun_on_resume(r, True) for r in diverged)
    kept = run_campaign(dataclass_replace(cfg, resume=True), progress=False)
    assert kept.new_rows == 0 and sum(r["outcome"] == "error" for r in kept.rows) == 2
    monkeypatch.delenv("NCGRASP_FAKE_DIVERGE")
    retried = run_campaign(dataclass_replace(cfg, resume=True, retry_errors=True), progress=False)
    assert retried.new_rows == 2 and retried.rerun == 2
    assert not any(r["outcome"] == "error" for r in retried.rows)


def test_retry_rule_truth_table():
    ok = {"outcome": "success", "engine_error": None, "trial_error": None}
    engine = {"outcome": "error", "engine_error": {"kind": "crash"}, "trial_error": None}
    raised = {"outcome": "error", "engine_error": None, "trial_error": {"kind": "exception"}}
    unknown = {"outcome": "error", "engine_error": None, "trial_error": None}
    diverged = {"outcome": "error", "engine_error": None, "trial_error": {"kind": "diverged"}}
    assert [rerun_on_resume(r) for r in (ok, engine, raised, unknown, diverged)] == [False, True, True, True, False]
    assert [rerun_on_resume(r, True) for r in (ok, engine, raised, unknown, diverged)] == [False, True, True, True, True]


def test_a_garbage_middle_line_lands_in_the_rejected_file(reference, tmp_path, capsys):
    ref_out, ref_keys = reference
    lines = (ref_out / "trials.jsonl").read_text().splitlines()
    lost = json.loads(lines[4])["trial_id"]
    lines[4] = "hand-edited: \x00 not a row"  # line 5
    (tmp_path / "trials.jsonl").write_text("\n".join(lines) + "\n")
    (tmp_path / "campaign.json").write_bytes((ref_out / "campaign.json").read_bytes())
    run = run_campaign(_cfg(tmp_path, resume=True), progress=False)
    err = capsys.readouterr().err
    assert "moved 1 unreadable line(s) (line 5)" in err and "trials.rejected.jsonl" in err
    rejected = [json.loads(l) for l in (tmp_path / "trials.rejected.jsonl").read_text().splitlines()]
    assert [(r["line"], r["text"], r["source"]) for r in rejected] == [(5, lines[4], "trials.jsonl")]
    assert run.new_rows == 1 and [r["trial_id"] for r in run.rows if r["trial_id"] == lost] == [lost]
    assert {row_key(r) for r in run.rows} == ref_keys


def test_report_only_names_unreadable_lines_and_refuses_an_unreadable_log(reference, tmp_path, capsys):
    ref_out, ref_keys = reference
    lines = (ref_out / "trials.jsonl").read_text().splitlines()
    lines[2] = "{garbage"
    (tmp_path / "trials.jsonl").write_text("\n".join(lines) + "\n")
    (tmp_path / "campaign.json").write_bytes((ref_out / "campaign.json").read_bytes())
    before = (tmp_path / "trials.jsonl").read_bytes()
    run = run_campaign(_cfg(tmp_path, report_only=True), progress=False)
    assert (tmp_path / "trials.jsonl").read_bytes() == before and len(run.rows) == 11
    assert "1 unreadable line(s)" in capsys.readouterr().err
    assert "Not counted: 1 unreadable line(s) of trials.jsonl** (lines 3)" in (tmp_path / "table2.md").read_text()
    assert json.loads((tmp_path / "summary.json").read_text())["campaign"]["unreadable_lines"] == [3]
    (tmp_path / "trials.jsonl").write_bytes(b'{"trial_id": "duck/nc/00')  # only a torn line
    with pytest.raises(UsageError, match="holds no readable trial row"):
        run_campaign(_cfg(tmp_path, report_only=True), progress=False)
    with pytest.raises(UsageError, match=r"differs in scenario\.hand\.kp \(2\.0 -> 3\.0\)"):
        (tmp_path / "trials.jsonl").write_bytes((ref_out / "trials.jsonl").read_bytes())
        run_campaign(_cfg(tmp_path, report_only=True, overrides=("hand.kp=3.0",)), progress=False)


def _terminal_signal_state() -> None:
    """In the child before exec: SIGINT at its default disposition and unblocked, as a shell
    starts a command. (A disposition of SIG_IGN or a blocked SIGINT is inherited through exec;
    then Python never raises KeyboardInterrupt. Whether the pytest process carries either
    depends on what ran before in it: in two full-suite CI runs the campaign ignored the signal
    and finished with status 0 and no output, while the test alone passed.)"""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


def test_sigint_then_resume_equals_the_uninterrupted_run(reference, tmp_path):
    """Ctrl-C (SIGINT to the whole process group, as a terminal sends it) in the
    middle of a real `ncgrasp table2`; `--resume` completes it to exactly the
    uninterrupted result set."""
    _, ref_keys = reference
    out = tmp_path / "interrupted"
    args = ["--trial-fn", "campaign_fakes:slow_trial", "--objects", "duck", "bottle", "--trials", "3",
            "--seed", "5", "--workers", "2", "--out", str(out)]
    # each trial sleeps 1 s more in the interrupted run, so the 8 trials left after the 4th row
    # outlast the poll + signal delay even on a loaded machine (the resumed run is fast again)
    slow_env = dict(ENV, NCGRASP_FAKE_SLEEP="1.0")
    proc = subprocess.Popen([sys.executable, "-m", "ncgrasp.experiments.cli", "table2", "--no-progress", *args],
                            env=slow_env, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            preexec_fn=_terminal_signal_state)
    log = out / "trials.jsonl"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not (log.exists() and log.read_bytes().count(b"\n") >= 4):
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "interrupted" in err.decode(), err.decode()
    assert 4 <= log.read_bytes().count(b"\n") < 12, "the interrupt must land mid-campaign"
    done = _table2(*args, "--resume")
    assert done.returncode == 0, done.stderr
    rows = read_rows(log)
    assert len(rows) == 12 and {row_key(r) for r in rows} == ref_keys


def dataclass_replace(cfg, **kw):
    import dataclasses

    return dataclasses.replace(cfg, **kw)
