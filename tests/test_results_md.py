"""Every results command writes OUT/<name>.md + its sidecar; docs-sync copies it between markers."""
from __future__ import annotations

import json
import re
import shlex
from pathlib import Path

import pytest

from ncgrasp.experiments import cli
from ncgrasp.experiments.tools.docs_sync import begin_marker, end_marker, sync_text
from ncgrasp.experiments.results_md import markdown_table, read_sidecar, write_results

#: top grasps of the upright cylinder from a free-space database: the station scenario of
#: tests/test_trial.py's BOX_TOP, so the session builds that one database once for all of them
CYLINDER_TOP = ["--set", "object.drop_orientation=upright", "--set", "selection.max_approach_z=-0.5",
                "--set", "selection.database_support=none"]
FAKE = ["--trial-fn", "campaign_fakes:fake_trial"]

#: (command line after `ncgrasp` without --out, the results files it must write)
COMMANDS = {
    "fig8": (["fig8"], ["fig8"]),
    "table1": (["table1", "--grasps", "2", "--repeats", "1", "--objects", "box"], ["table1"]),
    "fig10": (["fig10", "--grasps", "3", "--objects", "box"], ["fig10"]),
    "bench-planners": (["bench-planners", "--grasps", "2", "--repeats", "1", "--objects", "duck"], ["bench-planners"]),
    "bench-quality": (["bench-quality", "--n", "4", "--workers", "1"], ["bench-quality"]),
    "k-sweep": (["k-sweep", "--objects", "bottle", "--k", "8", "--grasps", "10", "--repeats", "1"], ["k-sweep"]),
    "bench-kappa": (["bench-kappa", "--points", "3", "--objects", "box"], ["bench-kappa"]),
    "edge-choice": (["edge-choice", "--objects", "duck", "--grasps", "2", "--seeds", "1"], ["edge-choice"]),
    "table2": (["table2", "--objects", "duck", "--trials", "2", "--workers", "1", "--no-progress", *FAKE],
               ["table2", "metric_vs_outcome"]),
    "bench-campaign": (["bench-campaign", "--objects", "duck", "--planners", "nc", "--trials", "1", "--workers", "1",
                        *FAKE], ["bench-campaign"]),
    "bench-trial": (["bench-trial", "--object", "cylinder", "--planner", "random", "--seeds", "0", "--configs",
                     "hydro_4ms", *CYLINDER_TOP], ["bench-trial"]),
    # two candidates: the markdown is this test's; every candidate's diagnosis is tests/test_station_diagnose.py's
    "diagnose-ik": (["diagnose-ik", "--objects", "cylinder", "--planners", "random", "--seeds", "0", "--quiet",
                     "--max-candidates", "2", *CYLINDER_TOP], ["diagnose-ik"]),
}


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_results_command_writes_its_markdown_and_sidecar(command, tmp_path, capsys):
    argv, names = COMMANDS[command]
    argv = [*argv, "--out", str(tmp_path / "out")]
    status = cli.main(argv)
    printed = capsys.readouterr().out
    assert status == 0, printed
    assert printed.strip(), "the command still prints its results on stdout"
    for name in names:
        md = tmp_path / "out" / f"{name}.md"
        text = md.read_text(encoding="utf-8")
        assert text.endswith("\n") and not text.endswith("\n\n")
        assert re.search(r"^\|.*\|\n\|(:?-{3,}:?\|)+\n(\|.*\|\n)+", text, re.M), f"{md} has no Markdown table"
        meta = read_sidecar(md)
        assert meta["name"] == name
        assert meta["command"] == "ncgrasp " + " ".join(shlex.quote(a) for a in argv)
        assert re.fullmatch(r"[0-9a-f]{7,40}(-dirty)?|unknown", meta["commit"]), meta
        assert re.fullmatch(r"\d{4}-\d{2}-\d{2}", meta["date"]), meta


def test_markdown_table_shape():
    md = markdown_table(["a", "b"], [["x", 1], ["y|z", 2.5]])
    assert md == "| a | b |\n|:---|---:|\n| x | 1 |\n| y\\|z | 2.5 |\n"
    with pytest.raises(ValueError):
        markdown_table(["a", "b"], [["only one"]])


def _meta(name="t1", commit="abc1234"):
    return {"name": name, "command": f"ncgrasp {name} --out X", "commit": commit, "date": "2026-12-16"}


def test_docs_sync_replaces_exactly_the_region():
    before = "# Planners\n\nIntro text.\n\n"
    after = "\nMore prose, kept byte for byte.\n<!-- END ncgrasp:t10 -->\n"
    old = begin_marker(_meta(commit="0000000")) + "\n| old |\n|---|\n| 1 |\n" + end_marker("t1")
    page = before + old + after
    new = sync_text(page, "| new |\n|---|\n| 2 |\n", _meta())
    region = begin_marker(_meta()) + "\n| new |\n|---|\n| 2 |\n" + end_marker("t1")
    assert new == before + region + after
    assert sync_text(new, "| new |\n|---|\n| 2 |\n", _meta()) == new          # idempotent
    assert "<!-- BEGIN ncgrasp:t1 | command: ncgrasp t1 --out X | commit: abc1234 | date: 2026-12-16 -->" in new


def test_docs_sync_appends_a_new_region_and_refuses_unbalanced_markers():
    page = "# Page\n"
    out = sync_text(page, "| a |\n|---|\n", _meta("fresh"))
    assert out == page + "\n" + begin_marker(_meta("fresh")) + "\n| a |\n|---|\n" + end_marker("fresh") + "\n"
    with pytest.raises(ValueError, match="no markers"):
        sync_text(page, "x", _meta("fresh"), append=False)
    with pytest.raises(ValueError, match="unbalanced"):
        sync_text(page + begin_marker(_meta("t1")) + "\n", "x", _meta("t1"))


def test_docs_sync_cli_copies_the_file_verbatim(tmp_path, capsys):
    md = write_results(tmp_path / "res", "demo", "| k | v |\n|:---|---:|\n| a | 1 |\n", argv=["demo", "--out", "res"])
    page = tmp_path / "page.md"
    page.write_text("# Results\n\n" + begin_marker(_meta("demo")) + "\nstale\n" + end_marker("demo") + "\n\nTail.\n")
    assert cli.main(["docs-sync", "--page", str(page), str(md)]) == 0
    text = page.read_text()
    meta = json.loads((tmp_path / "res" / "demo.md.json").read_text())
    assert text == ("# Results\n\n" + begin_marker(meta) + "\n" + md.read_text() + end_marker("demo")
                    + "\n\nTail.\n")
    assert meta["command"] == "ncgrasp demo --out res"
    # a results file without its sidecar: one line, exit 2
    bare = tmp_path / "bare.md"
    bare.write_text("| x |\n|---|\n")
    capsys.readouterr()
    assert cli.main(["docs-sync", "--page", str(page), str(bare)]) == 2
    assert "no sidecar" in capsys.readouterr().err
    assert page.read_text() == text
