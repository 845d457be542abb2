"""Coarse alignment with a direction known exactly (SD 0: a model with no gyro drift source) or with SDs so
far apart that gtsam's Marginals gives up on the ill-conditioned information.

Oracles, each independent of the code under test:

* the information of the two direction factors, written here,
  F = (I - u u^T)/s1^2 + (I - v v^T)/s2^2, inverted by numpy;
* its inverse in closed form, written here from the e1, e2, e3 frame of u, v (not the module's function),
  and gtsam's own Marginals on noise-free directions, where gtsam's Jacobian is exactly F's;
* the definition of the fit with an exact direction: it maps that direction onto its reference exactly,
  and the other direction into the plane of the two references, on its side; and it is the limit of
  gtsam's fits (both SDs > 0) as the exact direction's SD goes to 0;
* gtsam's direction error, |n x R b| (the tangent projection of R b onto n), for the ``error`` field;
* the CLI's exit code and its JSON document on a model file without gyro sources.
"""

from __future__ import annotations

import json
import math
import pathlib
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from errbudget.alignment.coarse import (DOWN, CoarseMeasurements, coarse_alignment, direction_covariance,
                                        earth_rate_direction)
from errbudget.errors import NumericalError
from alignment_fixtures import ypr_rotation
from clihelpers import run

ROOT = pathlib.Path(__file__).resolve().parents[1]
LAT = math.radians(59.35)
OMEGA = 7.292115e-5
EPS = np.finfo(float).eps


def _unit(x):
    x = np.asarray(x, dtype=float)
    return x / np.linalg.norm(x)


def _closed_form(u, v, s1, s2):
    """P of the two directions, written here: c = u.v, s = |u x v|, e1 = u, e2 = (v - c u)/s, e3 = u x v / s."""
    u, v = _unit(u), _unit(v)
    c = u @ v
    s = np.linalg.norm(np.cross(u, v))
    e1, e2, e3 = u, (v - c * u) / s, np.cross(u, v) / s
    last = s1**2 * s2**2 / (s1**2 + s2**2) if s1 or s2 else 0.0
    return ((s2**2 + c**2 * s1**2) / s**2 * np.outer(e1, e1) + s1**2 * c / s * (np.outer(e1, e2) + np.outer(e2, e1))
            + s1**2 * np.outer(e2, e2) + last * np.outer(e3, e3))


def _noisy(rng, r, lat, angle=1e-5):
    """The true directions of attitude ``r`` (instrumented axes), each turned by a random ``angle``-sized rotation."""
    turn = [Rotation.from_rotvec(angle * rng.standard_normal(3)).as_matrix() for _ in range(2)]
    return turn[0] @ r.T @ DOWN, turn[1] @ r.T @ earth_rate_direction(lat) * OMEGA


def _rel(a, b):
    return np.linalg.norm(a - b) / np.linalg.norm(b)


vectors = st.lists(st.floats(-1, 1), min_size=3, max_size=3)


@settings(max_examples=200, deadline=None)
@given(vectors, vectors, st.floats(-6, 6), st.floats(-8, -1))
def test_the_closed_form_is_the_inverse_of_the_information(u, v, log_ratio, log_s1):
    u, v = np.array(u), np.array(v)
    if min(np.linalg.norm(u), np.linalg.norm(v)) < 1e-3 or np.linalg.norm(np.cross(_unit(u), _unit(v))) < 0.05:
        return
    s1 = 10.0**log_s1
    s2 = s1 * 10.0**log_ratio
    uu, vv = _unit(u), _unit(v)
    info = (np.eye(3) - np.outer(uu, uu)) / s1**2 + (np.eye(3) - np.outer(vv, vv)) / s2**2
    inv = np.linalg.inv(info)
    # numpy's inverse is only as good as F's condition number allows (up to 1e12 here)
    assert _rel(direction_covariance(u, v, s1, s2), inv) <= 1e3 * EPS * np.linalg.cond(info) + 1e-13


@settings(max_examples=60, deadline=None)
@given(st.floats(-180, 180), st.floats(-85, 85), st.floats(-180, 180), st.floats(-80, 80), st.floats(-2, 2))
def test_gtsams_marginal_of_noise_free_directions_is_the_closed_form(yaw, pitch, roll, lat_deg, log_ratio):
    lat = math.radians(lat_deg)
    r = ypr_rotation(yaw, pitch, roll)
    g_sd = 1e-4
    w_sd = g_sd * 10.0**log_ratio
    b_g, b_w = r.T @ DOWN, r.T @ earth_rate_direction(lat) * OMEGA
    res = coarse_alignment(CoarseMeasurements(b_g, b_w, g_sd, w_sd), latitude=lat)
    assert _rel(res.tangent_covariance, _closed_form(b_g, b_w, g_sd, w_sd)) < 1e-9


@pytest.mark.parametrize("log_ratio", [-6.0, -5.0, -4.5, 4.5, 5.0, 6.0])
def test_ill_conditioned_information_gives_the_closed_form_and_the_truth(log_ratio):
    """SDs 10^4.5 apart or more: gtsam's Marginals raises (22 to 30 of 30 random attitudes at 10^±4, all at
    10^±5); the answer is still the truth and the covariance the closed form."""
    rng = np.random.default_rng(11)
    for _ in range(5):
        lat = math.radians(rng.uniform(-80, 80))
        r = ypr_rotation(*rng.uniform(-180, 180, 3) * (1, 0.45, 1))
        g_sd, w_sd = (1e-4, 1e-4 * 10**log_ratio) if log_ratio < 0 else (1e-4 * 10**-log_ratio, 1e-4)
        b_g, b_w = r.T @ DOWN, r.T @ earth_rate_direction(lat) * OMEGA
        res = coarse_alignment(CoarseMeasurements(b_g, b_w, g_sd, w_sd), latitude=lat)
        np.testing.assert_allclose(res.rotation, r, rtol=0, atol=1e-9)
        assert _rel(res.tangent_covariance, _closed_form(b_g, b_w, g_sd, w_sd)) < 1e-12


@pytest.mark.parametrize("log_ratio", [-5.0, -4.0, 4.0, 5.0])
def test_ill_conditioned_noisy_directions_fit_the_maximum_likelihood(log_ratio):
    """Noisy directions with SDs 10^4 apart or more: Levenberg-Marquardt's linear solves fail too, and a fit
    once stopped where it started (an error of 1.3e7 at 10^-4). Oracle: the fit's error is at most that of the
    attitude which fits the precise direction exactly (a feasible point, the limit of the fits), and the
    attitude is that one to within the ratio squared times the misfit angle."""
    rng = np.random.default_rng(3)
    for ypr in ((30.0, 2.0, 1.0), (-150.0, 40.0, 70.0), (100.0, -35.0, 10.0)):
        r = ypr_rotation(*ypr)
        b_g, b_w = _noisy(rng, r, LAT, angle=1e-4)
        g_sd, w_sd = (1e-4, 1e-4 * 10**log_ratio) if log_ratio < 0 else (1e-4 * 10**-log_ratio, 1e-4)
        res = coarse_alignment(CoarseMeasurements(b_g, b_w, g_sd, w_sd), latitude=LAT)
        exact = coarse_alignment(CoarseMeasurements(b_g, b_w, g_sd * (log_ratio < 0), w_sd * (log_ratio > 0)),
                                 latitude=LAT)
        assert res.error <= exact.error * (1 + 1e-9)
        assert np.abs(res.rotation - exact.rotation).max() < 10.0**(-2 * abs(log_ratio)) * 1e-3 + 1e-12
        assert _rel(res.tangent_covariance, _closed_form(b_g, b_w, g_sd, w_sd)) < 1e-9


@pytest.mark.parametrize("ypr", [(30.0, 2.0, 1.0), (-150.0, 40.0, 70.0), (100.0, -35.0, 10.0), (165.0, 60.0, -45.0)])
def test_an_exact_earth_rate_is_fitted_exactly_and_is_the_limit_of_gtsams_fits(ypr):
    rng = np.random.default_rng(sum(map(abs, ypr)).__int__())
    r = ypr_rotation(*ypr)
    n_w = earth_rate_direction(LAT)
    b_g, b_w = _noisy(rng, r, LAT)
    g_sd = 1e-5
    res = coarse_alignment(CoarseMeasurements(b_g, b_w, g_sd, 0.0), latitude=LAT)
    rot = res.rotation
    np.testing.assert_allclose(rot @ rot.T, np.eye(3), rtol=0, atol=1e-14)
    np.testing.assert_allclose(rot @ _unit(b_w), n_w, rtol=0, atol=1e-14)
    # gravity in the plane of DOWN and n_w, on DOWN's side
    assert abs(rot @ _unit(b_g) @ _unit(np.cross(DOWN, n_w))) < 1e-14 and rot @ b_g @ DOWN > 0.99
    # the error: gravity's factor alone, 1/2 |n x R b|^2 / s^2
    assert res.error == pytest.approx(0.5 * np.linalg.norm(np.cross(DOWN, rot @ _unit(b_g)))**2 / g_sd**2, rel=1e-9)
    # the limit of gtsam's fits: both the attitude and the covariance converge like the SD ratio squared
    # (seen: a factor 100 per decade exactly, the attitude 1e-9 off at 1e-2, the covariance 1.03 ratio^2)
    fits = {q: coarse_alignment(CoarseMeasurements(b_g, b_w, g_sd, q * g_sd), latitude=LAT) for q in (1e-2, 1e-3)}
    d_rot = {q: np.abs(f.rotation - rot).max() for q, f in fits.items()}
    d_cov = {q: _rel(f.tangent_covariance, res.tangent_covariance) for q, f in fits.items()}
    assert d_rot[1e-2] < 1e-8 and d_rot[1e-3] < 1.5e-2 * d_rot[1e-2]
    assert d_cov[1e-2] < 2e-4 and d_cov[1e-3] < 1.5e-2 * d_cov[1e-2]
    # the covariance: only a turn about the Earth-rate direction is left, SD s_g / |u x v|
    np.testing.assert_allclose(res.tangent_covariance,
                               g_sd**2 / np.linalg.norm(np.cross(_unit(b_g), _unit(b_w)))**2
                               * np.outer(_unit(b_w), _unit(b_w)), rtol=0, atol=1e-12 * g_sd**2)


def test_an_exact_gravity_is_fitted_exactly():
    rng = np.random.default_rng(4)
    r = ypr_rotation(-70.0, 25.0, -15.0)
    n_w = earth_rate_direction(LAT)
    b_g, b_w = _noisy(rng, r, LAT)
    w_sd = 3e-4
    res = coarse_alignment(CoarseMeasurements(b_g, b_w, 0.0, w_sd), latitude=LAT)
    np.testing.assert_allclose(res.rotation @ _unit(b_g), DOWN, rtol=0, atol=1e-14)
    assert abs(res.rotation @ _unit(b_w) @ _unit(np.cross(DOWN, n_w))) < 1e-14
    assert res.error == pytest.approx(0.5 * np.linalg.norm(np.cross(n_w, res.rotation @ _unit(b_w)))**2 / w_sd**2,
                                      rel=1e-9)
    limit = coarse_alignment(CoarseMeasurements(b_g, b_w, 1e-3 * w_sd, w_sd), latitude=LAT)
    assert np.abs(limit.rotation - res.rotation).max() < 1e-10
    assert _rel(limit.tangent_covariance, res.tangent_covariance) < 1e-5


def test_both_exact_give_the_truth_with_no_covariance_and_contradictory_ones_are_refused():
    r = ypr_rotation(40.0, -10.0, 5.0)
    n_w = earth_rate_direction(LAT)
    res = coarse_alignment(CoarseMeasurements(r.T @ DOWN, r.T @ n_w, 0.0, 0.0), latitude=LAT)
    np.testing.assert_allclose(res.rotation, r, rtol=0, atol=1e-14)
    assert res.error == 0.0 and np.all(res.covariance == 0.0)
    turned = Rotation.from_rotvec(1e-6 * _unit(np.cross(DOWN, n_w))).as_matrix() @ n_w
    with pytest.raises(NumericalError, match="both directions are exact"):
        coarse_alignment(CoarseMeasurements(r.T @ DOWN, r.T @ turned, 0.0, 0.0), latitude=LAT)


@pytest.mark.parametrize("meas", [
    CoarseMeasurements(np.array([0.0, 0.0, np.nan]), np.array([1.0, 0.0, -1.0]), 1e-4, 0.0),
    CoarseMeasurements(DOWN, np.array([1.0, 0.0, -1.0]), 1e-4, math.inf),
    CoarseMeasurements(DOWN, np.zeros(3), 1e-4, 0.0),
])
def test_non_finite_or_empty_directions_are_refused_in_one_line(meas):
    with pytest.raises(NumericalError) as err:
        coarse_alignment(meas, latitude=LAT)
    assert "\n" not in str(err.value) and len(str(err.value)) < 80


@pytest.mark.parametrize("method", ["coarse", "all"])
def test_align_of_a_model_without_gyro_sources_exits_0(method, tmp_path):
    text = (ROOT / "models" / "type2-3axis.toml").read_text()
    head, *sources = re.split(r"(?m)^(?=\[\[sources\]\])", text)
    kept = [s for s in sources if 'acts_on = "float_torque"' not in s]
    assert len(kept) == 2 and all('acts_on = "pendulum_torque"' in s for s in kept)
    model = tmp_path / "pendulum_only.toml"
    model.write_text(head + "".join(kept))
    p = run("align", str(model), "--method", method, "--duration", "2min", "--format", "json")
    assert p.returncode == 0, p.stderr
    sd = json.loads(p.stdout)["coarse"]["std_rad"]
    assert all(math.isfinite(x) for x in sd.values())
    # the Earth rate exact at a level frame: no east tilt, and azimuth = gravity SD * tan L
    assert sd["tilt_y"] == pytest.approx(0.0, abs=1e-20) and sd["azimuth"] == pytest.approx(sd["tilt_x"] * math.tan(LAT))
