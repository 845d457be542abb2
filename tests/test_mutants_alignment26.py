"""Tests written against the surviving mutants of alignment/ in the third sample (seed 26).

Oracles, each independent of the code under test:

* the conservation of variance for independent sources: the rows of ``classical_loop``'s responses (one
  per bias, white drift noise and white tilt noise) add up, in variance, to the total SD history's end;
* the characteristic polynomial of the loop evaluated as ``det(sI - A)`` by numpy's LU determinant at
  chosen points, and the report's determinant cubic written here from the module docstring (section 5.5);
* the covariance of an Ornstein-Uhlenbeck state in closed form, ``p0 e^{-2λt} + q/(2λ) (1 - e^{-2λt})``,
  on grids that do not start at 0;
* stability is a property of the poles, not of their unit: the verdict of poles in 1/s and of the same
  poles in 1/h (or any other unit) is the same;
* the information-form (batch least squares) posterior of two direction measurements, written here with
  the projector identity ``B Bᵀ = I - n nᵀ`` (no tangent basis), and "float32 data give the float64
  answer of the same values";
* ``measurement_sds``'s docstring: the largest eigenvalue of the drift covariance, for diagonal drifts the
  largest drift variance;
* the exact message of a covariance the fine filter refuses (the CLI pins one-line messages).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from errbudget.alignment.classical import (_model_args, classical_loop, loop_matrices, propagate_sd,
                                           stability_verdict)
from errbudget.alignment.coarse import CoarseMeasurements, earth_rate_direction, linear_coarse, measurement_sds
from errbudget.alignment.kalman import covariance_history, filter_model
from errbudget.errors import NumericalError
from errbudget.model.alignment import config_of
from errbudget.model.parameters import Source
from alignment_fixtures import DEG_H, DEG_RT_H, DYN_CM, three_axis_model
from hypothesis_profiles import examples


# ----------------------------------------------------------------------------- classical loop rows

def test_response_rows_add_up_in_variance_to_the_total_including_white_tilt_noise():
    # independent sources: the variance at the end of the alignment is the sum of the rows' variances
    # (each bias, the white drift noise, the white tilt noise), plus the initial misalignment's, which
    # is made negligible here (1e-12 rad against responses of ~1e-5 rad: a part of ~1e-14 in variance)
    base = three_axis_model()
    white_tilt = [Source(f"{ax} pendulum noise", "pendulum_torque", "white", 3000 * DYN_CM, axis=ax) for ax in "xy"]
    m = dataclasses.replace(base, sources=base.sources + tuple(white_tilt))
    cfg = dataclasses.replace(config_of(m), initial_tilt_sd=1e-12, initial_azimuth_sd=1e-12)
    res = classical_loop(m, cfg)
    assert res.stable
    names = [r.name for r in res.responses]
    assert "white tilt noise" in names and "white drift noise" in names
    rows = np.array([r.sd_at_duration_rad for r in res.responses]) ** 2
    tilt = rows[names.index("white tilt noise")]
    total = res.std_rad[-1] ** 2
    assert res.times_s[-1] == cfg.duration
    assert np.all(tilt[:2] > 0.05 * total[:2])        # the white tilt is a visible part of the tilts' total
    np.testing.assert_allclose(rows.sum(axis=0), total, rtol=1e-8)


# ----------------------------------------------------------------------------- the polynomials

def test_loop_polynomial_is_det_of_si_minus_a_and_report_polynomial_is_the_report_cubic():
    m = three_axis_model()
    cfg = config_of(m)
    res = classical_loop(m, cfg)
    a, _ = loop_matrices(**_model_args(m, cfg), couplings=cfg.couplings, drive="z")
    poly = np.asarray(res.polynomial, dtype=float)
    assert poly.shape == (6,) and poly[0] == pytest.approx(1.0, rel=1e-12)
    scale = float(np.max(np.abs(res.poles)))
    for s in scale * np.array([0.3, 1.0 + 0.5j, -2.0 + 1.0j, 3.0j, 5.0]):
        want = np.linalg.det(s * np.eye(5) - a)
        assert np.polyval(poly, s) == pytest.approx(want, rel=1e-8, abs=1e-10 * abs(s) ** 5)
    # the report's determinant (module docstring, section 5.5), type 2: S_z is the coupling itself
    e = m.earth
    wh, ws2 = e.rotation_rate * math.cos(e.latitude), e.gravity / e.radius
    tau, sz = cfg.damping_time_constant, cfg.gyrocompass_coupling
    cubic = [1.0, tau * ws2, ws2 + wh**2 + tau * ws2 * sz * wh, ws2 * sz * wh]
    np.testing.assert_allclose(np.asarray(res.report_polynomial, dtype=float), cubic, rtol=1e-12)


# ----------------------------------------------------------------------------- propagate_sd off zero

@settings(max_examples=examples(20), deadline=None)
@given(lam=st.floats(1e-3, 1e-1), h=st.floats(0.05, 5.0), start=st.sampled_from(["one", "one plus a step", "any"]),
       t0=st.floats(0.1, 50.0))
def test_propagate_sd_on_a_uniform_grid_that_does_not_start_at_zero_is_the_ou_closed_form(lam, h, start, t0):
    # a scalar Ornstein-Uhlenbeck state x' = -λ x + w (intensity q) from P(0) = p0 at t = 0: its variance
    # at t is p0 e^{-2λt} + q/(2λ)(1 - e^{-2λt}), whatever the grid of output times (uniform or not,
    # starting at 0 or later: the first output is after a first step from 0)
    q, p0 = 2.0, 9.0
    first = {"one": 1.0, "one plus a step": 1.0 + h, "any": t0}[start]
    times = first + h * np.arange(40)
    sd = propagate_sd(np.array([[-lam]]), np.array([[q]]), np.array([[p0]]), times, out_idx=(0,))[:, 0]
    decay = np.exp(-2.0 * lam * times)
    want = np.sqrt(p0 * decay + q / (2.0 * lam) * (1.0 - decay))
    # steps are rounded to 1 ns (propagate_sd): 40 steps move a time by <= 2e-8 s, the variance (>= 9) by
    # <= |q - 2λP| 2e-8 <= 4e-8: a band of 1e-7 on the SD holds for any draw
    np.testing.assert_allclose(sd, want, rtol=1e-7)


# ----------------------------------------------------------------------------- the stability verdict

@settings(max_examples=examples(40), deadline=None)
@given(unit=st.floats(-6.0, 6.0), rel=st.sampled_from([1e-11, -1e-11, 0.0, 1e-6, 3e-3, -1e-6, -0.2]))
def test_stability_verdict_does_not_depend_on_the_unit_of_the_poles(unit, rel):
    # the same poles in 1/s and in another unit (times 10^unit): the same verdict. The slowest pair sits
    # at a real part rel of the poles' scale: within 1e-11 of it is the imaginary axis (marginal), 1e-6
    # outside it is plainly unstable or stable
    poles = np.array([-1.0 + 0.0j, rel + 1.0j, rel - 1.0j, -0.5 + 0.3j, -0.5 - 0.3j])
    k = 10.0**unit
    stable, text = stability_verdict(poles)
    stable_k, text_k = stability_verdict(poles * k)
    word = "marginal" if abs(rel) < 1e-9 else ("unstable" if rel > 0 else "stable")
    assert text.split(":")[0] == word
    assert (stable_k, text_k.split(":")[0]) == (stable, word)


# ----------------------------------------------------------------------------- linear coarse alignment

def _skew(n):
    return np.array([[0.0, -n[2], n[1]], [n[2], 0.0, -n[0]], [-n[1], n[0], 0.0]])


def _information_posterior(meas, latitude, prior_sd):
    """Batch least squares with the prior (prior_sd² I): with B Bᵀ = I - n nᵀ and [n×]ᵀ = -[n×], a direction
    n measured as b̂ adds [n×]ᵀ[n×] / σ² to the information and (n × b̂) / σ² to the information vector."""
    info = np.eye(3) / prior_sd**2
    vec = np.zeros(3)
    for n, b, sd in ((np.array([0.0, 0.0, 1.0]), meas.gravity_direction, meas.gravity_sd),
                     (earth_rate_direction(latitude), meas.earth_rate, meas.earth_rate_sd)):
        b = np.asarray(b, dtype=np.float64)
        b = b / math.sqrt(float(b @ b))
        nx = _skew(n)
        info += nx.T @ nx / sd**2
        vec += np.cross(n, b) / sd**2
    p = np.linalg.inv(info)
    return p @ vec, p


_LAT = math.radians(59.35)


def _measurements(dtype=np.float64, g_sd=1e-4, w_sd=3e-3):
    c = np.array([1e-3, -2e-3, 1.5e-3])                   # b = (I + [c×]) n, up to second order
    g = (np.eye(3) + _skew(c)) @ np.array([0.0, 0.0, 1.0]) + np.array([2e-5, -1e-5, 0.0])
    w = (np.eye(3) + _skew(c)) @ earth_rate_direction(_LAT) * 7.292115e-5 + np.array([1e-8, 2e-8, -1e-8])
    return CoarseMeasurements(g.astype(dtype), w.astype(dtype), g_sd, w_sd)


def test_linear_coarse_default_prior_is_100_rad_and_the_posterior_is_the_information_form():
    # poor measurements (SDs of 0.4 and 0.9 rad) so that the diffuse prior of 100 rad per angle (the
    # documented default) shows in the posterior at ~1e-5 relative
    meas = _measurements(g_sd=0.4, w_sd=0.9)
    x, p = linear_coarse(meas, latitude=_LAT)
    want_x, want_p = _information_posterior(meas, _LAT, 100.0)
    np.testing.assert_allclose(p, want_p, rtol=1e-10, atol=1e-12 * np.max(want_p))
    np.testing.assert_allclose(x, want_x, rtol=1e-10, atol=1e-12 * np.max(np.abs(want_x)))
    # and any other prior likewise
    for prior in (0.5, 3.0, 1e3):
        x, p = linear_coarse(meas, latitude=_LAT, prior_sd=prior)
        want_x, want_p = _information_posterior(meas, _LAT, prior)
        np.testing.assert_allclose(p, want_p, rtol=1e-10, atol=1e-12 * np.max(want_p))
        np.testing.assert_allclose(x, want_x, rtol=1e-10, atol=1e-12 * np.max(np.abs(want_x)))


def test_linear_coarse_of_float32_data_is_the_float64_answer_of_the_same_values():
    # the number type of the measured directions is not part of the data: float32 values, upcast exactly
    # to float64, give bit for bit the float64 answer (coarse_alignment reads them as float64 too). A
    # float32 normalisation rounds b at ~6e-8 of each component; before the fix, the float32 norm alone
    # scaled B'b by 1 + ~6e-8 (a relative ~1e-7 in the estimate)
    m32 = _measurements(np.float32)
    m64 = CoarseMeasurements(m32.gravity_direction.astype(np.float64), m32.earth_rate.astype(np.float64),
                             m32.gravity_sd, m32.earth_rate_sd)
    x32, p32 = linear_coarse(m32, latitude=_LAT)
    x64, p64 = linear_coarse(m64, latitude=_LAT)
    want_x, _ = _information_posterior(m64, _LAT, 100.0)
    np.testing.assert_allclose(x64, want_x, rtol=1e-9)
    np.testing.assert_array_equal(x32, x64)
    np.testing.assert_array_equal(p32, p64)


# ----------------------------------------------------------------------------- coarse measurement SDs

def test_earth_rate_sd_takes_the_largest_drift_variance_of_three_unequal_axes():
    # three independent per-axis drift biases (type 2: gyro axes = geographic axes) of unequal SDs, the
    # largest on the middle axis: the drift covariance is diag(σx², σy², σz²), its largest eigenvalue σ_max²
    sds = {"x": 0.01 * DEG_H, "y": 0.03 * DEG_H, "z": 0.02 * DEG_H}
    srcs = tuple(Source(f"{ax} gyro drift", "float_torque", "random_constant", sd, axis=ax) for ax, sd in sds.items())
    base = three_axis_model(white=False)
    m = dataclasses.replace(base, sources=srcs)
    _, w_sd = measurement_sds(m)
    assert w_sd == pytest.approx(max(sds.values()) / m.earth.rotation_rate, rel=1e-12)
    # with white drift noise too: PSD/T is added on its axis (T the coarse window)
    q = 0.5 * DEG_RT_H
    m2 = dataclasses.replace(m, sources=srcs + (Source("x gyro noise", "float_torque", "white", q, axis="x"),))
    cfg = config_of(m2)
    _, w_sd2 = measurement_sds(m2, cfg)
    var = {"x": sds["x"] ** 2 + q**2 / cfg.coarse_window, "y": sds["y"] ** 2, "z": sds["z"] ** 2}
    assert w_sd2 == pytest.approx(math.sqrt(max(var.values())) / m.earth.rotation_rate, rel=1e-12)


# ----------------------------------------------------------------------------- the fine filter's refusal

def test_an_overflowing_fine_filter_covariance_is_refused_with_its_time_in_the_message():
    # a transition that multiplies the covariance by 1e400 per step overflows it in one step: the
    # refusal names what overflowed and when (steps * dt)
    fm = filter_model(three_axis_model())
    bad = dataclasses.replace(fm, phi=fm.phi * 1e200)
    steps = 3
    with np.errstate(all="ignore"), pytest.raises(NumericalError) as exc:
        covariance_history(bad, steps)
    assert str(exc.value) == (f"alignment covariance at t = {steps * fm.dt:g} s: not finite "
                              "(an overflow or an unstable loop)")
