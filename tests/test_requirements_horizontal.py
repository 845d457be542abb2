"""Horizontal requirements (CEP50, CEP95, 2DRMS, rate form) from the parser through the budget, gate,
metrics and allocation, against closed forms, an independent response and a Monte Carlo."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st

from errbudget.ci import gate
from errbudget.engine import horizontal
from errbudget.design.allocate import allocate
from errbudget.engine.budget import BudgetResult, Contribution, run_budget
from errbudget.design.metrics import evaluate as evaluate_metric, parse_metric
from errbudget.errors import InputError, RequirementError
from errbudget.model.modelfile import resolve
from errbudget.model.parameters import known_output, output_choices, outputs
from errbudget.model.requirements import parse_requirement, parse_requirements_section
from errbudget.plant.mechanisation import build_plant
from errbudget.stochastic.discretize import discretize
from errbudget.stochastic.sources import augment

from hypothesis_profiles import examples

#: √(χ²₁ quantile) at 0.5 and 0.95: the CEP of a rank-one (perfectly correlated) 2-D Gaussian per unit σ
RANK_ONE_50, RANK_ONE_95 = 0.6744897501960817, 1.959963984540054
#: σ √(2 ln 2): the CEP50 of equal uncorrelated variances per unit σ
CIRCULAR_50 = math.sqrt(2 * math.log(2))
R = 6.4e6   # the shipped three-axis models' radius, m


@pytest.fixture(scope="module")
def model3():
    return resolve("type1-3axis")


def only(model, *names):
    return model.with_sources(s for s in model.sources if s.name in names)


# ----------------------------------------------------------------------------- parser


def test_parse_forms():
    r = parse_requirement("horizontal CEP50 <= 1 nmi @ 1 h")
    assert (r.output, r.statistic, r.limit, r.limit_is_length, r.rate, r.time, r.unit) == \
        ("horizontal", "CEP50", 1852.0, True, False, 3600.0, "nmi")
    assert r.horizontal and r.si_unit == "m" and r.limit_as_written == 1.0
    r = parse_requirement("horizontal cep95 <= 2.5 nmi/h @ 8 h")
    assert r.statistic == "CEP95" and r.rate and r.si_unit == "m/s" and r.unit == "nmi/h"
    assert r.limit == pytest.approx(2.5 * 1852.0 / 3600.0, rel=1e-15) and r.limit_at_time == pytest.approx(2.5 * 1852 * 8)
    assert r.to_user(r.limit) == pytest.approx(2.5, rel=1e-14)
    assert parse_requirement("horizontal 2drms <= 3000 m @ 4 h").statistic == "2DRMS"
    # the single-output forms keep their meaning; rate and explicit rms work there too
    r = parse_requirement("nav_error <= 1 nmi/h @ 8 h")
    assert r.statistic == "rms" and r.rate and r.limit_rad(R) == pytest.approx(8 * 1852.0 / R)
    assert parse_requirement("north rms <= 1 nmi @ 1 h") == parse_requirement("north rms <= 1 nmi @ 1 h")
    r = parse_requirement("azimuth <= 1 arcmin/h @ 4 h")
    assert r.si_unit == "rad/s" and r.limit_at_time == pytest.approx(4 * math.radians(1 / 60))


@pytest.mark.parametrize("alias, name", [("CEP", "CEP50"), ("cep", "CEP50"), ("R50", "CEP50"), ("r95", "CEP95")])
def test_other_names_of_the_statistics(alias, name):
    """A CEP without a level is the 50 % radius by definition; R95 is the 95 % radius."""
    r = parse_requirement(f"horizontal {alias} <= 1 nmi @ 1 h")
    assert r.statistic == name and r.text == f"horizontal {alias} <= 1 nmi @ 1 h"   # the text as written
    assert r == replace(parse_requirement(f"horizontal {name} <= 1 nmi @ 1 h"), text=r.text)
    (t,) = parse_requirements_section([{"output": "horizontal", "statistic": alias, "limit": "1 nmi", "time": "1 h"}])
    assert t.statistic == name


def test_parse_section_with_statistic():
    (r,) = parse_requirements_section([{"output": "horizontal", "statistic": "cep50", "limit": "1 nmi/h",
                                        "time": "8 h"}])
    assert r == parse_requirement("horizontal CEP50 <= 1 nmi/h @ 8 h")


@pytest.mark.parametrize("text, message", [
    ("horizontal <= 1 nmi @ 1 h", "expected a statistic after 'horizontal' (CEP50, CEP95, 2DRMS"),
    ("horizontal CEP90 <= 1 nmi @ 1 h", "expected a horizontal statistic CEP50, CEP95, 2DRMS (CEP is CEP50, R95 CEP95), "
                                       "found 'CEP90'"),
    ("nav_error CEP50 <= 1 nmi @ 1 h", "a statistic such as 'CEP50' applies to 'horizontal' only"),
    ("horizontal CEP50 <= 1 nmi @ 1 h, 3 sigma", "'k sigma' applies to RMS requirements"),
    ("horizontal CEP50 <= 1 arcmin @ 1 h", "(a horizontal statistic is a length, or a length per time)"),
    ("horizontal CEP50 <= 1 nmi/h @ 0 h", "a rate limit ('1 nmi/h') is the value at TIME divided by TIME"),
    ("horizontal CEP50 <= 1e9 nmi/h @ 8 h", "expected a limit from 0.001 m to 2e+07 m at TIME"),
])
def test_parse_errors(text, message):
    with pytest.raises(RequirementError) as exc:
        parse_requirement(text)
    assert message in exc.value.message


@pytest.mark.parametrize("entry, field, message", [
    ({"output": "horizontal", "limit": "1 nmi", "time": "1 h"}, "requirements[0].statistic", "expected a statistic"),
    ({"output": "horizontal", "statistic": 50, "limit": "1 nmi", "time": "1 h"}, "requirements[0].statistic",
     "expected a string such as 'CEP50'"),
    ({"output": "north", "statistic": "CEP50", "limit": "1 nmi", "time": "1 h"}, "requirements[0].statistic",
     "applies to 'horizontal' only"),
])
def test_section_errors_name_the_key(entry, field, message):
    with pytest.raises(RequirementError) as exc:
        parse_requirements_section([entry])
    assert exc.value.field == field and message in exc.value.message


def test_horizontal_needs_a_three_axis_model():
    with pytest.raises(RequirementError, match="needs a three-axis model"):
        gate.evaluate(resolve("type1-paper"), [parse_requirement("horizontal CEP50 <= 1 nmi @ 1 h")])


# ----------------------------------------------------------------------------- the engine's 2x2


def test_mean_square_diagonal_is_rms_squared_and_symmetric(model3):
    b = run_budget(model3, [600.0, 3600.0, 14400.0])
    m = b.total_mean_square
    assert np.allclose(np.einsum("tii->ti", m), b.total_rms ** 2, rtol=1e-12, atol=0)
    assert np.array_equal(m, np.swapaxes(m, 1, 2))
    for c in b.contributions:
        assert np.allclose(np.einsum("tii->ti", c.mean_square), c.rms ** 2, rtol=1e-12, atol=1e-300)


def _constant_response(model, source, times):
    """Signed outputs of the plant for the constant input σ on the source's channel: an independent
    exponential of the augmented system (scipy), z(t) = e^{[A B; 0 0] t} [0; σ e_u], y = [C D] z."""
    plant = build_plant(model)
    n, m = plant.a.shape[0], plant.b.shape[1]
    aug = np.zeros((n + m, n + m))
    aug[:n, :n], aug[:n, n:] = plant.a, plant.b
    z0 = np.zeros(n + m)
    z0[n + plant.channel(source.channel)] = source.value
    out, z, last = [], z0, 0.0
    for t in times:   # 15-minute steps of one exponential each (scaling and squaring)
        while last < t:
            dt = min(900.0, t - last)
            z, last = scipy.linalg.expm(aug * dt) @ z, last + dt
        out.append(np.hstack([plant.c, plant.d]) @ z)
    return np.array(out)


@pytest.mark.parametrize("name", ["gyro bias x (equatorial)", "gyro bias z (polar)", "pendulum friction y"])
def test_random_constant_cross_term_against_independent_response(model3, name):
    # a random constant σ: y = σ g(t) with g the signed unit response, so E[y yᵀ] = σ² g gᵀ (rank one,
    # the north/east cross term with its sign)
    times = [1800.0, 3600.0, 7200.0]
    src = model3.source(name)
    y = _constant_response(model3, src, times)
    got = run_budget(only(model3, name), times).contributions[0].mean_square
    want = np.einsum("tp,tq->tpq", y, y)
    scale = np.max(np.abs(want))
    assert np.max(np.abs(got - want)) <= 1e-7 * scale
    # the cross term itself, sign included, to its own scale √(M_NN M_EE) (|ρ| = 1 here)
    own = np.sqrt(want[:, 0, 0] * want[:, 1, 1])
    assert np.all(np.abs(got[:, 0, 1] - want[:, 0, 1]) <= 1e-6 * own) and np.all(own > 0)


# ----------------------------------------------------------------------------- closed forms


@pytest.mark.parametrize("name", ["gyro bias x (equatorial)", "gyro bias y (equatorial)", "pendulum friction x"])
def test_single_random_constant_is_rank_one(model3, name):
    # perfectly correlated north/east: CEP_p = √(χ²₁⁻¹(p)) √(σ_N² + σ_E²), 2DRMS = 2 √(σ_N² + σ_E²)
    m = only(model3, name)
    b = run_budget(m, [3600.0, 14400.0])
    reqs = [parse_requirement(f"horizontal {s} <= 5000 nmi @ {t}") for s in ("CEP50", "CEP95", "2DRMS")
            for t in ("1 h", "4 h")]
    result = gate.evaluate(m, reqs)
    for c in result.checks:
        k = 0 if c.requirement.time == 3600.0 else 1
        sd_n, sd_e = b.total_rms[k, 0] * R, b.total_rms[k, 1] * R
        factor = {"CEP50": RANK_ONE_50, "CEP95": RANK_ONE_95, "2DRMS": 2.0}[c.requirement.statistic]
        assert c.predicted == pytest.approx(factor * math.hypot(sd_n, sd_e), rel=1e-9, abs=0)
        assert c.total_rms == pytest.approx(math.hypot(sd_n, sd_e), rel=1e-12)
        assert c.largest_source == name and c.largest_share == pytest.approx(1.0, rel=1e-12)


def _synthetic(model, blocks):
    """A budget of rows whose north/east mean-square matrices (rad²) are given at one time."""
    rows = []
    for i, block in enumerate(blocks):
        ms = np.zeros((1, 3, 3))
        ms[0, :2, :2] = block
        rows.append(Contribution(name=f"s{i}", acts_on="float_torque", kind="white", axis="x",
                                 rms=np.sqrt(np.einsum("tii->ti", ms)), mean_square=ms))
    return BudgetResult(model="t", mechanisation=model.mechanisation, times=np.array([3600.0]),
                        outputs=("north", "east", "azimuth"), radius=R, contributions=tuple(rows))


@pytest.mark.parametrize("sd", [1e-6, 3e-4])
def test_equal_uncorrelated_variances_from_two_sources(model3, sd):
    # one source moves north only, the other east only, equally: C = σ² I, CEP50 = σ √(2 ln 2) = 1.1774 σ
    b = _synthetic(model3, [np.diag([sd**2, 0.0]), np.diag([0.0, sd**2])])
    predicted, rms, shares = gate.predict(b, model3, parse_requirement("horizontal CEP50 <= 1 nmi @ 1 h"), 0)
    assert predicted == pytest.approx(CIRCULAR_50 * sd * R, rel=1e-12)
    assert predicted == pytest.approx(1.17741 * sd * R, rel=1e-5)
    assert shares == pytest.approx([0.5, 0.5]) and rms == pytest.approx(math.sqrt(2) * sd * R)
    # the cross terms count: two perfectly correlated sources (north = east) make a rank-one total
    b = _synthetic(model3, [np.full((2, 2), sd**2), np.full((2, 2), sd**2)])
    predicted, _, _ = gate.predict(b, model3, parse_requirement("horizontal CEP50 <= 1 nmi @ 1 h"), 0)
    assert predicted == pytest.approx(RANK_ONE_50 * 2 * sd * R, rel=1e-9)


def test_rate_form_is_the_statistic_over_the_time(model3):
    at, rate = gate.evaluate(model3, [parse_requirement("horizontal CEP50 <= 100 nmi @ 8 h"),
                                      parse_requirement("horizontal CEP50 <= 1 nmi/h @ 8 h")]).checks
    assert rate.unit == "m/s" and rate.predicted == pytest.approx(at.predicted / 28800.0, rel=1e-14)
    assert rate.requirement.to_user(rate.predicted) == pytest.approx(at.predicted / 1852.0 / 8, rel=1e-12)


# ----------------------------------------------------------------------------- Monte Carlo


def _sample_north_east(model, time, runs, seed):
    """Draws of the north/east position error at ``time`` (m): every source simulated on its own from
    its shaping system, x(t) = Φ x0 + L z, y = H x, and the independent sources summed run by run."""
    plant = build_plant(model)
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    total = np.zeros((runs, 2))
    for src in model.sources:
        system = augment(plant, src)
        phi, qd = discretize(system.f, system.w, time)
        lam, vec = np.linalg.eigh(0.5 * (qd + qd.T))
        lq = vec * np.sqrt(np.clip(lam, 0.0, None))                     # L Lᵀ = Q_d
        l0 = system.initial_factor(what=src.name)
        x = phi @ (l0 @ rng.standard_normal((l0.shape[1], runs))) + lq @ rng.standard_normal((lq.shape[1], runs))
        y = system.h @ x                                                 # (p, runs)
        total += y[:2].T
    return total * np.asarray(horizontal.position_radii(model))


def test_cep_and_cross_covariance_by_monte_carlo(model3):
    # the type-1 three-axis model at 4 h without its y bias and y friction (which cancel the x ones'
    # correlation): constants and white drifts, a tilted thin ellipse (the general case)
    m = model3.with_sources(s for s in model3.sources if s.axis != "y" or s.kind == "white")
    t, n = 14400.0, 20000
    c = horizontal.horizontal_covariance(run_budget(m, [t]), m)[0]
    assert abs(c[0, 1]) > 0.5 * math.sqrt(c[0, 0] * c[1, 1])             # correlated north/east
    e = _sample_north_east(m, t, n, seed=11)
    # each sample second moment against its standard error: Var(e_i e_j) = C_ii C_jj + C_ij²
    for i, j in ((0, 0), (1, 1), (0, 1)):
        se = math.sqrt((c[i, i] * c[j, j] + c[i, j] ** 2) / n)
        assert abs(np.mean(e[:, i] * e[:, j]) - c[i, j]) <= 5 * se, (i, j)
    # the count inside CEP_p is Binomial(n, p): a 5-sigma band
    radius = np.hypot(e[:, 0], e[:, 1])
    for name, p in (("CEP50", 0.5), ("CEP95", 0.95)):
        (check,) = gate.evaluate(m, [parse_requirement(f"horizontal {name} <= 1000 nmi @ 4 h")]).checks
        k = int(np.sum(radius <= check.predicted))
        assert abs(k - n * p) <= 5 * math.sqrt(n * p * (1 - p)), name
    # the 0.59 (σ1 + σ2) rule is not what is computed (it is off here by more than the MC's resolution)
    sd = np.sqrt(np.linalg.eigvalsh(c))
    assert abs(0.59 * sd.sum() / horizontal.cep50(c) - 1) > 1e-3


@settings(max_examples=examples(6), deadline=None)
@given(scales=st.lists(st.floats(0.0, 3.0), min_size=8, max_size=8))
def test_scaled_sources_by_monte_carlo(model3, scales):
    # hypothesis over the covariance: every source scaled (a_i² M_i summed is the new 2x2);
    # the gate's CEP equals the exact CEP of Σ a_i² M_i (superposition and scaling), and a
    # fixed-seed Monte Carlo of that model lands in the binomial band
    if not any(scales):
        scales[0] = 1.0
    m = model3.with_sources(replace(s, value=s.value * a) for s, a in zip(model3.sources, scales))
    base = horizontal.source_covariances(run_budget(model3, [3600.0]), model3)[:, 0]
    want = sum(a * a * mi for a, mi in zip(scales, base))
    (check,) = gate.evaluate(m, [parse_requirement("horizontal CEP50 <= 1000 nmi @ 1 h")]).checks
    assert check.predicted == pytest.approx(horizontal.cep50(want), rel=1e-8)
    n = 4000
    e = _sample_north_east(m, 3600.0, n, seed=5)
    k = int(np.sum(np.hypot(e[:, 0], e[:, 1]) <= check.predicted))
    assert abs(k - n / 2) <= 5 * math.sqrt(n / 4)


# ----------------------------------------------------------------------------- one radius helper


def test_position_radii_is_the_one_place(model3, monkeypatch):
    # a stand-in for an ellipsoid: east twice the north radius; every horizontal path follows it
    b = run_budget(model3, [3600.0])
    base = horizontal.horizontal_covariance(b, model3)[0]
    monkeypatch.setattr(horizontal, "position_radii", lambda model: (R, 2 * R))
    c = horizontal.horizontal_covariance(b, model3)[0]
    assert c == pytest.approx(base * np.array([[1, 2], [2, 4]]), rel=1e-15)
    (check,) = gate.evaluate(model3, [parse_requirement("horizontal 2DRMS <= 1000 nmi @ 1 h")]).checks
    assert check.predicted == pytest.approx(2 * math.sqrt(c[0, 0] + c[1, 1]), rel=1e-12)
    (east,) = gate.evaluate(model3, [parse_requirement("east <= 1000 nmi @ 1 h")]).checks
    assert east.predicted == pytest.approx(2 * R * b.total_rms[0, 1], rel=1e-12)
    value = evaluate_metric(model3, parse_metric("horizontal 2DRMS @ 1 h")).value
    assert value == pytest.approx(check.predicted, rel=1e-12)


# ----------------------------------------------------------------------------- metrics, allocation


def test_metric_equals_the_requirement(model3):
    metric = parse_metric("horizontal CEP95 @ 2 h")
    assert metric.name == "horizontal_cep95_at_2_h" and metric.unit == "m" and metric.statistic == "CEP95"
    (check,) = gate.evaluate(model3, [parse_requirement("horizontal CEP95 <= 1000 nmi @ 2 h")]).checks
    assert evaluate_metric(model3, metric).value == pytest.approx(check.predicted, rel=1e-12)
    with pytest.raises(InputError, match="needs a three-axis model"):
        evaluate_metric(resolve("type1-paper"), parse_metric("horizontal CEP50 @ 1 h"))
    with pytest.raises(InputError, match="applies to 'horizontal' only"):
        parse_metric("north CEP50 @ 1 h")


def test_peak_horizontal_metric(model3):
    # random constants only (white noise makes the search's microsecond steps ill-conditioned: see the report)
    m = only(model3, "gyro bias x (equatorial)", "gyro bias y (equatorial)", "pendulum friction x")
    metric = parse_metric("peak horizontal CEP50 over 0..1.5 h")
    assert metric.name == "peak_horizontal_cep50" and metric.kind == "peak"
    got = evaluate_metric(m, metric, step=60.0)
    fine = np.linspace(max(got.time - 60, 1.0), min(got.time + 60, 5400.0), 241)
    values = horizontal.cep50(horizontal.horizontal_covariance(run_budget(m, fine), m))
    assert got.value >= values.max() * (1 - 1e-9)
    assert got.value == pytest.approx(values.max(), rel=1e-6)


def test_allocate_horizontal_meets_the_limit_with_equality(model3):
    req = parse_requirement("horizontal CEP50 <= 1 nmi @ 1 h")
    a = allocate(model3, req)
    assert a.limit == pytest.approx(1852.0 / R, rel=1e-15)
    # the joint allocation put back into the model: the gate's CEP50 equals the limit
    allocated = model3.with_sources(replace(s, value=row.allocated) for s, row in zip(model3.sources, a.sources))
    (check,) = gate.evaluate(allocated, [req]).checks
    assert check.predicted == pytest.approx(1852.0, rel=1e-6)
    # each alone_max alone meets it with equality (homogeneity: CEP(a² M) = a CEP(M))
    row = a.sources[0]
    alone = model3.with_sources([replace(model3.sources[0], value=row.alone_max)])
    (check,) = gate.evaluate(alone, [req]).checks
    assert check.predicted == pytest.approx(1852.0, rel=1e-9)
    # the rate form allocates against the limit at its time
    a8 = allocate(model3, parse_requirement("horizontal CEP50 <= 0.5 nmi/h @ 2 h"))
    assert a8.limit == pytest.approx(1852.0 / R, rel=1e-12)
    assert [s.alone_max for s in a8.sources] != pytest.approx([s.alone_max for s in a.sources], rel=1e-3)


def test_allocate_rms_unchanged_by_kappa():
    # κ = 1 for a root-sum-square: the single-axis allocation still meets its limit with equality
    m = resolve("type1-paper")
    a = allocate(m, parse_requirement("nav_error <= 1 nmi @ 1 h"))
    assert a.predicted_allocated == pytest.approx(a.limit, rel=1e-9)


def test_output_names_are_decided_in_one_place():
    """The names every command accepts: the report's outputs (single axis: the navigation error; three
    axes: north, east, azimuth), and horizontal where north and east both exist."""
    assert output_choices(outputs("type1")) == ("nav_error",)
    assert output_choices(outputs("type2-3axis")) == ("north", "east", "azimuth", "horizontal")
    assert not known_output(outputs("type1"), "horizontal") and known_output(outputs("type1-3axis"), "horizontal")
    assert not known_output(("north", "azimuth"), "horizontal")
    assert not known_output(outputs("type1"), "north")
