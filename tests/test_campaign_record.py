"""``ncgrasp table2 --record SPEC``: parsing and errors, the chosen set against
an independent oracle, determinism under any worker count, and ``--resume``
(after SIGKILL, a lost replays directory, a changed SPEC) giving a complete,
duplicate-free set of replays.  Engine tests use the station-shaped fake
trial function (tests/campaign_fakes.py); tests/test_regression_trials.py runs
the real station."""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ncgrasp.experiments.campaign.record import (SPEC_OUTCOMES, Recorder, RecordSpec, Selector, parse_record_spec,
                                         select)
from ncgrasp.experiments.campaign.rows import row_key
from ncgrasp.experiments.campaign.specs import make_specs
from ncgrasp.experiments.cli import main
from ncgrasp.experiments.campaign.results_log import read_rows
from ncgrasp.experiments.paper.table2 import CampaignConfig, run_campaign

import campaign_fakes

TESTS = Path(__file__).resolve().parent
FAKE = "campaign_fakes:station_like_trial"
SPEC = "first:2,fail_sliding:3,success_sliding:2,error:all,fail_perception:all"


def _cfg(out, **kw):
    base = dict(objects=("duck", "bottle"), planners=("nc", "random"), n_trials=8, master_seed=5,
                out=Path(out), workers=2, trial_fn=FAKE, timeout_s=60.0, record=parse_record_spec(SPEC))
    return CampaignConfig(**(base | kw))


def oracle(rows, spec: RecordSpec) -> set[str]:
    """Picked iff some selector picks it: ``first:k`` by index, ``OUTCOME:k`` when
    fewer than k earlier trials of the cell had that outcome (counting, not scanning)."""
    out = set()
    for r in rows:
        cell = [u for u in rows if (u["object_name"], u["planner"]) == (r["object_name"], r["planner"])]
        for s in spec.selectors:
            k = float("inf") if s.k is None else s.k
            if s.what == "first" and r["index"] < k:
                out.add(r["trial_id"])
            if s.what == r["outcome"] and sum(u["index"] < r["index"] and u["outcome"] == s.what
                                              for u in cell) < k:
                out.add(r["trial_id"])
    return out


def replay_files(out: Path) -> dict[str, Path]:
    """{trial_id: file} of every file under replays/, asserting nothing else is there."""
    root = out / "replays"
    files = [p for p in root.rglob("*") if p.is_file()] if root.exists() else []
    ids = {}
    for p in files:
        rel = p.relative_to(root)
        assert not rel.parts[0].startswith(".") and not p.name.startswith("."), f"stray file {rel}"
        assert p.suffix == ".html", p
        tid = rel.with_suffix("").as_posix()
        assert tid not in ids
        ids[tid] = p
    assert not (root / ".pending").exists()
    return ids


def check_replays(out: Path, spec: RecordSpec) -> set[str]:
    """The replays on disk are exactly the oracle's picks, each its own trial's page."""
    rows = read_rows(out / "trials.jsonl")
    files = replay_files(out)
    assert set(files) == oracle(rows, spec)
    by_id = {r["trial_id"]: r for r in rows}
    for tid, p in files.items():
        text = p.read_text()
        assert f"replay of {tid}<" in text and f"data-seed='{by_id[tid]['seed']}'" in text
    return set(files)


# ------------------------------------------------------------------ parsing

def test_parse_good_specs():
    s = parse_record_spec(SPEC)
    assert s.selectors == (Selector("first", 2), Selector("fail_sliding", 3), Selector("success_sliding", 2),
                           Selector("error", None), Selector("fail_perception", None))
    assert parse_record_spec(s.text()) == s
    assert parse_record_spec(" first : 1 , error:all ").selectors == (Selector("first", 1), Selector("error", None))
    assert "fail_perception" in SPEC_OUTCOMES


@pytest.mark.parametrize("bad,needle", [
    ("", "empty SPEC"),
    ("first", "is not WHAT:K"),
    ("first:", "is not WHAT:K"),
    (":3", "is not WHAT:K"),
    ("teleported:2", "unknown selector 'teleported'"),
    ("first:0", "must be a positive integer"),
    ("first:-1", "must be a positive integer"),
    ("first:1.5", "must be a positive integer"),
    ("first:some", "must be a positive integer"),
    ("first:2,first:3", "given twice"),
    ("first:2,,error:all", "is not WHAT:K"),
])
def test_parse_bad_specs(bad, needle):
    with pytest.raises(ValueError, match=needle):
        parse_record_spec(bad)


def _one_error_line(capsys):
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith("ncgrasp table2: error: ")
    return lines[0]


@pytest.mark.parametrize("args,needle", [
    (["--record", "first:0"], "--record: count '0'"),
    (["--record", "sucess:2"], "unknown selector 'sucess'"),
    (["--record", "first:2", "--report-only"], "exclude each other"),
    (["--record", "first:1", "--trial-fn", "campaign_fakes:fake_trial"], "cannot record replays"),
    (["--hold", "/nonexistent-hold-dir"], "--hold: /nonexistent-hold-dir: no such directory"),
])
def test_cli_bad_record_or_hold_is_one_line_exit_2(tmp_path, capsys, args, needle):
    base = ["table2", "--out", str(tmp_path / "o"), "--trial-fn", FAKE, "--no-progress", "--trials", "1"]
    assert main(base + args) == 2
    assert needle in _one_error_line(capsys)
    assert not (tmp_path / "o" / "trials.jsonl").exists()


def test_cli_hold_dir_without_summary_is_one_line_exit_2(tmp_path, capsys):
    (tmp_path / "hold").mkdir()
    assert main(["table2", "--out", str(tmp_path / "o"), "--trial-fn", FAKE, "--no-progress",
                 "--hold", str(tmp_path / "hold")]) == 2
    assert "no summary.md in" in _one_error_line(capsys)


# ------------------------------------------------------------------ selection

_outcomes = st.sampled_from(("success", "success_sliding", "fail_sliding", "fail_motion_planning", "error"))
_selector = st.tuples(st.sampled_from(("first",) + SPEC_OUTCOMES), st.one_of(st.none(), st.integers(1, 4)))


@settings(max_examples=200, deadline=None)
@given(cells=st.lists(st.lists(_outcomes, min_size=1, max_size=9), min_size=1, max_size=3),
       sels=st.lists(_selector, min_size=1, max_size=4, unique_by=lambda s: s[0]))
def test_select_equals_oracle_and_settles_in_any_completion_order(cells, sels):
    spec = RecordSpec(tuple(Selector(w, k) for w, k in sels))
    rows = [{"trial_id": f"o{c}/nc/{i:04d}", "object_name": f"o{c}", "planner": "nc", "index": i, "outcome": o}
            for c, outs in enumerate(cells) for i, o in enumerate(outs)]
    assert select(rows, spec) == oracle(rows, spec)


def test_recorder_settles_pending_replays_in_any_order_and_skips_impossible_picks(tmp_path):
    """Rows arriving out of order: a pending replay is kept/deleted only once every
    earlier index of its cell is known; trials that cannot be picked are not recorded."""
    spec = parse_record_spec("first:1,fail_sliding:1")
    specs = make_specs(["duck"], ["nc"], 5, 0)
    outcomes = ["success", "fail_sliding", "fail_sliding", "success", "fail_sliding"]
    rows = {s.trial_id: {"trial_id": s.trial_id, "object_name": "duck", "planner": "nc", "index": s.index,
                         "outcome": outcomes[s.index], "seed": s.seed} for s in specs}
    rec = Recorder(spec, tmp_path)
    paths = {s.trial_id: rec.path_for(s) for s in specs}
    assert all(paths.values())  # nothing known yet: any trial may be picked
    for tid, p in paths.items():
        Path(p).write_text(tid)
    order = [specs[i] for i in (3, 2, 0, 4, 1)]
    rec.on_row(rows[order[0].trial_id])   # index 3: 0..2 unknown -> undecided
    rec.on_row(rows[order[1].trial_id])   # index 2
    assert rec.store.pending_ids() == set(paths) and not rec.store.kept_ids()
    rec.on_row(rows[order[2].trial_id])   # index 0: first:1 -> kept
    assert rec.store.kept_ids() == {"duck/nc/0000"}
    rec.on_row(rows[order[3].trial_id])   # index 4: 1 unknown -> undecided
    rec.on_row(rows[order[4].trial_id])   # index 1: the first fail_sliding -> kept; 2, 3, 4 dropped
    assert rec.store.kept_ids() == {"duck/nc/0000", "duck/nc/0001"} and rec.store.pending_ids() == set()
    # a later trial after a fail_sliding is known: cannot be picked, not recorded
    more = make_specs(["duck"], ["nc"], 7, 0)[5]
    assert rec.path_for(more) is None
    assert rec.finalize() == {"duck/nc/0000", "duck/nc/0001"}


# ------------------------------------------------------------------ campaigns

@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    out = tmp_path_factory.mktemp("recorded")
    run = run_campaign(_cfg(out), progress=False)
    return out, run


def test_campaign_replays_are_the_spec_picks_and_rows_unchanged(recorded, tmp_path):
    out, run = recorded
    spec = parse_record_spec(SPEC)
    picked = check_replays(out, spec)
    assert 0 < len(picked) < len(run.rows)
    plain = run_campaign(_cfg(tmp_path / "plain", record=None), progress=False)
    assert {row_key(r) for r in plain.rows} == {row_key(r) for r in run.rows}
    assert not (tmp_path / "plain" / "replays").exists()


def test_replay_set_independent_of_worker_count(recorded, tmp_path):
    out, _ = recorded
    one = run_campaign(_cfg(tmp_path / "w1", workers=1), progress=False)
    assert one.new_rows == 32
    a, b = replay_files(out), replay_files(tmp_path / "w1")
    assert set(a) == set(b)
    assert all(a[t].read_bytes() == b[t].read_bytes() for t in a)


def test_resume_after_losing_replays_or_changing_spec_completes_the_set(recorded, tmp_path):
    import shutil

    out, _ = recorded
    work = tmp_path / "c"
    shutil.copytree(out, work)
    shutil.rmtree(work / "replays" / "duck")           # lost part of the replays
    (work / "replays" / "bottle" / "nc" / "0007.html").parent.mkdir(parents=True, exist_ok=True)
    (work / "replays" / "bottle" / "nc" / "0007.html").write_text("stale")  # not picked by SPEC
    res = run_campaign(_cfg(work, resume=True), progress=False)
    assert res.new_rows == 0
    if "bottle/nc/0007" not in oracle(res.rows, parse_record_spec(SPEC)):
        assert not (work / "replays" / "bottle" / "nc" / "0007.html").exists()
    check_replays(work, parse_record_spec(SPEC))
    other = parse_record_spec("first:1,fail_motion_planning:all")
    run_campaign(_cfg(work, resume=True, record=other), progress=False)
    check_replays(work, other)


def test_sigkill_mid_recorded_campaign_then_resume(recorded, tmp_path):
    """A real `ncgrasp table2 --record` process group is SIGKILLed mid-campaign
    (pending replays on disk); --resume gives the complete, duplicate-free set."""
    ref_out, ref_run = recorded
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "ncgrasp.experiments.cli", "table2", "--trial-fn", FAKE, "--objects", "duck", "bottle",
           "--trials", "8", "--seed", "5", "--workers", "2", "--out", str(out), "--no-progress", "--record", SPEC]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(TESTS.parent), str(TESTS)]),
               NCGRASP_FAKE_SLEEP="0.12")
    proc = subprocess.Popen(cmd, env=env, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    log = out / "trials.jsonl"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if log.exists() and log.read_bytes().count(b"\n") >= 9:
            break
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    n_before = log.read_bytes().count(b"\n")
    assert 9 <= n_before < 32, "the kill must land mid-campaign"
    rc = subprocess.run(cmd + ["--resume"], env=env, capture_output=True, text=True)
    assert rc.returncode == 0, rc.stderr
    rows = read_rows(log)
    assert len(rows) == 32 and log.read_bytes().count(b"\n") == 32
    assert {row_key(r) for r in rows} == {row_key(r) for r in ref_run.rows}
    got = check_replays(out, parse_record_spec(SPEC))
    assert got == set(replay_files(ref_out))


def test_fake_replay_names_its_trial():
    spec = make_specs(["duck"], ["nc"], 1, 0)[0]
    assert spec.trial_id in campaign_fakes.replay_text(spec)


def test_bench_campaign_with_recording_reports_the_overhead(tmp_path, capsys):
    import json

    out = tmp_path / "bench.json"
    assert main(["bench-campaign", "--trial-fn", FAKE, "--objects", "duck", "--trials", "2",
                 "--record", "first:all", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "recording overhead at 1 worker(s)" in text
    runs = json.loads(out.read_text())
    assert [(r["workers"], r["record"]) for r in runs[:3]] == [(1, None), (1, "first:all"), (2, "first:all")]
    assert all(r["outcomes_identical_to_first"] for r in runs[:3])
    assert runs[1]["replays_kept"] == runs[2]["replays_kept"] == 4
    assert runs[0]["speedup"] is None and runs[1]["speedup"] == 1.0
    assert set(runs[3]["recording_overhead"]) == {"wall_ratio", "cpu_ratio"}
    assert main(["bench-campaign", "--trial-fn", FAKE, "--record", "first:x"]) == 2


def test_trials_that_die_or_raise_have_no_replay_and_are_named(tmp_path, capsys):
    """error:all picks the broken trials; they leave no replay (a raising trial is
    tried once more at the end, a crashed worker is not), the campaign says which,
    and every other picked trial has its replay."""
    spec = parse_record_spec("error:all,first:1")
    run = run_campaign(_cfg(tmp_path, objects=("duck",), n_trials=4, record=spec,
                            trial_fn="campaign_fakes:misbehaving_recording_trial"), progress=False)
    kinds = {r["trial_id"]: (r.get("engine_error") or {}).get("kind") for r in run.rows}
    assert kinds["duck/nc/0001"] == "exception" and kinds["duck/nc/0002"] == "crash"
    err = capsys.readouterr().err
    assert "4 chosen trial(s) have no replay" in err
    files = replay_files(tmp_path)
    assert set(files) == {"duck/nc/0000", "duck/random/0000"}
    assert set(files) | {t for t, k in kinds.items() if k} == oracle(run.rows, spec)
