"""Tests written for the surviving mutants of filtering/ of the seed-31 blind sample (docs/testing.md,
"Mutation testing"), each against an oracle of its own:

* the contract of :func:`longest_interval`, the longest interval whose peak stays ``<= limit``: with the
  limit set to the peak of the first interval the bisection tries, sqrt(lo · until) (a closed form), that
  interval holds, so the answer is no shorter than it;
* the documented ``noise`` of :class:`FilterSystem` ("Empty: (W_j, 1)"): a system without it gives
  ``(W_j, 1.0)`` per source, and a window search whose truth systems carry no ``noise`` is the independent
  dense covariance recursion of tests/test_filter_window.py (scipy expm and quadrature, its own Riccati);
* the refusals' contract (InputError: the field named, the message what was expected and what was found):
  an initial velocity error on a single-axis model names ``--initial-velocity-sd``; a rate over a window
  from t = 0 names ``metric`` and the start found.
"""

from __future__ import annotations

import dataclasses
from dataclasses import replace

import numpy as np
import pytest

import errbudget.filtering.window as window
from errbudget.errors import InputError
from errbudget.filtering.interval import longest_interval, peak_error
from errbudget.filtering.run import filter_setup
from errbudget.filtering.system import build_system, initial_velocity_sd
from errbudget.filtering.window import filter_window_peaks
from errbudget.model.fixes import parse_fix
from errbudget.plant.mechanisation import build_plant
from filter_oracle import SOURCES
from modelhelpers import make

from test_filter_window import MODEL, _sawtooth


# ----------------------------------------------------------------------------- interval.py

def test_an_interval_whose_peak_equals_the_limit_holds():
    """The limit is the peak with fixes every sqrt(lo · until) s, the bisection's first trial: "peak error
    stays <= limit" holds there, so the longest interval is at least that one (a `<` test would drop it and
    answer below it). Kills seed-31 interval.longest_interval #42."""
    model = make(sources=SOURCES)
    fix = parse_fix("nav_error 100 m every 30 min")
    lo, until, tol = 600.0, 3600.0, 0.05
    first = np.sqrt(lo * until)

    def peak(interval):
        return peak_error(model, replace(fix, interval=interval, start=interval), ["nav_error"], until=until)

    limit = peak(first)
    assert peak(until) > limit                   # the premise: a fix is needed before `until`
    got = longest_interval(model, fix, limit, outputs=["nav_error"], until=until, lo=lo, tol=tol)
    assert first <= got < until
    assert peak(got) <= limit


# ----------------------------------------------------------------------------- system.py

def test_a_system_without_unit_noise_gives_each_sources_own_intensity():
    """FilterSystem.noise empty: unit_noise(j) is (W_j, 1.0), the documented default. Kills seed-31
    system.FilterSystem.unit_noise #2."""
    system = build_system(build_plant(MODEL), MODEL.sources)
    bare = replace(system, noise=())
    for j in range(len(bare.sources)):
        w_unit, scale = bare.unit_noise(j)
        assert w_unit is bare.w[j] and scale == 1.0


def test_a_window_search_on_systems_without_unit_noise_matches_the_dense_recursion(monkeypatch):
    """Every truth system of the setup stripped of ``noise`` (W_j = 1² W_j): the window maximum is still the
    oracle's refined maximum. Kills seed-31 system.FilterSystem.unit_noise #2 (through the closed loop)."""
    def bare(*args, **kwargs):
        setup = filter_setup(*args, **kwargs)
        stages = tuple(dataclasses.replace(s, truth=replace(s.truth, noise=())) for s in setup.stages)
        return dataclasses.replace(setup, stages=stages, truth=stages[0].truth)

    monkeypatch.setattr(window, "filter_setup", bare)
    fix = parse_fix("nav_error 100 m every 30 min")
    got = filter_window_peaks(MODEL, "nav_error", 3000.0, 3700.0, fixes=[fix]).total
    _, refined, when = _sawtooth(MODEL, 1800, 100.0, 3000, 3700)
    assert got.time == pytest.approx(when, abs=1e-3)
    assert got.value == pytest.approx(refined, rel=1e-9)


def test_an_initial_velocity_error_on_a_single_axis_model_names_the_option():
    """A single-axis model has no velocity state: refused, naming the CLI option it came from. Kills seed-31
    system.initial_velocity_sd #6 (field "XX--initial-velocity-sdXX")."""
    model = make(sources=SOURCES)
    with pytest.raises(InputError) as exc:
        initial_velocity_sd(model, 1.0)
    assert exc.value.field == "--initial-velocity-sd"
    assert exc.value.message == f"an initial velocity error needs a three-axis model, found {model.mechanisation!r}"


# ----------------------------------------------------------------------------- window.py

@pytest.mark.parametrize("start", [0.0, 0])
def test_a_rate_from_time_zero_is_refused_naming_the_metric_and_the_start(start):
    """per_time over a window from t = 0 (v/t undefined there): an InputError on ``metric`` whose message says
    what was expected and the start found. Kills seed-31 window.filter_window_peaks #28 (message None)."""
    with pytest.raises(InputError) as exc:
        filter_window_peaks(MODEL, "nav_error", start, 3600.0, per_time=True)
    assert exc.value.field == "metric"
    assert exc.value.message == ("a value per time is undefined at t = 0: expected a window starting after 0, "
                                 f"found {start!r} s")
    assert str(exc.value) == f"metric: {exc.value.message}"
