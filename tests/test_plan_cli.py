"""The planners' subcommands: plan, db build, show-grasp, table1, fig10 (tiny runs) and bad input."""
import json
import subprocess
import sys

import numpy as np
import pytest
import trimesh

from ncgrasp.experiments.cli import main
from ncgrasp.planning.grasp.database import GraspDatabase


def _open_box(path):
    box = trimesh.creation.box([0.05, 0.05, 0.05])
    trimesh.Trimesh(box.vertices, box.faces[:-2]).export(path)
    return path


def test_bad_mesh_exits_2_with_one_line(tmp_path):
    bad = _open_box(tmp_path / "open.stl")
    proc = subprocess.run([sys.executable, "-m", "ncgrasp.experiments.cli", "plan", "--object", str(bad),
                           "--planner", "nc", "--out", str(tmp_path / "x.json")],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "not watertight" in lines[0] and "Traceback" not in proc.stderr
    assert not (tmp_path / "x.json").exists()


# trimesh's OBJ reader drops the faces of a NaN vertex, leaving a degenerate mesh
@pytest.mark.parametrize("content, why", [(None, ("m.obj: no such file",)),
                                          ("garbage", ("cannot read mesh", "empty")),
                                          ("nan", ("NaN", "degenerate"))])
def test_other_bad_meshes_exit_2(tmp_path, capsys, content, why):
    path = tmp_path / "m.obj"
    if content == "garbage":
        path.write_text("this is not a mesh\n")
    elif content == "nan":
        path.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv nan 0 1\nf 1 2 3\nf 1 2 4\nf 2 3 4\nf 1 3 4\n")
    rc = main(["plan", "--object", str(path), "--planner", "random", "--out", str(tmp_path / "x.json")])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and err.startswith("ncgrasp plan: error:")
    assert any(w in err for w in why), err


def test_unknown_name_and_bad_counts_exit_2(tmp_path, capsys):
    assert main(["plan", "--object", "teapot", "--planner", "nc", "--out", str(tmp_path / "x.json")]) == 2
    assert main(["plan", "--object", "bottle", "--planner", "nc", "--grasps", "0",
                 "--out", str(tmp_path / "x.json")]) == 2
    assert main(["db", "build", "--out", str(tmp_path), "--objects", "teapot"]) == 2


def test_plan_writes_a_database_and_reports_rate(tmp_path, capsys):
    out = tmp_path / "bottle_nc.json"
    assert main(["plan", "--object", "bottle", "--planner", "nc", "--grasps", "2", "--seed", "1",
                 "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "2 of 2 grasps" in text and "grasps/s" in text
    db = GraspDatabase.load(out)
    assert len(db) == 2 and db.header.planner == "nc" and db.header.seed == 1
    html = tmp_path / "g.html"
    assert main(["show-grasp", "--db", str(out), "--rank", "1", "--out", str(html)]) == 0
    assert html.stat().st_size > 10_000 and "<html" in html.read_text()[:2000].lower()
    assert main(["show-grasp", "--db", str(out), "--rank", "5", "--out", str(html)]) == 2


def test_db_build_on_a_convex_object(tmp_path, capsys):
    assert main(["db", "build", "--out", str(tmp_path), "--objects", "box", "--grasps", "2"]) == 0
    nc = GraspDatabase.load(tmp_path / "box_nc.json")
    rnd = GraspDatabase.load(tmp_path / "box_random.json")
    assert len(nc) == 0 and nc.header.status == "no_concave_region"
    assert len(rnd) == 2 and rnd.header.status == "complete"
    assert "no concave edges" in capsys.readouterr().out


def test_table1_and_fig10_tiny(tmp_path, capsys):
    assert main(["table1", "--grasps", "2", "--repeats", "2", "--objects", "cylinder",
                 "--out", str(tmp_path)]) == 0
    t1 = json.loads((tmp_path / "table1.json").read_text())
    runs = t1["results"]["cylinder"]["random"]["runs"]
    assert [r["n_grasps"] for r in runs] == [2, 2] and all(r["time_s"] > 0 for r in runs)
    assert t1["results"]["cylinder"]["nc"]["runs"][0]["status"] == "no_concave_region"
    assert "| cylinder |" in (tmp_path / "table1.md").read_text()
    assert main(["fig10", "--grasps", "2", "--objects", "cylinder", "--out", str(tmp_path)]) == 0
    f10 = json.loads((tmp_path / "fig10.json").read_text())
    assert len(f10["data"]["cylinder"]["random"]["grasps"]) == 2
    eps = [g["expanded"]["ferrari_canny_l1"] for g in f10["data"]["cylinder"]["random"]["grasps"]]
    row = next(r for r in f10["summary"] if r["object"] == "cylinder" and r["planner"] == "random")
    assert row["expanded.ferrari_canny_l1.top_mean"] == pytest.approx(np.mean(eps))   # 2 grasps < TOP_K: all
    assert "The best grasps" in (tmp_path / "fig10.md").read_text()
    assert (tmp_path / "fig10.png").stat().st_size > 10_000


def test_edge_of_points_finds_the_edge_a_point_lies_on():
    from types import SimpleNamespace

    from ncgrasp.experiments.paper.edge_choice import edge_of_points

    edges = SimpleNamespace(points=np.array([[[0, 0, 0], [1, 0, 0]], [[0, 1, 0], [0, 1, 1]], [[2, 2, 2], [3, 2, 2]]], float))
    pts = np.array([[0.3, 0.0, 0.0], [0.0, 1.0, 0.7], [2.5, 2.0, 2.0], [1.2, 0.1, 0.0]])
    np.testing.assert_array_equal(edge_of_points(edges, pts), [0, 1, 2, 0])


def test_edge_choice_tiny(capsys):
    """Both rules run on the doralogo; every printed rate lies in [0, 1]; convex objects say n/a."""
    assert main(["edge-choice", "--objects", "doralogo", "cylinder", "--grasps", "4", "--seeds", "1",
                 "--edge-rates", "1"]) == 0
    out = capsys.readouterr().out
    rows = [line.split() for line in out.splitlines() if line.startswith("doralogo ") and "admissible" not in line]
    assert [r[1] for r in rows] == ["length", "adaptive"]
    for r in rows:
        assert float(r[2]) >= 1.0 and 0.0 <= float(r[3]) <= 1.0 and int(r[4]) >= 1
    assert "admissible share of tries per edge" in out
    assert "cylinder  length    n/a: nc: the mesh has no concave edges" in out


def test_table1_reports_the_generation_ceiling(tmp_path):
    """With both planners run, the ceiling line is there and it bounds the measured ratio."""
    import re

    assert main(["table1", "--grasps", "3", "--repeats", "1", "--objects", "doralogo", "--out", str(tmp_path)]) == 0
    md = (tmp_path / "table1.md").read_text()
    t1 = json.loads((tmp_path / "table1.json").read_text())
    nc = t1["results"]["doralogo"]["nc"]["runs"][0]
    rd = t1["results"]["doralogo"]["random"]["runs"][0]
    assert 0.0 < nc["time_propose_s"] < nc["time_generate_s"]
    ceiling = float(re.search(r"doralogo NC closing [0-9.]+ s → random/NC \(generation\) ≤ ([0-9.]+)×", md).group(1))
    # the line prints two decimals, so it agrees with the recorded times to 0.005 (plus 1 %)
    assert ceiling == pytest.approx(rd["time_generate_s"] / (nc["time_generate_s"] - nc["time_propose_s"]), rel=0.01, abs=0.005)
    assert ceiling >= rd["time_generate_s"] / nc["time_generate_s"]
