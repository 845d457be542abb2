"""Hypothesis profiles for the suite, registered and loaded by conftest.py.

``ci`` (the default): each property test runs the small example count written in the test, derandomised,
so CI cannot flake and the suite stays fast. ``long``: every property test runs at least
``ERRBUDGET_HYPOTHESIS_EXAMPLES`` examples (default 500), randomised, to hunt for new counterexamples::

    ERRBUDGET_HYPOTHESIS_PROFILE=long python -m pytest
    ERRBUDGET_HYPOTHESIS_EXAMPLES=2000 python -m pytest tests/test_propagation_robust.py

(setting ``ERRBUDGET_HYPOTHESIS_EXAMPLES`` alone selects ``long``).
"""

from __future__ import annotations

import os

from hypothesis import settings

LONG_EXAMPLES = int(os.environ.get("ERRBUDGET_HYPOTHESIS_EXAMPLES", "500"))
PROFILE = os.environ.get("ERRBUDGET_HYPOTHESIS_PROFILE",
                         "long" if "ERRBUDGET_HYPOTHESIS_EXAMPLES" in os.environ else "ci")

settings.register_profile("ci", deadline=None, derandomize=True)
settings.register_profile("long", deadline=None, derandomize=False, max_examples=LONG_EXAMPLES)


def examples(n: int) -> int:
    """The example count of a property test: ``n`` in the ``ci`` profile, at least the long count in ``long``."""
    if PROFILE not in ("ci", "long"):
        raise ValueError(f"ERRBUDGET_HYPOTHESIS_PROFILE: expected 'ci' or 'long', found {PROFILE!r}")
    return n if PROFILE == "ci" else max(n, LONG_EXAMPLES)


def load() -> None:
    settings.load_profile(PROFILE)
