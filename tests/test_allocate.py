"""Allocation: putting the allocated magnitudes back into the model meets the requirement with equality.

Oracles: the budget itself (round trips through run_budget, independently of the verification inside
allocate); the closed form of the mistuned velocity-step response (Table 4.21 read backwards); the
linear scaling contribution ∝ magnitude.
"""

import json
import math
from dataclasses import replace

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis_profiles import examples

from errbudget.design.allocate import allocate, allocate_param, parse_weights
from errbudget.engine.budget import run_budget
from errbudget.errors import InputError, RequirementError
from errbudget.model.modelfile import resolve
from errbudget.render.tables import render_allocation
from errbudget.model.requirements import parse_requirement

REQ = "nav_error <= 1 nmi @ 1 h"


@pytest.fixture(scope="module")
def type1():
    return resolve("type1-paper")


@pytest.fixture(scope="module")
def alloc(type1):
    return allocate(type1, parse_requirement(REQ))


def _total(model, req):
    r = run_budget(model, [req.time])
    o = r.output_index(req.output)
    return req.sigma * float(r.total_rms[0, o]), {c.name: float(c.rms[0, o]) for c in r.contributions}


def _with(model, values):
    return model.with_sources(replace(s, value=values[s.name]) if s.name in values else s for s in model.sources)


def test_single_source_limits_round_trip(type1, alloc):
    req = alloc.requirement
    limit = req.limit_rad(type1.earth.radius)
    assert limit == pytest.approx(1852.0 / 6.4e6, rel=1e-15, abs=0)
    for row in alloc.sources:
        alone = type1.with_sources([replace(type1.source(row.name), value=row.alone_max)])
        got, _ = _total(alone, req)
        assert got == pytest.approx(limit, rel=1e-6, abs=0), row.name


def test_rss_allocation_round_trip(type1, alloc):
    values = {s.name: s.allocated for s in alloc.sources}
    got, parts = _total(_with(type1, values), alloc.requirement)
    assert got == pytest.approx(alloc.limit, rel=1e-6, abs=0)
    share = alloc.limit / math.sqrt(len(values))
    for name, c in parts.items():  # equal shares of the variance budget
        assert c == pytest.approx(share, rel=1e-6, abs=0), name


def test_weighted_allocation_with_sigma(type1):
    req = parse_requirement("nav_error <= 30 arcsec @ 2 h, 3 sigma")
    weights = parse_weights("gyro unbalance=4, velocity step=0.5,resolver error=0", [s.name for s in type1.sources])
    a = allocate(type1, req, weights=weights)
    values = {s.name: s.allocated for s in a.sources}
    got, parts = _total(_with(type1, values), req)
    assert got == pytest.approx(a.limit, rel=1e-6, abs=0)
    w_total = sum(weights.values())
    for name, c in parts.items():   # (k c_i)^2 = L^2 w_i / sum w
        assert (3 * c) ** 2 == pytest.approx(a.limit**2 * weights[name] / w_total, rel=1e-6, abs=1e-30), name
    assert values["resolver error"] == 0.0


def test_linear_scaling(type1, alloc):
    for row in alloc.sources:   # alone_max / value = limit / contribution  (c proportional to |v|)
        assert row.alone_max / row.value == pytest.approx(alloc.limit / row.contribution, rel=1e-9, abs=0)


def test_zero_magnitude_source_is_probed(type1):
    model = _with(type1, {"gyro unbalance": 0.0})
    a = allocate(model, parse_requirement(REQ))
    row = next(s for s in a.sources if s.name == "gyro unbalance")
    assert row.value == 0.0 and row.contribution == 0.0 and math.isfinite(row.alone_max)
    ref = allocate(type1, parse_requirement(REQ))
    ref_row = next(s for s in ref.sources if s.name == "gyro unbalance")
    assert row.alone_max == pytest.approx(ref_row.alone_max, rel=1e-9, abs=0)


def test_param_mistuning_is_table_4_21_backwards(make_model):
    # one velocity step of 400 m/s, g = 10: eps(t) = delta K v0 / (r (m r h - delta K) w) sin(w t)
    model = make_model(earth={"gravity": "10 m/s^2"}, tuning={"mistuning": 1e-4},
                       sources=[{"name": "v", "acts_on": "velocity_step", "kind": "deterministic", "value": "400 m/s"}])
    req = parse_requirement("nav_error <= 10 arcsec @ 1250 s")
    p = allocate_param(model, req, "tuning.mistuning")
    assert p.limited_by == "requirement" and p.value == 1e-4
    limit = 10 * math.pi / 648000
    m, r, jp, g = 0.2, 6.4e6, 1e-2, 10.0
    k = m * r - jp
    d = p.max
    w = math.sqrt(m * g / (m * r - d * k))
    assert d * k * 400 / (r * (m * r - d * k) * w) * math.sin(w * 1250.0) == pytest.approx(limit, rel=1e-6, abs=0)
    assert d == pytest.approx(1e-3 * limit / (5e-5 * math.sin(1250 / 800)), rel=2e-2, abs=0)  # the printed table: ~1e-3
    got, _ = _total(replace(model, tuning=replace(model.tuning, mistuning=d)), req)
    assert got == pytest.approx(limit, rel=1e-6, abs=0)


def test_param_lag_and_unbounded(type1):
    req = parse_requirement(REQ)
    lag = allocate_param(type1, req, "tuning.lag")
    assert lag.value == 0.0 and lag.limited_by == "requirement" and lag.max > 0
    got, _ = _total(replace(type1, tuning=replace(type1.tuning, lag=lag.max)), req)
    assert got == pytest.approx(req.limit_rad(6.4e6), rel=1e-6, abs=0)
    unb = allocate_param(type1, req, "pendulum.unbalance")   # more unbalance only lowers the error here
    assert unb.limited_by == "unbounded" and math.isinf(unb.max)


def test_param_infeasible(type1):
    req = parse_requirement("nav_error <= 30 arcsec @ 2 h")   # the gyro unbalance alone gives 68 arcsec
    p = allocate_param(type1, req, "tuning.mistuning")
    assert p.limited_by == "infeasible" and math.isnan(p.max) and p.predicted_at_max > req.limit_rad(6.4e6)
    data = json.loads(render_allocation(allocate(type1, req, params=["tuning.mistuning"]), "json"))
    assert data["params"][0]["max"] is None and data["params"][0]["limited_by"] == "infeasible"


def test_param_current_value_fails_searches_down(type1):
    req = parse_requirement("nav_error <= 45 arcsec @ 1 h")   # the model gives 45.78 arcsec
    p = allocate_param(type1, req, "sources.gyro unbalance.value")
    assert p.max < p.value and p.limited_by == "requirement"


def test_json_shape(alloc):
    data = json.loads(render_allocation(alloc, "json"))
    assert data["requirement"] == REQ and data["params"] == []
    src = data["sources"][0]
    assert {"name", "unit", "value", "alone_max", "allocated"} <= set(src)
    assert src["name"] == "velocity step" and src["unit"] == "m/s" and src["value"] == 400.0
    gyro = next(s for s in data["sources"] if s["name"] == "gyro unbalance")
    assert gyro["unit"] == "deg/h" and gyro["value"] == pytest.approx(0.01, rel=1e-12, abs=0)


def test_markdown_and_csv(alloc):
    md = render_allocation(alloc, "md")
    assert "| velocity step" in md and "alone max" in md and "ratio 1.000000" in md
    csv_text = render_allocation(alloc, "csv")
    header = csv_text.splitlines()[0].split(",")
    assert header[:7] == ["row_type", "name", "kind", "unit", "value", "alone_max", "allocated"]


@pytest.mark.parametrize("text, message", [
    ("nobody=1", "no source 'nobody'"),
    ("gyro unbalance=-1", "expected a number >= 0"),
    ("gyro unbalance", "expected name=weight"),
    ("velocity step=x", "expected a number >= 0"),
])
def test_bad_weights(type1, text, message):
    with pytest.raises(InputError, match=message):
        parse_weights(text, [s.name for s in type1.sources])


def test_all_zero_weights(type1):
    names = [s.name for s in type1.sources]
    with pytest.raises(InputError, match="at least one positive weight"):
        parse_weights(",".join(f"{n}=0" for n in names), names)


def test_unknown_output_and_param(type1):
    with pytest.raises(RequirementError, match="unknown output 'north'"):
        allocate(type1, parse_requirement("north <= 1 nmi @ 1 h"))
    with pytest.raises(InputError, match="unknown parameter"):
        allocate_param(type1, parse_requirement(REQ), "tuning.nothing")


def test_param_discontinuity_and_validity(type1):
    import errbudget.design.allocate as alloc_mod
    from errbudget.errors import ModelError

    req = parse_requirement(REQ)
    limit = req.limit_rad(type1.earth.radius)

    def jump(model, requirement):  # the error jumps from L/2 to 2 L at delta = 0.3
        return alloc_mod.Prediction((0.5 * limit if model.tuning.mistuning < 0.3 else 2.0 * limit), [])

    p = allocate_param(type1, req, "tuning.mistuning", predict=jump)
    assert p.limited_by == "discontinuity" and p.max == pytest.approx(0.3, rel=1e-9, abs=0) and p.max < 0.3

    def unstable(model, requirement):  # met until the model stops being valid at delta = 0.7
        if model.tuning.mistuning >= 0.7:
            raise ModelError("the Schuler loop is unstable")
        return alloc_mod.Prediction(0.5 * limit, [])

    p = allocate_param(type1, req, "tuning.mistuning", predict=unstable)
    assert p.limited_by == "validity" and p.max == pytest.approx(0.7, rel=1e-9, abs=0) and p.max < 0.7


@settings(max_examples=examples(6), suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(weights=st.lists(st.floats(0.01, 100.0), min_size=6, max_size=6), sigma=st.sampled_from([1.0, 2.0, 3.0]),
       arcsec=st.floats(5.0, 500.0))
def test_property_weighted_round_trip(type1, weights, sigma, arcsec):
    req = parse_requirement(f"nav_error <= {arcsec!r} arcsec @ 2 h, {sigma:g} sigma")
    names = [s.name for s in type1.sources]
    a = allocate(type1, req, weights=dict(zip(names, weights)))
    got, parts = _total(_with(type1, {s.name: s.allocated for s in a.sources}), req)
    assert got == pytest.approx(a.limit, rel=1e-6, abs=0)
    for name, w in zip(names, weights):   # each takes its share w / sum w of the variance budget
        assert (sigma * parts[name]) ** 2 == pytest.approx(a.limit**2 * w / sum(weights), rel=1e-6, abs=0)
