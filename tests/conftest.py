"""Test-session set-up shared by every test module.

The grasp-database cache (ncgrasp.planning.grasp.database_cache) is redirected to a fresh
temporary directory for the whole session, inherited by every subprocess the
tests start: the tests never read or write the user's cache, so a warm cache
on a developer's machine cannot hide the cost or a bug of building databases
on a fresh one (CI).
"""
import atexit
import os
import shutil
import tempfile

_CACHE = tempfile.mkdtemp(prefix="ncgrasp-test-cache-")
os.environ["NCGRASP_CACHE_DIR"] = _CACHE
atexit.register(shutil.rmtree, _CACHE, ignore_errors=True)
