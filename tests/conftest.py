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


#: Scheduling only (no test reads it): the suite's costliest files, costliest first, with their
#: seconds of one worker's time (the sum of each file's durations in ``python -m pytest -q -n auto
#: --dist loadfile --durations=60`` at e80666f). ``--dist loadfile`` hands a worker the next file
#: of its queue when it runs low; by default pytest-xdist orders that queue by the number of
#: tests in a file, which puts these few-test station files last, where one of them ends the run
#: alone on one worker. The second file builds the cylinder's free-space database that
#: test_trial, test_station_diagnose, test_results_md and test_guarded_closing load, so none of
#: them starts while it is being built (they would wait on its lock). A stale entry only changes
#: the order.
COSTLIEST_FILES = (
    "test_regression_trials.py",    # 406 s: the regression mini-campaign and the recorded one
    "test_perception.py",           # 313 s: builds the cylinder's free-space database
    "test_trial.py",                # 193 s
    "test_hold_test.py",            # 152 s
    "test_station_diagnose.py",     # 113 s
    "test_results_md.py",           # 98 s
    "test_fingerprint_install.py",  # 76 s
    "test_fast_evaluator.py",       # 75 s
    "test_lift_test.py",            # 68 s
    "test_sweep.py",                # 65 s
    "test_guarded_closing.py",      # 48 s
    "test_hold_bodex.py",           # 47 s
    "test_hand_probe.py",           # 46 s
    "test_real_hand_model.py",      # 43 s
    "test_campaign_integrity.py",   # 42 s
    "test_campaign_record.py",      # 41 s
)


def pytest_configure(config):
    """Keep the collection order for pytest-xdist's file queue (see :data:`COSTLIEST_FILES`)."""
    if hasattr(config.option, "loadscopereorder"):
        config.option.loadscopereorder = False


def pytest_collection_modifyitems(session, config, items):
    """The files of :data:`COSTLIEST_FILES` first, in that order, then the others in their
    collection order; the tests within a file keep theirs (a stable sort)."""
    rank = {name: k for k, name in enumerate(COSTLIEST_FILES)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))
