"""The paper's Fig. 8/9 reproduction: computed curvature, the Fig. 9 claims, and the CLI outputs."""
import csv

import numpy as np
import pytest

from ncgrasp.experiments import cli
from ncgrasp.experiments.paper import fig8


@pytest.fixture(scope="module")
def rows():
    return fig8.compute()


def _family(rows, name):
    rs = [r for r in rows if r.family == name]
    assert [r.alpha for r in rs] == list(fig8.ALPHAS)
    return rs


def test_curvature_is_computed_from_the_curves(rows):
    for r in _family(rows, "parabola"):
        np.testing.assert_allclose([*r.kappa_p1, *r.kappa_p2], 2 * r.alpha, rtol=1e-6, atol=1e-8)
    for r in _family(rows, "cubic"):
        e = 3 * r.alpha * fig8.H
        # p1 (outward normal -x) is concave towards -y, p2 (outward +x) towards +y
        np.testing.assert_allclose([*r.kappa_p1, *r.kappa_p2], [-e, e, e, -e], rtol=1e-5, atol=1e-9)


def test_all_grasps_are_force_closure(rows):
    assert all(r.status_standard == "force_closure" == r.status_expanded for r in rows)


def test_fig9_parabola_epsilon_strictly_increases(rows):
    rs = _family(rows, "parabola")
    fc = np.array([r.fc_expanded for r in rs])
    assert np.all(np.diff(fc) > 1e-6)
    assert np.all(np.diff([r.vgws_expanded for r in rs]) > 1e-6)
    # the standard cone ignores curvature
    np.testing.assert_allclose([r.fc_standard for r in rs], rs[0].fc_standard, rtol=1e-12)


def test_fig9_cubic_epsilon_constant_while_volume_grows(rows):
    rs = _family(rows, "cubic")
    fc = np.array([r.fc_expanded for r in rs])
    np.testing.assert_allclose(fc, fc[0], rtol=1e-9)
    assert np.all(np.diff([r.vgws_expanded for r in rs]) > 1e-3)
    assert rs[-1].vgws_expanded > rs[0].vgws_standard


def test_cli_writes_all_outputs(tmp_path, capsys):
    out = tmp_path / "fig"
    assert cli.main(["fig8", "--out", str(out)]) == 0
    with open(out / "fig8.csv") as f:
        table = list(csv.reader(f))
    assert tuple(table[0]) == fig8.CSV_COLUMNS
    assert len(table) == 1 + 2 * len(fig8.ALPHAS)
    assert {t[0] for t in table[1:]} == {"parabola", "cubic"}
    for name in ("fig8.png", "fig9.png"):
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    md = (out / "fig8.md").read_text()
    assert md.count("\n| parabola |") + md.count("\n| cubic |") == 6
    assert "| cubic | 4 |" in md
    assert md in capsys.readouterr().out
    assert not [p.name for p in out.iterdir() if p.name.startswith(".")]  # no temporary leftovers


def test_cli_bad_out_dir(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert cli.main(["fig8", "--out", str(blocker / "sub")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "error" in err[0]
