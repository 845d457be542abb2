"""Tests written for the surviving mutants of the sixth sample (seed 29) in engine/budget.py,
engine/horizontal.py and filtering/ (docs/testing.md, "Mutation testing"), each against an oracle of its own:

* the documented contract of a horizontal statistic's ``mean``: shape (2,) or (T, 2), T the number of
  covariances; for one covariance a (2, 2) mean is refused with the exact one-line message and field;
* the documented window of :func:`filter_window_peaks`, ``0 <= start < stop``: an empty window
  (start == stop) is refused with the exact message and field ``window``.
"""

from __future__ import annotations

import numpy as np
import pytest

from errbudget.engine.horizontal import statistic
from errbudget.errors import InputError
from errbudget.filtering.window import filter_window_peaks

from filter_oracle import SOURCES
from modelhelpers import make


# ----------------------------------------------------------------------------- engine/horizontal.py

@pytest.mark.parametrize("name", ["CEP50", "CEP95", "2DRMS"])
def test_one_covariance_refuses_a_mean_of_shape_2_2_with_the_exact_message(name):
    """One 2x2 covariance (T = 1): a mean is (2,) or (1, 2); a (2, 2) mean is two offsets for one
    covariance, refused naming the shapes."""
    cov = np.diag([4.0, 1.0])
    assert statistic(name, cov, np.array([[1.0, 0.5]])) == pytest.approx(statistic(name, cov, [1.0, 0.5]))
    with pytest.raises(InputError) as err:
        statistic(name, cov, np.ones((2, 2)))
    assert str(err.value) == "mean: expected a mean of shape (2,) or (1, 2), found (2, 2)"
    assert err.value.field == "mean"


# ----------------------------------------------------------------------------- filtering/window.py

MODEL = make(sources=SOURCES)


@pytest.mark.parametrize("t", [0.0, 3600.0])
def test_an_empty_filter_window_is_refused_with_the_exact_message(t):
    with pytest.raises(InputError) as err:
        filter_window_peaks(MODEL, "nav_error", t, t)
    assert str(err.value) == f"window: expected a window 0 <= T0 < T1, found {t!r}..{t!r} s"
    assert err.value.field == "window"
