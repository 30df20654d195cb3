"""`ncgrasp compare-runs`: two campaigns' trials compared field by field, machine fields aside."""
from __future__ import annotations

import json

import pytest

from ncgrasp.experiments.cli import main
from ncgrasp.experiments.tools.compare_runs import compare, differing_fields


def _row(tid: str, outcome: str = "success", slip: float = 0.004, wall: float = 5.0, pid: int = 11) -> dict:
    return {"trial_id": tid, "seed": 7, "outcome": outcome, "wall_time_s": wall, "cpu_time_s": wall - 0.5,
            "worker_pid": pid, "grasp_metrics": {"standard": {"ferrari_canny_l1": 0.01}},
            "result": {"slip": {"max_distance": slip}, "wall": {"simulate": wall}, "phases": {"closed": 4.5}}}


def _write(path, rows):
    path.mkdir(parents=True, exist_ok=True)
    (path / "trials.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    return path


def test_machine_fields_are_aside_and_identical_runs_pass(tmp_path, capsys):
    a = _write(tmp_path / "a", [_row("duck/nc/0000"), _row("duck/nc/0001", "fail_sliding")])
    b = _write(tmp_path / "b", [_row("duck/nc/0001", "fail_sliding", wall=9.0, pid=99),
                                _row("duck/nc/0000", wall=1.0, pid=42)])
    assert main(["compare-runs", str(a), str(b / "trials.jsonl"), "--out", str(tmp_path / "out")]) == 0
    text = capsys.readouterr().out
    assert "2 common trials, 2 identical" in text and "the same" in text and "NOT" not in text
    assert (tmp_path / "out" / "compare-runs.md").read_text().startswith("Compared ")


def test_a_changed_field_or_a_missing_trial_fails_and_is_named(tmp_path, capsys):
    a = _write(tmp_path / "a", [_row("duck/nc/0000"), _row("duck/nc/0001"), _row("duck/nc/0002")])
    b = _write(tmp_path / "b", [_row("duck/nc/0000", slip=0.0041), _row("duck/nc/0001", "fail_sliding")])
    assert main(["compare-runs", str(a), str(b)]) == 1
    text = capsys.readouterr().out
    assert "`duck/nc/0000` differs in result.slip.max_distance" in text
    assert "`duck/nc/0001` differs in outcome" in text
    assert "only in A" in text and "duck/nc/0002" in text and "NOT the same" in text


def test_ignore_leaves_a_field_aside(tmp_path):
    rows_a = {"x": _row("x")}
    rows_b = {"x": {**_row("x"), "fingerprint": "other"}}
    assert compare(rows_a, rows_b)["differing"] == {"x": ["fingerprint"]}
    assert compare(rows_a, rows_b, ("fingerprint",))["identical"] == 1
    rows_c = {"x": {**_row("x"), "result": {**_row("x")["result"], "sim_time": 3.0}}}
    assert compare(rows_a, rows_c, ("result.sim_time",))["identical"] == 1


def test_differing_fields_paths():
    assert list(differing_fields({"a": [1, {"b": 2}]}, {"a": [1, {"b": 3}]})) == ["a[1].b"]
    assert list(differing_fields({"a": [1, 2]}, {"a": [1, 2, 3]})) == ["a"]
    assert list(differing_fields({"a": 1}, {"c": 1})) == ["a", "c"]
    assert list(differing_fields(1.0, 1.0)) == []


@pytest.mark.parametrize("argv, message", [
    (["compare-runs", "nope", "nope2"], "nope: no such file or directory"),
    (["compare-runs", ".", ".", "--out", "/proc/foo"], "/proc/foo"),
])
def test_bad_inputs_are_one_line_and_status_2(argv, message, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err and err.startswith("ncgrasp compare-runs: error:")
