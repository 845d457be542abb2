"""analysis.horizontal with a known offset: e ~ N(m, C), CEP and 2DRMS of the offset Gaussian.

Oracles: a seeded 10⁶-sample Monte Carlo (the fraction inside the CEP radius within the 99.9 %
binomial band), the Rice distribution (scipy.stats.rice) for a circular C, the 1-D normal for a
rank-one C, |m| for C = 0, the zero-mean routine at m = 0, and scipy's dblquad for general shapes.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats
from scipy.integrate import dblquad

from errbudget.engine.horizontal import cep, cep50, cep95, drms2, error_ellipse, probability_within
from errbudget.errors import InputError

from hypothesis_profiles import examples


def rotation(theta):
    return np.array([[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]])


#: z(0.9995): the two-sided 99.9 % band of a binomial fraction is p ± z √(p (1 − p) / n)
Z999 = 3.2905267314919255


@pytest.mark.parametrize("offset_sigmas", [0.0, 0.5, 1.0, 2.0, 3.0, 5.0, 10.0])
@pytest.mark.parametrize("p", [0.5, 0.95])
def test_cep_by_monte_carlo_band(offset_sigmas, p):
    # an ellipse 3:1 at 30°, the offset at 100° from north, |m| = k σ1
    rng = np.random.default_rng(np.random.SeedSequence([2025, int(offset_sigmas * 10), int(p * 100)]))
    sd1, sd2 = 120.0, 40.0
    c = rotation(math.radians(30)) @ np.diag([sd1**2, sd2**2]) @ rotation(math.radians(30)).T
    m = offset_sigmas * sd1 * np.array([math.cos(math.radians(100)), math.sin(math.radians(100))])
    n = 10**6
    e = m + rng.multivariate_normal(np.zeros(2), c, size=n, method="cholesky")
    r = cep(c, p, m)
    inside = np.count_nonzero(np.hypot(e[:, 0], e[:, 1]) <= r) / n
    band = Z999 * math.sqrt(p * (1 - p) / n)
    assert abs(inside - p) <= band, (inside, p, band)


@pytest.mark.parametrize("nu_over_sigma", [1e-6, 0.3, 1.0, 2.5, 10.0, 300.0])
@pytest.mark.parametrize("p", [0.01, 0.5, 0.95, 0.999])
def test_circular_is_rice(nu_over_sigma, p):
    # C = σ² I, |m| = ν: |e|/σ ~ Rice(ν/σ), so CEP_p = σ · rice.ppf(p, ν/σ) and P(r) = rice.cdf(r/σ, ν/σ)
    sigma = 7.0
    m = nu_over_sigma * sigma * np.array([-0.28, 0.96])
    c = sigma**2 * np.eye(2)
    assert cep(c, p, m) == pytest.approx(sigma * stats.rice.ppf(p, nu_over_sigma), rel=1e-9)
    r = 1.3 * sigma * (1 + nu_over_sigma)
    assert probability_within(c, r, m) == pytest.approx(stats.rice.cdf(r / sigma, nu_over_sigma), rel=1e-9,
                                                        abs=1e-14)
    # the same through the noncentral χ²₂: |e|²/σ² ~ ncx2(2, ν²/σ²)
    assert probability_within(c, r, m) == pytest.approx(stats.ncx2.cdf((r / sigma) ** 2, 2, nu_over_sigma**2),
                                                        rel=1e-9, abs=1e-14)


def test_zero_covariance_is_the_offset():
    # C = 0: the error is m exactly, every CEP is |m| (the 7803 m of the issue: never 0.6745 · 7803)
    m = np.array([7803.0 * 0.6, -7803.0 * 0.8])
    for p in (0.01, 0.5, 0.95):
        assert cep(np.zeros((2, 2)), p, m) == pytest.approx(7803.0, rel=1e-12)
    assert probability_within(np.zeros((2, 2)), 7802.9, m) == 0.0
    assert probability_within(np.zeros((2, 2)), 7803.1, m) == 1.0
    # a covariance negligible against the offset: the CEP tends to |m|
    assert cep50(np.diag([1e-6, 1e-8]), m) == pytest.approx(7803.0, rel=1e-9)


@pytest.mark.parametrize("shape", [(1.0, 1.0, 0.0), (3.0, 0.2, 0.7), (1.0, 1e-4, 2.0)])
def test_zero_offset_limit_is_the_zero_mean_cep(shape):
    # m → 0: the offset integral tends to the existing zero-mean integral (continuity, different quadratures)
    sd1, sd2, th = shape
    c = rotation(th) @ np.diag([sd1**2, sd2**2]) @ rotation(th).T
    for p in (0.5, 0.95):
        assert cep(c, p, [1e-9, 0.0]) == pytest.approx(cep(c, p), rel=1e-8)
    assert cep50(c, [0.0, 0.0]) == cep50(c)                 # an exact zero is the zero-mean path


@pytest.mark.parametrize("m_along, m_across", [(0.0, 0.5), (2.0, 0.3), (-1.0, 0.0)])
def test_rank_one_with_offset(m_along, m_across):
    # C = σ² u uᵀ: e = m + σ z u; |e| ≤ r ⇔ the segment of the line within the circle:
    # P = Φ((√(r² − m⊥²) − m∥)/σ) − Φ((−√(r² − m⊥²) − m∥)/σ)
    sigma, r, th = 1.5, 2.2, 0.4
    u, v = np.array([math.cos(th), math.sin(th)]), np.array([-math.sin(th), math.cos(th)])
    c = sigma**2 * np.outer(u, u)
    m = m_along * u + m_across * v
    half = math.sqrt(r * r - m_across**2)
    want = stats.norm.cdf((half - m_along) / sigma) - stats.norm.cdf((-half - m_along) / sigma)
    assert probability_within(c, r, m) == pytest.approx(want, rel=1e-10)


@pytest.mark.parametrize("seed", range(5))
def test_probability_against_dblquad(seed):
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(2, 2))
    c = a @ a.T
    m = rng.normal(size=2) * 2
    r = 0.5 + 2 * rng.random()
    ci, det = np.linalg.inv(c), np.linalg.det(c)
    # the density in floats (d' C^-1 d as (d C^-1) d, the products numpy forms): the integrand is called some
    # 30 000 times per case, where building and multiplying 2-vectors cost five times the arithmetic
    (c00, c01), (c10, c11) = ci.tolist()
    m0, m1 = float(m[0]), float(m[1])
    norm = 2 * math.pi * math.sqrt(det)

    def density(y, x):
        d0, d1 = x - m0, y - m1
        return math.exp(-0.5 * ((d0 * c00 + d1 * c10) * d0 + (d0 * c01 + d1 * c11) * d1)) / norm

    want = dblquad(density, -r, r, lambda x: -math.sqrt(r * r - x * x), lambda x: math.sqrt(r * r - x * x),
                   epsabs=1e-11, epsrel=1e-9)[0]
    assert probability_within(c, r, m) == pytest.approx(want, rel=1e-8, abs=1e-11)


def test_time_axis_and_drms():
    cs = np.array([np.diag([4.0, 1.0]), np.zeros((2, 2)), np.eye(2)])
    ms = np.array([[1.0, 2.0], [3.0, 4.0], [0.0, 0.0]])
    got = cep95(cs, ms)
    assert got.shape == (3,)
    for k in range(3):
        assert got[k] == pytest.approx(cep95(cs[k], ms[k]), rel=1e-12)
    # 2DRMS = 2 √(E|e|²) = 2 √(trace C + |m|²)
    assert drms2(cs, ms) == pytest.approx([2 * math.sqrt(5 + 5), 2 * 5.0, 2 * math.sqrt(2)], rel=1e-15)


def test_error_ellipse():
    th = math.radians(35)
    c = rotation(th) @ np.diag([9.0, 1.0]) @ rotation(th).T
    major, minor, orient = error_ellipse(c[None])
    assert (major[0], minor[0]) == pytest.approx((3.0, 1.0), rel=1e-12)
    assert orient[0] == pytest.approx(th, rel=1e-12)
    assert error_ellipse(np.diag([1.0, 4.0])[None])[2][0] == pytest.approx(math.pi / 2)   # east-west


def test_rejects_a_bad_mean():
    with pytest.raises(InputError) as exc:
        cep50(np.eye(2), [1.0, 2.0, 3.0])
    assert exc.value.field == "mean"
    with pytest.raises(InputError):
        cep50(np.eye(2), [math.nan, 0.0])


@settings(max_examples=examples(25), deadline=None)
@given(sd1=st.floats(1e-3, 1e3), ratio=st.floats(0.0, 1.0), theta=st.floats(0.0, math.pi),
       k=st.floats(0.0, 10.0), phi=st.floats(0.0, 2 * math.pi), turn=st.floats(0.0, 2 * math.pi),
       scale=st.floats(1e-3, 1e3), p=st.sampled_from([0.5, 0.95]))
def test_offset_cep_invariances(sd1, ratio, theta, k, phi, turn, scale, p):
    # rotating the error (C → R C Rᵀ, m → R m) keeps the distance; scaling it by a scales the radius by a;
    # and the probability at the radius is p
    c = rotation(theta) @ np.diag([sd1**2, (ratio * sd1) ** 2]) @ rotation(theta).T
    m = k * sd1 * np.array([math.cos(phi), math.sin(phi)])
    r = cep(c, p, m)
    rr = rotation(turn)
    assert cep(rr @ c @ rr.T, p, rr @ m) == pytest.approx(r, rel=1e-9)
    assert cep(scale**2 * c, p, scale * m) == pytest.approx(scale * r, rel=1e-9)
    assert probability_within(c, r, m) == pytest.approx(p, abs=1e-10)
    assert r >= max(0.0, np.hypot(*m) - sd1 * 12)                 # within the bracket's reach of |m|
