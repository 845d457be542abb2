"""Tests written for the surviving mutants of alignment/ of the seed-31 blind sample.

Oracles, each independent of the code under test:

* the fine filter's Riccati recursion written here: the Earth-rate matrix from the kalman module
  docstring (report 5.41 with W = omega - eps), one bias column per drift (its gyro axis) and a -1 in the
  pick-off row per tilt bias, Phi and Q_d by Van Loan's method with scipy's ``expm``, the short-form update
  P = (I - K H) P^- and P(0) = diag(initial tilt SD^2, tilt SD^2, azimuth SD^2, bias SD^2 ...);
  ``initial_state_covariance``'s documented hand-over (the filter's misalignment block and cross terms,
  the cross terms negated, the biases' prior block) taken from that recursion;
* the coarse window averages' SDs in closed form (module docstring of alignment/coarse.py):
  sigma_g^2 = sigma_pick^2 / N + sigma_b^2 and sigma_w = sqrt(sigma_eps^2 + N_ARW^2 / T) / Omega;
* noise-free directions have an exact maximum-likelihood fit: the factor-graph error 0 at the true
  attitude (any azimuth, 180 deg included);
* ``propagate_sd``'s contract that steps are rounded to 1 ns: a grid off by a fraction of a nanosecond
  gives bit for bit the SDs of the exact grid (and both the SD of an Ornstein-Uhlenbeck state in closed
  form, p0 e^{-2 lam t} + q/(2 lam) (1 - e^{-2 lam t}));
* the documented contracts: the channel each classical response row names (``drift_y`` ...), the shape
  of a covariance history (index 0 is p0, ``steps + 1`` entries) and the refusal of a covariance that is not
  PSD, and the exact refusal (type, field) of a second ``initial misalignment`` source.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from errbudget.alignment import budget_initial_condition
from errbudget.alignment.classical import augmented_system, classical_loop, propagate_sd
from errbudget.alignment.coarse import DOWN, coarse_alignment, earth_rate_direction, CoarseMeasurements
from errbudget.alignment.coarse import simulate_measurements
from errbudget.alignment.kalman import covariance_history, filter_model
from errbudget.engine.budget import run_budget
from errbudget.errors import ModelError, NumericalError
from errbudget.model.alignment import config_of
from errbudget.model.modelfile import resolve
from errbudget.model.parameters import Source
from alignment_fixtures import DEG_H, DEG_RT_H, DYN_CM, riccati_history, three_axis_model, ypr_rotation


# ----------------------------------------------------------------------------- the oracle recursion

def _fine_filter_oracle(model, cfg, steps, *, drifts, tilts, white_psd=0.0):
    """The fine-alignment covariances P_0 … P_steps, written from the kalman module docstring.

    ``drifts``: (axis, SD rad/s) per drift bias, ``tilts``: (axis, SD rad) per tilt bias, in the order
    the model lists them (drifts first here, as the models below list them); ``white_psd``: the
    (isotropic) white drift PSD, rad^2/s. Gyro axes are geographic (type 2).
    """
    e = model.earth
    wh, wv = e.rotation_rate * math.cos(e.latitude), e.rotation_rate * math.sin(e.latitude)
    nb = len(drifts) + len(tilts)
    n = 3 + nb
    a = np.zeros((n, n))
    # cdot_x = -Omega_V c_y + eps_x;  cdot_y = Omega_V c_x + Omega_H c_z + eps_y;  cdot_z = -Omega_H c_y + eps_z
    a[0, 1], a[1, 0], a[1, 2], a[2, 1] = -wv, wv, wh, -wh
    h = np.zeros((2, n))
    h[0, 0] = h[1, 1] = 1.0                       # z = c - b + v
    sd = []
    for j, (ax, s) in enumerate(drifts):
        a["xyz".index(ax), 3 + j] = 1.0
        sd.append(s)
    for j, (ax, s) in enumerate(tilts):
        h["xy".index(ax), 3 + len(drifts) + j] = -1.0
        sd.append(s)
    q = np.zeros((n, n))
    q[:3, :3] = white_psd * np.eye(3)
    r = cfg.pickoff_noise_sd**2 * np.eye(2)
    p = np.diag([cfg.initial_tilt_sd**2, cfg.initial_tilt_sd**2, cfg.initial_azimuth_sd**2] + [s**2 for s in sd])
    return riccati_history(a, q, h, r, p, cfg.measurement_interval, steps)[2]


# ----------------------------------------------------------------------------- alignment/kalman.py

def test_the_fine_filters_riccati_history_is_the_textbook_recursion_from_the_initial_sds():
    """kills seed-31 kalman.filter_model #77 (the initial tilt_x variance sigma^3 for sigma^2).

    The first 30 covariances of the fine filter against the recursion written here from P(0) =
    diag(tilt SD^2, tilt SD^2, azimuth SD^2, bias SD^2 ...): the 1-deg default initial tilt gives 3e-4 rad^2,
    its cube 5e-6 (and a tilt_x SD at 30 s of the pick-off noise either way, but the history's head moves).
    """
    m = three_axis_model()
    cfg = config_of(m)
    mgh = m.pendulum.unbalance * m.earth.gravity
    want = _fine_filter_oracle(m, cfg, 30, drifts=[(ax, 0.01 * DEG_H) for ax in "xyz"],
                               tilts=[(ax, 50 * DYN_CM / mgh) for ax in "xy"], white_psd=(0.001 * DEG_RT_H) ** 2)
    fm = filter_model(m, cfg)
    got = covariance_history(fm, 30)
    assert got.shape == want.shape
    for k in range(31):
        scale = np.sqrt(np.outer(np.diag(want[k]), np.diag(want[k])))
        np.testing.assert_allclose(got[k] / scale, want[k] / scale, rtol=0, atol=1e-8, err_msg=f"step {k}")


def test_a_covariance_history_of_no_steps_is_p0_and_still_judges_it():
    """kills seed-31 kalman.covariance_history #31 (the PSD check of out[+1] for out[-1]).

    Documented shape (steps + 1, n, n) with index 0 = p0: no steps gives [p0] (an IndexError with the
    mutant), and then a p0 that is not PSD is refused, as the last covariance of any history is
    (NumericalError naming the time).
    """
    m = three_axis_model()
    cfg = config_of(m)
    fm = filter_model(m, cfg)
    got = covariance_history(fm, 0)
    assert got.shape == (1,) + fm.p0.shape
    np.testing.assert_array_equal(got[0], fm.p0)
    bad = np.diag([1e-6, 1e-6, 1e-6])
    bad[0, 1] = bad[1, 0] = 1e-5                  # |rho| = 10: indefinite
    fm_bad = filter_model(m, cfg, p0_misalignment=bad)
    with pytest.raises(NumericalError, match="alignment covariance at t = 0 s"):
        covariance_history(fm_bad, 0)


# ----------------------------------------------------------------------------- budget --aligned

def test_an_aligned_budget_with_a_bias_that_is_not_joint_keeps_the_square_joint_block():
    """kills seed-31 alignment.budget_initial_condition #65 (``p[np.ix_(keep)]``: rows only).

    A deterministic drift is a bias of the fine filter (SD |value|) but not a joint source: the joint
    covariance is the square block of (c_x, c_y, c_z, east bias), against the recursion written here
    (misalignment block and negated cross terms of P(T), the east bias's prior), and the budget runs.
    """
    base = resolve("type2-3axis")
    east = next(s for s in base.sources if s.name == "gyro bias y (east)")
    det = Source("det drift z", "float_torque", "deterministic", 0.005 * DEG_H, axis="z")
    model = base.with_sources([east, det])
    cfg = config_of(model)
    _, ic = budget_initial_condition(model)
    assert ic.states == ("c_x", "c_y", "c_z") and ic.correlated == ("gyro bias y (east)",)
    assert ic.scales == (1.0,)
    p = _fine_filter_oracle(model, cfg, cfg.steps, drifts=[("y", east.value), ("z", det.value)], tilts=[])[-1]
    want = np.empty((4, 4))
    want[:3, :3] = p[:3, :3]
    want[:3, 3] = want[3, :3] = -p[:3, 3]
    want[3, 3] = east.value**2
    assert np.shape(ic.cov) == (4, 4)
    scale = np.sqrt(np.outer(np.diag(want), np.diag(want)))
    np.testing.assert_allclose(np.asarray(ic.cov) / scale, want / scale, rtol=0, atol=1e-7)
    r = run_budget(model, [600.0, 3600.0], initial_condition=ic)
    assert [c.name for c in r.contributions] == ["det drift z", "initial misalignment (joint with 1 correlated bias)"]


def test_a_single_axis_model_with_its_own_initial_misalignment_source_is_refused():
    """kills seed-31 alignment._single_axis_initial_condition #1 (the name guard never matching).

    The aligned row is named ``initial misalignment``; a model that already has a source of that name is
    refused (ModelError on the field ``sources``), not given a second source of the same name.
    """
    m = resolve("type1-paper")
    taken = Source("initial misalignment", "initial_tilt", "random_constant", 1e-5)
    model = m.with_sources(list(m.sources) + [taken])
    with pytest.raises(ModelError) as err:
        budget_initial_condition(model)
    assert err.value.field == "sources"
    assert err.value.message == "a source is already called 'initial misalignment'; rename it to use --aligned"


# ----------------------------------------------------------------------------- alignment/classical.py

def test_each_classical_response_row_names_its_alignment_channel():
    """kills seed-31 classical.classical_loop #130 (a bias row's channel None).

    SourceResponse.channel is the alignment channel (``drift_y`` …): a gyro drift on axis a is
    ``drift_a``, a pendulum torque ``tilt_bias_a``, the white drift noise ``drift_noise``.
    """
    m = three_axis_model()
    res = classical_loop(m, config_of(m))
    assert res.stable
    want = {f"{ax} gyro drift": f"drift_{ax}" for ax in "xyz"}
    want |= {f"{ax} pendulum torque": f"tilt_bias_{ax}" for ax in "xy"}
    want["white drift noise"] = "drift_noise"
    assert {r.name: r.channel for r in res.responses} == want


@pytest.mark.parametrize("jitter", [1e-10, 2e-10, 2.4e-10])
def test_propagate_sd_rounds_steps_to_a_nanosecond(jitter):
    """kills seed-31 classical.propagate_sd #26 (steps rounded to 0.1 ns for 1 ns).

    Grid points off by +-jitter (< 0.25 ns, alternating: steps 2 s +- 2 jitter) are the 2-s grid once its
    steps are rounded to 1 ns: the SDs are bit for bit those of the exact grid (the mutant sees unequal
    0.1-ns steps and takes the per-step path, equal only to rounding). Both grids also give the
    Ornstein-Uhlenbeck closed form.
    """
    t = 2.0 * np.arange(101)
    off = t + jitter * (-1.0) ** np.arange(t.size)
    off[0] = 0.0
    assert not np.array_equal(off, t)
    m = three_axis_model()
    a, w, p0, _, _ = augmented_system(m, config_of(m))
    np.testing.assert_array_equal(propagate_sd(a, w, p0, off), propagate_sd(a, w, p0, t))

    lam, q, v0 = 0.01, 3e-4, 2.5
    a1, w1, p1 = np.array([[-lam]]), np.array([[q]]), np.array([[v0]])
    want = np.sqrt(v0 * np.exp(-2 * lam * t) + q / (2 * lam) * (1 - np.exp(-2 * lam * t)))
    exact = propagate_sd(a1, w1, p1, t, out_idx=(0,))[:, 0]
    np.testing.assert_allclose(exact, want, rtol=1e-12)
    np.testing.assert_array_equal(propagate_sd(a1, w1, p1, off, out_idx=(0,))[:, 0], exact)


# ----------------------------------------------------------------------------- alignment/coarse.py

_LAT = math.radians(59.35)
_OMEGA = 7.292115e-5



@pytest.mark.parametrize("pitch", [-15.0, 15.0])
def test_coarse_alignment_fits_noise_free_directions_at_azimuth_180_deg(pitch):
    """kills seed-31 coarse.coarse_alignment #74 (initial azimuths k/pi/2 rad, all within 28 deg of 0,
    for the documented 0, 90, 180, 270 deg).

    Noise-free directions of an attitude at azimuth 180 deg, pitched and rolled about 60 deg: the
    maximum-likelihood attitude fits them exactly (error 0, the truth). From starts near 0 deg only,
    Levenberg-Marquardt stops on a non-minimum (error ~4e7) at several of these attitudes.
    """
    n_w = earth_rate_direction(_LAT)
    for roll in (58.0, 59.0, 60.0, 61.0, 62.0):
        r = ypr_rotation(180.0, pitch, roll)
        meas = CoarseMeasurements(r.T @ DOWN, r.T @ n_w * _OMEGA, 1e-4, 3e-3)
        res = coarse_alignment(meas, latitude=_LAT)
        assert res.error < 1e-12, roll
        np.testing.assert_allclose(res.rotation, r, rtol=0, atol=1e-9, err_msg=f"roll {roll}")
        assert abs(abs(res.yaw_rad) - math.pi) < 1e-9


def test_simulated_coarse_measurements_have_the_sds_of_the_given_config():
    """kills seed-31 coarse.simulate_measurements #1 (the given cfg dropped for the model's).

    The SDs of the drawn window averages are those of the closed form with the *given* config's window,
    interval and pick-off noise (not the model's); deterministic: the directions are unit vectors turned by
    a rotation, the Earth rate keeps its magnitude Omega.
    """
    m = three_axis_model()
    own = config_of(m)
    cfg = dataclasses.replace(own, coarse_window=30.0, measurement_interval=0.5, pickoff_noise_sd=4e-5)
    assert (cfg.coarse_window, cfg.pickoff_noise_sd) != (own.coarse_window, own.pickoff_noise_sd)
    n = 60                                        # 30 s of 0.5-s samples
    b = 50 * DYN_CM / (m.pendulum.unbalance * m.earth.gravity)
    g_sd = math.sqrt(cfg.pickoff_noise_sd**2 / n + b**2)
    w_sd = math.sqrt((0.01 * DEG_H) ** 2 + (0.001 * DEG_RT_H) ** 2 / cfg.coarse_window) / m.earth.rotation_rate
    r = ypr_rotation(30.0, 5.0, -3.0)
    meas = simulate_measurements(m, r, np.random.default_rng(), cfg)
    assert meas.gravity_sd == pytest.approx(g_sd, rel=1e-12)
    assert meas.earth_rate_sd == pytest.approx(w_sd, rel=1e-12)
    assert np.linalg.norm(meas.gravity_direction) == pytest.approx(1.0, rel=1e-12)
    assert np.linalg.norm(meas.earth_rate) == pytest.approx(m.earth.rotation_rate, rel=1e-12)
