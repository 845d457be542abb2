"""Tests written for the survivors of the full mutmut run of alignment/__init__.py and alignment/kalman.py.

Oracles, each independent of the code under test:

* the fine filter's model and Riccati recursion written here from the kalman module docstring, for every kind
  of bias: the Earth-rate matrix (report 5.41 with W = omega - eps), a drift's column its gyro axis, a -1 in the
  pick-off row per tilt bias; a random constant a = 0, q = 0, P(0) = SD^2; a Gauss-Markov bias
  a = -1/tau, q = 2 SD^2/tau (``gauss_markov``'s docstring), P(0) = SD^2; a random walk a = 0, q = root PSD^2,
  P(0) = 0; Phi and Q_d by Van Loan's method with scipy's ``expm``, the short-form update
  P = (I - K H) P^-; ``initial_state_covariance``'s documented hand-over (misalignment block and negated cross
  terms of that recursion, the biases' prior block);
* the classical limits of ``KalmanResult.limit_sd_rad`` in closed form: sigma(b_x), sigma(b_y) and
  sqrt(sigma(eps_y)^2/(Omega cos L)^2 + sigma(b_x)^2 tan^2 L), each sigma^2 the sum over the sources on it;
* a simulated run replayed here from its documented generative model x_k = Phi x_(k-1) + w, z = H x + v with
  the same normals (a twin generator; w and v are the normals times the ``psd_factor`` of Q_d and R, the factor
  the simulation's comment names), and a textbook Kalman filter written here run on the replayed pick-off samples;
* the documented contracts: the exact refusals (message, field) of ``run_alignment`` and of
  ``budget_initial_condition``, the defaults (seed 0 through SeedSequence; the model's own ``[alignment]``
  when no config is given), ``duration`` overriding the model's duration for every method, which methods give a
  coarse result and a simulation, the speed-up's definition, ``missing_values``' wording, the single-axis
  ``initial misalignment`` row written in arcsec, and the noise-free coarse alignment at the nominal attitude
  (identity: the measured directions are the references).
"""

from __future__ import annotations

import dataclasses
import math
import types

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import errbudget.alignment as alignment
from errbudget.alignment import (budget_initial_condition, initial_state_covariance, missing_values,
                                 run_alignment)
from errbudget.alignment.kalman import filter_model, kalman_alignment, simulate
from errbudget.errors import ModelError
from errbudget.model.alignment import AlignmentConfig, config_of
from errbudget.model.modelfile import resolve
from errbudget.model.parameters import Model, Source
from errbudget.stochastic.psd import psd_factor
from alignment_fixtures import DEG_H, DEG_RT_H, DYN_CM, riccati_history, three_axis_model

ARCSEC = math.pi / 648000.0

# ----------------------------------------------------------------------------- a model with every bias kind

_SX, _SY, _SZ = 0.01 * DEG_H, 0.02 * DEG_H, 0.03 * DEG_H     # x, y (Gauss-Markov), z drift SDs
_TAU_Y = 3000.0
_WALK_Z = 2e-9                                               # z drift random walk, rad/s/sqrt(s)
_M1, _M2, _MY = 50 * DYN_CM, 30 * DYN_CM, 40 * DYN_CM         # two x pendulum torques, one y
_CFG = AlignmentConfig(duration=600.0, measurement_interval=2.0, initial_tilt_sd=math.radians(0.5),
                       initial_azimuth_sd=math.radians(3.0), pickoff_noise_sd=2 * ARCSEC)


def _every_kind_model() -> Model:
    src = (Source("x drift", "float_torque", "random_constant", _SX, axis="x"),
           Source("y drift", "float_torque", "gauss_markov", _SY, correlation_time=_TAU_Y, axis="y"),
           Source("z drift", "float_torque", "random_constant", _SZ, axis="z"),
           Source("z walk", "float_torque", "random_walk", _WALK_Z, axis="z"),
           Source("x torque 1", "pendulum_torque", "random_constant", _M1, axis="x"),
           Source("x torque 2", "pendulum_torque", "random_constant", _M2, axis="x"),
           Source("y torque", "pendulum_torque", "random_constant", _MY, axis="y"),
           Source("gyro noise", "float_torque", "white", 0.001 * DEG_RT_H, axis="x"))
    return Model(name="every bias kind", mechanisation="type2", sources=src, extra={"alignment": _CFG})


def _oracle(model, cfg, steps):
    """(a, w, phi, qd, h, r, p0, [P_0 ... P_steps]) of ``_every_kind_model`` written from the docstrings."""
    e = model.earth
    mgh = model.pendulum.unbalance * e.gravity
    wh, wv = e.rotation_rate * math.cos(e.latitude), e.rotation_rate * math.sin(e.latitude)
    # (column axis, pick-off row, SD, a_ii, q_ii) in the model's order
    biases = [("x", None, _SX, 0.0, 0.0), ("y", None, _SY, -1.0 / _TAU_Y, 2 * _SY**2 / _TAU_Y),
              ("z", None, _SZ, 0.0, 0.0), ("z", None, 0.0, 0.0, _WALK_Z**2),
              (None, 0, _M1 / mgh, 0.0, 0.0), (None, 0, _M2 / mgh, 0.0, 0.0), (None, 1, _MY / mgh, 0.0, 0.0)]
    n = 3 + len(biases)
    a = np.zeros((n, n)); q = np.zeros((n, n)); h = np.zeros((2, n))
    a[0, 1], a[1, 0], a[1, 2], a[2, 1] = -wv, wv, wh, -wh
    h[0, 0] = h[1, 1] = 1.0
    q[0, 0] = (0.001 * DEG_RT_H) ** 2                          # the white x-gyro noise
    sd = []
    for j, (ax, row, s, aii, qii) in enumerate(biases):
        i = 3 + j
        if ax is not None:
            a["xyz".index(ax), i] = 1.0
        else:
            h[row, i] = -1.0
        a[i, i], q[i, i] = aii, qii
        sd.append(s)
    r = cfg.pickoff_noise_sd**2 * np.eye(2)
    p0 = np.diag([cfg.initial_tilt_sd**2, cfg.initial_tilt_sd**2, cfg.initial_azimuth_sd**2] + [s**2 for s in sd])
    phi, qd, hist = riccati_history(a, q, h, r, p0, cfg.measurement_interval, steps)
    return a, q, phi, qd, h, r, p0, hist


def _close(got, want, atol, what=""):
    """Entries compared on the scale sqrt(want_ii want_jj) (the states differ by ten orders of magnitude)."""
    d = np.sqrt(np.abs(np.diag(want)))
    d[d == 0] = 1.0
    scale = np.outer(d, d) if want.ndim == 2 and want.shape[0] == want.shape[1] else 1.0
    np.testing.assert_allclose(np.asarray(got) / scale, want / scale, rtol=0, atol=atol, err_msg=what)


# ----------------------------------------------------------------------------- kalman.py: the filter model

def test_the_fine_filter_of_every_bias_kind_from_the_models_own_config():
    """kills full-run kalman.filter_model #3 and kalman.kalman_alignment #3 (the default config taken from no
    model: the defaults, 1-s samples of 1 arcsec, for the model's 2-s samples of 2 arcsec), filter_model #54
    (a Gauss-Markov bias's noise 2 sigma^2/tau overwritten by its walk 0), #55, #56, #57 (a random walk's
    intensity -psi^2, 2 psi, psi^3 for psi^2).

    A model with a random constant, a Gauss-Markov and a random-walk drift, two tilt biases on one axis and a
    white drift, built with no config given: its continuous and discrete model, P(0) and the SD history of
    kalman_alignment against the model written here from the docstrings (Van Loan's Phi, Q_d with scipy).
    """
    m = _every_kind_model()
    a, q, phi, qd, h, r, p0, hist = _oracle(m, _CFG, _CFG.steps)
    fm = filter_model(m)
    assert fm.dt == 2.0
    np.testing.assert_array_equal(fm.h, h)
    np.testing.assert_allclose(fm.a, a, rtol=1e-15, atol=0)
    np.testing.assert_allclose(np.diag(fm.w), np.diag(q), rtol=1e-12, atol=0)
    _close(fm.qd, qd, 1e-9, "qd")
    np.testing.assert_allclose(fm.phi, phi, rtol=0, atol=1e-12)
    np.testing.assert_allclose(fm.r, r, rtol=1e-12, atol=0)
    np.testing.assert_allclose(fm.p0, p0, rtol=1e-12, atol=0)
    res = kalman_alignment(m)
    np.testing.assert_allclose(res.times_s, 2.0 * np.arange(_CFG.steps + 1), rtol=0, atol=0)
    want_sd = np.sqrt(np.array([np.diag(p)[:3] for p in hist]))
    np.testing.assert_allclose(res.std_rad, want_sd, rtol=1e-7, atol=0)
    _close(res.final_covariance, hist[-1][:3, :3], 1e-7, "final")


def test_the_classical_limits_sum_the_sources_on_each_channel():
    """kills full-run kalman.bias_limits #28 (the drift's down component for its east one: the 0.03 deg/h z
    drift for the 0.02 deg/h y drift), #30 (a second tilt bias on x replacing the first, ``=`` for ``+=``).

    The closed form of ``KalmanResult.limit_sd_rad``: sigma(b_x) = sqrt(M_1^2 + M_2^2)/(m g h), sigma(b_y) =
    M_y/(m g h), azimuth sqrt(sigma(eps_y)^2/(Omega cos L)^2 + sigma(b_x)^2 tan^2 L).
    """
    m = _every_kind_model()
    e = m.earth
    mgh = m.pendulum.unbalance * e.gravity
    bx, by = math.hypot(_M1, _M2) / mgh, _MY / mgh
    az = math.sqrt(_SY**2 / (e.rotation_rate * math.cos(e.latitude)) ** 2 + bx**2 * math.tan(e.latitude) ** 2)
    got = kalman_alignment(m).limit_sd_rad
    np.testing.assert_allclose(got, (bx, by, az), rtol=1e-12)


def test_initial_state_covariance_is_the_hand_over_of_the_models_own_filter():
    """kills full-run alignment.initial_state_covariance #2 (the config of no model: the defaults' 15 min of
    1-s samples for the model's 10 min of 2-s samples), #28, #29, #30 (a misalignment's channel "XXXX" for "").

    Documented: the misalignment block and the cross terms of the final covariance, the cross terms negated,
    the biases' prior block; the recursion written here. Channels "" for the misalignments, then the biases'.
    """
    m = _every_kind_model()
    *_, p0, hist = _oracle(m, _CFG, _CFG.steps)
    want = hist[-1].copy()
    want[3:, 3:] = p0[3:, 3:]
    want[:3, 3:] *= -1.0
    want[3:, :3] *= -1.0
    names, channels, p = initial_state_covariance(m)
    assert names == ("tilt_x", "tilt_y", "azimuth", "x drift", "y drift", "z drift", "z walk",
                     "x torque 1", "x torque 2", "y torque")
    assert channels == ("", "", "", "drift_x", "drift_y", "drift_z", "drift_z", "tilt_bias_x", "tilt_bias_x",
                        "tilt_bias_y")
    d = np.sqrt(np.diag(want))
    d[d == 0] = np.sqrt(hist[-1][6, 6])              # the random walk's prior is 0: its filter SD as scale
    np.testing.assert_allclose(p / np.outer(d, d), want / np.outer(d, d), rtol=0, atol=1e-7)


# ----------------------------------------------------------------------------- kalman.py: a simulated run

@settings(max_examples=6, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), scale=st.floats(0.1, 3.0))
def test_a_simulated_run_from_a_given_start_is_its_generative_model_replayed(seed, scale):
    """kills full-run kalman.simulate #15 (the given x0 ignored for a draw), #19, #21 (x0 dropped: a TypeError),
    #57, #61 (the process and the pick-off noise subtracted: for the same normals another run), #89 (the
    run's states None), #97 (epochs k/dt for k dt).

    Any seed: the run is replayed here with a twin generator, x_k = Phi x_(k-1) + L_q u_k,
    z_k = H x_k + L_r v_k (L the ``psd_factor`` of Q_d and R, the draws in that order, none for x0 when it is
    given), and filtered by a textbook Kalman filter written here; epochs 0, 2, 4 ... s (2-s samples).
    """
    m = _every_kind_model()
    fm = filter_model(m)
    n = len(fm.states)
    steps = 25
    x0 = scale * np.sqrt(np.diag(fm.p0))
    x0[6] = 1e-9                                     # the walk's prior is 0: a start of its own
    run = simulate(fm, steps, np.random.default_rng(seed), x0=list(x0))
    assert run.states == fm.states
    np.testing.assert_array_equal(run.times_s, 2.0 * np.arange(steps + 1))
    np.testing.assert_array_equal(run.truth[0], x0)
    twin = np.random.default_rng(seed)
    lq, lr = psd_factor(fm.qd), psd_factor(fm.r)
    x, xh, p = x0.copy(), np.zeros(n), fm.p0.copy()
    sd = np.sqrt(np.diag(fm.p0) + np.diag(fm.qd) * steps)
    for k in range(1, steps + 1):
        x = fm.phi @ x + lq @ twin.standard_normal(lq.shape[1])
        z = fm.h @ x + lr @ twin.standard_normal(lr.shape[1])
        np.testing.assert_allclose(run.truth[k] / sd, x / sd, rtol=0, atol=1e-12, err_msg=f"truth {k}")
        xp, pm = fm.phi @ xh, fm.phi @ p @ fm.phi.T + fm.qd
        s = fm.h @ pm @ fm.h.T + fm.r
        y = z - fm.h @ xp
        gain = pm @ fm.h.T @ np.linalg.inv(s)
        xh = xp + gain @ y
        p = (np.eye(n) - gain @ fm.h) @ pm
        np.testing.assert_allclose(run.innovations[k - 1], y, rtol=0, atol=1e-9 * ARCSEC, err_msg=f"y {k}")
        np.testing.assert_allclose(run.innovation_covariances[k - 1], s, rtol=1e-9, atol=0)
        np.testing.assert_allclose(run.estimate[k] / sd, xh / sd, rtol=0, atol=1e-7, err_msg=f"estimate {k}")


# ----------------------------------------------------------------------------- run_alignment

_FAST = dict(duration=120.0)


def test_run_alignment_refuses_an_unknown_method_exactly():
    """kills full-run alignment.run_alignment #5, #6, #7, #8, #9, #10, #11, #12 (the refusal's message None,
    dropped, joined by "XX, XX" or from None; its field None, dropped, "XXmethodXX", "METHOD")."""
    with pytest.raises(ModelError) as err:
        run_alignment(three_axis_model(**_FAST), method="fine")
    assert err.value.message == "expected method one of kalman, classical, coarse, all, found 'fine'"
    assert err.value.field == "method"


@pytest.mark.parametrize("duration", [math.inf, 0.5])
def test_run_alignment_refuses_a_duration_shorter_than_one_sample_or_infinite_exactly(duration):
    """kills full-run alignment.run_alignment #17 (``or``: an infinite duration passed on), #20, #21, #23,
    #24, #25 (the refusal's message None; its field None, dropped, "XXdurationXX", "DURATION")."""
    with pytest.raises(ModelError) as err:
        run_alignment(three_axis_model(**_FAST), method="kalman", duration=duration, seed=None)
    assert err.value.message == f"expected a duration >= the measurement interval (1 s), found {duration!r} s"
    assert err.value.field == "duration"


def test_run_alignment_takes_a_duration_of_one_sample():
    """kills full-run alignment.run_alignment #19 (``>`` for ``>=``: one sample refused).

    Documented: a duration >= the measurement interval (1 s) is taken; one sample at 0 and 1 s."""
    res = run_alignment(three_axis_model(**_FAST), method="kalman", duration=1.0, seed=None)
    assert res.config.duration == 1.0
    np.testing.assert_array_equal(res.kalman.times_s, [0.0, 1.0])


def test_the_duration_given_overrides_the_models_for_the_classical_loop_too():
    """kills full-run alignment.run_alignment #39, #42 (the classical loop given no config: the model's own
    600 s, not the 120 s asked for, in its bias responses at the end).

    Metamorphic: ``duration=120`` on a 600-s model is the model with 120 s in its ``[alignment]`` section."""
    over = run_alignment(three_axis_model(duration=600.0), method="classical", duration=120.0, seed=None)
    own = run_alignment(three_axis_model(duration=120.0), method="classical", seed=None)
    assert over.config == own.config
    assert over.classical.responses == own.classical.responses
    assert over.classical.settling_time_s == own.classical.settling_time_s


def test_which_methods_give_a_coarse_result_and_a_simulation():
    """kills full-run alignment.run_alignment #44 (no coarse result "" for None), #79, #80 (``kalman`` never
    simulated: "XXkalmanXX", "KALMAN"), #3 (the default seed 1 for 0), #65, #66 (the nominal gravity direction
    (1, 0, 1) or (0, 1, 1) for down).

    Documented: ``coarse`` only for coarse/all (else None), a simulation for kalman/all with a seed (default
    0 through SeedSequence); the coarse alignment predicted at the nominal attitude, where the measured
    directions are the references: the identity, azimuth 0.
    """
    m = three_axis_model(**_FAST)
    kal = run_alignment(m, method="kalman")
    assert kal.coarse is None
    assert run_alignment(m, method="classical", seed=None).coarse is None
    assert kal.simulation is not None and run_alignment(m, method="classical").simulation is None
    assert run_alignment(m, method="kalman", seed=None).simulation is None
    cfg = config_of(m)
    want = simulate(filter_model(m, cfg), cfg.steps, np.random.default_rng(np.random.SeedSequence(0)))
    np.testing.assert_array_equal(kal.simulation.truth, want.truth)
    coarse = run_alignment(m, method="coarse", seed=None).coarse
    np.testing.assert_allclose(coarse.rotation, np.eye(3), rtol=0, atol=1e-9)
    assert abs(coarse.yaw_rad) < 1e-9


def test_the_speedup_is_the_settling_time_over_the_kalman_time():
    """kills full-run alignment.run_alignment #115 (the product for the ratio).

    Documented: the Kalman time is the first epoch with the azimuth SD <= 1.1 times the classical steady
    azimuth SD, the speed-up the classical settling time over it."""
    res = run_alignment(three_axis_model(duration=900.0), method="kalman", seed=None)
    c = res.classical
    first = np.nonzero(res.kalman.std_rad[:, 2] <= 1.1 * c.steady_sd_rad[2])[0][0]
    t_k = float(res.kalman.times_s[first])
    assert t_k > 0 and math.isfinite(c.settling_time_s)
    assert res.kalman_time_to_classical_limit_s == t_k
    assert res.speedup == pytest.approx(c.settling_time_s / t_k, rel=1e-15)


# ----------------------------------------------------------------------------- missing_values

def test_missing_values_of_an_unstable_loop_say_so_for_every_figure():
    """kills full-run alignment.missing_values #3, #5 (the unstable loop's clause None, upper-cased)."""
    res = run_alignment(three_axis_model(tau=0.0, duration=60.0), method="classical", seed=None)
    assert not res.classical.stable
    why = "none: the classical loop is unstable, it has no steady state"
    assert missing_values(res) == {"settling": why, "kalman_time": why, "speedup": why}


def test_missing_values_without_a_bias_source_name_the_zero_limit():
    """kills full-run alignment.missing_values #14, #15 (the clause "XX...XX", "sd" for "SD")."""
    base = three_axis_model(duration=60.0)
    white = tuple(s for s in base.sources if s.kind == "white")
    res = run_alignment(dataclasses.replace(base, sources=white), method="classical", seed=None)
    why = "none: no bias source sets an azimuth limit (its bias-limited SD is 0)"
    assert missing_values(res) == {"settling": why, "kalman_time": why, "speedup": why}


def test_missing_values_of_an_unsettled_loop_without_a_long_grid_name_the_duration():
    """kills full-run alignment.missing_values #21 (the last long-grid time read from an empty grid).

    A ClassicalResult's ``long_times_s`` defaults to empty: the clause then names the alignment's duration."""
    res = run_alignment(three_axis_model(duration=60.0), method="classical", seed=None)
    c = dataclasses.replace(res.classical, settling_time_s=math.nan, long_times_s=np.zeros(0))
    out = missing_values(dataclasses.replace(res, classical=c))
    assert out["settling"] == "none: the azimuth SD is not within 10 % of its limit by 60 s"


# ----------------------------------------------------------------------------- budget --aligned

def test_a_single_axis_aligned_row_is_written_in_arcsec():
    """kills full-run alignment._single_axis_initial_condition #24, #30, #38, #39 (its unit None, dropped,
    "XXarcsecXX", "ARCSEC"), #25, #31 (its unit scale None, dropped: 1).

    The row's value is the fine-alignment SD of tilt_y in rad; as written it is in arcsec (pi/648000 rad)."""
    model, ic = budget_initial_condition(resolve("type1-paper"))
    assert ic is None
    row = model.sources[-1]
    assert row.name == "initial misalignment"
    assert row.unit == "arcsec"
    assert row.unit_scale == pytest.approx(ARCSEC, rel=1e-15)


def test_a_plant_without_misalignment_states_is_refused_exactly(monkeypatch):
    """kills full-run alignment.budget_initial_condition #15, #17, #18, #19, #20 (the refusal's message None,
    dropped; its field dropped, "XXmechanisationXX", "MECHANISATION").

    Every shipped three-axis plant has c_x, c_y, c_z: a plant without them is made here (build_plant stood in
    for by one whose states are the nav errors only), the guard's documented case."""
    monkeypatch.setattr(alignment, "build_plant", lambda model: types.SimpleNamespace(states=("north", "east")))
    with pytest.raises(ModelError) as err:
        budget_initial_condition(resolve("type2-3axis"))
    assert err.value.message == "--aligned needs misalignment states c_x, c_y, c_z in the 'type2-3axis' plant"
    assert err.value.field == "mechanisation"


def test_a_source_named_like_a_misalignment_is_joint_only_as_its_bias():
    """kills full-run alignment.budget_initial_condition #34 (the joint sources looked up from state 0: the
    misalignment state ``tilt_y`` taken for the source of that name as well).

    A gyro bias named ``tilt_y``: its bias state is joint once (correlated ("tilt_y",), a 4x4 covariance)."""
    base = resolve("type2-3axis")
    east = next(s for s in base.sources if s.name == "gyro bias y (east)")
    model = base.with_sources([dataclasses.replace(east, name="tilt_y")])
    _, ic = budget_initial_condition(model)
    assert ic.correlated == ("tilt_y",)
    assert np.shape(ic.cov) == (4, 4) and ic.scales == (1.0,)
