"""sensitivity of a window requirement (``OUTPUT <= LIMIT over T0..T1``): the elasticity of its largest value.

Oracle: central differences of independent window maxima, each from the dense evaluation of
tests/windowhelpers.py (the requirement's value every second of the window from its own budget run,
refined every 5 ms around the largest seconds) on the model with the parameter moved by ±h; models
written here (windowhelpers), not shipped ones. The envelope theorem (the derivative of a maximum is
the derivative at the maximising time) holds where the maximum is unique, inside the window or at one of
its ends (then it stays there: the one-sided value); both cases are checked.
"""

import json
import math
from dataclasses import replace

import pytest
from clihelpers import run
from windowhelpers import SHIP, SURVEY, dense_maximum

from errbudget.design.prediction import window_peak
from errbudget.design.sensitivity import sensitivities
from errbudget.model.keys import get_value, resolve_key, with_value
from errbudget.model.modelfile import loads
from errbudget.model.requirements import parse_requirement

#: Central-difference step of the oracle (relative); its truncation error is O(h^2), about 1e-6 here.
H = 1e-3


def _quiet(model):
    """The ship model with a five times smaller gyro drift: the pendulum bias's Schuler hump (about 42 min)
    makes the window maxima interior."""
    return model.with_sources(replace(s, value=s.value / 5) if s.name == "gyro drift" else s for s in model.sources)


def _scaled(model, name, factor):
    return model.with_sources(replace(s, value=s.value * factor) if s.name == name else s for s in model.sources)


def _dense(model, req):
    return dense_maximum(model, req)[1]


#: An interior maximum (the pendulum bias's hump), one at the window's end (rising through it), a rate.
WINDOWS = ("nav_error <= 0.2 nmi over 20..100 min", "nav_error <= 0.2 nmi over 30..40 min",
           "nav_error <= 0.3 nmi/h over 30 min..3 h")


@pytest.fixture(scope="module")
def ship():
    return _quiet(loads(SHIP))


@pytest.mark.parametrize("text", WINDOWS)
def test_source_elasticities_equal_differences_of_independent_window_maxima(ship, text):
    req = parse_requirement(text)
    result = sensitivities(ship, requirements=[req], params=[])
    assert result.totals[0] == pytest.approx(_dense(ship, req), rel=1e-9)
    for row in result.rows:
        name = row.name.split(".", 1)[1].rsplit(".", 1)[0]
        up, down = _dense(_scaled(ship, name, 1 + H), req), _dense(_scaled(ship, name, 1 - H), req)
        want = (math.log(up) - math.log(down)) / (math.log1p(H) - math.log1p(-H))
        if abs(want) < 1e-3:            # a source that hardly moves the maximum: its share, to rounding
            assert abs(row.elasticity[0]) < 2e-3, name
            continue
        assert row.elasticity[0] == pytest.approx(want, rel=1e-5), name


def test_the_window_maxima_are_interior_and_at_an_end():
    # what the parametrisation above covers: the first window's maximum inside it, the second's at its end
    ship = _quiet(loads(SHIP))
    inside, end = (window_peak(ship, parse_requirement(t)) for t in WINDOWS[:2])
    assert 20 * 60 + 60 < inside.time < 100 * 60 - 60
    assert end.time == 40 * 60


# the Earth's radius and gravity move the Schuler period, so the time of the largest value moves too
@pytest.mark.parametrize("key", ["pendulum.unbalance", "earth.gravity", "earth.radius"])
def test_plant_parameter_derivative_equals_differences_of_independent_window_maxima(ship, key):
    req = parse_requirement(WINDOWS[0])
    row = sensitivities(ship, requirements=[req], params=[key]).rows[-1]
    assert row.converged
    pk = resolve_key(ship, key)
    v = get_value(ship, pk)
    h = H * abs(v)
    up, down = _dense(with_value(ship, pk, v + h), req), _dense(with_value(ship, pk, v - h), req)
    want = (up - down) / (2 * h) * pk.unit_scale       # per display unit, as the row reports it
    assert row.derivative[0] == pytest.approx(want, rel=1e-5)


def test_horizontal_cep_window_source_elasticities():
    survey = loads(SURVEY)
    req = parse_requirement("horizontal CEP50 <= 1 nmi over 20..70 min")
    result = sensitivities(survey, requirements=[req], params=[])
    rows = {r.name: r for r in result.rows}
    for name in ("pendulum bias x", "gyro bias x"):
        up, down = _dense(_scaled(survey, name, 1 + H), req), _dense(_scaled(survey, name, 1 - H), req)
        want = (math.log(up) - math.log(down)) / (math.log1p(H) - math.log1p(-H))
        assert abs(want) > 1e-2
        assert rows[f"sources.{name}.value"].elasticity[0] == pytest.approx(want, rel=1e-5), name


def test_cli_window_sensitivity(tmp_path):
    model = tmp_path / "ship.toml"
    model.write_text(SHIP.replace('value = "0.003 deg/h"', 'value = "0.0006 deg/h"'))
    r = run("sensitivity", model, "--require", WINDOWS[0], "--param", "tuning.mistuning", "--format", "json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    ship = _quiet(loads(SHIP))
    text = json.dumps(doc)
    assert WINDOWS[0] in text
    want = sensitivities(ship, requirements=[parse_requirement(WINDOWS[0])], params=["tuning.mistuning"])
    got = {row["name"]: row for row in doc["rows"]} if "rows" in doc else None
    assert got is not None, list(doc)
    for row in want.rows:
        assert got[row.name]["elasticity"][0] == pytest.approx(float(row.elasticity[0]), rel=1e-9)
    # where the derivatives are taken: the time of the window's largest value, the gate's
    peak = window_peak(ship, parse_requirement(WINDOWS[0]))
    assert doc["targets"][0]["time_of_max_s"] == peak.time and doc["targets"][0]["value"] == peak.value


@pytest.mark.parametrize("text", ["nav_error <= 200 m over 70..110 min", "nav_error <= 200 m over 1..3 h"])
def test_filtered_window_source_elasticities_equal_differences_of_window_maxima(text):
    # on the fix-aided filter's error (design fixed): a Schuler hump between fixes, and a window whose
    # largest value is the top of the sawtooth before the fix at its start; the oracle is the difference of
    # the filtered window maxima (the gate's search) of the model with one magnitude moved
    from errbudget.design.filtered_allocation import filter_prediction
    from errbudget.filtering.window import filter_window_peak
    from errbudget.model.fixes import parse_fix

    model = loads(SHIP)
    model = replace(model, extra={**model.extra, "fixes": (parse_fix("nav_error 20 m every 1 h"),)})
    req = parse_requirement(text)
    result = sensitivities(model, requirements=[req], params=[], predict=filter_prediction(model))
    assert result.peak_times[0] == filter_window_peak(model, req, design=model).time
    for row in result.rows:
        name = row.name.split(".", 1)[1].rsplit(".", 1)[0]
        up, down = (filter_window_peak(_scaled(model, name, f), req, design=model).value for f in (1 + H, 1 - H))
        want = (math.log(up) - math.log(down)) / (math.log1p(H) - math.log1p(-H))
        if abs(want) < 1e-3:
            continue
        assert row.elasticity[0] == pytest.approx(want, rel=1e-5), name
