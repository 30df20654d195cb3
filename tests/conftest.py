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

