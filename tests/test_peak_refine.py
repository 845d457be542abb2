"""The peak search between grid points (errbudget.design.metrics.refine_peak) on functions whose maximum
is known: a sinusoid on a ramp (positive, as an RMS is), sampled on grids of any length and phase, against
the maximum of its closed form (its ends and stationary points)."""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from errbudget.design.metrics import CANDIDATE_BAND, TIE, refine_peak

from hypothesis_profiles import examples


def _true_max(a, w, phi, c, b, t0, t1):
    """sup of a sin(w t + phi) + c (t - t0) + b on [t0, t1]: the ends and every stationary point inside."""
    f = lambda t: a * math.sin(w * t + phi) + c * (t - t0) + b   # noqa: E731
    best = max(f(t0), f(t1))
    if abs(c) < a * w:
        base = math.acos(-c / (a * w))            # cos(w t + phi) = -c / (a w)
        for root in (base, -base):
            k0 = math.floor((w * t0 + phi - root) / (2 * math.pi))
            for k in range(k0, k0 + int((w * (t1 - t0)) / (2 * math.pi)) + 3):
                t = (root + 2 * math.pi * k - phi) / w
                if t0 <= t <= t1:
                    best = max(best, f(t))
    return best


@settings(max_examples=examples(80))
@given(a=st.floats(0.0, 2.0), periods=st.floats(0.05, 6.0), phi=st.floats(0.0, 2 * math.pi),
       c=st.floats(-3.0, 3.0), points=st.integers(2, 400), t0=st.floats(0.0, 5e4), span=st.floats(1.0, 9e4))
def test_refined_peak_is_the_functions_maximum(a, periods, phi, c, points, t0, span):
    w = 2 * math.pi * periods / span
    c = c / span                                          # the ramp: up to 3 over the window
    b = a + abs(c) * span + 1.0                           # positive everywhere

    def f(t):
        return a * math.sin(w * t + phi) + c * (t - t0) + b

    grid = np.linspace(t0, t0 + span, points)
    values = np.array([f(t) for t in grid])
    found = refine_peak(grid, values, lambda lo: f)
    top = _true_max(a, w, phi, c, b, t0, t0 + span)
    # the search (scipy's bounded Brent) places a maximum to about sqrt(eps) |t| in time, which costs
    # a w^2 dt^2 / 2 in value; and of equal maxima (within TIE) the earliest time is given
    search = 1e-9 * b + a * w**2 * (2e-8 * (t0 + span)) ** 2 * 10
    assert found.value <= top + 1e-12 * b
    step = span / (points - 1)
    if a * (w * step) ** 2 / 8 < CANDIDATE_BAND * b / 2:  # resolved (samples within half the band of each
        # peak they straddle): the top's neighbours are candidates, and the search finds the top
        assert found.value >= top - search
    assert abs(found.value - f(found.time)) <= search + TIE * found.value
    assert t0 <= found.time <= t0 + span


def test_a_maximum_at_the_end_of_the_window_costs_five_evaluations():
    # a ramp: the last grid point is the maximum, found without creeping up on the bound
    calls = []

    def f(t):
        calls.append(t)
        return 1e-3 * t

    grid = np.linspace(0.0, 1200.0, 241)
    found = refine_peak(grid, 1e-3 * grid, lambda lo: f)
    assert (found.value, found.time) == (1.2, 1200.0) and len(calls) == 5
    # falling from t = 0: the first point, likewise
    calls.clear()
    found = refine_peak(grid, 1.0 - 1e-3 * grid, lambda lo: lambda t: (calls.append(t), 1.0 - 1e-3 * t)[1])
    assert (found.value, found.time) == (1.0, 0.0) and len(calls) == 5


def test_a_hump_in_the_last_interval_is_still_searched():
    # the last grid point is the largest sample, but the function peaks between the last two samples
    f = lambda t: 1.0 - (t - 1199.0) ** 2 * 1e-3   # noqa: E731  (maximum 1 at t = 1199)
    grid = np.linspace(0.0, 1200.0, 241)           # step 5 s: samples at 1195 (0.984) and 1200 (0.999)
    found = refine_peak(grid, np.array([f(t) for t in grid]), lambda lo: f)
    assert math.isclose(found.value, 1.0, abs_tol=1e-12) and math.isclose(found.time, 1199.0, abs_tol=1e-4)


def test_a_hump_just_after_the_start_is_still_searched():
    # the first sample is the largest and the quarter samples fall, but the function first rises
    f = lambda t: 1.0 - (t - 0.1) ** 2   # noqa: E731  (maximum 1 at t = 0.1)
    grid = np.linspace(0.0, 120.0, 25)   # step 5 s: the quarter samples at 1.25, 2.5, 3.75 s are below f(0)
    found = refine_peak(grid, np.array([f(t) for t in grid]), lambda lo: f)
    assert math.isclose(found.value, 1.0, abs_tol=1e-12) and math.isclose(found.time, 0.1, abs_tol=1e-6)
