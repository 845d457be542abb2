"""Tests written for the surviving mutants of the fourth sample (seed 27) in filtering/ (docs/testing.md,
"Mutation testing"), each against an oracle of its own:

* the filtered error of a time-invariant run whose truth has more process-noise factor columns than twice
  its states (Loop.prime's compression) against tests/test_filter_window.py's independent dense covariance
  recursion (scipy expm and quadrature, the design's own Riccati recursion);
* the window search at a fix on the window's start (the gate takes the value before the update there) and a
  rate (÷ t) against the same recursion: its 1-s maximum refined every millisecond, and the bounds
  v(T1)/T1 <= max v/t <= max v/T0 of a rate over [T0, T1];
* the longest fix interval whose peak stays inside a limit when only the shortest interval ``lo`` does: the
  documented contract (``lo`` itself returned, an InputError only when even ``lo`` exceeds the limit);
* the exact message of a closed loop that overflows in the window (a truth growing like e^t beside a
  stable design: e^{800} overflows a float).
"""

from __future__ import annotations

import dataclasses
from dataclasses import replace

import numpy as np
import pytest

import errbudget.filtering.window as window
from errbudget.errors import NumericalError
from errbudget.filtering.interval import longest_interval, peak_error
from errbudget.filtering.run import filter_setup, run_filter
from errbudget.filtering.window import filter_window_peaks
from errbudget.model.fixes import parse_fix
from filter_oracle import SOURCES
from modelhelpers import make

from test_filter_window import MODEL, _sawtooth


# ----------------------------------------------------------------------------- closedloop.py: Loop.prime

#: Five more white drifts on the same channel: each one's Q_d over 15 min has 5 columns on the 9 truth
#: states, 3 + 6·5 in all, beyond the 2·9 at which prime compresses them by QR.
WIDE = SOURCES + [{"name": f"drift {k}", "acts_on": "float_torque", "kind": "white",
                   "value": f"0.00{k} deg/sqrt(h)"} for k in (2, 3, 4, 5, 6)]


def test_a_truth_with_many_noise_columns_beside_an_omitting_design_matches_a_dense_recursion():
    """The batched total (total_only: Loop.prime, its noise factors compressed) with a design that omits a
    drift (so the design's steps are not reused) is the independent recursion's RMS before each fix."""
    model = make(sources=WIDE)
    fix = parse_fix("nav_error 100 m every 30 min")
    omit = ("drift 3",)
    result = run_filter(model, [900.0, 1800.0, 2700.0, 3600.0], fixes=[fix], omit=omit, total_only=True)
    i = result.output_index("nav_error")
    for t in (900.0, 2700.0, 3600.0):
        k = [r for r, (at, phase) in enumerate(zip(result.times, result.phases)) if at == t and phase != "after"]
        want = _sawtooth(model, 1800, 100.0, int(t), int(t), omit, refine=False)[0]    # before the fix at t
        assert result.actual_rms[k[0], i] == pytest.approx(want, rel=1e-6)


# ----------------------------------------------------------------------------- window.py

def test_a_fix_on_the_windows_start_is_judged_before_its_update():
    """Fixes every 30 min, window 3600..3700 s: the error is largest at 3600 s just before the fix (it drops
    then and 100 s of growth do not bring it back); the oracle's value there, refined."""
    fix = parse_fix("nav_error 100 m every 30 min")
    got = filter_window_peaks(MODEL, "nav_error", 3600.0, 3700.0, fixes=[fix]).total
    coarse, refined, when = _sawtooth(MODEL, 1800, 100.0, 3600, 3700)
    assert when == 3600.0
    assert got.time == 3600.0 and got.value == pytest.approx(refined, rel=1e-9)


def test_a_rate_over_a_window_is_the_value_divided_by_its_time():
    """max v(t)/t over [T0, T1] lies between v(T1)/T1 and max v / T0 (v from the dense recursion)."""
    fix = parse_fix("nav_error 100 m every 30 min")
    t0, t1 = 1000, 3600
    rate = filter_window_peaks(MODEL, "nav_error", float(t0), float(t1), fixes=[fix], per_time=True).total
    _, top, _ = _sawtooth(MODEL, 1800, 100.0, t0, t1)
    at_end = _sawtooth(MODEL, 1800, 100.0, t1, t1, refine=False)[0]
    assert at_end / t1 * (1 - 1e-9) <= rate.value <= top / t0 * (1 + 1e-9)
    assert t0 <= rate.time <= t1


def test_an_overflowing_closed_loop_in_the_window_names_the_propagation(monkeypatch):
    """A truth growing like e^{t} (F + I) beside the stable design overflows before 800 s: the message names
    the propagation ("filter total") and the window."""
    def unstable(*args, **kwargs):
        setup = filter_setup(*args, **kwargs)
        stage = setup.stages[0]
        grown = dataclasses.replace(stage.truth, f=stage.truth.f + np.eye(stage.truth.n))
        return dataclasses.replace(setup, stages=(dataclasses.replace(stage, truth=grown),) + setup.stages[1:],
                                   truth=grown)

    monkeypatch.setattr(window, "filter_setup", unstable)
    model = make(sources=SOURCES[:1])
    fix = parse_fix("nav_error 100 m every 100 s")
    with np.errstate(all="ignore"), pytest.raises(NumericalError) as err:
        filter_window_peaks(model, "nav_error", 0.0, 800.0, fixes=[fix])
    assert str(err.value) == "filter total: the closed-loop covariance is not finite in the window"


# ----------------------------------------------------------------------------- interval.py

def test_the_shortest_interval_is_returned_when_only_it_keeps_the_limit():
    """A limit just above the peak with fixes every ``lo`` s (and below it at lo·(1 + tol)): ``lo`` is the
    longest interval that holds (the docstring: an InputError only if even ``lo`` exceeds the limit)."""
    model = make(sources=SOURCES)
    fix = parse_fix("nav_error 100 m every 30 min")
    lo, until, tol = 600.0, 3600.0, 0.01

    def peak(interval):
        return peak_error(model, replace(fix, interval=interval, start=interval), ["nav_error"], until=until)

    limit = peak(lo) * (1 + 1e-9)
    assert peak(lo * (1 + tol)) > limit          # the premise: nothing longer than lo holds
    got = longest_interval(model, fix, limit, outputs=["nav_error"], until=until, lo=lo, tol=tol)
    assert got == lo
