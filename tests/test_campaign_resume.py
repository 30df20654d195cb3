"""Results log durability and --resume: a campaign killed at any moment
(SIGKILL of the whole process group, torn last line, truncated file) and
resumed gives exactly the uninterrupted result set and the same table."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ncgrasp.experiments.campaign.rows import row_key
from ncgrasp.experiments.errors import UsageError
from ncgrasp.experiments.campaign.results_log import ResultsLog, read_rows, repair
from ncgrasp.experiments.paper.table2 import CampaignConfig, run_campaign

TESTS = Path(__file__).resolve().parent
FAKE = "campaign_fakes:fake_trial"


def _cfg(out, **kw):
    base = dict(objects=("duck", "bottle"), planners=("nc", "random"), n_trials=5, master_seed=3,
                out=Path(out), workers=2, trial_fn=FAKE, timeout_s=60.0)
    return CampaignConfig(**(base | kw))


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """One uninterrupted campaign (the result set every resume must reproduce)."""
    out = tmp_path_factory.mktemp("uninterrupted")
    run = run_campaign(_cfg(out), progress=False)
    return out, {row_key(r) for r in run.rows}, run.summary


def test_log_append_read_and_torn_tail_repair(tmp_path):
    p = tmp_path / "trials.jsonl"
    with ResultsLog(p) as log:
        for i in range(3):
            log.append({"trial_id": f"t{i}", "outcome": "success"})
    with open(p, "ab") as f:
        f.write(b'{"trial_id": "t3", "outc')  # kill -9 in the middle of a write
    assert [r["trial_id"] for r in read_rows(p)] == ["t0", "t1", "t2"]
    rep = repair(p)
    assert rep.kept == 3 and rep.torn_tail_bytes == len(b'{"trial_id": "t3", "outc')
    assert p.read_bytes().endswith(b"}\n")
    assert not repair(p).changed  # idempotent


def test_repair_moves_corrupt_lines_and_duplicates_to_the_rejected_file(tmp_path):
    p = tmp_path / "trials.jsonl"
    p.write_bytes(b'{"trial_id": "a", "v": 1}\nnot json\n[1, 2]\n{"trial_id": "a", "v": 2}\n'
                  b'{"trial_id": "b", "v": 3}\n{"trial_id": "c", "v"')
    rep = repair(p)
    assert rep.dropped_lines == (2, 3, 4) and rep.kept == 2 and rep.torn_tail_bytes == len(b'{"trial_id": "c", "v"')
    assert rep.rejected_path == tmp_path / "trials.rejected.jsonl"
    rows = read_rows(p)
    assert [(r["trial_id"], r["v"]) for r in rows] == [("a", 1), ("b", 3)]  # the first row of a trial wins
    assert p.read_bytes() == b'{"trial_id": "a", "v": 1}\n{"trial_id": "b", "v": 3}\n'
    rejected = [json.loads(l) for l in rep.rejected_path.read_text().splitlines()]
    assert [(r["line"], r["text"]) for r in rejected] == [(2, "not json"), (3, "[1, 2]"),
                                                          (4, '{"trial_id": "a", "v": 2}')]
    assert "invalid JSON" in rejected[0]["reason"] and "second row of trial a" in rejected[2]["reason"]
    assert not repair(p).changed  # idempotent


@pytest.mark.parametrize("cut_fraction", [0.0, 0.37, 0.5, 0.93])
def test_resume_after_truncation_mid_file_gives_uninterrupted_set(reference, tmp_path, cut_fraction):
    ref_out, ref_keys, ref_summary = reference
    data = (ref_out / "trials.jsonl").read_bytes()
    (tmp_path / "trials.jsonl").write_bytes(data[: int(len(data) * cut_fraction)])
    run = run_campaign(_cfg(tmp_path, resume=True), progress=False)
    assert {row_key(r) for r in run.rows} == ref_keys
    ids = [json.loads(l)["trial_id"] for l in (tmp_path / "trials.jsonl").read_text().splitlines()]
    assert len(ids) == len(set(ids)) == 20  # no duplicates, nothing lost
    assert run.summary["cells"] == ref_summary["cells"]
    assert run.summary["fisher"] == ref_summary["fisher"]
    assert (tmp_path / "table2.md").read_text() == (ref_out / "table2.md").read_text()


def test_same_master_seed_same_table_different_seed_different_rows(reference, tmp_path):
    ref_out, ref_keys, _ = reference
    again = run_campaign(_cfg(tmp_path / "a", workers=1), progress=False)
    assert {row_key(r) for r in again.rows} == ref_keys
    assert (tmp_path / "a" / "table2.csv").read_text() == (ref_out / "table2.csv").read_text()
    other = run_campaign(_cfg(tmp_path / "b", master_seed=4), progress=False)
    assert {row_key(r) for r in other.rows} != ref_keys


def test_resume_of_a_complete_campaign_runs_nothing(reference, tmp_path):
    ref_out, ref_keys, _ = reference
    (tmp_path / "trials.jsonl").write_bytes((ref_out / "trials.jsonl").read_bytes())
    run = run_campaign(_cfg(tmp_path, resume=True), progress=False)
    assert run.new_rows == 0 and run.skipped == 20
    assert {row_key(r) for r in run.rows} == ref_keys


def test_existing_log_without_resume_or_with_other_seed_is_refused(reference, tmp_path):
    ref_out, _, _ = reference
    for name in ("trials.jsonl", "campaign.json"):
        (tmp_path / name).write_bytes((ref_out / name).read_bytes())
    with pytest.raises(UsageError, match="--resume"):
        run_campaign(_cfg(tmp_path), progress=False)
    with pytest.raises(UsageError, match=r"differs in master_seed \(3 -> 99\)"):
        run_campaign(_cfg(tmp_path, resume=True, master_seed=99), progress=False)


def test_sigkill_mid_campaign_then_resume(reference, tmp_path):
    """A real `ncgrasp table2` process group is SIGKILLed while trials run;
    a torn half-line is appended as if the kill hit a write; --resume then
    completes to exactly the uninterrupted result set."""
    _, ref_keys, _ = reference
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "ncgrasp.experiments.cli", "table2", "--trial-fn", "campaign_fakes:slow_trial",
           "--objects", "duck", "bottle", "--trials", "5", "--seed", "3", "--workers", "2",
           "--out", str(out), "--no-progress"]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(TESTS.parent), str(TESTS)]))
    proc = subprocess.Popen(cmd, env=env, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    log = out / "trials.jsonl"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if log.exists() and log.read_bytes().count(b"\n") >= 6:
            break
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    n_before = log.read_bytes().count(b"\n")
    assert 6 <= n_before < 20, "the kill must land mid-campaign"
    with open(log, "ab") as f:
        f.write(b'{"trial_id": "duck/nc/00')
    rc = subprocess.run(cmd + ["--resume"], env=env, capture_output=True, text=True)
    assert rc.returncode == 0, rc.stderr
    assert "repaired" in rc.stderr
    rows = read_rows(log)
    assert len(rows) == 20 and log.read_bytes().count(b"\n") == 20
    assert {row_key(r) for r in rows} == ref_keys


def test_report_only_reads_a_partial_log_without_touching_it(reference, tmp_path):
    ref_out, ref_keys, _ = reference
    data = (ref_out / "trials.jsonl").read_bytes()
    partial = data[: int(len(data) * 0.6)]  # ends with a torn line
    (tmp_path / "trials.jsonl").write_bytes(partial)
    run = run_campaign(_cfg(tmp_path, report_only=True), progress=False)
    assert (tmp_path / "trials.jsonl").read_bytes() == partial  # read-only
    assert run.new_rows == 0 and 0 < len(run.rows) < 20
    assert {row_key(r) for r in run.rows} <= ref_keys
    md = (tmp_path / "table2.md").read_text()
    assert f"Partial campaign: {len(run.rows)} of 20 trials finished" in md
