"""The single-axis loops against closed forms derived from the report.

Constants: r = 6.4e6 m, g = 9.8 m/s^2 (report 1.12), m h = 0.2 kg m, J_P = 1e-2 kg m^2,
so omega_s^2 = g/r and gamma = J_P/(m r h) = 7.8e-9. Each test names the ODE or
transfer function behind its expected value and its tolerance.
"""

import math

import numpy as np
import pytest

from errbudget.engine.budget import run_budget
from errbudget.plant.singleaxis import loop_polynomials, schuler_poles

from modelhelpers import make

R, G, MH, JP = 6.4e6, 9.8, 0.2, 1e-2
WS = math.sqrt(G / R)
MRH = MH * R
K = MRH - JP
GAMMA = JP / MRH
MGH = MH * G
TIMES = np.array([60.0, 600.0, 1250.0, 3600.0, 5027.0, 14400.0, 86400.0])
#: One source: a model file needs at least one (the loop tests do not depend on which).
STEP = {"name": "v", "acts_on": "velocity_step", "kind": "deterministic", "value": "1 m/s"}
BASE = dict(earth={"radius": "6.4e6 m", "gravity": "9.8 m/s^2"},
            pendulum={"unbalance": "0.2 kg*m", "moment_of_inertia": "1e-2 kg*m^2"})


def contribution(mech, source, times=TIMES, **sections):
    model = make(mech, [source], **{**BASE, **sections})
    return run_budget(model, times).contributions[0]


def drift(kind="deterministic", value="0.01 deg/h", **extra):
    return {"name": "d", "acts_on": "float_torque", "kind": kind, "value": value, **extra}


D = 0.01 * math.pi / 180 / 3600  # 0.01 deg/h in rad/s


def test_constant_drift_type2_exact():
    # eps(p) = d/p^2 (gamma p^2 + ws^2)/(p^2 + ws^2)   (eq. 3.38, A = m r h - J_P)
    # => eps(t) = d [t - (1 - gamma) sin(ws t)/ws]     (exact; tolerance 1e-10 relative)
    c = contribution("type2", drift())
    expected = D * (TIMES - (1 - GAMMA) * np.sin(WS * TIMES) / WS)
    assert np.allclose(c.response[:, 0], expected, rtol=1e-10, atol=0)
    assert np.allclose(c.rms[:, 0], np.abs(expected), rtol=1e-10, atol=0)


def inverse_laplace(num, den, t):
    """f(t) for F(p) = num/den by partial fractions (scipy.signal.residue), repeated poles included:
    F = sum r_i/(p - p_i)^m  =>  f = sum r_i t^(m-1)/(m-1)! exp(p_i t). Independent of errbudget."""
    from scipy import signal   # here, not at the top: collecting the suite need not import scipy.signal

    r, p, _ = signal.residue(num, den)
    out = np.zeros(np.shape(t), dtype=complex)
    i = 0
    while i < len(p):
        j = i
        while j + 1 < len(p) and abs(p[j + 1] - p[i]) <= 1e-9 * max(1.0, abs(p[i])):
            j += 1
        for m, ri in enumerate(r[i:j + 1]):
            out += ri * np.asarray(t) ** m / math.factorial(m) * np.exp(p[i] * np.asarray(t))
        i = j + 1
    return out.real


def test_constant_drift_type1_stiff_platform():
    # Perfect tuning, stiff platform (beta = 1e4 rad/s): the closed form
    # eps(t) = d (t - sin(ws t)/ws), here with the J_P correction (1 - gamma) on the sine;
    # the platform transient adds ~ d/beta^2 (tolerance 1e-9 relative).
    c = contribution("type1", drift(), platform={"bandwidth": "1e4 rad/s"})
    expected = D * (TIMES - (1 - GAMMA) * np.sin(WS * TIMES) / WS)
    assert np.allclose(c.response[:, 0], expected, rtol=1e-9, atol=0)


def test_constant_drift_type1_default_platform_exact():
    # eq. 3.27 with A = m r h - J_P and the platform loop T_p = (2 zeta beta p + beta^2)/(p^2 + 2 zeta beta p + beta^2):
    # eps(p) = d (J_P p^2 + mgh)(2 zeta beta p + beta^2) / (p^2 (m r h p^2 + mgh)(p^2 + 2 zeta beta p + beta^2)),
    # inverted by partial fractions (tolerance 1e-10)
    c = contribution("type1", drift())
    b, z = 100.0, 0.7
    num = np.polymul([JP, 0, MGH], [2 * z * b, b * b]) * D
    den = np.polymul(np.polymul([1, 0, 0], [MRH, 0, MGH]), [1, 2 * z * b, b * b])
    assert np.allclose(c.response[:, 0], inverse_laplace(num, den, TIMES), rtol=1e-10, atol=0)


def test_random_constant_is_abs_response():
    det = contribution("type2", drift())
    rc = contribution("type2", drift("random_constant"))
    assert rc.response is None
    assert np.allclose(rc.rms, np.abs(det.response), rtol=1e-12, atol=0)


def test_white_float_torque_closed_form():
    # White drift of root PSD Q: var eps(t) = Q^2 int_0^t g(s)^2 ds with the impulse response
    # g(s) = 1 - c cos(ws s), c = 1 - gamma:
    #   int = t - 2c sin(ws t)/ws + c^2 (t/2 + sin(2 ws t)/(4 ws))     (tolerance 1e-9)
    q = 0.001 * math.pi / 180 / 60
    c = contribution("type2", drift("white", "0.001 deg/sqrt(h)"))
    cc = 1 - GAMMA
    t = TIMES
    var = q**2 * (t - 2 * cc * np.sin(WS * t) / WS + cc**2 * (t / 2 + np.sin(2 * WS * t) / (4 * WS)))
    assert np.allclose(c.rms[:, 0], np.sqrt(var), rtol=1e-9, atol=0)


def test_white_float_torque_type1_quality_figure_long_run():
    # Report 4.31: rms -> Q sqrt(t) as a random walk of the platform, modulated by the
    # Schuler loop: var/(Q^2 t) -> 1 + c^2/2 for ws t >> 1 (time average of (1 - c cos)^2)
    c = contribution("type1", drift("white", "0.001 deg/sqrt(h)"), times=[10 * 86400.0])
    q = 0.001 * math.pi / 180 / 60
    assert c.rms[0, 0] ** 2 / (q**2 * 864000) == pytest.approx(1.5, rel=2e-3, abs=0)


def test_gauss_markov_drift_against_double_integral():
    # Stationary GM drift (sigma, tau) through g(s) = 1 - c cos(ws s):
    # var eps(t) = sigma^2 int_0^t int_0^t g(t-u) g(t-v) exp(-|u-v|/tau) du dv   (dblquad, 1e-7)
    sigma, tau = 0.005 * math.pi / 180 / 3600, 3600.0
    times = np.array([900.0, 3600.0, 10800.0])
    c = contribution("type2", drift("gauss_markov", "0.005 deg/h", correlation_time="1 h"), times=times)
    cc = 1 - GAMMA
    from scipy import integrate

    def var(t):
        f = lambda v, u: (1 - cc * np.cos(WS * (t - u))) * (1 - cc * np.cos(WS * (t - v))) * np.exp(-abs(u - v) / tau)
        # split at u = v for accuracy
        lo = integrate.dblquad(f, 0, t, 0, lambda u: u, epsabs=0, epsrel=1e-11)[0]
        return 2 * sigma**2 * lo

    assert np.allclose(c.rms[:, 0], [math.sqrt(var(t)) for t in times], rtol=1e-7, atol=0)


def test_constant_pendulum_torque_exact():
    # eps(p) = M0/(p D), D = (m r h - delta K) p^2 + m g h   (eq. 4.24 with A = K(1 - delta))
    # => eps(t) = M0/(m g h) (1 - cos(w1 t)), w1^2 = m g h/(m r h - delta K)   (exact, 1e-10)
    for mech, delta in (("type1", 0.0), ("type2", 1e-3)):
        c = contribution(mech, {"name": "M", "acts_on": "pendulum_torque", "kind": "deterministic",
                                "value": "50 dyn*cm"}, tuning={"mistuning": delta})
        w1 = math.sqrt(MGH / (MRH - delta * K))
        expected = 5e-6 / MGH * (1 - np.cos(w1 * TIMES))
        assert np.allclose(c.response[:, 0], expected, rtol=1e-10, atol=0), mech


def test_example1_mistuning_velocity_step_exact_and_report():
    # Report 4.21 Example 1, exact: eps(p) = delta K v0/(r D), D = (m r h - delta K) p^2 + m g h
    #   => eps(t) = delta K v0/(r (m r h - delta K) w1) sin(w1 t)       (tolerance 1e-10)
    # report's approximation: delta v0 ws/g sin(ws t), within O(delta) (tolerance 2 delta)
    delta, v0 = 1e-3, 400.0
    c = contribution("type1", {"name": "v", "acts_on": "velocity_step", "kind": "deterministic",
                               "value": "400 m/s"}, tuning={"mistuning": delta})
    w1 = math.sqrt(MGH / (MRH - delta * K))
    exact = delta * K * v0 / (R * (MRH - delta * K) * w1) * np.sin(w1 * TIMES)
    assert np.allclose(c.response[:, 0], exact, rtol=1e-10, atol=1e-18)
    approx = delta * v0 * WS / G * np.sin(WS * TIMES[:4])
    assert np.allclose(c.response[:4, 0], approx, rtol=2 * delta, atol=0)


def test_example2_lag_velocity_step_against_residues():
    # Report 4.21 Example 2, exact: eps(p) = K T p v0/(r (J_P T p^3 + m r h p^2 + m g h T p + m g h)),
    # an impulse response; expected from scipy.signal.residue (independent of our discretiser),
    # tolerance 1e-8. The report's approximation
    #   v0 T/r [exp(-ws^2 T t/2) cos(ws t) - exp(-t/(gamma T))]
    # holds to O(ws T) = 1e-3 (tolerance 3e-3 of the peak).
    T, v0 = 0.8, 400.0
    c = contribution("type2", {"name": "v", "acts_on": "velocity_step", "kind": "deterministic",
                               "value": "400 m/s"}, tuning={"lag": "0.8 s"})
    from scipy import signal

    r, p, _ = signal.residue([K * T * v0 / R, 0.0], [JP * T, MRH, MGH * T, MGH])
    exact = np.real(sum(ri * np.exp(pi * TIMES) for ri, pi in zip(r, p) if pi.real > -1e3))
    assert np.allclose(c.response[:, 0], exact, rtol=1e-8, atol=1e-14)
    report = v0 * T / R * (np.exp(-WS**2 * T * TIMES / 2) * np.cos(WS * TIMES))
    assert np.max(np.abs(c.response[:, 0] - report)) < 3e-3 * v0 * T / R


def test_resolver_constant_error_type1():
    # eps(p) = (J_P p^2 + m g h)/D * delta0/p = delta0 (gamma p^2 + ws^2)/(p (p^2 + ws^2))
    # => eps(t) = delta0 [1 - (1 - gamma) cos(ws t)]     (exact, 1e-10; note eps(0+) = gamma delta0)
    c = contribution("type1", {"name": "r", "acts_on": "resolver", "kind": "deterministic", "value": "5 arcsec"})
    d0 = 5 * math.pi / 180 / 3600
    assert np.allclose(c.response[:, 0], d0 * (1 - (1 - GAMMA) * np.cos(WS * TIMES)), rtol=1e-10, atol=0)


def test_gimbal_torque_type1():
    # eqs. 3.24, 3.27: chi = M1/(bJ (p^2 + 2 zeta beta p + beta^2)), eps = (J_P p^2 + mgh)/D chi, so for a constant M1
    # eps(p) = M1 (J_P p^2 + mgh) / (bJ p (m r h p^2 + mgh)(p^2 + 2 zeta beta p + beta^2))   (partial fractions, 1e-9)
    # ~ M1/(bJ beta^2) (1 - cos ws t): the report's "negligible by design" (4.32)
    c = contribution("type1", {"name": "g", "acts_on": "gimbal_torque", "kind": "deterministic", "value": "10 dyn*cm"})
    b, z, m1, ig = 100.0, 0.7, 1e-6, 1e-2
    num = np.array([JP, 0, MGH]) * m1 / ig
    den = np.polymul(np.polymul([1, 0], [MRH, 0, MGH]), [1, 2 * z * b, b * b])
    assert np.allclose(c.response[:, 0], inverse_laplace(num, den, TIMES), rtol=1e-9, atol=0)
    assert np.max(c.rms) < 2.1 * m1 / (ig * b * b)


def test_white_resolver_is_refused():
    from errbudget.errors import ModelError

    with pytest.raises(ModelError, match="infinite variance"):
        contribution("type1", {"name": "r", "acts_on": "resolver", "kind": "white", "value": "1 arcsec*s^0.5"})


def test_scheme_i_with_fast_float_matches_ideal_tuning():
    # Scheme (i): A(p) = H^2/(aJ p^2 + c p + k), k = H^2/K. A float much faster than Schuler
    # (tiny aJ and c) is an ideal tuning: the velocity-step error vanishes to O(c/k * ws).
    v = {"name": "v", "acts_on": "velocity_step", "kind": "deterministic", "value": "400 m/s"}
    fast = contribution("type2", v, gyro={"coupling": "i", "float_inertia": "1e-20 kg*m^2",
                                          "float_damping": "1e-18 N*m*s/rad", "angular_momentum": "1 kg*m^2/s"})
    assert np.max(np.abs(fast.rms)) < 1e-9
    # with a 1960 float (aJ = 1e-4 kg m^2, c = 0.1 N m s/rad, H = 0.01) the float is slower
    # than Schuler: no Schuler loop at all (the report's point about the Anschuetz scheme), so the
    # model is refused at build time instead of printing a 571 rad swing (docs/errata.md, 18).
    from errbudget.errors import ModelError

    with pytest.raises(ModelError, match=r"gyro\.coupling: scheme 'i' .* does not Schuler-tune"):
        contribution("type2", v, gyro={"coupling": "i"})


def test_loop_poles_are_schuler_and_lag():
    # D(p)(1 + pT) with T: roots ~ -1/(gamma T) and ws^2 T/2 damping of the Schuler pair (report 4.21)
    model = make("type1", [STEP], **BASE, tuning={"lag": "0.8 s"})
    poles = schuler_poles(model)
    fast = poles[np.argmin(poles.real)]
    assert fast.real == pytest.approx(-1 / (GAMMA * 0.8), rel=1e-6, abs=0)
    slow = poles[np.abs(poles) < 1]
    assert np.allclose(np.abs(slow.imag), WS, rtol=1e-6, atol=0)
    assert np.allclose(slow.real, -WS**2 * 0.8 / 2, rtol=1e-3, atol=0)
    assert loop_polynomials(model)["dn"][0] == pytest.approx(JP * 0.8)


def test_unstable_loop_is_an_input_error():
    # model files refuse |delta| >= 1 first; the loop check guards the library path: with delta = 2,
    # J_P + K(1 - delta) < 0 and D(p) has a real root in the right half-plane
    from dataclasses import replace

    from errbudget.errors import ModelError
    from errbudget.model.parameters import Tuning
    from errbudget.plant.singleaxis import build_plant

    model = replace(make("type1", [STEP], **BASE), tuning=Tuning(mistuning=2.0))
    with pytest.raises(ModelError, match=r"^tuning: the Schuler loop is unstable: pole at \+"):
        build_plant(model)


def test_plant_cache_keys_and_threads():
    """The cached plant is the one built afresh from the model's own sections; a change of a source's value
    shares it, a change of any plant section does not; threads building plants at once get them right."""
    import dataclasses
    import threading

    from errbudget.model.modelfile import resolve
    from errbudget.plant import lti, singleaxis

    base = resolve("type1-paper")
    varied = [dataclasses.replace(base, tuning=dataclasses.replace(base.tuning, mistuning=1e-4 * (k % 80 + 1)))
              for k in range(200)]     # 80 plants: more than the cache holds, most asked for two or three times

    def fresh(model):
        channels = [ch for ch in singleaxis.CHANNELS[model.mechanisation] if ch != "gyro_g_drift"]  # (no g-drift source)
        return lti.stack([singleaxis.channel_plant(model, ch) for ch in channels])

    errors: list = []

    def work(models):
        try:
            for m in models:
                got, want = singleaxis.build_plant(m), fresh(m)
                assert all(np.array_equal(getattr(got, k), getattr(want, k)) for k in "abcd"), m.tuning
        except Exception as exc:   # handed to the main thread
            errors.append(exc)

    threads = [threading.Thread(target=work, args=(varied[i::4],)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == [] and len(singleaxis.PLANTS) <= singleaxis.PLANT_CACHE_SIZE
    louder = dataclasses.replace(base, sources=tuple(dataclasses.replace(s, value=3 * s.value) for s in base.sources))
    assert singleaxis.build_plant(louder) is singleaxis.build_plant(base)
    heavier = dataclasses.replace(base, pendulum=dataclasses.replace(base.pendulum, unbalance=2 * base.pendulum.unbalance))
    assert singleaxis.build_plant(heavier) is not singleaxis.build_plant(base)
    assert not singleaxis.build_plant(base).a.flags.writeable
