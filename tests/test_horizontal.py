"""engine.horizontal: CEP and 2DRMS of a zero-mean 2-D Gaussian error."""

import inspect
import math
import re
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats
from scipy.integrate import quad
from scipy.special import erf

from errbudget.engine.horizontal import (cep, cep50, cep95, drms2, horizontal_statistics, output_radius,
                                         probability_within)
from errbudget.errors import InputError
from errbudget.model.parameters import Model

from hypothesis_profiles import examples
from modelhelpers import make


def rotation(theta):
    return np.array([[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]])


def covariance(sd1, ratio, theta):
    # C = R diag(σ1², (ratio σ1)²) Rᵀ
    r = rotation(theta)
    return r @ np.diag([sd1**2, (ratio * sd1) ** 2]) @ r.T


covariances = st.builds(covariance, sd1=st.floats(1e-3, 1e4), ratio=st.floats(0.0, 1.0),
                        theta=st.floats(0.0, math.pi))


# ---------------------------------------------------------------------------------------------
# closed forms

@pytest.mark.parametrize("sd_n, sd_e, sign", [(1.0, 1.0, 1), (3.0, 0.5, 1), (2.0, 7.0, -1), (1e-6, 2e-6, 1)])
def test_rank_one(sd_n, sd_e, sign):
    # perfectly correlated north/east: e = z (σ_N, ±σ_E), |e| = |z| √(σ_N² + σ_E²), z ~ N(0, 1),
    # so CEP_p = √(χ²₁ quantile(p)) √(σ_N² + σ_E²): 0.674490 √(σ_N² + σ_E²) for p = 0.5
    c = np.array([[sd_n**2, sign * sd_n * sd_e], [sign * sd_n * sd_e, sd_e**2]])
    total = math.hypot(sd_n, sd_e)
    assert cep50(c) == pytest.approx(0.6744897501960817 * total, rel=1e-12, abs=0)
    for p in (0.01, 0.5, 0.9, 0.95, 0.999):
        assert cep(c, p) == pytest.approx(math.sqrt(stats.chi2.ppf(p, 1)) * total, rel=1e-10, abs=0)


@pytest.mark.parametrize("sd", [1e-7, 1.0, 250.0])
def test_equal_uncorrelated_variances(sd):
    # |e|²/σ² ~ χ²₂: P(r) = 1 − exp(−r²/(2σ²)), r_p = σ √(−2 ln(1 − p))
    c = np.diag([sd**2, sd**2])
    assert cep50(c) == pytest.approx(sd * math.sqrt(2 * math.log(2)), rel=1e-12, abs=0)
    assert cep50(c) == pytest.approx(1.17741 * sd, rel=1e-5, abs=0)
    assert cep95(c) == pytest.approx(sd * math.sqrt(-2 * math.log(0.05)), rel=1e-12, abs=0)
    for p in (1e-6, 0.3, 0.99):
        assert cep(c, p) == pytest.approx(sd * math.sqrt(-2 * math.log1p(-p)), rel=1e-10, abs=0)


def test_zero_covariance_and_drms():
    assert cep(np.zeros((2, 2)), 0.9) == 0.0
    assert drms2(np.zeros((2, 2))) == 0.0
    # 2DRMS = 2 √(σ_N² + σ_E²), whatever the correlation
    assert drms2([[9.0, 2.0], [2.0, 16.0]]) == pytest.approx(10.0, rel=1e-15, abs=0)


def test_rounding_sized_negative_eigenvalue_is_zero():
    v = np.array([0.1, 0.3])
    c = np.outer(v, v) * (1 + 1e-16)          # rank one in exact arithmetic
    c[0, 1] = c[1, 0] = c[0, 1] * (1 + 2e-16)  # det slightly negative in floating point
    assert cep50(c) == pytest.approx(0.6744897501960817 * math.hypot(*v), rel=1e-9, abs=0)


# ---------------------------------------------------------------------------------------------
# an independent form of the probability

def p_by_strips(lam1, lam2, r):
    # slices along the major axis: P = ∫_{−a}^{a} φ(z) P(λ2 Z2² ≤ r² − λ1 z²) dz, a = r/√λ1,
    # and P(λ2 Z2² ≤ u) = erf(√(u/(2λ2)))
    a = r / math.sqrt(lam1)
    f = lambda z: math.exp(-z * z / 2) / math.sqrt(2 * math.pi) * erf(math.sqrt(max(r * r - lam1 * z * z, 0)
                                                                             / (2 * lam2)))
    return 2 * quad(f, 0, a, epsabs=0, epsrel=1e-12, limit=200)[0]


@settings(max_examples=examples(40), deadline=None)
@given(sd1=st.floats(1e-3, 1e3), ratio=st.floats(0.05, 1.0), theta=st.floats(0, math.pi),
       p=st.sampled_from([0.1, 0.5, 0.9, 0.95, 0.99]))
def test_cep_against_strip_integral(sd1, ratio, theta, p):
    c = covariance(sd1, ratio, theta)
    r = cep(c, p)
    assert p_by_strips(sd1**2, (ratio * sd1) ** 2, r) == pytest.approx(p, rel=1e-9, abs=0)
    assert probability_within(c, r) == pytest.approx(p, rel=1e-11, abs=0)


@settings(max_examples=examples(15), deadline=None)
@given(rows=st.lists(st.tuples(st.floats(1e-3, 1e3), st.floats(0.05, 1.0), st.floats(0, math.pi)),
                     min_size=1, max_size=30),
       zero_at=st.integers(0, 40), p=st.sampled_from([0.1, 0.5, 0.9, 0.95, 0.99]))
def test_cep_of_a_time_series_against_strip_integrals(rows, zero_at, p):
    """A (T, 2, 2) series at once, as a budget gives it (solved together, in groups of the same graded
    rule: its shapes span several), with a zero covariance somewhere: each radius holds p by the strips."""
    c = [covariance(*row) for row in rows]
    c.insert(min(zero_at, len(c)), np.zeros((2, 2)))
    r = cep(np.array(c), p)
    assert r.shape == (len(c),) and r[min(zero_at, len(rows))] == 0.0
    for (sd1, ratio, _), ri in zip(rows, np.delete(r, min(zero_at, len(rows)))):
        assert p_by_strips(sd1**2, (ratio * sd1) ** 2, ri) == pytest.approx(p, rel=1e-9, abs=0)


# ---------------------------------------------------------------------------------------------
# Monte Carlo

@settings(max_examples=examples(25), deadline=None)
@given(c=covariances)
def test_cep_by_monte_carlo(c):
    # the count inside CEP_p of n draws is Binomial(n, p): a 5-sigma band
    rng = np.random.default_rng(np.random.SeedSequence(2024))
    n = 20000
    e = rng.multivariate_normal(np.zeros(2), c, size=n, method="eigh")
    radius = np.hypot(e[:, 0], e[:, 1])
    for p in (0.5, 0.95):
        k = int(np.sum(radius <= cep(c, p)))
        assert abs(k - n * p) <= 5 * math.sqrt(n * p * (1 - p))


# ---------------------------------------------------------------------------------------------
# invariances and vectorisation

@settings(max_examples=examples(30), deadline=None)
@given(c=covariances, theta=st.floats(0, 2 * math.pi), scale=st.floats(1e-3, 1e3))
def test_rotation_and_scale(c, theta, scale):
    r = rotation(theta)
    base = cep50(c)
    # |R e| = |e|: the CEP of R C Rᵀ is that of C; and CEP(a² C) = a CEP(C)
    assert cep50(r @ c @ r.T) == pytest.approx(base, rel=1e-10, abs=1e-300)
    assert cep50(scale**2 * c) == pytest.approx(scale * base, rel=1e-10, abs=1e-300)
    # between the rank-one and the circular radius of the larger eigenvalue
    lam1 = np.linalg.eigvalsh(c)[-1]
    assert 0.6744897501960817 * math.sqrt(lam1) * (1 - 1e-12) <= base <= 1.1774100225154747 * math.sqrt(lam1) * (1 + 1e-12)


def test_time_axis_matches_one_at_a_time():
    rng = np.random.default_rng(np.random.SeedSequence(5))
    a = rng.standard_normal((12, 2, 2))
    cs = a @ a.transpose(0, 2, 1)
    cs[3] = 0.0
    out = cep95(cs)
    assert out.shape == (12,)
    np.testing.assert_allclose(out, [cep95(c) for c in cs], rtol=1e-15)
    np.testing.assert_allclose(drms2(cs), 2 * np.sqrt(np.trace(cs, axis1=1, axis2=2)), rtol=1e-15)
    assert np.all(np.diff([cep(cs[0], p) for p in (0.1, 0.5, 0.9, 0.99)]) > 0)


# ---------------------------------------------------------------------------------------------
# validation

@pytest.mark.parametrize("cov2, p, field", [
    (np.eye(3), 0.5, "cov2"),
    (np.zeros((2, 2, 2, 2)), 0.5, "cov2"),
    ([[1.0, 0.5], [0.4, 1.0]], 0.5, "cov2"),
    ([[1.0, 2.0], [2.0, 1.0]], 0.5, "cov2"),
    ([[-1.0, 0.0], [0.0, 1.0]], 0.5, "cov2"),
    ([[np.nan, 0.0], [0.0, 1.0]], 0.5, "cov2"),
    ("abc", 0.5, "cov2"),
    (np.eye(2), 0.0, "p"),
    (np.eye(2), 1.0, "p"),
    (np.eye(2), float("nan"), "p"),
])
def test_rejects(cov2, p, field):
    with pytest.raises(InputError) as err:
        cep(cov2, p)
    assert err.value.field == field


def test_rejects_negative_radius():
    with pytest.raises(InputError) as err:
        probability_within(np.eye(2), -1.0)
    assert err.value.field == "radius"


def documented_parameters(doc):
    # names of the numpydoc "Parameters" section: lines "name : type" up to the next underlined header
    section = re.search(r"^Parameters\n-+\n(.*?)(?=^\S[^\n]*\n-+\n|\Z)", doc, flags=re.MULTILINE | re.DOTALL)
    return set() if section is None else set(re.findall(r"^(\w+) :", section.group(1), flags=re.MULTILINE))


@pytest.mark.parametrize("func", [cep, drms2, probability_within])
def test_docstrings_document_exactly_the_parameters(func):
    assert documented_parameters(inspect.getdoc(func)) == set(inspect.signature(func).parameters)


@settings(max_examples=examples(40), deadline=None)
@given(log_s2=st.floats(-16, 3), log_kappa=st.floats(-32, 0), exact_zero=st.booleans())
def test_probability_quadrature_against_quadpack(log_s2, log_kappa, exact_zero):
    """The graded rule, with its levels below √κ/8 merged into one interval (a round ellipse needs 50 nodes,
    not 610), against QUADPACK's adaptive Gauss–Kronrod (scipy's quad, to a relative 1e-13) on the same
    integral, split at the scales where the integrand changes: thin ellipses (κ to 1e-32, and 0) and
    small radii included (400 random examples: 1.3e-14 apart at most)."""
    from errbudget.engine.circle_probability import p_normalised

    s2, kappa = 10.0 ** log_s2, 0.0 if exact_zero else 10.0 ** log_kappa

    def g(psi):
        rho = math.sin(psi) ** 2 + kappa * math.cos(psi) ** 2
        return -math.expm1(-s2 / (2 * rho)) if rho > 0 else 1.0

    cuts = sorted({0.0, math.sqrt(kappa), math.sqrt(s2), *(math.pi / 2 * 2.0 ** -k for k in range(0, 64, 4))})
    cuts = [c for c in cuts if c < math.pi / 2] + [math.pi / 2]
    exact = 2 / math.pi * sum(quad(g, a, b, epsabs=0, epsrel=1e-13, limit=200)[0] for a, b in zip(cuts, cuts[1:]))
    assert p_normalised(s2, kappa) == pytest.approx(exact, rel=1e-13, abs=0)


# ---------------------------------------------------------------------------------------------
# horizontal_statistics of a budget: offset from the deterministic rows, ellipse and CEP of the rest

def test_horizontal_statistics_of_a_budget_against_rice_and_eigh():
    model = Model(name="m", mechanisation="type2-3axis")        # sphere: both radii 6.4e6 m
    rad = 6.4e6
    outputs = ("tilt_x", "north", "east")
    # time 0: a deterministic row (known error y) plus a random row of circular covariance s² I;
    # time 1: no offset, an elliptical random covariance
    s, y_n, y_e = 3.0 / rad, 4.0 / rad, -2.0 / rad
    ell = np.array([[5.0, 1.5], [1.5, 2.0]]) / rad**2
    det_ms = np.zeros((2, 3, 3))
    det_ms[0, 1:, 1:] = np.outer([y_n, y_e], [y_n, y_e])     # a known error: mean square = y yᵀ
    det_resp = np.zeros((2, 3))
    det_resp[0, 1:] = (y_n, y_e)
    rnd_ms = np.zeros((2, 3, 3))
    rnd_ms[0, 1:, 1:] = s**2 * np.eye(2)
    rnd_ms[1, 1:, 1:] = ell
    rnd_ms[:, 0, 0] = 1.0                                     # an output the statistics must not read
    rows = [SimpleNamespace(name="bias", mean_square=det_ms, response=det_resp),
            SimpleNamespace(name="noise", mean_square=rnd_ms, response=None)]
    budget = SimpleNamespace(times=np.array([60, 120]), outputs=outputs, contributions=rows,
                             output_index=outputs.index)
    st_ = horizontal_statistics(budget, model)
    assert st_.times.dtype == float and list(st_.times) == [60.0, 120.0]
    assert st_.phases == ("", "")
    assert (st_.mean_north[0], st_.mean_east[0]) == pytest.approx((4.0, -2.0), rel=1e-12)
    assert (st_.mean_north[1], st_.mean_east[1]) == (0.0, 0.0)
    # time 0: |e| is Rice(ν = |m|, σ = 3 m); 2DRMS = 2 √(2σ² + |m|²)
    nu, sig = math.hypot(4.0, 2.0), 3.0
    assert st_.cep50[0] == pytest.approx(stats.rice.ppf(0.5, nu / sig, scale=sig), rel=1e-8)
    assert st_.cep95[0] == pytest.approx(stats.rice.ppf(0.95, nu / sig, scale=sig), rel=1e-8)
    assert st_.drms2[0] == pytest.approx(2 * math.sqrt(2 * sig**2 + nu**2), rel=1e-12)
    assert (st_.semi_major[0], st_.semi_minor[0]) == pytest.approx((3.0, 3.0), rel=1e-12)
    # time 1: the ellipse from numpy's eigen-decomposition, the major axis' angle from north in [0, π)
    lam, vec = np.linalg.eigh(ell * rad**2)
    assert (st_.semi_major[1], st_.semi_minor[1]) == pytest.approx(tuple(np.sqrt(lam[::-1])), rel=1e-12)
    assert st_.orientation[1] == pytest.approx(math.atan2(vec[1, 1], vec[0, 1]) % math.pi, rel=1e-12)
    assert st_.drms2[1] == pytest.approx(2 * math.sqrt(7.0), rel=1e-12)
    # a filter result's phases pass through
    budget.phases = ("before", "after")
    assert horizontal_statistics(budget, model).phases == ("before", "after")


def test_cep_default_is_the_median_and_a_non_numeric_mean_is_named():
    # pinned by mutation testing (docs/testing.md): cep's default p is 0.5, |e|²/σ² ~ χ²₂ for a circle
    c = np.diag([4.0, 4.0])
    assert cep(c) == pytest.approx(2.0 * math.sqrt(2 * math.log(2)), rel=1e-12)
    with pytest.raises(InputError) as exc:
        cep50(np.eye(2), ["north", "east"])
    assert exc.value.field == "mean"


def test_a_bad_covariance_in_a_series_is_named_by_its_index():
    # pinned by mutation testing (docs/testing.md): the message says which time of a (T, 2, 2) series is bad
    good = np.eye(2)
    for bad, what in ((np.array([[1.0, 0.5], [0.0, 1.0]]), "symmetric"), (np.diag([1.0, -1.0]), "semi-definite")):
        with pytest.raises(InputError, match=what) as exc:
            cep50(np.array([good, bad, good]))
        assert "at index 1" in str(exc.value)
        with pytest.raises(InputError, match=what) as exc:
            cep50(bad)
        assert "at index" not in str(exc.value)


def test_output_radius_of_each_output_on_the_wgs84_ellipsoid():
    # pinned by mutation testing (docs/testing.md): north in meridian metres, east in prime-vertical metres,
    # R_M = a (1 − e²)/(1 − e² sin² L)^1.5, R_N = a/√(1 − e² sin² L), e² = f (2 − f); others the radius
    src = [{"name": "gz", "acts_on": "float_torque", "axis": "z", "kind": "random_constant", "value": "0.01 deg/h"}]
    model = make("type2-3axis", src, earth={"model": "wgs84", "latitude": "50 deg"})
    a, f, lat = model.earth.radius, model.earth.ellipticity, model.earth.latitude
    e2 = f * (2 - f)
    w = 1 - e2 * math.sin(lat) ** 2
    assert output_radius(model, "north") == pytest.approx(a * (1 - e2) / w**1.5, rel=1e-12)
    assert output_radius(model, "east") == pytest.approx(a / math.sqrt(w), rel=1e-12)
    assert output_radius(model, "azimuth") == a
