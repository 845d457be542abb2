"""Window requirements ``OUTPUT <= LIMIT over T0..T1``: the largest value over the window, in the gate and
the allocation, against an independent dense evaluation (``windowhelpers.dense_maximum``: a budget run on
every second of the window, refined by a run every millisecond around each 1-s local maximum)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from errbudget.design.allocate import allocate, allocate_all
from errbudget.ci.gate import evaluate
from errbudget.design.prediction import window_peak
from errbudget.design.metrics import parse_metric
from errbudget.errors import RequirementError
from errbudget.model.modelfile import loads, resolve, shipped_models
from errbudget.model.requirements import parse_requirement, parse_requirements_section, parse_window
from errbudget.plant.mechanisation import outputs

from hypothesis_profiles import examples
from windowhelpers import SHIP, SURVEY, dense_maximum, one_second_grid, requirement_values, source_values

HOUR = 3600.0


@pytest.fixture(scope="module")
def ship():
    return loads(SHIP, source="ship52.toml")


@pytest.fixture(scope="module")
def survey():
    return loads(SURVEY, source="survey52.toml")


# ----------------------------------------------------------------------------- grammar


@pytest.mark.parametrize("text, span, rate, sigma", [
    ("nav_error <= 2 nmi over 0..24 h", (0.0, 86400.0), False, 1.0),
    ("nav_error <= 2 nmi over 30 min..2 h, 3 sigma", (1800.0, 7200.0), False, 3.0),
    ("north <= 1 nmi/h over 1..24 h", (3600.0, 86400.0), True, 1.0),
    ("horizontal CEP95 <= 4 km OVER 0.5..1.5 h", (1800.0, 5400.0), False, 1.0),
    ("azimuth <= 5 arcmin over 600 s..3 h", (600.0, 10800.0), False, 1.0),
])
def test_window_forms(text, span, rate, sigma):
    r = parse_requirement(text)
    assert r.window and r.span == span and r.start == span[0] and r.time == span[1]
    assert (r.rate, r.sigma, r.text) == (rate, sigma, text)
    assert not parse_requirement("nav_error <= 2 nmi @ 24 h").window
    assert parse_requirement("nav_error <= 2 nmi @ 24 h").span == (86400.0, 86400.0)


@pytest.mark.parametrize("text, message", [
    ("nav_error <= 2 nmi over 2..1 h", "expected a window T0..T1 with T0 < T1, found '2..1 h' in "),
    ("nav_error <= 2 nmi over 24 h", "expected a window 'T0..T1'"),
    ("nav_error <= 2 nmi over 1 h..2 m", "expected 's', found '2 m'"),
    ("nav_error <= 1 nmi/h over 0..8 h", "undefined at t = 0: expected a window that starts after 0"),
    ("nav_error <= 2 nmi over 0..1e9 h", "expected a time from 0 s to 1e+07 s"),
])
def test_window_errors(text, message):
    with pytest.raises(RequirementError) as err:
        parse_requirement(text, field="--require")
    assert message in err.value.message and err.value.field == "--require"


def test_window_parser_alone_and_in_metrics():
    assert parse_window("0..24 h") == (0.0, 86400.0) and parse_window("1.5..3 h") == (5400.0, 10800.0)
    assert parse_window(" 10 min .. 1 h ") == (600.0, 3600.0)
    # the sweep metrics read windows with the same parser; 'peak' may be left out as in a requirement
    m = parse_metric("nav_error over 0.5..1.5 h")
    assert (m.kind, m.start, m.stop, m.name) == ("peak", 1800.0, 5400.0, "peak_nav_error")
    assert parse_metric("peak nav_error over 0.5..1.5 h").stop == 5400.0


def test_model_file_over_key():
    (r,) = parse_requirements_section([{"output": "nav_error", "limit": "2 nmi", "over": "0..24 h"}])
    assert r == parse_requirement("nav_error <= 2 nmi over 0..24 h")
    for entry, field, message in [
        ({"output": "nav_error", "limit": "2 nmi"}, "requirements[0].time", "missing key 'time'"),
        ({"output": "nav_error", "limit": "2 nmi", "time": "1 h", "over": "0..1 h"}, "requirements[0].over",
         "found both"),
        ({"output": "nav_error", "limit": "2 nmi", "over": 3}, "requirements[0].over", "expected a window"),
        ({"output": "nav_error", "limit": "2 nmi", "over": "3 h..1 h"}, "requirements[0].over", "T0 < T1"),
    ]:
        with pytest.raises(RequirementError) as err:
            parse_requirements_section([entry])
        assert err.value.field == field and message in err.value.message


# ----------------------------------------------------------------------------- the window maximum


def _scaled(model, logs):
    """``model`` with each source's magnitude times 10**log (cycled): other shapes of the total over time."""
    return model.with_sources(dataclasses.replace(s, value=s.value * 10.0 ** logs[i % len(logs)])
                              for i, s in enumerate(model.sources))


def _requirement(model, choice: int, t0: float, t1: float, rate: bool):
    names = list(outputs(model.mechanisation))
    options = [(o, None) for o in names] + ([("horizontal", s) for s in ("CEP50", "2DRMS")]
                                            if "north" in names else [])
    output, statistic = options[choice % len(options)]
    unit = ("nmi" if output != "azimuth" else "arcmin") + ("/h" if rate else "")
    head = output if statistic is None else f"horizontal {statistic}"
    return parse_requirement(f"{head} <= 1 {unit} over {t0!r} s..{t1!r} s")


@settings(max_examples=examples(8), suppress_health_check=[HealthCheck.too_slow])
@given(name=st.sampled_from(sorted(shipped_models())), logs=st.lists(st.floats(-3.0, 1.0), min_size=1, max_size=4),
       choice=st.integers(0, 5), t0=st.floats(0.0, 1.5 * HOUR), span=st.floats(60.0, 1.5 * HOUR),
       rate=st.booleans())
def test_window_maximum_against_a_dense_evaluation(name, logs, choice, t0, span, rate):
    model = _scaled(resolve(name), logs)
    t0 = max(t0, 60.0) if rate else t0
    r = _requirement(model, choice, t0, t0 + span, rate)
    found = window_peak(model, r)
    every_second, refined = dense_maximum(model, r)
    # never below the 1-s maximum (but for the rounding of two propagation paths) ...
    assert found.value >= every_second * (1 - 1e-12)
    # ... and the maximum itself: between two seconds a Schuler hump rises (omega 0.5 s)^2 / 2 ~ 2e-7 of
    # its value above the 1-s samples, which the millisecond refinement of the oracle resolves
    assert found.value == pytest.approx(refined, rel=1e-9, abs=0)
    assert r.start <= found.time <= r.time
    assert requirement_values(model, r, [found.time])[0] == pytest.approx(found.value, rel=1e-9, abs=0)


#: The survey model with a deterministic initial tilt: a known offset in the horizontal statistic.
TILTED = SURVEY + '''
[[sources]]
name = "initial tilt x"
acts_on = "initial_tilt"
axis = "x"
kind = "deterministic"
value = "40 arcsec"
'''


@pytest.mark.parametrize("name, text", [
    ("survey", "horizontal CEP50 <= 1 nmi/h over 600 s..1.5 h"),
    ("tilted", "horizontal CEP50 <= 1 nmi over 1..6 min"),
    ("tilted", "horizontal CEP95 <= 1 nmi/h over 2..6 min"),
    ("survey", "horizontal CEP95 <= 1 nmi over 0.5..2 h"),
    ("type2-3axis", "horizontal 2DRMS <= 1 nmi/h over 0.2..1.2 h"),
    ("type1-3axis-wgs84", "horizontal CEP50 <= 1 nmi over 1..2 h"),
])
def test_horizontal_window_maximum_against_a_dense_evaluation(name, text, survey):
    model = {"survey": survey, "tilted": loads(TILTED, source="tilted.toml")}.get(name) or resolve(name)
    r = parse_requirement(text)
    found = window_peak(model, r)
    every_second, refined = dense_maximum(model, r)
    assert found.value >= every_second * (1 - 1e-12)
    assert found.value == pytest.approx(refined, rel=1e-9, abs=0)


def test_a_maximum_between_seconds_is_found():
    # a velocity step's Schuler oscillation dominates: the largest value is inside the window, between samples
    paper = resolve("type1-paper")
    model = _scaled(paper, [0.0, -3.0, -3.0, -3.0, -3.0, -3.0])        # velocity step first: kept
    r = parse_requirement("nav_error <= 1 nmi over 0..2 h")
    found = window_peak(model, r)
    every_second, refined = dense_maximum(model, r)
    assert 0 < found.time < r.time and found.value > every_second * (1 + 1e-9)   # the 1-s grid misses it
    assert found.value == pytest.approx(refined, rel=1e-9, abs=0)


def test_long_horizon_window():
    # a day into the mission, three hours of Schuler humps on the Earth-rate envelope
    model = _scaled(resolve("type1-paper"), [0.0, -2.0, -2.0, -2.0, -2.0, -2.0])
    r = parse_requirement("nav_error <= 1 nmi over 22..25 h")
    found = window_peak(model, r)
    every_second, refined = dense_maximum(model, r)
    assert found.value >= every_second * (1 - 1e-12)
    assert found.value == pytest.approx(refined, rel=1e-9, abs=0)


def test_at_time_rate_is_the_value_at_t_over_t(ship):
    # '@ T' unchanged: the value at T divided by T (not the largest of value(t) / t before T)
    at = evaluate(ship, [parse_requirement("nav_error <= 1 nmi/h @ 8 h")]).checks[0]
    value = requirement_values(ship, parse_requirement("nav_error <= 1 nmi @ 8 h"), [8 * HOUR])[0]
    assert at.predicted == pytest.approx(value / (8 * HOUR), rel=1e-12) and at.time == 8 * HOUR


def test_gate_reports_where_the_window_maximum_is(ship):
    reqs = [parse_requirement(t) for t in ("nav_error <= 3 nmi over 0..12 h", "nav_error <= 1 nmi/h over 1..12 h",
                                           "nav_error <= 3 nmi @ 12 h")]
    result = evaluate(ship, reqs)
    window, rate, at = result.checks
    grid = one_second_grid(0.0, 12 * HOUR)
    values = requirement_values(ship, reqs[0], grid)
    assert window.predicted >= values.max() * (1 - 1e-12)
    assert abs(window.time - grid[np.argmax(values)]) <= 1.0
    rates = requirement_values(ship, reqs[1], one_second_grid(HOUR, 12 * HOUR))
    assert rate.predicted == pytest.approx(rates.max(), rel=1e-6)
    assert at.time == 12 * HOUR and at.predicted <= window.predicted * (1 + 1e-12)
    # the largest source is the one at the time of the maximum
    assert window.largest_source == "gyro drift"


# ----------------------------------------------------------------------------- allocation over a window


def _check_allocation(model, text):
    """Allocate for ``text``; then, independently, budget runs with the allocated and the alone magnitudes on
    every second of the window: the limit holds at every second, and is reached (within the 1-s sampling)."""
    r = parse_requirement(text)
    a = allocate(model, r)
    grid = one_second_grid(*r.span)
    allocated = model.with_sources(dataclasses.replace(s, value=row.allocated)
                                   for s, row in zip(model.sources, a.sources))
    joint = requirement_values(allocated, r, grid)
    assert joint.max() <= r.limit * (1 + 1e-9)
    assert joint.max() >= r.limit * (1 - 1e-6)
    alone = model.with_sources(dataclasses.replace(s, value=row.alone_max)
                               for s, row in zip(model.sources, a.sources))
    each = source_values(alone, r, grid)
    assert np.all(each.max(axis=1) <= r.limit * (1 + 1e-9))
    assert np.all(each.max(axis=1) >= r.limit * (1 - 1e-6))
    return a


def test_allocation_holds_at_every_second_of_the_window(ship):
    a = _check_allocation(ship, "nav_error <= 1 nmi over 0..6 h")
    # the pendulum bias binds at its own Schuler peak, not at the window's end
    bias = a.sources[0]
    assert 0 < bias.peak_time < 6 * HOUR and a.time is not None and a.allocated_time is not None


def test_allocation_against_a_rate_window_holds_at_every_second(ship):
    _check_allocation(ship, "nav_error <= 0.5 nmi/h over 1..4 h")


def test_horizontal_and_heading_allocation_hold_at_every_second(survey):
    _check_allocation(survey, "horizontal CEP50 <= 1 nmi over 0..2 h")
    _check_allocation(loads(TILTED, source="tilted.toml"), "horizontal CEP50 <= 1 nmi over 1..6 min")
    _check_allocation(survey, "azimuth <= 2 arcmin over 0.5..2.5 h")


def test_the_instant_allocation_is_far_too_generous_where_the_window_is_not(ship):
    # the case: at 24 h the pendulum bias's Schuler response is near a zero crossing
    at = allocate(ship, parse_requirement("nav_error <= 2 nmi @ 24 h")).sources[0]
    over = allocate(ship, parse_requirement("nav_error <= 2 nmi over 0..24 h")).sources[0]
    assert at.name == over.name == "pendulum bias"
    assert over.alone_max < at.alone_max / 100
    # checked independently on every 10 s of the day (a Schuler hump moves 1e-5 of its value in 5 s)
    r = parse_requirement("nav_error <= 2 nmi over 0..24 h")
    alone = ship.with_sources([dataclasses.replace(ship.sources[0], value=over.alone_max)])
    values = requirement_values(alone, r, np.linspace(0.0, 24 * HOUR, 8641))
    assert values.max() <= r.limit * (1 + 1e-9) and values.max() >= r.limit * (1 - 1e-4)


def test_allocate_all_with_a_window_and_an_instant(ship):
    reqs = [parse_requirement("nav_error <= 1 nmi over 0..6 h"), parse_requirement("nav_error <= 0.8 nmi @ 2 h")]
    a = allocate_all(ship, reqs)
    assert all(c.predicted_allocated <= c.limit * (1 + 1e-6) for c in a.checks)
    assert a.checks[0].allocated_time is not None and a.checks[1].allocated_time is None
    allocated = ship.with_sources(dataclasses.replace(s, value=row.allocated) for s, row in zip(ship.sources,
                                                                                                  a.sources))
    assert requirement_values(allocated, reqs[0], one_second_grid(0.0, 6 * HOUR)).max() <= \
        reqs[0].limit * (1 + 1e-9)


def test_filtered_allocation_refuses_a_fix_interval_over_a_window(ship):
    from errbudget.design.filtered_allocation import refuse_window

    with pytest.raises(RequirementError, match="for fixes.interval: the fix interval is allocated against"):
        refuse_window(parse_requirement("nav_error <= 1 nmi over 0..6 h"))
    assert math.isfinite(ship.sources[0].value)


def test_a_window_too_long_to_search_is_refused_before_any_work(survey):
    from errbudget.errors import InputError

    r = parse_requirement("north <= 1 nmi over 0..2700 h")
    for run_it in (lambda: evaluate(survey, [r]), lambda: allocate(survey, r)):
        with pytest.raises(InputError, match=r"the search grid of 'north <= 1 nmi over 0..2700 h' is 1944010 "
                                             r"times x \d+ states"):
            run_it()
