"""Tests written for the surviving mutants of engine/budget.py and engine/horizontal.py (docs/testing.md,
"Mutation testing"), each against an oracle of its own:

* the joint row of an initial condition and the biases correlated with it, as :func:`row_systems` hands it
  to the Monte Carlo and the window search: the closed-form LTI solution y(t) = [C D] expm(F t) z0, with
  Var y = H E S Eᵀ Hᵀ over the joint covariance S of the initial states and the biases, written here with
  scipy's expm (also on the first leg of a voyage, which runs along a parallel: constant coefficients);
* the cheap CEP bounds of an offset Gaussian in the two limits they are built from (a far offset: the
  half-plane bound; a rank-one covariance: the strip bound), against the probability inside a disk by
  scipy quadrature (conditioning on the component across the offset, not the principal axes the library
  integrates in) and the noncentral chi-square of a circular covariance;
* the exact messages of the covariance checks (the project's CLI tests assert exact messages), the
  eigenvalues they quote being the closed form of a diagonal matrix;
* the probability inside a circle of an error with no covariance: the distribution function of a point
  mass, P(|e| <= r) = 1 for r >= |m| (r = 0 included), the same whether or not other rows carry an offset.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate, linalg, stats

from errbudget.alignment import budget_initial_condition
from errbudget.engine.budget import row_systems, run_budget, voyage_budget
from errbudget.engine.horizontal import error_ellipse, probability_within, statistic, statistic_bounds
from errbudget.errors import InputError, ModelError
from errbudget.model.modelfile import loads, resolve
from errbudget.plant.mechanisation import build_plant

from test_voyage import LEGS, voyage_model

TIMES = [600.0, 1800.0, 3600.0]
CORRELATED = ("gyro bias y (east)", "pendulum friction x")


def _aligned(model):
    """``model`` reduced to the two biases a gyrocompass alignment cannot separate from its residual."""
    model = model.with_sources([s for s in model.sources if s.name in CORRELATED])
    _, ic = budget_initial_condition(model)
    assert ic.correlated == CORRELATED and ic.scales[1] != 1.0     # a scale other than 1 is exercised
    return model, ic


def _joint_rms_oracle(model, ic, times):
    """RMS of each output of the joint row by the closed form of the LTI plant of ``model``: the state
    z = (x, u_1, …, u_m) with the biases constant inputs, z(t) = expm(F t) z0, y = [C D] z."""
    plant = build_plant(model)
    n = plant.a.shape[0]
    cols = [plant.channel(model.source(name).channel) for name in ic.correlated]
    m = len(cols)
    f = np.zeros((n + m, n + m))
    f[:n, :n] = plant.a
    f[:n, n:] = plant.b[:, cols]
    h = np.hstack([plant.c, plant.d[:, cols]])
    where = [plant.states.index(s) for s in ic.states] + list(range(n, n + m))
    scale = np.concatenate([np.ones(len(ic.states)), ic.scales])
    s = ic.cov * np.outer(scale, scale)                  # the biases in their channel units
    out = []
    for t in times:
        e = linalg.expm(f * t)[:, where]
        out.append(np.sqrt(np.diagonal(h @ e @ s @ e.T @ h.T)))
    return np.array(out)


def test_the_joint_row_of_an_initial_condition_carries_its_correlated_biases():
    """row_systems' joint row (what the Monte Carlo samples) is the closed-form solution over the joint
    covariance; without the biases the row is not even buildable, and its RMS would lose the cancellation
    an aligned system shows (the budget's own row agrees too)."""
    model, ic = _aligned(resolve("type2-3axis"))
    rows = row_systems(model, TIMES[-1], ic)
    assert [name for name, _ in rows] == [ic.row_name()]
    system = rows[0][1]
    got = system.propagate_from(system.x0, system.initial_factor(), TIMES, what="joint").rms
    want = _joint_rms_oracle(model, ic, TIMES)
    np.testing.assert_allclose(got, want, rtol=1e-7, atol=1e-15)
    np.testing.assert_allclose(run_budget(model, TIMES, initial_condition=ic).contributions[-1].rms, want,
                               rtol=1e-7, atol=1e-15)


def test_the_joint_row_of_a_voyage_carries_its_correlated_biases():
    """The same on a voyage (row_systems' segmented branch): the first leg runs east along a parallel, so up
    to its end the coefficients are constant and the closed form of that leg's plant holds."""
    sources = [("gyro bias y (east)", "float_torque", "y", "0.01 deg/h", "random_constant"),
               ("pendulum friction x", "pendulum_torque", "x", "1 dyn*cm", "random_constant")]
    first = (2.0, 7.7, 90.0)
    voyage, ic = _aligned(loads(voyage_model("type2-3axis", "sphere", legs=[first, LEGS[1]], sources=sources)))
    leg = loads(voyage_model("type2-3axis", "sphere", legs=[first], sources=sources).replace(
        'duration = "2.0 h"\n', ""))
    times = [600.0, 3600.0, 7000.0]
    rows = row_systems(voyage, 3 * 3600.0, ic)
    assert [name for name, _ in rows] == [ic.row_name()]
    system = rows[0][1]
    assert len(system.ends) > 1                          # the segmented path, not the time-invariant one
    mean, cov, _, _ = system.propagate_from(system.first.x0, system.first.initial_factor(), 0.0, times,
                                            what="joint")
    got = np.sqrt(mean**2 + np.diagonal(cov, axis1=1, axis2=2))
    np.testing.assert_allclose(got, _joint_rms_oracle(leg, ic, times), rtol=1e-7, atol=1e-15)


def test_a_voyage_budget_names_its_model_and_mechanisation():
    """The result of the segmented path records the model file's name and mechanisation (a report's header)."""
    text = voyage_model("type2-3axis", "sphere", legs=LEGS[:2])
    model = loads(text)
    for result in (voyage_budget(model, [3600.0]), run_budget(model, [3600.0])):
        assert (result.model, result.mechanisation) == ("voyage", "type2-3axis")


def test_a_frozen_voyage_is_refused_with_the_exact_message():
    """The message names the model file's keys as they are spelt there ([[legs]], [motion])."""
    model = loads(voyage_model("type2-3axis", "sphere", legs=LEGS[:2]), source="voyage.toml")
    with pytest.raises(ModelError) as exc:
        run_budget(model, [3600.0], frozen=True)
    assert exc.value.field == "legs"
    assert exc.value.message == ("a frozen budget takes the plant of the start point for all time; expected a "
                                 "model without [[legs]] (a [motion] is taken frozen at the start point)")


@pytest.mark.parametrize("cov, message", [
    ([[1.0, math.nan], [math.nan, 1.0]], "expected finite variances, found NaN or inf"),
    ([[math.inf, 0.0], [0.0, 1.0]], "expected finite variances, found NaN or inf"),
    ([[1.0, 0.5], [0.0, 1.0]], "expected a symmetric covariance, found off-diagonal terms 0.5 and 0.0"),
    ([np.eye(2), [[1.0, 0.5], [0.0, 1.0]]],
     "expected a symmetric covariance, found off-diagonal terms 0.5 and 0.0 at index 1"),
    # diag(4, −1): eigenvalues 4 and −1
    ([[4.0, 0.0], [0.0, -1.0]], "expected a positive semi-definite covariance, found eigenvalues 4.0 and -1.0"),
    ([np.eye(2), [[4.0, 0.0], [0.0, -1.0]]],
     "expected a positive semi-definite covariance, found eigenvalues 4.0 and -1.0 at index 1"),
    (np.zeros((2, 3)), "expected shape (2, 2) or (T, 2, 2), found (2, 3)"),
])
@pytest.mark.parametrize("call", [error_ellipse, lambda c: probability_within(c, 1.0),
                                  lambda c: statistic("CEP50", c)])
def test_covariance_refusals_have_exact_messages(call, cov, message):
    """Each refusal names the field, what was expected and what was found, with an index only for a stack."""
    with pytest.raises(InputError) as exc:
        call(np.asarray(cov, dtype=float))
    assert (exc.value.field, exc.value.message) == ("cov2", message)


def _disk_probability(cov, mean, r):
    """P(|e| <= r), e ~ N(mean, cov), by quadrature: in the frame of the offset (u along m, v across), given v
    the component u is normal with mean |m| + (C_uv/C_vv) v and variance C_uu − C_uv²/C_vv, and the disk
    is −√(r² − v²) <= |m| + u' <= √(r² − v²)."""
    norm = math.hypot(*mean)
    a = np.asarray(mean) / norm
    rot = np.array([a, [-a[1], a[0]]])                   # rows: m̂ and its normal
    c = rot @ np.asarray(cov) @ rot.T
    cuu, cuv, cvv = c[0, 0], c[0, 1], c[1, 1]
    mu_k, var_u = cuv / cvv, cuu - cuv * cuv / cvv
    sv, su = math.sqrt(cvv), math.sqrt(var_u)

    def f(v):
        half = math.sqrt(max(r * r - v * v, 0.0))
        centre = norm + mu_k * v
        return stats.norm.pdf(v, scale=sv) * (stats.norm.cdf((half - centre) / su)
                                               - stats.norm.cdf((-half - centre) / su))

    span = min(r, 12 * sv)
    value, _ = integrate.quad(f, -span, span, epsabs=1e-13, epsrel=1e-11, limit=200, points=[0.0])
    return value


def _ellipse(s1, s2, angle):
    u = np.array([math.cos(angle), math.sin(angle)])
    w = np.array([-u[1], u[0]])
    return s1 * s1 * np.outer(u, u) + s2 * s2 * np.outer(w, w)


@pytest.mark.parametrize("name, p", [("CEP50", 0.5), ("CEP95", 0.95)])
@pytest.mark.parametrize("along", ["major", "minor", "oblique"])
def test_the_half_plane_bound_is_tight_for_a_far_offset(name, p, along):
    """|m| = 400 σ1: the disk near the mean is the half-plane m̂ᵀe <= r to O(σ²/|m|), so the probability
    inside lo = |m| + σ_m Φ⁻¹(p) is p within 0.003, and inside hi at least p."""
    angle = 0.4
    cov = _ellipse(3.0, 1.0, angle)
    direction = {"major": angle, "minor": angle + math.pi / 2, "oblique": angle + 1.0}[along]
    mean = 1200.0 * np.array([math.cos(direction), math.sin(direction)])
    lo, hi = statistic_bounds(name, cov[None], mean[None])
    p_lo, p_hi = _disk_probability(cov, mean, lo[0]), _disk_probability(cov, mean, hi[0])
    assert p - 0.003 < p_lo <= p + 1e-9
    assert p_hi >= p - 1e-9


def test_the_half_plane_bound_for_a_circle_against_the_noncentral_chi_square():
    """C = σ² I, |e|²/σ² ~ χ'²(2, |m|²/σ²): the exact CEP95 is within 0.01 σ above lo for |m| = 200 σ."""
    sigma, offset = 2.0, 400.0
    cov, mean = sigma**2 * np.eye(2), np.array([offset * 0.6, -offset * 0.8])
    exact = sigma * math.sqrt(stats.ncx2.ppf(0.95, 2, (offset / sigma) ** 2))
    lo, hi = statistic_bounds("CEP95", cov[None], mean[None])
    assert exact - 0.01 * sigma < lo[0] <= exact and exact <= hi[0]
    # the quadrature of the other tests, checked on this circle
    assert _disk_probability(cov, mean, lo[0]) == pytest.approx(
        stats.ncx2.cdf((lo[0] / sigma) ** 2, 2, (offset / sigma) ** 2), abs=1e-9)


@pytest.mark.parametrize("name, p", [("CEP50", 0.5), ("CEP95", 0.95)])
def test_the_strip_bound_is_tight_for_a_thin_ellipse_and_a_small_offset(name, p):
    """C ≈ diag(σ1², 0) and |m| ≪ σ1: the disk is the strip |x| <= r, P = 2Φ(r/σ1) − 1, so CEP = σ1 Φ⁻¹((1+p)/2)
    and lo is that to rounding."""
    s1 = 3.0
    cov, mean = _ellipse(s1, 1e-7, 0.3), np.array([1e-9, 0.0])
    lo, hi = statistic_bounds(name, cov[None], mean[None])
    assert lo[0] == pytest.approx(s1 * stats.norm.ppf(0.5 + 0.5 * p), rel=1e-9)
    assert hi[0] >= lo[0]


@pytest.mark.parametrize("spelling, scale", [
    (lambda c: np.asarray(c, dtype=np.float32), 1.0),
    (lambda c: np.asarray(c, dtype=np.float16), 1.0),
    (lambda c: [[int(v) for v in row] for row in c], 1.0),                 # Python integers
    (lambda c: [[int(v) * 10**20 for v in row] for row in c], 1e20),       # integers beyond int64: (1e10 m)²
])
def test_a_covariance_in_another_number_type_is_the_same_covariance(spelling, scale):
    """float32/float16 or integer entries (exact in float64) give the float64 results: the ellipse's orientation
    is ½ atan2(2 C_NE, C_NN − C_EE) = ½ atan2(2, 1) in float64, λ1 = 5/2 + √(5/4) (times the scale), and the
    offset CEP's bounds are those of the float64 matrix."""
    base = [[3.0, 1.0], [1.0, 2.0]]
    given = spelling(base)
    major, _, theta = error_ellipse(given)
    assert theta.dtype == np.float64 and theta[0] == pytest.approx(0.5 * math.atan2(2.0, 1.0), rel=1e-15)
    assert major[0] ** 2 == pytest.approx((2.5 + math.sqrt(1.25)) * scale, rel=1e-14)
    mean = [math.sqrt(scale), 0.5 * math.sqrt(scale)]
    for name in ("CEP50", "CEP95"):
        np.testing.assert_allclose(statistic_bounds(name, given, mean),
                                   statistic_bounds(name, np.asarray(base) * scale, mean), rtol=1e-15)


def test_no_covariance_is_a_point_mass_inside_every_circle_that_reaches_it():
    """e ≡ m: P(|e| <= r) = 1 for r >= |m| (r = 0 for m = 0 included: the distribution function is
    right-continuous), 0 below; the same for a row of a stack whose other rows carry an offset. A row with a
    covariance has no mass on a circle of radius 0, offset or not."""
    zero, eye = np.zeros((2, 2)), np.eye(2)
    assert probability_within(zero, 0.0) == 1.0
    assert probability_within(zero, 0.0, mean=[0.0, 0.0]) == 1.0
    np.testing.assert_array_equal(
        probability_within(np.stack([zero, zero, zero]), [0.0, 5.0, 4.999], mean=[[0.0, 0.0], [3.0, 4.0],
                                                                                  [3.0, 4.0]]), [1.0, 1.0, 0.0])
    np.testing.assert_array_equal(probability_within(np.stack([eye, eye]), [0.0, 0.0], mean=[[0.0, 0.0], [1.0, 0.0]]),
                                  [0.0, 0.0])
    assert probability_within(eye, 0.0) == 0.0
