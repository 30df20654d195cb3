"""Test-session set-up shared by every test module.

The grasp-database cache (ncgrasp.planning.grasp.database_cache) is redirected to a fresh
temporary directory for the whole session, inherited by every subprocess the
tests start: the tests never read or write the user's cache, so a warm cache
on a developer's machine cannot hide the cost or a bug of building databases
on a fresh one (CI).

Under pytest-xdist the controller imports this file before it starts its workers, which
inherit its environment: they find ``_NCGRASP_TEST_CACHE`` and share the controller's
directory, so a database the tests need is built once per run, not once per worker (the
cache writes atomically; two processes building one database at once are tested in
tests/test_grasp_db.py). Only the process that made the directory removes it.
"""
import atexit
import os
import shutil
import tempfile

_CACHE = os.environ.get("_NCGRASP_TEST_CACHE")
if not _CACHE or not os.path.isdir(_CACHE):
    _CACHE = tempfile.mkdtemp(prefix="ncgrasp-test-cache-")
    os.environ["_NCGRASP_TEST_CACHE"] = _CACHE
    atexit.register(shutil.rmtree, _CACHE, ignore_errors=True)
os.environ["NCGRASP_CACHE_DIR"] = _CACHE


#: Scheduling hint only (no test reads it): the suite's costliest files, in seconds of one
#: worker's time, from ``python -m pytest -q -n 2 --dist loadfile --durations=70`` at a562b77
#: (the sum of each file's listed durations, on a loaded machine). pytest-xdist's
#: ``--dist loadfile`` hands files to the workers in collection order as they free up, so
#: starting the longest first (longest-processing-time-first scheduling) keeps one worker
#: from ending the run alone on a long file. A stale or missing entry only changes the order.
FILE_COST_S = {
    "test_regression_trials.py": 488, "test_record_station.py": 483, "test_perception.py": 424,
    "test_trial.py": 306, "test_guarded_closing.py": 274, "test_hold_test.py": 233,
    "test_hand_probe.py": 203, "test_results_md.py": 162, "test_retrieval_search.py": 141,
    "test_fast_evaluator.py": 139, "test_sweep.py": 89, "test_lift_test.py": 87,
    "test_real_hand_model.py": 72, "test_station_diagnose.py": 59, "test_fingerprint_install.py": 59,
    "test_campaign_integrity.py": 55, "test_selection.py": 51, "test_hold_bodex.py": 50,
}


def pytest_collection_modifyitems(session, config, items):
    """Costliest files first (:data:`FILE_COST_S`), the rest in their collection order; the
    order of the tests within a file is kept (a stable sort on the file's cost)."""
    items.sort(key=lambda item: -FILE_COST_S.get(item.path.name, 0))
