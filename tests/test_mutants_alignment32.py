"""Tests written for the surviving mutants of alignment/ of the seed-32 blind sample.

Oracles, each independent of the code under test:

* noise-free directions have an exact maximum-likelihood fit: the factor-graph error 0 at the true
  attitude (the Rz Ry Rx rotation of ``alignment_fixtures.ypr_rotation``);
* the maximum-likelihood attitude of noisy directions found here with scipy: ``least_squares`` over a
  rotation vector of the cost of the two ``gtsam.AttitudeFactorRot3`` factors, written from their
  definition (gtsam's direction error is the tangent projection of R b onto the reference n, of norm
  |n x R b|): error = 1/2 sum_i |n_i x R b_i|^2 / sigma_i^2 (the ``error`` field's "half the sum of
  squared whitened residuals"), with the distance between two attitudes measured in that cost's own
  Gauss-Newton metric (scipy's Jacobian at its minimum);
* the loop's steady state under a constant northward velocity written here from the equations of the
  classical module docstring and of ``loop_matrices`` for the type-1 polar-axis drive (c_z = L'/Omega_H, the
  gyrocompass speed error, when only the report's couplings are kept);
* the documented contracts: ``coarse_alignment``'s refusals (NumericalError, and the messages: a single
  ``initial`` start that ends on a fit with a measured direction not on its reference's side; an exact
  Earth rate is fitted exactly, not refused), and the shape of a SimulatedRun (steps + 1 epochs 0, dt, 2 dt ...).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from errbudget.alignment.classical import classical_loop
from errbudget.alignment.coarse import DOWN, CoarseMeasurements, coarse_alignment, coarse_then_fine
from errbudget.alignment.coarse import earth_rate_direction
from errbudget.alignment.kalman import filter_model, simulate
from errbudget.errors import NumericalError
from errbudget.model.alignment import config_of
from errbudget.model.modelfile import resolve
from errbudget.model.parameters import Model
from alignment_fixtures import three_axis_model, ypr_rotation

_LAT = math.radians(59.35)
_OMEGA = 7.292115e-5
_REVERSED = "coarse alignment: every start ended with a measured direction reversed"


def _ml_fit(meas, latitude, start):
    """The maximum-likelihood attitude by scipy from ``start`` (3x3): ``(R, cost, metric)``.

    cost = 1/2 sum |n x R b|^2 / sigma^2 over the two directions (unit b); R = start Exp(v), v found by
    Levenberg-Marquardt to scipy's tightest tolerances; metric = J'J at the minimum (v-coordinates).
    """
    pairs = ((DOWN, meas.gravity_direction, meas.gravity_sd),
             (earth_rate_direction(latitude), meas.earth_rate, meas.earth_rate_sd))

    def residuals(v):
        r = start @ Rotation.from_rotvec(v).as_matrix()
        return np.concatenate([np.cross(n, r @ (np.asarray(b) / np.linalg.norm(b))) / sd for n, b, sd in pairs])

    sol = least_squares(residuals, np.zeros(3), method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15)
    return start @ Rotation.from_rotvec(sol.x).as_matrix(), 0.5 * float(np.sum(residuals(sol.x) ** 2)), sol


def _cost(meas, latitude, r):
    """1/2 sum |n x R b|^2 / sigma^2 at the attitude ``r``."""
    pairs = ((DOWN, meas.gravity_direction, meas.gravity_sd),
             (earth_rate_direction(latitude), meas.earth_rate, meas.earth_rate_sd))
    return 0.5 * sum(float(np.sum(np.cross(n, r @ (np.asarray(b) / np.linalg.norm(b))) ** 2)) / sd**2
                     for n, b, sd in pairs)


def _noise_free(r, g_sd=1e-4, w_sd=3e-3):
    return CoarseMeasurements(r.T @ DOWN, r.T @ earth_rate_direction(_LAT) * _OMEGA, g_sd, w_sd)


# ----------------------------------------------------------------------------- coarse.coarse_alignment

@pytest.mark.parametrize("ypr", [(30.0, 5.0, -3.0), (180.0, 15.0, 60.0), (-100.0, -35.0, 10.0)])
def test_coarse_alignment_from_one_initial_guess_fits_noise_free_directions_exactly(ypr):
    """kills seed-32 coarse.coarse_alignment #69 (the ``initial`` guess dropped: ``np.asarray(dtype=float)``,
    a TypeError whenever an initial attitude is given).

    ``initial`` is the one start (documented); from a guess 10 deg off the truth, noise-free directions
    are fitted exactly: error 0 and the true attitude (Rz Ry Rx written in alignment_fixtures).
    """
    r = ypr_rotation(*ypr)
    guess = r @ Rotation.from_rotvec(np.radians([3.0, -2.0, 9.0])).as_matrix()
    res = coarse_alignment(_noise_free(r), latitude=_LAT, initial=guess)
    assert res.error < 1e-12
    np.testing.assert_allclose(res.rotation, r, rtol=0, atol=1e-9)


@pytest.mark.parametrize("ypr", [(30.0, 5.0, -3.0), (180.0, 15.0, 60.0), (-100.0, -35.0, 10.0)])
def test_a_single_initial_start_on_the_reversed_minimum_is_refused_not_restarted(ypr):
    """kills seed-32 coarse.coarse_alignment #105 (``initial is None or ...``: with an initial guess the
    TRIAD restart is always taken).

    Documented (Raises): the starts are ``initial``, *or* the four level ones and then the TRIAD attitude,
    and a fit that reverses a measured direction is refused. The guess truth * Exp(pi k), k normal to both
    measured directions, turns both exactly onto minus their references: gtsam's tangent error is zero
    there (a false minimum, where Levenberg-Marquardt stays). From that one start: NumericalError with the
    reversed-fit message (the mutant restarts from TRIAD and returns the truth). Without ``initial`` the
    same directions give the truth (the default starts).
    """
    r = ypr_rotation(*ypr)
    meas = _noise_free(r)
    k = np.cross(meas.gravity_direction, meas.earth_rate)
    flip = r @ Rotation.from_rotvec(math.pi * k / np.linalg.norm(k)).as_matrix()
    np.testing.assert_allclose(flip @ meas.gravity_direction, -DOWN, atol=1e-12)
    with pytest.raises(NumericalError) as err:
        coarse_alignment(meas, latitude=_LAT, initial=flip)
    assert str(err.value) == _REVERSED
    np.testing.assert_allclose(coarse_alignment(meas, latitude=_LAT).rotation, r, rtol=0, atol=1e-9)


def test_a_start_that_stops_with_the_earth_rate_exactly_perpendicular_to_its_reference_is_refused():
    """kills seed-32 coarse.coarse_alignment #85 (``R b_w . n_w < 0`` for ``<= 0``: a fit with the Earth rate
    exactly at 90 deg from its reference accepted).

    Not equivalent: such a fit is a stationary point of gtsam's error (|n x R b| = sin(theta) is largest at
    90 deg, so the Gauss-Newton step is zero) and Levenberg-Marquardt stops on it. At latitude 0.05 rad, with
    gravity measured down and the Earth rate measured east, the start R = I has R b_g = down (error 0) and
    R b_w . n_w = 0 exactly (east . (cos L, 0, -sin L)); its error is 1/(2 sigma_w^2) = 1250, while the
    maximum-likelihood attitude found by scipy has an error of about 3 (and the default starts find it). The
    one start's fit is not on the Earth rate's side: refused (NumericalError, the reversed-fit message), not
    returned (the mutant returns I with error 1250).
    """
    lat = 0.05
    meas = CoarseMeasurements(DOWN.copy(), np.array([0.0, _OMEGA, 0.0]), 1e-3, 2e-2)
    assert float(np.eye(3) @ meas.earth_rate @ earth_rate_direction(lat)) == 0.0
    assert _cost(meas, lat, np.eye(3)) == pytest.approx(0.5 / 2e-2**2, rel=1e-12)
    with pytest.raises(NumericalError) as err:
        coarse_alignment(meas, latitude=lat, initial=np.eye(3))
    assert str(err.value) == _REVERSED
    res = coarse_alignment(meas, latitude=lat)
    best, cost, _ = _ml_fit(meas, lat, res.rotation)
    assert cost < 10.0
    assert res.error == pytest.approx(cost, rel=1e-9)
    np.testing.assert_allclose(res.rotation, best, rtol=0, atol=1e-9)


def test_a_start_that_stops_with_gravity_exactly_perpendicular_to_down_is_refused():
    """The gravity twin of the test above (``R b_g . down < 0`` for ``<= 0`` survived the whole suite: a
    fit with gravity exactly at 90 deg from down accepted).

    Gravity measured east and the Earth rate measured on its reference n_w: the start R = I has the Earth
    rate's error 0 and R b_g . down = 0 exactly, a stationary point of gtsam's error (the same argument as
    above), where Levenberg-Marquardt stops with error 1/(2 sigma_g^2). The one start's fit is not on
    gravity's side: refused, not returned; the default starts find the maximum-likelihood attitude, which
    turns the measured gravity onto down's side.
    """
    lat = 0.05
    meas = CoarseMeasurements(np.array([0.0, 1.0, 0.0]), earth_rate_direction(lat) * _OMEGA, 1e-3, 2e-2)
    assert float(np.eye(3) @ meas.gravity_direction @ DOWN) == 0.0
    with pytest.raises(NumericalError) as err:
        coarse_alignment(meas, latitude=lat, initial=np.eye(3))
    assert str(err.value) == _REVERSED
    res = coarse_alignment(meas, latitude=lat)
    best, cost, _ = _ml_fit(meas, lat, res.rotation)
    assert cost < 10.0 and float(res.rotation @ meas.gravity_direction @ DOWN) > 0.9
    np.testing.assert_allclose(res.rotation, best, rtol=0, atol=1e-9)


def test_coarse_alignment_with_a_noise_free_earth_rate_fits_it_exactly():
    """Was the kill of seed-32 coarse.coarse_alignment #150 (the marginal-covariance refusal's message
    None); that refusal is gone. A valid model with no gyro drift source has an Earth-rate SD of 0
    (measurement_sds: the largest drift variance is 0): the Earth-rate direction is known exactly, which is
    not ill-posed. Oracle: the only uncertainty left is a turn about the Earth-rate direction (the hand-over
    covariance, geographic axes, has rank 1, along n_w); test_coarse_exact_direction.py checks the fit.
    """
    model = Model(name="no drift", mechanisation="type2")
    coarse, _ = coarse_then_fine(model, ypr_rotation(30.0, 2.0, 1.0), np.random.default_rng(0))
    n_w = earth_rate_direction(model.earth.latitude)
    w, vec = np.linalg.eigh(coarse.covariance)
    assert abs(abs(vec[:, 2] @ n_w) - 1.0) < 1e-12 and w[2] > 0 and np.all(np.abs(w[:2]) < 1e-12 * w[2])


def _grid():
    """Directions of 54 attitudes whose angle apart is k SDs from the references' (k = -4, 4): no random
    numbers, every fit has an error of about 8 (k^2 / 2)."""
    for lat_deg in (-50.0, 10.0, 59.35):
        lat = math.radians(lat_deg)
        n_w = earth_rate_direction(lat)
        axis = np.cross(DOWN, n_w) / np.linalg.norm(np.cross(DOWN, n_w))
        for ypr in ((30.0, 5.0, -3.0), (-150.0, 20.0, 35.0), (100.0, -35.0, 10.0)):
            r = ypr_rotation(*ypr)
            for g_sd, w_sd in ((1e-3, 1e-2), (1e-4, 3e-2), (3e-3, 5e-2)):
                for k in (-4, 4):
                    turned = Rotation.from_rotvec(k * math.hypot(g_sd, w_sd) * axis).as_matrix() @ n_w
                    yield lat, CoarseMeasurements(r.T @ DOWN, r.T @ turned * _OMEGA, g_sd, w_sd)


def test_coarse_fits_of_inconsistent_directions_are_the_minimum_of_the_factor_cost():
    """kills seed-32 coarse._optimize #18 (the configured Levenberg-Marquardt parameters dropped: gtsam's
    defaults stop at a relative error decrease of 1e-5 instead of 1e-12, an absolute one of 1e-5 for 1e-15).

    Directions whose angle apart differs by 4 SDs from that of down and the Earth rate (a 1-dof misfit,
    error about 8; Earth-rate SDs 0.01-0.05 rad: slow, linear convergence of Gauss-Newton) on a grid of 54
    latitudes, attitudes and SDs. Against scipy's minimum of the same cost started from gtsam's answer:
    gtsam's attitude is within 2e-5 in the cost's own metric (sqrt(v' J'J v); seen: at most 1.3e-6) and its
    cost exceeds the minimum by at most 1e-10 relative (seen: 1.4e-13); gtsam's defaults miss by up to 4e-3
    and 2e-6 (half the grid beyond each bound). ``error`` is the cost at the returned rotation.
    """
    for lat, meas in _grid():
        res = coarse_alignment(meas, latitude=lat)
        _, best, sol = _ml_fit(meas, lat, res.rotation)
        jac = sol.jac
        dist = math.sqrt(float(sol.x @ jac.T @ jac @ sol.x))
        own = _cost(meas, lat, res.rotation)
        assert dist < 2e-5, (lat, meas)
        assert own - best <= 1e-10 * best, (lat, meas)
        assert res.error == pytest.approx(own, rel=1e-9)


# ----------------------------------------------------------------------------- kalman.simulate

@pytest.mark.parametrize("steps", [0, 1, 7])
def test_a_simulated_fine_alignment_has_one_epoch_per_state_from_zero(steps):
    """kills seed-32 kalman.simulate #99 (``np.arange(steps - 1) * dt``: two epochs short).

    Documented shapes: ``steps`` measurements give steps + 1 epochs 0, dt, 2 dt ..., one per row of
    ``truth``, ``estimate`` and ``covariance``, and ``steps`` innovations.
    """
    m = three_axis_model()
    fm = filter_model(m, config_of(m))
    run = simulate(fm, steps, np.random.default_rng(3))
    assert run.truth.shape[0] == run.estimate.shape[0] == run.covariance.shape[0] == steps + 1
    assert run.innovations.shape == (steps, 2)
    np.testing.assert_array_equal(run.times_s, fm.dt * np.arange(steps + 1))


# ----------------------------------------------------------------------------- classical.loop_matrices

def _polar_speed_error(model, cfg, couplings):
    """Steady azimuth per m/s of northward velocity of the type-1 (polar-axis drive) loop, rad/(m/s).

    At rest in the loop (cdot = 0, sdot = 0, so s = e) with L' = v / r and no bias (docstring equations):
        e_x = X (c_z L' - c_y Omega_V),        e_y = c_z Omega_H + X c_x Omega_V
        0 = ws^2 c_x - X tanL (Omega_H e_y - L' e_x)
        0 = ws^2 c_y - 2 X Omega_V e_x
        0 = -Omega_H c_y - X c_x L' - S (e_y - L'),   S = S_p |sin L|
    with X = 1 (exact) or 0 (the report's couplings); solved for (c_x, c_y, c_z) at v = 1 m/s.
    """
    e = model.earth
    lat = e.latitude
    wh, wv = e.rotation_rate * math.cos(lat), e.rotation_rate * math.sin(lat)
    ws2, tl, ld = e.gravity / e.radius, math.tan(lat), 1.0 / e.radius
    s = cfg.gyrocompass_coupling * abs(math.sin(lat))
    x = 1.0 if couplings == "exact" else 0.0
    ex = np.array([0.0, -x * wv, x * ld])       # coefficients of (c_x, c_y, c_z)
    ey = np.array([x * wv, 0.0, wh])
    a = np.array([np.array([ws2, 0.0, 0.0]) - x * tl * (wh * ey - ld * ex),
                  np.array([0.0, ws2, 0.0]) - 2 * x * wv * ex,
                  np.array([-x * ld, -wh, 0.0]) - s * ey])
    rhs = np.array([0.0, 0.0, -s * ld])
    return float(np.linalg.solve(a, rhs)[2])


@pytest.mark.parametrize("couplings", ["report", "exact"])
def test_type1_gyrocompass_speed_error_is_v_over_r_omega_cos_l(couplings):
    """kills seed-32 classical.loop_matrices #246 (``Q[4, ld_] = +sp`` for ``-sp``: the latitude rate's
    input to the polar-axis drive with the wrong sign).

    ld_ is the latitude-rate input L' (LOOP_INPUTS[5], not a lag state), present in every loop and driven
    only by classical_loop's probe of a constant northward velocity; row 4's ``-sp`` is the type-1 (polar
    drive) branch only. Its steady azimuth per m/s against the equations written here: with the report's
    couplings exactly c_z = L'/Omega_H = 1/(r Omega cos L); with every coupling, the 3x3 steady state solved
    here (0.3 % from it). The mutant gives -1/(r Omega cos L): the sign of the speed error reversed.
    """
    m = resolve("type1-paper")
    cfg = config_of(m)
    res = classical_loop(m, cfg, times=[0.0, 10.0], couplings=couplings)
    assert res.drive == "polar" and res.stable
    want = _polar_speed_error(m, cfg, couplings)
    e = m.earth
    assert want == pytest.approx(1.0 / (e.radius * e.rotation_rate * math.cos(e.latitude)),
                                 rel=1e-12 if couplings == "report" else 1e-2)
    assert res.azimuth_per_north_velocity == pytest.approx(want, rel=1e-9, abs=0)
