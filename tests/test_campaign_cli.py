"""`ncgrasp table2` argument handling: bad input is one clear line on stderr
and exit status 2; a good run names its outputs in a one-line summary."""
import csv
import json

import pytest

from ncgrasp.experiments.cli import main

FAKE = ["--trial-fn", "campaign_fakes:fake_trial", "--no-progress"]


def _err(capsys):
    err = capsys.readouterr().err
    lines = [l for l in err.splitlines() if l.strip()]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    assert lines[0].startswith("ncgrasp table2: error: ")
    return lines[0]


@pytest.mark.parametrize("args,needle", [
    (["--objects", "teapot"], "unknown object 'teapot'"),
    (["--planners", "greedy"], "unknown planner 'greedy'"),
    (["--trials", "0"], "argument --trials: must be an integer in [1, 100000], got '0'"),
    (["--trials", "-3"], "argument --trials: must be an integer in [1, 100000], got '-3'"),
    (["--workers", "0"], "argument --workers: must be an integer in [1, 256], got '0'"),
    (["--seed", "-1"], "argument --seed: a seed must be an integer in [0, 2^32), got -1"),
    (["--timeout", "0"], "--timeout must be in (0, 1e6] seconds, got 0.0"),
    (["--executor", "dask"], "needs --scheduler"),
    (["--set", "novalue"], "not key=value"),
    (["--grasp-db-dir", "/nonexistent-dir"], "/nonexistent-dir: no such directory"),
    (["--grasp-db-dir", "."], "missing grasp database"),
])
def test_bad_arguments_exit_2_with_one_line(tmp_path, capsys, args, needle):
    # unknown objects are checked against the models package only for the
    # station trial function, so that case runs without --trial-fn
    extra = [] if args[0] == "--objects" else FAKE
    rc = main(["table2", "--out", str(tmp_path / "o")] + extra + args)
    assert rc == 2
    assert needle in _err(capsys)


def test_unwritable_out_dir(tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory")
    rc = main(["table2", "--out", str(blocker / "sub")] + FAKE)
    assert rc == 2
    assert f"{blocker} is not a directory" in _err(capsys)


def test_unreachable_scheduler(tmp_path, capsys):
    pytest.importorskip("distributed", reason="the cluster extra (dask[distributed]) is not installed")
    rc = main(["table2", "--out", str(tmp_path / "o"), "--executor", "dask",
               "--scheduler", "tcp://127.0.0.1:9", "--connect-timeout", "1", "--trials", "1"] + FAKE)
    assert rc == 2
    assert "cannot reach Dask scheduler" in _err(capsys)
    assert not (tmp_path / "o").exists()  # nothing written before the scheduler answered


def test_good_run_writes_all_outputs_and_one_summary_line(tmp_path, capsys):
    out = tmp_path / "t2"
    rc = main(["table2", "--out", str(out), "--trials", "3", "--objects", "duck", "bottle",
               "--workers", "2", "--seed", "1"] + FAKE)
    assert rc == 0
    stdout = capsys.readouterr().out.strip().splitlines()
    assert len(stdout) == 1 and stdout[0].startswith("table2: 12 trials")
    for name in ("trials.jsonl", "table2.md", "table2.csv", "summary.json", "table2.png",
                 "metric_vs_outcome.md"):
        assert (out / name).exists() and (out / name).stat().st_size > 0
        assert str(out / name) in stdout[0]
    assert (out / "table2.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["campaign"]["complete"] and summary["campaign"]["n_rows"] == 12
    rows = list(csv.reader((out / "table2.csv").open()))
    assert [r[0] for r in rows[1:]] == ["Success", "Success (sliding)", "Fail (sliding)",
                                        "Fail (motion planning)", "Fail (perception)", "Error",
                                        "Fail (motion planning incl. perception)", "Total success", "n"]
    counts = [int(r[1]) for r in rows[1:6]]  # duck/nc counts of the 5 outcomes
    assert sum(counts) == 3
    assert rows[1][5] == "7"  # the paper's duck/nc Success count sits beside ours


def test_progress_bar_shows_eta_and_per_cell_tally(tmp_path, capsys):
    rc = main(["table2", "--out", str(tmp_path / "p"), "--trials", "2", "--objects", "duck",
               "--workers", "1", "--trial-fn", "campaign_fakes:fake_trial"])
    assert rc == 0
    err = capsys.readouterr().err
    assert "table2: 100%" in err and "4/4" in err  # 1 object x 2 planners x 2
    assert "duck/nc:" in err and "duck/random:" in err  # live tally per cell
    assert "<" in err  # tqdm's elapsed<remaining (ETA) field
