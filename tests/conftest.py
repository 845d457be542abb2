"""pytest configuration: see modelhelpers.py for model-building helpers and hypothesis_profiles.py for
the hypothesis profiles (``ci`` by default; ``ERRBUDGET_HYPOTHESIS_PROFILE=long`` for long property runs)."""

import pytest

import hypothesis_profiles
from modelhelpers import make

hypothesis_profiles.load()


@pytest.fixture
def make_model():
    """Build a validated model from keyword sections (see modelhelpers.make)."""
    return make
