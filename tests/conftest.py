"""pytest configuration: see modelhelpers.py for model-building helpers."""

import pytest

from modelhelpers import make


@pytest.fixture
def make_model():
    """Build a validated model from keyword sections (see modelhelpers.make)."""
    return make
