"""The campaign ENGINE (seeds, local process pool, isolation, determinism),
exercised through the trial-function seam with the cheap deterministic
trial functions of tests/campaign_fakes.py (not the physics)."""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from campaign_fakes import fake_trial
from ncgrasp.experiments.campaign.rows import execute_trial, row_key
from ncgrasp.experiments.campaign.specs import TrialSpec, make_specs, trial_id, trial_seed
from ncgrasp.experiments.campaign.executors import LocalExecutor

TESTS = Path(__file__).resolve().parent


def test_trial_ids_and_paired_seeds():
    specs = make_specs(["duck", "bottle"], ["nc", "random"], 3, master_seed=7)
    assert len(specs) == 12 and len({s.trial_id for s in specs}) == 12
    assert trial_id("duck", "nc", 3) == "duck/nc/0003"
    by = {s.trial_id: s.seed for s in specs}
    for obj in ("duck", "bottle"):
        for i in range(3):  # paired: both planners see the same randomization
            assert by[f"{obj}/nc/{i:04d}"] == by[f"{obj}/random/{i:04d}"]
    assert len({by[f"{o}/nc/{i:04d}"] for o in ("duck", "bottle") for i in range(3)}) == 6
    # a trial's seed does not depend on which other trials exist
    assert make_specs(["bottle"], ["random"], 3, 7)[2].seed == by["bottle/random/0002"]
    assert trial_seed(8, "duck", 0) != trial_seed(7, "duck", 0)


def test_seed_independent_of_python_hash_salt():
    code = "from ncgrasp.experiments.campaign.specs import trial_seed; print(trial_seed(3, 'duck', 17))"
    outs = set()
    for salt in ("0", "1", "12345"):
        env = dict(os.environ, PYTHONHASHSEED=salt, PYTHONPATH=str(TESTS.parent))
        outs.add(subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                                text=True, check=True).stdout.strip())
    assert outs == {str(trial_seed(3, "duck", 17))}


@pytest.mark.parametrize("bad", [dict(n_trials=0), dict(n_trials=-2), dict(master_seed=-1),
                                 dict(objects=["duck", "duck"]), dict(planners=[])])
def test_make_specs_rejects_bad_campaigns(bad):
    kw = dict(objects=["duck"], planners=["nc"], n_trials=2, master_seed=0) | bad
    with pytest.raises(ValueError):
        make_specs(**kw)


def test_failing_trials_become_error_rows_and_others_complete():
    """index 1 raises, 2 segfaults its worker, 3 hangs past the limit,
    4 returns an invalid outcome; 0 and 5 must complete normally."""
    specs = make_specs(["duck"], ["nc"], 6, master_seed=5)
    ex = LocalExecutor("campaign_fakes:misbehaving_trial", workers=2, timeout_s=2.0)
    rows = {r["trial_id"]: r for r in ex.run(specs)}
    assert sorted(rows) == [s.trial_id for s in specs]
    kind = {s.index: (rows[s.trial_id]["engine_error"] or {}).get("kind") for s in specs}
    assert kind == {0: None, 1: "exception", 2: "crash", 3: "timeout", 4: "invalid_output", 5: None}
    assert "RuntimeError: boom" in rows["duck/nc/0001"]["engine_error"]["detail"]
    assert "SIGSEGV" in rows["duck/nc/0002"]["engine_error"]["message"]
    assert "Fatal Python error" in rows["duck/nc/0002"]["engine_error"]["detail"]  # faulthandler
    for s in specs:
        r = rows[s.trial_id]
        if s.index in (1, 2, 3, 4):
            assert r["outcome"] == "error"
        else:
            assert row_key(r) == row_key(execute_trial(fake_trial, s))
    assert ex.respawns == 2  # the crashed and the timed-out workers


def test_pool_results_equal_in_process_results_for_any_worker_count():
    specs = make_specs(["duck", "box"], ["nc", "random"], 4, master_seed=2)
    expected = {row_key(execute_trial(fake_trial, s)) for s in specs}
    for workers in (1, 3):
        rows = list(LocalExecutor("campaign_fakes:fake_trial", workers=workers).run(specs))
        assert len(rows) == len(specs)
        assert {row_key(r) for r in rows} == expected
        assert len({r["worker_pid"] for r in rows}) == min(workers, len(specs))  # workers reused


def test_unimportable_trial_function_gives_error_rows():
    specs = make_specs(["duck"], ["nc"], 2, master_seed=0)
    rows = list(LocalExecutor("no_such_module_xyz:run", workers=1).run(specs))
    assert [r["outcome"] for r in rows] == ["error", "error"]
    assert "cannot load trial function" in rows[0]["engine_error"]["message"]


def test_worker_stdout_noise_does_not_corrupt_protocol(tmp_path):
    mod = tmp_path / "noisy_trial_mod.py"
    mod.write_text("import os\n"
                   "def run(spec):\n"
                   "    print('hello from python stdout')\n"
                   "    os.write(1, b'raw fd-1 bytes without newline')\n"
                   "    return {'outcome': 'success'}\n")
    sys.path.insert(0, str(tmp_path))
    try:
        specs = make_specs(["duck"], ["nc"], 2, master_seed=0)
        rows = list(LocalExecutor("noisy_trial_mod:run", workers=1, log_dir=tmp_path / "logs").run(specs))
    finally:
        sys.path.remove(str(tmp_path))
    assert [r["outcome"] for r in rows] == ["success", "success"]
    assert "hello from python stdout" in (tmp_path / "logs" / "worker-0.log").read_text()


def test_spec_round_trip():
    s = TrialSpec("duck/nc/0001", "duck", "nc", 1, 123, 9, ("a=1",))
    assert TrialSpec.from_dict(json.loads(json.dumps(s.to_dict()))) == s
    assert "payload" not in s.to_dict()  # a campaign's messages carry no payload
    # a job's payload travels with the spec to the worker; it is not part of the spec's identity
    p = TrialSpec("duck/nc/0001", "duck", "nc", 1, 123, 9, ("a=1",), payload={"row": [1, 2.5, None]})
    back = TrialSpec.from_dict(json.loads(json.dumps(p.to_dict())))
    assert back.payload == {"row": [1, 2.5, None]} and back == s and hash(back) == hash(s)
