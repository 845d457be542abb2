"""pytest configuration: see modelhelpers.py for model-building helpers and hypothesis_profiles.py for
the hypothesis profiles (``ci`` by default; ``ERRBUDGET_HYPOTHESIS_PROFILE=long`` for long property runs)."""

import atexit
import os
import shutil
import tempfile

import pytest

import hypothesis_profiles
from modelhelpers import make

hypothesis_profiles.load()

# The tests parse thousands of made-up unit strings: keep them out of the user's unit caches (and the
# user's cache out of the tests) with a cache folder of the session's own, inherited by subprocesses.
if "ERRBUDGET_CACHE_DIR" not in os.environ:
    _cache = tempfile.mkdtemp(prefix="errbudget-test-cache-")
    os.environ["ERRBUDGET_CACHE_DIR"] = _cache
    atexit.register(shutil.rmtree, _cache, True)


@pytest.fixture
def make_model():
    """Build a validated model from keyword sections (see modelhelpers.make)."""
    return make
