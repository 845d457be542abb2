"""Tests written for a surviving mutant of alignment/ of the seed-32 blind sample (the others are in
test_mutants_alignment32.py).

Oracle: ``covariance_history``'s documented time base, index k at ``k * dt`` (its docstring), and the
refusal of a covariance that is not PSD naming that time (``psd_factor``'s message, "... at t = T s").
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from errbudget.alignment.kalman import covariance_history, filter_model
from errbudget.errors import NumericalError
from errbudget.model.alignment import config_of
from alignment_fixtures import three_axis_model


@pytest.mark.parametrize("steps, interval, when", [(1, 0.25, "0.25"), (3, 0.25, "0.75"), (1, 0.5, "0.5")])
def test_a_history_that_ends_not_psd_is_refused_at_steps_times_dt(steps, interval, when):
    """kills seed-32 kalman.covariance_history #33 (the refusal's time ``steps / dt`` for ``steps * dt``).

    A negative azimuth variance (-1e-2 rad^2, a caller's covariance that is not PSD) is not repaired by a
    few pendulum-tilt updates: the last covariance of the history, at ``steps * dt`` by the docstring's
    time base, is refused naming that time (0.25 s and 0.75 s at dt = 0.25 s, 0.5 s at dt = 0.5 s; the mutant
    names 4 s, 12 s and 2 s).
    """
    m = three_axis_model()
    cfg = dataclasses.replace(config_of(m), measurement_interval=interval)
    fm = filter_model(m, cfg, p0_misalignment=np.diag([1e-6, 1e-6, -1e-2]))
    assert fm.dt == interval
    with pytest.raises(NumericalError, match=rf"alignment covariance at t = {when} s: not positive semi-definite"):
        covariance_history(fm, steps)
