"""Hypothesis profiles for the suite, registered and loaded by conftest.py.

``ci`` (the default): each property test runs the small example count written in the test, derandomised,
so CI cannot flake and the suite stays fast. ``long``: every property test runs at least
``ERRBUDGET_HYPOTHESIS_EXAMPLES`` examples (default 500), randomised, to hunt for new counterexamples::

    ERRBUDGET_HYPOTHESIS_PROFILE=long python -m pytest
    ERRBUDGET_HYPOTHESIS_EXAMPLES=2000 python -m pytest tests/test_propagation_robust.py

(setting ``ERRBUDGET_HYPOTHESIS_EXAMPLES`` alone selects ``long``).

Under pytest-xdist each worker gets a hypothesis storage folder of its own (``.hypothesis/<worker>``:
its caches, e.g. of the constants found in source files, are written without locking), while the
example database (used by ``long`` only: ``derandomize=True`` implies no database) stays the one
``.hypothesis/examples`` for all workers, so a failing example is replayed whichever worker runs the
test next; that database writes each example as its own file, by a rename, so sharing it is safe.
"""

from __future__ import annotations

import os

from hypothesis import settings
from hypothesis.configuration import set_hypothesis_home_dir
from hypothesis.database import DirectoryBasedExampleDatabase

LONG_EXAMPLES = int(os.environ.get("ERRBUDGET_HYPOTHESIS_EXAMPLES", "500"))
PROFILE = os.environ.get("ERRBUDGET_HYPOTHESIS_PROFILE",
                         "long" if "ERRBUDGET_HYPOTHESIS_EXAMPLES" in os.environ else "ci")
HOME = os.environ.get("HYPOTHESIS_STORAGE_DIRECTORY") or os.path.join(os.getcwd(), ".hypothesis")
WORKER = os.environ.get("PYTEST_XDIST_WORKER")

settings.register_profile("ci", deadline=None, derandomize=True)
settings.register_profile("long", deadline=None, derandomize=False, max_examples=LONG_EXAMPLES,
                          database=DirectoryBasedExampleDatabase(os.path.join(HOME, "examples")))


def examples(n: int) -> int:
    """The example count of a property test: ``n`` in the ``ci`` profile, at least the long count in ``long``."""
    if PROFILE not in ("ci", "long"):
        raise ValueError(f"ERRBUDGET_HYPOTHESIS_PROFILE: expected 'ci' or 'long', found {PROFILE!r}")
    return n if PROFILE == "ci" else max(n, LONG_EXAMPLES)


def load() -> None:
    """Load the profile; under pytest-xdist, give this worker its own hypothesis storage folder."""
    if WORKER:
        set_hypothesis_home_dir(os.path.join(HOME, WORKER))
    settings.load_profile(PROFILE)
