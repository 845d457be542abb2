"""Kalman fine alignment: Riccati vs an independent recursion, NEES/NIS, bias limits, speed-up."""

from __future__ import annotations

import math
import pathlib
import sys

import numpy as np
import pytest
from scipy.linalg import expm

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from alignment_fixtures import DEG_H, three_axis_model  # noqa: E402

from errbudget.alignment import run_alignment
from errbudget.alignment.kalman import covariance_history, filter_model, kalman_alignment, simulate

WH = 7.292115e-5 * math.cos(math.radians(59.35))


def joseph_riccati(phi, q, h, r, p0, steps):
    """Independent numpy recursion: P- = Phi P Phi' + Q;  K = P- H' (H P- H' + R)^-1;
    P = (I - K H) P- (I - K H)' + K R K'."""
    p = p0.copy()
    out = [p]
    eye = np.eye(p.shape[0])
    for _ in range(steps):
        pm = phi @ p @ phi.T + q
        s = h @ pm @ h.T + r
        k = np.linalg.solve(s.T, (pm @ h.T).T).T
        ikh = eye - k @ h
        p = ikh @ pm @ ikh.T + k @ r @ k.T
        p = 0.5 * (p + p.T)
        out.append(p)
    return np.array(out)


def test_filterpy_covariance_matches_independent_joseph_recursion():
    fm = filter_model(three_axis_model())
    hist = covariance_history(fm, 400)
    ref = joseph_riccati(fm.phi, fm.qd, fm.h, fm.r, fm.p0, 400)
    for k in (1, 10, 100, 400):
        d = np.sqrt(np.diag(ref[k]))
        np.testing.assert_allclose(hist[k] / np.outer(d, d), ref[k] / np.outer(d, d), atol=1e-8)


def test_riccati_with_independently_discretised_model():
    # Van Loan in one exponential (accurate here: |A| dt ~ 7e-5): expm([[-A, W], [0, A']] dt) = [[., F12], [0, F22]],
    # Phi = F22', Qd = F22' F12; then the Joseph recursion above, against filterpy on errbudget.stochastic.discretize.
    fm = filter_model(three_axis_model())
    n = fm.a.shape[0]
    vl = np.zeros((2 * n, 2 * n))
    vl[:n, :n] = -fm.a * fm.dt
    vl[:n, n:] = fm.w * fm.dt
    vl[n:, n:] = fm.a.T * fm.dt
    f = expm(vl)
    phi = f[n:, n:].T
    qd = phi @ f[:n, n:]
    ref = joseph_riccati(phi, 0.5 * (qd + qd.T), fm.h, fm.r, fm.p0, 300)
    hist = covariance_history(fm, 300)
    d = np.sqrt(np.diag(ref[-1]))
    np.testing.assert_allclose(hist[-1] / np.outer(d, d), ref[-1] / np.outer(d, d), atol=1e-7)


def test_transition_matrix_is_the_matrix_exponential():
    # Phi = e^{A dt}; for the noise-free part the constant-coefficient A is small, so expm is exact here
    fm = filter_model(three_axis_model())
    np.testing.assert_allclose(fm.phi, expm(fm.a * fm.dt), rtol=1e-12, atol=1e-15)
    # Earth-rate coupling (5.41 with W = omega - eps): cdot_y = W_V c_x + W_H c_z + eps_y
    assert fm.a[1, 2] == pytest.approx(WH)


def test_covariance_independent_of_how_the_step_is_split():
    m = three_axis_model(duration=120.0)
    from dataclasses import replace

    cfg = m.extra["alignment"]
    coarse = kalman_alignment(m, replace(cfg, measurement_interval=2.0, pickoff_noise_sd=cfg.pickoff_noise_sd))
    # same information per unit time: halve the rate, divide the sample variance by 2
    fine = kalman_alignment(m, replace(cfg, measurement_interval=1.0, pickoff_noise_sd=cfg.pickoff_noise_sd * math.sqrt(2)))
    np.testing.assert_allclose(coarse.std_rad[-1], fine.std_rad[-1], rtol=2e-2)


def test_final_accuracy_reaches_the_classical_bias_limits():
    m = three_axis_model(duration=900.0)
    res = kalman_alignment(m)
    tilt_lim, _, az_lim = res.limit_sd_rad
    # tilt limited by the pendulum torque: M/(m g h) = 50 dyn cm / (0.2 kg m * 9.8 m/s^2)
    assert tilt_lim == pytest.approx(50e-7 / (0.2 * 9.8), rel=1e-12, abs=0)
    # azimuth by the east gyro drift: eps_E/(Omega cos L) (and the x tilt bias through tan L)
    assert az_lim == pytest.approx(math.hypot(0.01 * DEG_H / WH, tilt_lim * math.tan(math.radians(59.35))), rel=1e-12, abs=0)
    assert res.std_rad[-1, 0] == pytest.approx(tilt_lim, rel=0.12, abs=0)
    assert res.std_rad[-1, 2] == pytest.approx(az_lim, rel=0.03, abs=0)      # 2 % above after 15 min
    assert np.all(res.std_rad[-1] >= np.array(res.limit_sd_rad) * 0.999)


def test_kalman_is_much_faster_than_the_classical_loop():
    res = run_alignment(three_axis_model(duration=900.0), method="kalman")
    assert res.kalman_time_to_classical_limit_s < 300.0
    assert res.classical.settling_time_s > 2 * 3600.0
    assert res.speedup > 20.0


def _runs(seed, n_runs, steps):
    fm = filter_model(three_axis_model(duration=float(steps)))
    return fm, [simulate(fm, steps, np.random.default_rng(s)) for s in np.random.SeedSequence(seed).spawn(n_runs)]


def test_nees_and_nis_inside_their_chi_square_bands():
    """NEES and NIS over N simulated runs, each check at a level that any seed passes with probability
    0.999 or more (the seed is not chosen; docs/alignment.md):

    * at an epoch, N * mean NEES ~ chi2(N n): ten epochs spread over the run before its end, each inside
      its 99.99 % band (99.9 % for all ten together). Not "95 % of epochs inside the 95 % band": the estimation
      errors of one run are correlated over the whole run (constant biases), so that fraction is a coin
      toss per seed (0.62 to 1.0 over 25 seeds of 20 runs);
    * the innovations of a consistent filter are white: N * mean NIS ~ chi2(2 N), independently at every
      epoch, so the epochs inside the 95 % band are Binomial(steps, 0.95), checked against its 0.1 % quantile;
    * the grand-mean NIS over all runs and epochs against the 99.9 % band of chi2(2 N steps), and the
      final-epoch NEES against its 99.9 % band.
    """
    from scipy.stats import binom, chi2   # here, not at the top: collecting the suite need not import scipy.stats

    n_runs, steps = 20, 300
    fm, runs = _runs(4, n_runs, steps)
    n = len(fm.states)
    nees = np.mean([r.nees()[1:] for r in runs], axis=0)
    nis = np.mean([r.nis() for r in runs], axis=0)
    epochs = np.arange(1, 11) * (steps // 11) - 1      # (the last epoch has its own, narrower check below)
    lo, hi = chi2.ppf([5e-5, 1 - 5e-5], n_runs * n) / n_runs
    assert np.all((nees[epochs] > lo) & (nees[epochs] < hi)), nees[epochs] / n
    lo2, hi2 = chi2.ppf([0.025, 0.975], 2 * n_runs) / n_runs
    assert np.sum((nis > lo2) & (nis < hi2)) >= binom.ppf(0.001, steps, 0.95)
    lo3, hi3 = chi2.ppf([0.0005, 0.9995], 2 * n_runs * steps) / (n_runs * steps)
    assert lo3 < nis.mean() < hi3
    lo4, hi4 = chi2.ppf([0.0005, 0.9995], n_runs * n) / n_runs
    assert lo4 < nees[-1] < hi4


def test_simulated_run_estimates_track_truth():
    fm, runs = _runs(11, 1, 600)
    run = runs[0]
    err = run.truth[-1, :3] - run.estimate[-1, :3]
    sd = np.sqrt(np.diag(run.covariance[-1])[:3])
    assert np.all(np.abs(err) < 4 * sd)
    assert np.abs(run.truth[0, 2]) > 10 * sd[2] or sd[2] < np.sqrt(fm.p0[2, 2]) / 10


def test_alignment_leaves_the_system_at_the_pendulum_equilibrium():
    # Regression of the residual misalignment on the true biases, Cov(e, b)/Var(b) (= P_eb / P0_bb):
    # tilt error ~ +b (the pendulum's own equilibrium, eq. 1.18) and azimuth error ~ -eps_y/(Omega cos L),
    # i.e. the classical loop's steady state: no transient when navigation starts.
    from errbudget.alignment import initial_state_covariance

    m = three_axis_model(duration=900.0, white=False)
    fm = filter_model(m)
    p = covariance_history(fm, 900)[-1]
    idx = {s: i for i, s in enumerate(fm.states)}
    bx, ey = idx["x pendulum torque"], idx["y gyro drift"]
    assert p[0, bx] / fm.p0[bx, bx] == pytest.approx(1.0, rel=0.25, abs=0)
    assert p[2, ey] / fm.p0[ey, ey] == pytest.approx(-1.0 / WH, rel=0.05, abs=0)
    names, channels, q = initial_state_covariance(m)
    assert names == fm.states and channels[bx] == "tilt_bias_x"
    np.testing.assert_allclose(q[3:, 3:], fm.p0[3:, 3:], rtol=0, atol=0)          # biases at their prior
    np.testing.assert_allclose(q[:3, 3:], -p[:3, 3:], rtol=0, atol=0)             # threeaxis sign convention
    assert np.linalg.eigvalsh(q)[0] > -1e-12 * np.max(np.diag(q))


@pytest.mark.parametrize("mechanisation, latitude_deg, axis, force_axis",
                         [("type2-3axis", -35.0, "y", "z"), ("type2-3axis", 50.0, "x", "x"),
                          ("type1-3axis", 59.35, "y", "z")])
def test_g_sensitive_drift_is_the_constant_drift_at_the_specific_force_at_rest(mechanisation, latitude_deg, axis,
                                                                                 force_axis):
    """At rest a g-sensitive drift k f_j is a constant drift of its gyro: the alignment equals the one with a
    float_torque random constant of k |f_j| on that gyro, f the specific force at rest computed here: the
    centripetal acceleration Omega^2 r (sin L cos L, 0, cos^2 L) minus gravitation (0, 0, g), NED, resolved in
    the polar frame for type 1 (x_P = (-sin L, 0, -cos L), y_P east, z_P = (cos L, 0, -sin L))."""
    from dataclasses import replace

    from errbudget.model.parameters import Source
    from modelhelpers import make

    k = 0.05 * DEG_H / 9.80665          # 0.05 deg/h/g0, rad/s per m/s^2
    bias_axis = "z" if mechanisation == "type1-3axis" else "x"    # (type 1: the polar gyro)
    base = make(mechanisation, [{"name": "bias", "acts_on": "float_torque", "axis": bias_axis,
                                 "kind": "random_constant", "value": "0.01 deg/h"}],
                earth={"latitude": f"{latitude_deg} deg"})
    lat = math.radians(latitude_deg)
    w2r = base.earth.rotation_rate**2 * base.earth.radius
    f = np.array([w2r * math.sin(lat) * math.cos(lat), 0.0, w2r * math.cos(lat) ** 2 - base.earth.gravity])
    if mechanisation == "type1-3axis":
        frame = np.array([[-math.sin(lat), 0, -math.cos(lat)], [0, 1, 0], [math.cos(lat), 0, -math.sin(lat)]])
        f = frame @ f
    drift = k * abs(f["xyz".index(force_axis)])
    (bias,) = base.sources
    g_model = replace(base, sources=(bias, Source("g drift", "gyro_g_drift", "random_constant", k, axis=axis,
                                                  force_axis=force_axis)))
    channel = "float_torque_inertial" if mechanisation == "type1-3axis" and axis != "z" else "float_torque"
    oracle = replace(base, sources=(bias, Source("g drift", channel, "random_constant", drift, axis=axis)))
    a, b = kalman_alignment(g_model), kalman_alignment(oracle)
    assert drift > 0 and a.std_rad.shape == b.std_rad.shape
    np.testing.assert_allclose(a.std_rad, b.std_rad, rtol=1e-9, atol=0)
