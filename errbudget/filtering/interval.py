"""How often to fix: the peak filtered error as a function of the fix interval, and the longest interval
that keeps it inside a limit.

The metric of a run is the largest RMS of the (root-sum-square of the) chosen
outputs over the run — the top of the sawtooth, looked for on a grid of
:data:`PEAK_POINTS` times per interval besides the instants just before each
fix (the error need not peak just before a fix: beyond half a Schuler period
the free oscillation can peak between fixes). For a horizontal position the
outputs are ``north, east`` and the metric is the radial RMS (DRMS).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..errors import InputError
from ..model.fixes import Fix
from .run import run_filter

#: Output times per fix interval on which the peak is looked for.
PEAK_POINTS = 16


def peak_error(model, fix: Fix, outputs, *, until: float, design=None, omit=(), fixes=()) -> float:
    """Largest actual RMS of ``outputs`` (their RSS), rad, over ``(0, until]`` s with ``fix`` (plus the other
    fix series ``fixes``, unchanged)."""
    step = min(fix.interval, until) / PEAK_POINTS
    times = step * np.arange(1, int(np.ceil(until / step)) + 1)
    times[-1] = min(times[-1], until)
    times = np.unique(times)
    result = run_filter(model, times, fixes=[fix, *fixes], design=design, omit=omit)
    idx = [result.output_index(o) for o in outputs]
    return float(np.max(np.sqrt(np.sum(result.total_rms[:, idx] ** 2, axis=1))))


def longest_interval(model, fix: Fix, limit: float, *, outputs, until: float = 86400.0, lo: float = 60.0,
                     tol: float = 0.01, design=None, omit=(), fixes=(), exact: bool = False) -> float:
    """The longest fix interval (fixes from one interval on) whose peak error stays <= ``limit`` rad.

    Bisection on the interval between ``lo`` and ``until`` s to a relative ``tol``, assuming the
    peak grows with the interval (it does for the shipped models; the result is checked). With
    ``exact`` the last bracket is solved for equality, peak = ``limit``, by
    :func:`scipy.optimize.brentq` (the peak is continuous in the interval). ``fixes`` are other
    fix series, kept as they are. ``until`` itself means no fix is needed before ``until``.

    Raises
    ------
    InputError
        If even fixes every ``lo`` s exceed the limit (the limit is below the fix noise's floor).
    """
    def excess(interval: float) -> float:
        trial = replace(fix, interval=interval, start=interval)
        return peak_error(model, trial, outputs, until=until, design=design, omit=omit, fixes=fixes) - limit

    if excess(until) <= 0:
        return float(until)
    a, b = lo, until                              # ok(a) is checked last: short intervals are the costly runs
    while b - a > tol * a:
        mid = np.sqrt(a * b)
        a, b = (mid, b) if excess(mid) <= 0 else (a, mid)
    f_a = excess(a) if exact or a == lo else -1.0
    if a == lo and f_a > 0:
        raise InputError(f"even a fix every {lo:g} s exceeds the limit {limit:.4g} rad", field="limit")
    if exact and f_a < 0:
        from scipy.optimize import brentq

        a = brentq(excess, a, b, xtol=1e-12 * b, rtol=1e-12, maxiter=100)
    return float(a)
