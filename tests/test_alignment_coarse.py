"""gtsam coarse alignment: any azimuth, marginal covariance, agreement with the linear filterpy answer."""

from __future__ import annotations

import math
import pathlib
import sys

import gtsam
import numpy as np
import pytest

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from alignment_fixtures import three_axis_model  # noqa: E402

from errbudget.alignment.coarse import (CoarseMeasurements, coarse_alignment, coarse_then_fine, earth_rate_direction,
                                        linear_coarse, measurement_sds, simulate_measurements)
from errbudget.errors import NumericalError

MODEL = three_axis_model()
LAT = MODEL.earth.latitude


@pytest.mark.parametrize("yaw_deg", [180.0, -179.0, 90.0, 135.0, -45.0, 0.0])
def test_converges_from_any_azimuth_including_180(yaw_deg):
    rng = np.random.default_rng(int(yaw_deg * 10) % 2**31)
    truth = gtsam.Rot3.Ypr(math.radians(yaw_deg), 0.03, -0.02)
    meas = simulate_measurements(MODEL, truth.matrix(), rng)
    res = coarse_alignment(meas, latitude=LAT)
    resid = gtsam.Rot3.Logmap(truth.between(gtsam.Rot3(res.rotation)))
    sd = np.sqrt(np.diag(res.tangent_covariance))
    assert np.all(np.abs(resid) < 5 * sd)
    assert abs(math.remainder(res.yaw_rad - math.radians(yaw_deg), 2 * math.pi)) < 5 * sd[2] + 1e-6


def test_single_start_from_identity_with_truth_at_180_is_handled_by_multistart():
    truth = gtsam.Rot3.Rz(math.pi)
    g_sd, w_sd = measurement_sds(MODEL)
    meas = CoarseMeasurements(truth.matrix().T @ np.array([0, 0, 1.0]),
                              truth.matrix().T @ earth_rate_direction(LAT) * 7.292115e-5, g_sd, w_sd)
    res = coarse_alignment(meas, latitude=LAT)
    assert abs(abs(res.yaw_rad) - math.pi) < 1e-9
    assert res.error < 1e-12


def test_small_angles_gtsam_and_filterpy_agree():
    rng = np.random.default_rng(7)
    truth = gtsam.Rot3.Expmap(np.array([1e-3, -2e-3, 1.5e-3]))
    meas = simulate_measurements(MODEL, truth.matrix(), rng)
    res = coarse_alignment(meas, latitude=LAT)
    x, p = linear_coarse(meas, latitude=LAT)
    sd = np.sqrt(np.diag(p))
    np.testing.assert_allclose(res.misalignment_rad, x, atol=1e-2 * sd.min() + 5e-6)
    np.testing.assert_allclose(res.covariance / np.outer(sd, sd), p / np.outer(sd, sd), atol=1e-2)
    # and the truth is within the predicted SDs: c = -Log(R)
    assert np.all(np.abs(-gtsam.Rot3.Logmap(truth) - x) < 5 * sd)


def test_azimuth_sd_is_the_earth_rate_limit():
    # azimuth SD = sigma_omega / (Omega cos L) for a level frame
    g_sd, w_sd = measurement_sds(MODEL)
    meas = CoarseMeasurements(np.array([0, 0, 1.0]), earth_rate_direction(LAT) * 7.292115e-5, g_sd, w_sd)
    res = coarse_alignment(meas, latitude=LAT)
    assert math.sqrt(res.covariance[2, 2]) == pytest.approx(math.hypot(w_sd / math.cos(LAT), g_sd * math.tan(LAT)),
                                                           rel=1e-3)
    assert math.sqrt(res.covariance[0, 0]) == pytest.approx(g_sd, rel=1e-3, abs=0)


def test_hand_over_to_the_fine_filter_from_180():
    coarse, fine = coarse_then_fine(MODEL, gtsam.Rot3.Rz(math.pi).matrix(), np.random.default_rng(3))
    assert abs(abs(coarse.yaw_rad) - math.pi) < 0.01
    assert fine.std_rad[0, 2] == pytest.approx(math.sqrt(coarse.covariance[2, 2]))
    assert fine.std_rad[-1, 2] <= fine.std_rad[0, 2]


def test_at_the_pole_azimuth_is_unobservable():
    meas = CoarseMeasurements(np.array([0, 0, 1.0]), np.array([0, 0, -7.29e-5]), 1e-5, 1e-3)
    with pytest.raises(NumericalError, match="not observable"):
        coarse_alignment(meas, latitude=math.pi / 2)


def test_gtsam_marginal_covariance_is_consistent_at_180_degrees():
    # NEES of the coarse attitude over seeded runs: mean of chi2(3) -> 3; 99.9 % band of chi2(3 N)/N.
    # The pair of directions carries only 4 independent numbers, but the 3-D covariance is full rank.
    from scipy.stats import chi2

    truth = gtsam.Rot3.Ypr(math.pi, 0.01, 0.02)
    n_runs = 150
    rng = np.random.default_rng(np.random.SeedSequence(2024))
    nees = []
    for _ in range(n_runs):
        res = coarse_alignment(simulate_measurements(MODEL, truth.matrix(), rng), latitude=LAT)
        d = gtsam.Rot3.Logmap(gtsam.Rot3(res.rotation).between(truth))     # R_true = R_hat Exp(d)
        nees.append(d @ np.linalg.solve(res.tangent_covariance, d))
    lo, hi = chi2.ppf([0.0005, 0.9995], 3 * n_runs) / n_runs
    assert lo < np.mean(nees) < hi
