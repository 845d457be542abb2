"""Type 1's equatorial gyros with a correlated drift (acts_on = "float_torque_inertial", axis = "xy") for any tau.

Independent oracle, written here (not errbudget's shaping filter): each equatorial gyro is fixed in inertial space,
so its drift in the polar frame is d(s) = R(s) e u(s), R(s) = exp(-w J s) (w = Omega + l', the rotation of the
plant's float_torque_inertial channel), e its axis at t = 0, u its own Gauss-Markov drift. Because rotations about
one axis commute, R(s) = exp(w J (t - s)) R(t), and the error is

    y(t) = int C e^{A(t-s)} B e^{K(t-s)} u(s) ds . R(t) e = M(t) R(t) e,      K = w J,

where the 3x2 matrix M(t) is the output of the time-invariant system with state xi = vec(X), X' = A X + X K:

    xi' = (I (x) A + K^T (x) I) xi + vec(B) u,      M = (I (x) C) xi       (Kronecker realisation).

Its covariance is propagated with a Van Loan recursion in this file (scipy's expm). One gyro's variance is
sum_jk e_j(t) e_k(t) Cov(M_j, M_k) with e(t) = R(t) e; summed over both gyros (e = e_x, e_y, independent,
same sigma and tau) the rotation drops out: var = Var(M_1) + Var(M_2).
"""

import math

import numpy as np
import pytest
from scipy.linalg import expm

from modelhelpers import make
from errbudget.engine.budget import run_budget
from errbudget.errors import InputError
from errbudget.plant.mechanisation import build_plant
from errbudget.stochastic.sources import augment

DEG = math.pi / 180.0
SIGMA = 0.01 * DEG / 3600.0      # 0.01 deg/h, rad/s
TIMES = np.arange(0.0, 4 * 3600.0 + 1.0, 600.0)
J = np.array([[0.0, -1.0], [1.0, 0.0]])


def _model(sources, **sections):
    return make("type1-3axis", earth={"latitude": "45 deg"}, sources=sources, **sections)


def _gm(name, axis, tau, acts_on="float_torque_inertial", value="0.01 deg/h", kind="gauss_markov"):
    src = {"name": name, "acts_on": acts_on, "axis": axis, "kind": kind, "value": value}
    if kind == "gauss_markov":
        src["correlation_time"] = tau
    return src


def _oracle_moments(model, tau):
    """Covariance of the six outputs M_1, M_2 at TIMES (Kronecker realisation + Van Loan), and w."""
    plant = build_plant(model)
    keep = [i for i, s in enumerate(plant.states) if not s.startswith("gimbal_")]   # not driven by a drift
    a = plant.a[np.ix_(keep, keep)]
    b = plant.b[np.ix_(keep, [plant.inputs.index("float_torque_x"), plant.inputs.index("float_torque_y")])]
    c = plant.c[:, keep]
    r1, r2 = plant.states.index("rot_1"), plant.states.index("rot_2")
    w = plant.a[r1, r2]                                           # rot_1' = w rot_2 + ...: w = Omega + l'
    n = a.shape[0]
    k = w * J
    big = np.kron(np.eye(2), a) + np.kron(k.T, np.eye(n))
    f = np.zeros((2 * n + 1, 2 * n + 1))
    f[:2 * n, :2 * n] = big
    f[:2 * n, 2 * n] = b.reshape(-1, order="F")                  # vec(B), column-major
    qw = np.zeros_like(f)
    p = np.zeros_like(f)
    if tau is None:                                               # a random constant u = sigma
        p[2 * n, 2 * n] = SIGMA**2
    else:
        f[2 * n, 2 * n] = -1.0 / tau
        qw[2 * n, 2 * n] = 2.0 * SIGMA**2 / tau
        p[2 * n, 2 * n] = SIGMA**2
    h = np.hstack([np.kron(np.eye(2), c), np.zeros((6, 1))])
    dt = TIMES[1] - TIMES[0]
    m = 2 * n + 1
    vl = expm(np.block([[-f, qw], [np.zeros((m, m)), f.T]]) * dt)   # Van Loan
    phi = vl[m:, m:].T
    qd = phi @ vl[:m, m:]
    out = []
    for _ in TIMES:
        out.append(h @ p @ h.T)
        p = phi @ p @ phi.T + qd
        p = 0.5 * (p + p.T)
    return np.array(out), w


def _one_gyro_var(moments, w, axis_index):
    e0 = np.eye(2)[axis_index]
    var = np.zeros((TIMES.size, 3))
    for t_i, t in enumerate(TIMES):
        rot = expm(-w * J * t)
        e = rot @ e0
        for i in range(3):
            var[t_i, i] = sum(e[j] * e[kk] * moments[t_i, 3 * j + i, 3 * kk + i] for j in range(2) for kk in range(2))
    return var


def test_oracle_reproduces_the_exact_inertial_constant_channel():
    # the oracle's rotation conventions, checked on what the plant already does exactly: a random constant
    model = _model([_gm("x", "x", None, kind="random_constant"), _gm("y", "y", None, kind="random_constant")])
    moments, w = _oracle_moments(model, None)
    result = run_budget(model, TIMES)
    for name, idx in (("x", 0), ("y", 1)):
        np.testing.assert_allclose(result.contribution(name).rms, np.sqrt(_one_gyro_var(moments, w, idx)),
                                   rtol=1e-6, atol=1e-9 * result.contribution(name).rms.max())


@pytest.mark.parametrize("tau", ["2 h", "10 min", "30 h"])
def test_pair_matches_the_independent_recursion(tau):
    from errbudget import units

    model = _model([_gm("pair", "xy", tau)])
    moments, _ = _oracle_moments(model, units.parse_time(tau))
    expected = np.sqrt(moments[:, [0, 1, 2], [0, 1, 2]] + moments[:, [3, 4, 5], [3, 4, 5]])
    got = run_budget(model, TIMES).contribution("pair").rms
    np.testing.assert_allclose(got, expected, rtol=1e-6, atol=1e-9 * expected.max())


def test_long_tau_approaches_two_random_constants():
    # tau -> infinity: the GM drift of each gyro is a random constant of the same sigma (E u(t)u(0) = s^2 e^{-t/tau})
    model = _model([_gm("pair", "xy", "1e7 s"), _gm("x", "x", None, kind="random_constant"),
                    _gm("y", "y", None, kind="random_constant")])
    result = run_budget(model, TIMES)
    pair = result.contribution("pair").rms
    both = np.hypot(result.contribution("x").rms, result.contribution("y").rms)
    np.testing.assert_allclose(pair[1:], both[1:], rtol=5e-3)


def test_short_tau_agrees_with_the_polar_frame_approximation():
    # (Omega + l') tau = 7e-3: the polar-frame float_torque channels are the documented close approximation
    model = _model([_gm("pair", "xy", "100 s"), _gm("px", "x", "100 s", acts_on="float_torque"),
                    _gm("py", "y", "100 s", acts_on="float_torque")])
    result = run_budget(model, TIMES)
    pair = result.contribution("pair").rms
    approx = np.hypot(result.contribution("px").rms, result.contribution("py").rms)
    np.testing.assert_allclose(pair[1:], approx[1:], rtol=2e-2)


def test_white_and_random_walk_pairs():
    # white: rotated isotropic white noise is the same white noise (= the two polar-frame white sources)
    model = _model([_gm("pair", "xy", None, kind="white", value="0.001 deg/sqrt(h)"),
                    _gm("wx", "x", None, kind="white", value="0.001 deg/sqrt(h)", acts_on="float_torque"),
                    _gm("wy", "y", None, kind="white", value="0.001 deg/sqrt(h)", acts_on="float_torque"),
                    _gm("rw", "xy", None, kind="random_walk", value="0.001 deg/h/sqrt(h)")])
    result = run_budget(model, TIMES)
    np.testing.assert_allclose(result.contribution("pair").rms,
                               np.hypot(result.contribution("wx").rms, result.contribution("wy").rms), rtol=1e-9)
    assert np.all(np.isfinite(result.contribution("rw").rms)) and result.contribution("rw").rms[-1, 0] > 0


def test_one_gyro_with_a_long_tau_is_refused_with_the_reason():
    with pytest.raises(InputError, match=r"sources\.gx\.correlation_time: a gauss_markov drift on a type-1 equatorial "
                                         r"gyro needs \(Omega \+ l'\) tau <= 0\.1 \(tau <= 1371 s\), found tau = "
                                         r"7200\.0 s: the gyro is fixed in inertial space.*axis = 'xy' \(exact for "
                                         r"any tau\)"):
        _model([_gm("gx", "x", "2 h", acts_on="float_torque")])


@pytest.mark.parametrize("kind", ["deterministic", "random_constant"])
def test_pair_constants_are_refused(kind):
    with pytest.raises(InputError, match=r"sources\.c\.kind: .*axis 'xy' \(both equatorial gyros\) takes kind"):
        _model([_gm("c", "xy", None, kind=kind)])


def test_pair_is_type1_only():
    with pytest.raises(InputError, match="float_torque_inertial exists for type1-3axis only"):
        make("type2-3axis", sources=[_gm("p", "xy", "2 h")])


@pytest.mark.parametrize("acts_on", ["float_torque", "float_torque_inertial"])
@pytest.mark.parametrize("kind", ["deterministic", "random_constant", "white", "random_walk", "gauss_markov"])
def test_a_refused_one_gyro_kind_names_a_place_that_takes_it(acts_on, kind):
    """The refusal of a kind on one equatorial gyro points where that kind is accepted, and following it
    works: the other one-gyro channel, or (a random walk, which neither takes) the pair of both gyros.
    It once sent a random walk from float_torque to float_torque_inertial and back (found on a new-user pass)."""
    values = {"deterministic": "0.01 deg/h", "random_constant": "0.01 deg/h", "white": "0.001 deg/sqrt(h)",
              "random_walk": "0.001 deg/h/sqrt(h)", "gauss_markov": "0.01 deg/h"}
    tau = "10 min" if kind == "gauss_markov" else None
    try:
        _model([_gm("g", "y", tau, acts_on=acts_on, kind=kind, value=values[kind])])
        return                                          # taken where it is
    except InputError as refused:
        message = str(refused)
    assert "sources.g.kind: a type-1 equatorial gyro is fixed in inertial space" in message
    if "axis = 'xy'" in message:
        assert kind == "random_walk" and "use acts_on = 'float_torque_inertial', axis = 'xy'" in message
        model = _model([_gm("g", "xy", tau, kind=kind, value=values[kind])])
    else:
        other = "float_torque_inertial" if acts_on == "float_torque" else "float_torque"
        assert f"use acts_on = {other!r}" in message
        model = _model([_gm("g", "y", tau, acts_on=other, kind=kind, value=values[kind])])
    assert np.all(np.isfinite(run_budget(model, [3600.0]).total_rms))


@pytest.mark.parametrize("kind, value", [("white", "0.003 deg/sqrt(h)"), ("random_walk", "0.003 deg/h/sqrt(h)"),
                                         ("gauss_markov", "0.03 deg/h")])
def test_pair_intensity_is_the_same_for_the_budget_and_the_monte_carlo(kind, value):
    # pinned by mutation testing (docs/testing.md): the budget propagates w_unit scaled by noise_scale²,
    # the Monte Carlo samples w; SourceSystem's contract is w = noise_scale² w_unit, noise_scale = value
    model = _model([_gm("pair", "xy", "1 h", kind=kind, value=value)])
    system = augment(build_plant(model), model.sources[0])
    value = model.sources[0].value
    assert system.noise_scale == value
    assert np.any(system.w_unit)
    np.testing.assert_allclose(system.w, value**2 * system.w_unit, rtol=1e-15, atol=0)
    factor = system.initial_factor()
    np.testing.assert_allclose(system.p0, factor @ factor.T, rtol=1e-15, atol=0)   # stationary, or zero
