"""`ncgrasp quality`: valid inputs, flags vs per-grasp fields, and one-line errors for bad input."""
import json
import subprocess
import sys
from pathlib import Path

import pytest

from ncgrasp.experiments import cli
from ncgrasp.planning.metric.quality import Contact, Grasp, MetricParams, evaluate

REPO = Path(__file__).resolve().parents[1]

G2D = {"contacts": [{"point": [-2, 0], "normal": [-1, 0], "tangent": [0, 1], "curvature": [4, 4]},
                    {"point": [2, 0], "normal": [1, 0], "tangent": [0, 1], "curvature": [4, 4]}],
       "mu": 0.5, "k": 0.05}
G3D = {"contacts": [{"point": [0, 0, 0.05], "normal": [0, 0, 1]},
                    {"point": [0, 0.05, 0], "normal": [0, 1, 0], "curvature": [10, 0, -5, 0, 0, 0, 0, 20]},
                    {"point": [0, -0.05, 0], "normal": [0, -1, 0]}],
       "com": [0, 0, 0.01]}
KEYS = {"ferrari_canny_l1", "ferrari_canny_linf", "gws_volume", "force_closure", "status"}


def _run(capsys, *argv):
    rc = cli.main(["quality", *argv])
    out, err = capsys.readouterr()
    return rc, out, err


def _write(tmp_path, text, name="g.jsonl"):
    p = tmp_path / name
    p.write_text(text)
    return str(p)


def test_valid_jsonl_matches_the_api(tmp_path, capsys):
    path = _write(tmp_path, json.dumps(G2D) + "\n\n" + json.dumps(G3D) + "\n")
    rc, out, err = _run(capsys, "--input", path, "--k", "0.01")
    assert rc == 0 and err == ""
    lines = [json.loads(x) for x in out.splitlines()]
    assert len(lines) == 2
    for d in lines:
        assert set(d) == {"standard", "expanded", "torque_scale"} and set(d["standard"]) == KEYS == set(d["expanded"])
        assert d.pop("torque_scale") == 1.0   # the default lambda, recorded with every result
    # per-grasp fields win over flags (G2D has k = 0.05), flags fill the rest (G3D gets k = 0.01)
    g2 = Grasp((Contact([-2, 0], [-1, 0], [0, 1], [4, 4]), Contact([2, 0], [1, 0], [0, 1], [4, 4])), com=[0, 0])
    assert lines[0] == evaluate(g2, MetricParams(mu=0.5, k=0.05)).to_dict()
    assert lines[0]["expanded"]["ferrari_canny_l1"] > lines[0]["standard"]["ferrari_canny_l1"]
    c = G3D["contacts"]
    g3 = Grasp(tuple(Contact(x["point"], x["normal"], curvature=x.get("curvature")) for x in c), com=[0, 0, 0.01])
    assert lines[1] == evaluate(g3, MetricParams(k=0.01)).to_dict()


def test_object_sets_com_and_the_object_torque_scale(tmp_path, capsys):
    """--object NAME: lambda = the largest centre-of-mass-to-vertex distance, the com from the object."""
    import numpy as np

    from ncgrasp.planning.grasp.database_cache import resolve_object

    path = _write(tmp_path, json.dumps({"contacts": G3D["contacts"]}) + "\n")
    rc, out, err = _run(capsys, "--input", path, "--object", "bottle")
    assert rc == 0 and err == ""
    d = json.loads(out)
    obj = resolve_object("bottle")
    lam = float(np.max(np.linalg.norm(obj.mesh.vertices - obj.com, axis=1)))
    assert d.pop("torque_scale") == pytest.approx(lam, rel=1e-12) and 0.05 < lam < 0.08
    c = G3D["contacts"]
    g = Grasp(tuple(Contact(x["point"], x["normal"], curvature=x.get("curvature")) for x in c), com=obj.com)
    assert d == evaluate(g, MetricParams(torque_scale=lam)).to_dict()
    assert d != evaluate(g, MetricParams()).to_dict()   # lambda matters
    rc, out, err = _run(capsys, "--input", path, "--object", "no_such_thing")
    assert rc == 2 and out == "" and err.count("\n") == 1 and "--object" in err


def test_single_multiline_object_and_output_file(tmp_path, capsys):
    path = _write(tmp_path, json.dumps(G3D, indent=2), "g.json")
    out_file = tmp_path / "res.jsonl"
    rc, out, err = _run(capsys, "--input", path, "--output", str(out_file), "--workers", "1")
    assert rc == 0 and out == "" and err == ""
    lines = out_file.read_text().splitlines()
    assert len(lines) == 1 and json.loads(lines[0])["standard"]["status"] == "force_closure"


def test_workers_give_identical_output(tmp_path, capsys):
    path = _write(tmp_path, "\n".join([json.dumps(G3D)] * 6) + "\n")
    _, one, _ = _run(capsys, "--input", path, "--workers", "1")
    rc, two, _ = _run(capsys, "--input", path, "--workers", "2")
    assert rc == 0 and one == two


def _bad(tmp_path, capsys, text, *extra, expect):
    path = _write(tmp_path, text) if text is not None else str(tmp_path / "missing.jsonl")
    out_file = tmp_path / "out.jsonl"
    rc, out, err = _run(capsys, "--input", path, "--output", str(out_file), *extra)
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err and lines[0].startswith("ncgrasp quality: error: ")
    for word in expect:
        assert word in lines[0], lines[0]
    assert not out_file.exists() and out == ""


def _c3(**over):
    c = {"point": [0, 0, 0.05], "normal": [0, 0, 1]}
    c.update(over)
    return c


@pytest.mark.parametrize("text,expect", [
    (json.dumps({"mu": 0.5}), ["line 1", "missing field 'contacts'"]),
    (json.dumps(G3D) + "\n" + json.dumps({"contacts": [{"normal": [0, 0, 1]}]}), ["line 2", "missing field 'point'"]),
    ('{"contacts": [{"point": [0, 0, NaN], "normal": [0, 0, 1]}]}', ["line 1", "finite"]),
    (json.dumps({"contacts": [_c3(normal=[0, 1])]}), ["line 1", "'normal'", "3 numbers"]),
    (json.dumps({"contacts": [_c3(point=[0, 0, 0, 1])]}), ["'point'", "2 or 3"]),
    (json.dumps({"contacts": [_c3(curvature=[1, 2])]}), ["'curvature'", "8 values"]),
    (json.dumps({"contacts": [_c3(normal=[0, 0, 2])]}), ["unit vector"]),
    (json.dumps({"contacts": [_c3()], "mu": -1}), ["mu"]),
    (json.dumps({"contacts": [_c3()], "edges": 2.5}), ["'edges'", "integer"]),
    (json.dumps({"contacts": [_c3()], "colour": 1}), ["unknown key 'colour'"]),
    (json.dumps({"contacts": [_c3()], "com": [0, 0]}), ["'com'", "3 numbers"]),
    (json.dumps(G3D) + "\n{not json\n", ["line 2", "invalid JSON"]),
    ("", ["is empty"]),
    ("  \n\n", ["is empty"]),
    (None, ["--input", "no such file"]),
])
def test_bad_input_gives_one_line_and_status_2(tmp_path, capsys, text, expect):
    _bad(tmp_path, capsys, text, expect=expect)


def test_bad_flags(tmp_path, capsys):
    good = json.dumps(G3D)
    _bad(tmp_path, capsys, good, "--workers", "zero", expect=["--workers"])
    _bad(tmp_path, capsys, good, "--mu", "nan", expect=["--mu", "finite"])
    _bad(tmp_path, capsys, good, "--com", "1", expect=["--com"])
    _bad(tmp_path, capsys, json.dumps(G2D), "--com", "0", "0", "0", expect=["line 1", "'com'", "2 numbers"])


def test_directory_as_input(tmp_path, capsys):
    rc, _, err = _run(capsys, "--input", str(tmp_path))
    assert rc == 2 and len(err.strip().splitlines()) == 1 and "is a directory, not a file" in err


def test_real_program_smoke(tmp_path):
    good = _write(tmp_path, json.dumps(G2D) + "\n", "good.jsonl")
    bad = _write(tmp_path, '{"contacts": [{"point": [1, 2], "normal": [1, 0, 0]}]}\n', "bad.jsonl")
    ok = subprocess.run([sys.executable, "-m", "ncgrasp.experiments.cli", "quality", "--input", good],
                        cwd=REPO, capture_output=True, text=True, timeout=120)
    assert ok.returncode == 0, ok.stderr
    assert json.loads(ok.stdout)["expanded"]["status"] == "force_closure"
    err = subprocess.run([sys.executable, "-m", "ncgrasp.experiments.cli", "quality", "--input", bad],
                         cwd=REPO, capture_output=True, text=True, timeout=120)
    assert err.returncode == 2 and "Traceback" not in err.stderr
    assert err.stderr.strip().count("\n") == 0 and "line 1" in err.stderr


def test_bench_quality_smoke(capsys):
    # one grasp: the benchmark runs the real CLI and the scipy baseline and checks value agreement
    assert cli.main(["bench-quality", "--n", "1", "--seed", "3"]) == 0
    out = capsys.readouterr().out
    assert "throughput ratio" in out and ": OK" in out
    assert cli.main(["bench-quality", "--n", "2", "--baseline-n", "3"]) == 2
