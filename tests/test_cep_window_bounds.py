"""The cheap CEP bounds behind a window search (``statistic_bounds``, ``near_top``) and the search they
speed up: the bounds hold against the exact offset-Gaussian CEP and a seeded sampling of it, and the
window maximum found through them is the one found on the exact values, bit for bit."""

from __future__ import annotations

import numpy as np
from hypothesis import example, given, settings, strategies as st

from errbudget.engine.horizontal import statistic, statistic_bounds
from errbudget.engine.peaks import CANDIDATE_BAND, near_top, refine_peak


def _rows(seed_values):
    """Offset Gaussians from hypothesis' numbers: covariance L Lᵀ and an offset, m² and m."""
    a, b, c, mx, my = seed_values
    cov = np.array([[a * a, a * b], [a * b, b * b + c * c]])
    return cov, np.array([mx, my])


finite = st.floats(-1e3, 1e3, allow_nan=False)
positive = st.floats(1e-3, 1e3, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(positive, finite, st.floats(0, 1e3), finite, finite), min_size=1, max_size=8),
       st.sampled_from(["CEP50", "CEP95"]))
@example([(1.0, 0.0, 0.0, 0.0, 1.8239470663085925e-256)], "CEP50")   # |m|² underflows (found by hypothesis)
def test_the_bounds_hold_against_the_exact_cep(rows, name):
    cov = np.array([_rows(r)[0] for r in rows])
    mean = np.array([_rows(r)[1] for r in rows])
    bounds = statistic_bounds(name, cov, mean)
    if bounds is None:                 # every offset exactly zero: the zero-mean rule, no bounds needed
        assert not np.any(mean)
        return
    lo, hi = bounds
    exact = np.atleast_1d(statistic(name, cov, mean))
    assert np.all(lo <= exact * (1 + 1e-12) + 1e-12)
    assert np.all(exact <= hi * (1 + 1e-12) + 1e-12)


def test_the_bounds_against_sampling():
    """The probability inside lo is below p and inside hi above it, by 200 000 seeded samples (any seed: the
    margins are many binomial standard deviations, 0.0011 at p = 0.5)."""
    rng = np.random.default_rng()
    cov = np.array([[4.0, 1.5], [1.5, 1.0]])
    mean = np.array([3.0, -1.0])
    lo, hi = statistic_bounds("CEP50", cov[None], mean[None])
    e = rng.multivariate_normal(mean, cov, size=200_000)
    r = np.hypot(e[:, 0], e[:, 1])
    assert np.mean(r <= lo[0]) < 0.5 - 0.01 and np.mean(r <= hi[0]) > 0.5 + 0.01


@settings(max_examples=15, deadline=None)
@given(st.floats(0.1, 10), st.floats(0.0, 3.0), st.floats(0.2, 5.0), st.floats(0, 6.28), st.booleans())
def test_a_window_maximum_through_the_bounds_is_the_exact_one(sigma, offset_rate, ellipse, phase, rate):
    """A day of Schuler-like offset and covariance on a 15-min grid: refine_peak on ``near_top``'s values gives
    the maximum and its time it gives on the exact values (the rows it prunes can be neither)."""
    t = np.arange(1.0, 86400.0, 900.0)
    w = 2 * np.pi / 5060.0
    m = np.stack([offset_rate * t * (1 + 0.3 * np.sin(w * t + phase)), 50 * np.cos(w * t)], axis=1)
    s1 = (sigma * np.sqrt(t)) ** 2
    cov = np.zeros((t.size, 2, 2))
    cov[:, 0, 0], cov[:, 1, 1], cov[:, 0, 1] = s1, s1 / ellipse, 0.1 * s1 / ellipse
    cov[:, 1, 0] = cov[:, 0, 1]
    divisor = t if rate else None
    exact = np.atleast_1d(statistic("CEP50", cov, m))
    exact = exact / t if rate else exact
    fast = near_top("CEP50", cov, m, divisor)
    top = exact.max()
    band = fast < (1 - CANDIDATE_BAND) * top
    assert np.all(fast[~band] == exact[~band])          # the kept rows are exact, bit for bit
    assert np.all(fast >= exact * (1 - 1e-12))           # the others are upper bounds, below the band
    def local_at(lo):                                    # a stand-in refinement: interpolate the exact values
        return lambda x: float(np.interp(x, t, exact))
    assert refine_peak(t, fast, local_at) == refine_peak(t, exact, local_at)


def test_the_search_prunes_rows_far_below_the_maximum():
    """A known offset growing over the day: the early rows are bounds (cheap), the rows near the end exact."""
    t = np.arange(1.0, 86400.0, 900.0)
    m = np.stack([0.05 * t, 0.02 * t], axis=1)
    cov = np.zeros((t.size, 2, 2))
    cov[:, 0, 0], cov[:, 1, 1] = 100.0 + 0.01 * t, 50.0 + 0.005 * t
    exact = np.atleast_1d(statistic("CEP50", cov, m))
    fast = near_top("CEP50", cov, m)
    pruned = fast != exact
    assert pruned[: t.size // 2].all() and not pruned[-2:].any()   # the maximum and its neighbour
    assert np.all(fast[pruned] < (1 - CANDIDATE_BAND) * exact.max())


def test_rows_whose_bounds_are_tight_stay_exact():
    """A known offset with a small scatter (σ ~ 1e-4 |m|): lo and hi are within 1.2e-4 of each other, so the
    rows near the maximum must be evaluated, not given their hi (which is above the exact value)."""
    t = np.arange(1.0, 86400.0, 900.0)
    m = np.stack([100.0 * t, 20.0 * t], axis=1)
    cov = np.zeros((t.size, 2, 2))
    cov[:, 0, 0] = cov[:, 1, 1] = (1e-4 * 100.0 * t) ** 2
    exact = np.atleast_1d(statistic("CEP50", cov, m))
    fast = near_top("CEP50", cov, m)
    inside = exact >= (1 - CANDIDATE_BAND) * exact.max()
    assert inside.sum() >= 1 and np.all(fast[inside] == exact[inside])
