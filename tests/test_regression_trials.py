"""CI regression trials: a fixed-seed mini-campaign on the REAL Drake station
(one trial per object × planner, through the campaign engine and the default
trial function ``ncgrasp.experiments.campaign.station_adapter:run_station_trial``),
whose outcomes must equal the committed golden file
``tests/golden/regression_trials.json``.

The grasp databases are pinned: ``tests/golden/regression_dbs/{object}-{planner}.json``
(built by ``ncgrasp.planning.grasp.database_cache.get_or_build`` with 400 grasps and the
planners of ALGORITHM_VERSION 6 on the manufacturer's hand, never edited; the station's own databases are larger
since issue 23, 3000 grasps with the NC planner's approach bins, too large to commit),
passed with ``--grasp-db-dir``.  So the test checks the station and
the engine, needs no database build (CI time), and does not depend on a
user's cache; the planners have their own tests.

Master seed 0: these trials have the seeds of the README's Table II trials 0 and 1
of every cell, on the pinned databases (since issue 23 not the station's own, so
their outcomes are not the published table's), so a change of the station or the
engine that alters a trial fails here. The golden file itself lists the outcomes.

The same campaign's rows are the unrecorded side of the replay tests below: a recorded campaign of
the duck's NC trials 0 and 1 (an executed grasp and a motion-planning failure) must give them field by field, and its replays and report
must open in headless Chromium. (These were tests/test_record_station.py, with a plain campaign of
their own; the station's trials are the suite's largest cost.)

A change that alters an outcome fails this test.  If the change is
intended, regenerate the golden file from a real run and commit it with the
reason in the commit message::

    python tests/test_regression_trials.py --update-golden [--rebuild-dbs]

(never edit outcomes by hand; ``--rebuild-dbs`` also rebuilds the pinned databases).
"""
from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path
from urllib.parse import unquote, urlparse

import numpy as np
import pytest

GOLDEN = Path(__file__).resolve().parent / "golden" / "regression_trials.json"
DB_DIR = GOLDEN.parent / "regression_dbs"
OBJECTS = ("duck", "bottle", "doralogo")
#: grasps in each pinned database (the station's own have 3000: too large to commit)
PINNED_GRASPS = 400
PLANNERS = ("nc", "random")
MASTER_SEED = 0
TRIALS_PER_CELL = 2


def _station_available() -> str | None:
    """None if ncgrasp.station.trial.run_trial imports, else the reason it does not."""
    try:
        from ncgrasp.station.trial import run_trial  # noqa: F401
    except Exception as exc:  # noqa: BLE001 - any import failure means: not available
        return f"ncgrasp.station.trial.run_trial is not available ({type(exc).__name__}: {exc})"
    return None


def run_mini_campaign(out: Path) -> dict:
    """Run the mini-campaign; return ``{trial_id: {"seed", "outcome"}}`` and the rows."""
    from ncgrasp.experiments.paper.table2 import CampaignConfig, run_campaign

    cfg = CampaignConfig(objects=OBJECTS, planners=PLANNERS, n_trials=TRIALS_PER_CELL,
                         master_seed=MASTER_SEED, out=out, workers=2, timeout_s=600.0,
                         grasp_db_dir=DB_DIR)
    res = run_campaign(cfg, progress=False)
    return res.rows


def _outcomes(rows) -> dict:
    return {r["trial_id"]: {"seed": r["seed"], "outcome": r["outcome"]} for r in rows}


@pytest.fixture(scope="module")
def regression_rows(tmp_path_factory):
    """The mini-campaign's rows (skips, with the reason, if the station does not import)."""
    reason = _station_available()
    if reason is not None:
        pytest.skip(reason)
    return run_mini_campaign(tmp_path_factory.mktemp("regression"))


@pytest.mark.slow
def test_regression_trials_match_golden(regression_rows):
    assert GOLDEN.exists(), f"{GOLDEN} missing: generate it with `python {__file__} --update-golden`"
    golden = json.loads(GOLDEN.read_text())
    assert golden["master_seed"] == MASTER_SEED and golden["objects"] == list(OBJECTS)
    rows = regression_rows
    errors = {r["trial_id"]: (r.get("engine_error") or {}).get("message") for r in rows
              if r["outcome"] == "error"}
    got = _outcomes(rows)
    assert got == golden["trials"], (
        f"outcomes changed (errors: {errors}); if intended, run "
        f"`python tests/test_regression_trials.py --update-golden` and say why in the commit")


# ------------------------------------------------------------------ recorded replays
#: the duck's NC trials 0 and 1 on the pinned databases: trial 0 executes a grasp, trial 1 fails
#: at motion planning (tests/golden/regression_trials.json): both kinds of trial
RECORDED_OBJECTS, RECORDED_PLANNERS, RECORDED_TRIALS = ("duck",), ("nc",), 2


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """(out, result) of a recorded campaign of RECORDED_OBJECTS' first trials, on one worker (each
    Meshcat rig reused by a second trial), while the mini-campaign ran on two with other
    trials before: equal rows also mean that neither a rig's history nor the recording leaks
    into a trial."""
    from ncgrasp.experiments.campaign.record import parse_record_spec
    from ncgrasp.experiments.paper.table2 import CampaignConfig, run_campaign

    out = tmp_path_factory.mktemp("recorded")
    cfg = CampaignConfig(objects=RECORDED_OBJECTS, planners=RECORDED_PLANNERS, n_trials=RECORDED_TRIALS,
                         master_seed=MASTER_SEED,
                         out=out, workers=1, timeout_s=600.0, grasp_db_dir=DB_DIR,
                         record=parse_record_spec(f"first:{RECORDED_TRIALS}"))
    return out, run_campaign(cfg, progress=False)


def bin_fraction(img) -> float:
    """Share of the picture showing the bin's blue (diffuse 0.2 0.45 0.7 in models/workcell/bin.sdf)."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return float(((b > r + 0.25) & (b > g + 0.08)).mean())


@pytest.mark.slow
def test_recorded_rows_equal_unrecorded_rows(recorded, regression_rows):
    from ncgrasp.experiments.campaign.rows import row_key

    _, rec = recorded
    assert len(rec.rows) == 2
    assert not any(r["outcome"] == "error" for r in rec.rows), [r.get("engine_error") for r in rec.rows]
    a = {r["trial_id"]: r for r in rec.rows}
    b = {r["trial_id"]: r for r in regression_rows if r["trial_id"] in a}
    assert {row_key(r) for r in a.values()} == {row_key(r) for r in b.values()}
    for tid in a:  # field by field, wall-clock fields aside
        ra = {k: v for k, v in a[tid]["result"].items() if k != "wall"}
        rb = {k: v for k, v in b[tid]["result"].items() if k != "wall"}
        assert ra == rb, tid
        assert a[tid]["grasp_metrics"] == b[tid]["grasp_metrics"]
        assert a[tid]["result"]["wall"]["record"] > 0 and "record" not in b[tid]["result"]["wall"]
    assert "fail_motion_planning" in {r["outcome"] for r in rec.rows}
    assert {r["outcome"] for r in rec.rows} - {"fail_motion_planning"}, "no executed trial recorded"


@pytest.mark.slow
def test_every_trial_has_a_replay_framing_the_bin(recorded):
    from headless_chromium import find_chromium, image_stats, load_page

    out, rec = recorded
    files = sorted((out / "replays").rglob("*.html"))
    assert [f.relative_to(out / "replays").as_posix() for f in files] == sorted(
        f"{r['trial_id']}.html" for r in rec.rows)
    for f in files:  # standalone Meshcat pages: the viewer's code and the scene are inline (> 1 MB)
        text = f.read_text()
        assert len(text) > 1_000_000 and "<html" in text.lower()
    exe = find_chromium()
    if exe is None:
        pytest.skip(reason="chromium is not installed and could not be installed with apt-get")
    rep = load_page(exe, (out / "replays" / "duck" / "nc" / "0000.html").as_uri(), width=800, height=600,
                    settle_s=2.0, webgl=True)
    assert rep.exceptions == [], rep.exceptions
    img = image_stats(rep.screenshot)
    colors = np.unique((img * 255).astype(np.uint8).reshape(-1, 3), axis=0)
    assert img.std() > 0.03 and len(colors) > 50, "blank replay"
    # Meshcat's default view of the whole floor shows the bin on ~0.4 % of the
    # picture; framed on the pick it covers several percent
    assert bin_fraction(img) > 0.02, bin_fraction(img)


@pytest.mark.slow
def test_report_of_a_recorded_station_campaign_in_chromium(recorded):
    from headless_chromium import find_chromium, load_page

    out, rec = recorded
    exe = find_chromium()
    if exe is None:
        pytest.skip(reason="chromium is not installed and could not be installed with apt-get")
    rep = load_page(exe, (out / "report.html").as_uri(), width=1250, height=2000, attribute="data-report-ready")
    assert rep.problems() == [] and rep.console == [], rep.problems()
    assert rep.attribute == "1"
    targets = {Path(unquote(urlparse(u).path)) for u in rep.links if not urlparse(u).fragment}
    assert targets == set((out / "replays").rglob("*.html")) and len(targets) == len(rec.rows)


def _update_golden(rebuild_dbs: bool) -> int:
    """Regenerate the golden outcomes; with ``rebuild_dbs``, first rebuild the pinned databases
    (:data:`PINNED_GRASPS` grasps each, the station's planner parameters, the build's wall budget
    as large as the station's so that the machine's load cannot truncate a database)."""
    reason = _station_available()
    if reason is not None:
        print(reason, file=sys.stderr)
        return 2
    import subprocess

    from ncgrasp.planning.grasp.database_cache import get_or_build

    from ncgrasp.station.scenario import load_scenario
    from ncgrasp.station.trial.database_loading import station_planner_params

    params = station_planner_params(load_scenario())
    with tempfile.TemporaryDirectory() as cache:  # fresh build, not a user's stale cache
        for obj in OBJECTS if rebuild_dbs else ():
            for planner in PLANNERS:
                db = get_or_build(obj, planner, params=params, cache_dir=cache, n_grasps=PINNED_GRASPS)
                if len(db.grasps) != PINNED_GRASPS:
                    raise RuntimeError(f"{obj}/{planner}: {len(db.grasps)} of {PINNED_GRASPS} grasps ({db.header.status})")
                db.save(DB_DIR / f"{obj}-{planner}.json")
    with tempfile.TemporaryDirectory() as tmp:
        rows = run_mini_campaign(Path(tmp))
    root = Path(__file__).resolve().parents[1]
    commit = subprocess.run(["git", "describe", "--always", "--dirty"], cwd=root,
                            capture_output=True, text=True).stdout.strip()
    doc = {"description": "outcomes of the CI regression mini-campaign on the real station "
                          "(generated by `python tests/test_regression_trials.py --update-golden`)",
           "master_seed": MASTER_SEED, "objects": list(OBJECTS), "planners": list(PLANNERS),
           "trials_per_cell": TRIALS_PER_CELL, "generated_at_commit": commit,
           "trials": _outcomes(rows)}
    GOLDEN.parent.mkdir(parents=True, exist_ok=True)
    GOLDEN.write_text(json.dumps(doc, indent=2, sort_keys=True) + "\n")
    print(json.dumps(doc["trials"], indent=2))
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    if sys.argv[1:2] == ["--update-golden"] and set(sys.argv[2:]) <= {"--rebuild-dbs"}:
        sys.exit(_update_golden(rebuild_dbs="--rebuild-dbs" in sys.argv[2:]))
    print(__doc__)
    sys.exit(2)
