"""The engine never fails on a legitimate model (issue 9): propagation against independent references.

Property test
-------------
:func:`test_budget_matches_independent_reference` draws models (mechanisations
``type1``, ``type2``, ``type1-3axis``, ``type2-3axis``; every source kind;
magnitudes, mistuning and correlation times across their valid ranges) and
output grids (random times up to 30 days, plus a pair 1 s apart straddling a
multiple of the Schuler period 2π/ω_s ≈ 5064 s), and asserts that the budget
runs and agrees with a reference to 1e-6 of the peak.

The reference is computed fresh at each time, never by stepping across the
output grid, in 40-digit arithmetic (mpmath), from the definitions

    x(t) = e^{F t} x0,      P(t) = e^{F t} P0 e^{Fᵀ t} + ∫_0^t e^{F s} W e^{Fᵀ s} ds,

evaluated as: a Taylor series on the short step h = t / 2^K (‖F‖₁ h <= 1e-3,
so 14 terms are exact to 40 digits), then K exact doublings
Φ(2h) = Φ(h)², Q(2h) = Q(h) + Φ(h) Q(h) Φ(h)ᵀ. A Van Loan block exponential or
scipy's expm cannot serve at any precision: the blocks contain e^{+|λ| t} with
|λ| up to 1e8 rad/s and t up to 2.6e6 s, and a float64 expm of the stiff F
perturbs the slow Schuler mode by ε·‖F‖·t ≈ 0.05 rad of phase. In 40 digits
the ~60 doublings lose at most ~18 digits, leaving > 20, so the reference is
exact for a 1e-6 test. It shares no code with errbudget (no scipy, no
errbudget.stochastic.discretize); only the model's F, W, H, x0, S0 are read from
:func:`errbudget.stochastic.sources.augment`.

The property tests evaluate the same definitions, with the same K, in exact integer arithmetic
(:func:`reference_block`: 640-bit block floating point, ~8 times cheaper than mpmath's matrices);
:func:`test_block_reference_equals_mpmath_reference` holds the two references together to 1e-15.

The commands that failed in issue 9 are run in ``tests/test_cli_robust.py``.

The number of examples is small by default (this file runs in a few seconds);
raise it with the environment variable ``ERRBUDGET_HYPOTHESIS_EXAMPLES``, e.g.
``ERRBUDGET_HYPOTHESIS_EXAMPLES=500 pytest tests/test_propagation_robust.py`` (the ``long``
profile of hypothesis_profiles.py). By default examples are derandomised, so CI cannot flake.
"""

from __future__ import annotations

import math

import mpmath as mp
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis_profiles import examples

from errbudget.alignment import budget_initial_condition
from errbudget.engine.budget import run_budget
from errbudget.stochastic.sources import initial_condition_system
from errbudget.stochastic.propagation import (PSD_ROUNDING_FACTOR, compress_factor, factor_step, propagate,
                                              psd_factor, psd_tolerance)
from errbudget.errors import NumericalError
from errbudget.plant.mechanisation import build_plant
from errbudget.model.modelfile import load_default, loads
from errbudget.stochastic.sources import augment

from modelhelpers import make

EXAMPLES = examples(8)
DAY = 86400.0

# ----------------------------------------------------------------------------- the independent reference


def _mp(a) -> mp.matrix:
    return mp.matrix(np.asarray(a, dtype=float).tolist())


def reference(f, w, h, x0, s0, t: float, dps: int = 40) -> tuple[np.ndarray, np.ndarray]:
    """Output mean H x(t) and variances diag(H P(t) Hᵀ) by Taylor short step + exact doubling in mpmath."""
    with mp.workdps(dps):
        n = f.shape[0]
        F, W, H = _mp(f), _mp(w), _mp(h)
        X0, S0 = _mp(np.reshape(x0, (n, 1))), _mp(s0) if np.size(s0) else mp.zeros(n, 1)
        norm = float(np.abs(f).sum(axis=0).max())
        k = max(0, math.ceil(math.log2(max(norm * t, 1e-300) / 1e-3))) if norm * t > 1e-3 else 0
        hh = mp.mpf(t) / mp.mpf(2) ** k
        # Phi(h) = sum (F h)^j / j!;  Q(h) = sum h^(j+1)/(j+1)! L^j(W),  L(X) = F X + X F'
        phi, term = mp.eye(n), mp.eye(n)
        q, lw = mp.zeros(n, n), W
        for j in range(1, 16):
            term = term * F * hh / j
            phi += term
        fact = hh
        for j in range(16):
            q += lw * fact
            lw = F * lw + lw * F.T
            fact = fact * hh / (j + 2)
        for _ in range(k):
            q = q + phi * q * phi.T          # Q(2h) = Q(h) + Phi(h) Q(h) Phi(h)'
            phi = phi * phi                  # Phi(2h) = Phi(h)^2
        x = phi * X0
        ps = phi * S0
        p = ps * ps.T + q
        mean = H * x
        cov = H * p * H.T
        return (np.array([float(mean[i]) for i in range(H.rows)]),
                np.array([float(cov[i, i]) for i in range(H.rows)]))


# The same definitions (Taylor short step, then K exact doublings) in exact integer arithmetic: each matrix
# is A·2^e with A a matrix of Python integers whose largest entry has BITS bits (block floating point),
# so every operation is exact but for the truncation of bits below 2^e, i.e. 2^-BITS of the matrix's
# largest entry: 640 bits are 190 digits, of which the ~60 doublings and the range of the entries of a
# matrix (< 1e40 here) leave > 100. The property tests use it (integer products in numpy object arrays
# cost ~1/8 of mpmath's); test_block_reference_equals_mpmath_reference checks it against reference().
BITS = 640


def _bf(a):
    """A float array as (integer matrix, exponent), exactly (every double is an integer times 2^e)."""
    a = np.atleast_2d(np.asarray(a, dtype=float))
    parts = [math.frexp(float(x)) for x in a.flat]
    ints = [int(m * 2.0**53) for m, _ in parts]
    exps = [e - 53 for (_, e), i in zip(parts, ints) if i]
    e0 = min(exps) if exps else 0
    out = np.array([i << (e - 53 - e0) if i else 0 for i, (_, e) in zip(ints, parts)], dtype=object)
    return _norm(out.reshape(a.shape), e0)


def _norm(a, e):
    """Shift so that the largest entry has exactly BITS bits (bits below 2^e are cut: floor)."""
    top = max(abs(int(x)).bit_length() for x in a.flat)
    if top == 0:
        return a, 0
    shift = top - BITS
    return (a >> shift if shift > 0 else a << -shift), e + shift


def _mul(x, y):
    return _norm(x[0].dot(y[0]), x[1] + y[1])


def _add(x, y):
    if not any(x[0].flat):
        return y
    if not any(y[0].flat):
        return x
    e = max(x[1], y[1])   # keep the larger matrix's precision: the smaller one loses bits below 2^e
    return _norm((x[0] >> (e - x[1])) + (y[0] >> (e - y[1])), e)


def _scale(x, num: int, den: int, exp: int):
    """x * num / den * 2^exp (num, den positive integers)."""
    return _norm((x[0] * num) // den, x[1] + exp)


def _t(x):
    return x[0].T.copy(), x[1]


def _float(x, i, j) -> float:
    return math.ldexp(float(int(x[0][i, j])), x[1])


def reference_block(f, w, h, x0, s0, t: float) -> tuple[np.ndarray, np.ndarray]:
    """:func:`reference` in block floating point of BITS bits (see above); same step count K."""
    n = f.shape[0]
    F, W, H = _bf(f), _bf(w), _bf(h)
    X0 = _bf(np.reshape(x0, (n, 1)))
    S0 = _bf(s0) if np.size(s0) else (np.zeros((n, 1), dtype=object), 0)
    norm = float(np.abs(f).sum(axis=0).max())
    k = max(0, math.ceil(math.log2(max(norm * t, 1e-300) / 1e-3))) if norm * t > 1e-3 else 0
    tm, te = math.frexp(float(t))
    hm, he = int(tm * 2.0**53), te - 53 - k          # h = t / 2^K = hm 2^he exactly
    eye = _norm(np.identity(n, dtype=int).astype(object), 0)
    # Phi(h) = sum (F h)^j / j!;  Q(h) = sum h^(j+1)/(j+1)! L^j(W),  L(X) = F X + X F'
    phi, term = eye, eye
    for j in range(1, 16):
        term = _scale(_mul(term, F), hm, j, he)
        phi = _add(phi, term)
    q, lw, Ft = (np.zeros((n, n), dtype=object), 0), W, _t(F)
    for j in range(16):
        q = _add(q, _scale(lw, hm ** (j + 1), math.factorial(j + 1), he * (j + 1)))
        lw = _add(_mul(F, lw), _mul(lw, Ft))
    for _ in range(k):
        q = _add(q, _mul(_mul(phi, q), _t(phi)))   # Q(2h) = Q(h) + Phi(h) Q(h) Phi(h)'
        phi = _mul(phi, phi)                       # Phi(2h) = Phi(h)^2
    x = _mul(phi, X0)
    ps = _mul(phi, S0)
    p = _add(_mul(ps, _t(ps)), q)
    mean = _mul(H, x)
    cov = _mul(_mul(H, p), _t(H))
    return (np.array([_float(mean, i, 0) for i in range(h.shape[0])]),
            np.array([_float(cov, i, i) for i in range(h.shape[0])]))


# ----------------------------------------------------------------------------- strategies

KINDS = ("deterministic", "random_constant", "white", "random_walk", "gauss_markov")
MECHS = ("type1", "type2", "type1-3axis", "type2-3axis")
# magnitude of each kind per channel, as (unit, log10 range)
UNITS = {("float_torque", "deterministic"): "deg/h", ("float_torque", "random_constant"): "deg/h",
         ("float_torque", "white"): "deg/sqrt(h)", ("float_torque", "random_walk"): "deg/h/sqrt(h)",
         ("float_torque", "gauss_markov"): "deg/h",
         ("pendulum_torque", "deterministic"): "dyn*cm", ("pendulum_torque", "random_constant"): "dyn*cm",
         ("pendulum_torque", "white"): "dyn*cm*sqrt(s)", ("pendulum_torque", "random_walk"): "dyn*cm/sqrt(s)",
         ("pendulum_torque", "gauss_markov"): "dyn*cm"}
SCHULER = 2 * math.pi * math.sqrt(6.4e6 / 9.8)    # 2 pi / omega_s of the test models, s


@st.composite
def models(draw):
    mech = draw(st.sampled_from(MECHS))
    kind = draw(st.sampled_from(KINDS))
    channel = draw(st.sampled_from(("float_torque", "pendulum_torque")))
    magnitude = 10.0 ** draw(st.floats(-4, 1))
    sign = -1.0 if kind == "deterministic" and draw(st.booleans()) else 1.0
    src = {"name": "s", "acts_on": channel, "kind": kind, "value": f"{sign * magnitude!r} {UNITS[channel, kind]}"}
    if kind == "gauss_markov":
        src["correlation_time"] = f"{10.0 ** draw(st.floats(1, 6))!r} s"
    if "3axis" in mech:
        src["axis"] = "z" if channel == "float_torque" else draw(st.sampled_from(("x", "y")))
    sections = {"earth": {"radius": "6.4e6 m", "gravity": "9.8 m/s^2"}}
    if draw(st.booleans()):
        sections["tuning"] = {"mistuning": draw(st.floats(-0.5, 0.5))}
    return make(mech, [src], **sections)


@st.composite
def grids(draw):
    raw = draw(st.lists(st.floats(1.0, 30 * DAY), min_size=1, max_size=3))
    k = draw(st.integers(1, int(30 * DAY / SCHULER) - 1))
    pair = [math.floor(k * SCHULER), math.floor(k * SCHULER) + 1.0]   # 1 s apart, straddling k periods
    grid = np.unique(np.round(np.array(raw + pair), 3))
    if draw(st.booleans()):   # nanosecond-to-millisecond first steps (as the peak search's grid has)
        first = 10.0 ** draw(st.floats(-9, -3))
        grid = np.concatenate([[first, first * draw(st.floats(1.5, 20))], grid])
    return grid


@st.composite
def run_grids(draw):
    """A long run of equal steps (propagated as sums of squared responses) between irregular points."""
    step = draw(st.floats(1.0, 2000.0))
    start = draw(st.floats(0.0, 3 * DAY))
    count = draw(st.integers(40, 400))
    head = [10.0 ** draw(st.floats(-9, 0))] if draw(st.booleans()) else []
    run = start + step * np.arange(1, count + 1)
    tail = [run[-1] + draw(st.floats(0.001, 5000.0))]
    return np.unique(np.concatenate([head, [start] if start > 0 else [], run, tail]))


@settings(max_examples=EXAMPLES,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(model=models(), times=grids())
def test_budget_matches_independent_reference(model, times):
    result = run_budget(model, times)              # must not raise
    row = result.contributions[0]
    system = augment(build_plant(model), model.sources[0])
    s0 = system.initial_factor()
    ref = np.empty_like(row.rms)
    for i, t in enumerate(times):
        mean, var = reference_block(system.f, system.w, system.h, system.x0, s0, float(t))
        ref[i] = np.sqrt(mean**2 + np.clip(var, 0.0, None))
    peak = float(np.max(ref))
    assert np.all(np.isfinite(row.rms)) and np.all(row.rms >= 0)
    assert np.max(np.abs(row.rms - ref)) <= 1e-6 * peak, (model.mechanisation, model.sources[0], times)
    if row.response is not None:
        assert np.max(np.abs(np.abs(row.response) - ref)) <= 1e-6 * peak


@settings(max_examples=EXAMPLES,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(model=models(), times=run_grids(), pick=st.lists(st.floats(0, 1), min_size=2, max_size=3))
def test_long_uniform_runs_match_independent_reference(model, times, pick):
    """The piecewise path (runs of equal steps as sums of squares, the rest step by step), checked at the
    end and at drawn points of the grid against the reference evaluated at those times alone."""
    row = run_budget(model, times).contributions[0]
    system = augment(build_plant(model), model.sources[0])
    s0 = system.initial_factor()
    idx = sorted({times.size - 1, *(int(u * (times.size - 1)) for u in pick)})
    ref = np.empty((len(idx), row.rms.shape[1]))
    for j, i in enumerate(idx):
        mean, var = reference_block(system.f, system.w, system.h, system.x0, s0, float(times[i]))
        ref[j] = np.sqrt(mean**2 + np.clip(var, 0.0, None))
    peak = float(np.max(row.rms))
    assert np.all(np.isfinite(row.rms)) and np.all(row.rms >= 0)
    assert np.max(np.abs(row.rms[idx] - ref)) <= 1e-6 * max(peak, float(np.max(ref))), (model.sources[0], idx)


@pytest.mark.parametrize("mech, kind, channel, t", [
    ("type1", "deterministic", "float_torque", 30 * DAY),
    ("type1", "random_constant", "pendulum_torque", math.floor(3 * SCHULER) + 1.0),
    ("type2", "white", "float_torque", 2.5e-7),
    ("type1-3axis", "random_walk", "float_torque", 7 * DAY + 0.5),
    ("type2-3axis", "gauss_markov", "pendulum_torque", 20 * DAY),
])
def test_block_reference_equals_mpmath_reference(mech, kind, channel, t):
    """The two references (40-digit mpmath; 640-bit block floating point) agree to 1e-15 of the peak."""
    src = {"name": "s", "acts_on": channel, "kind": kind, "value": f"0.3 {UNITS[channel, kind]}"}
    if kind == "gauss_markov":
        src["correlation_time"] = "3000 s"
    if "3axis" in mech:
        src["axis"] = "z" if channel == "float_torque" else "x"
    model = make(mech, [src], earth={"radius": "6.4e6 m", "gravity": "9.8 m/s^2"}, tuning={"mistuning": 0.1})
    system = augment(build_plant(model), model.sources[0])
    args = (system.f, system.w, system.h, system.x0, system.initial_factor(), float(t))
    (m1, v1), (m2, v2) = reference(*args), reference_block(*args)
    rms = np.sqrt(m1**2 + v1)
    assert np.all(rms > 0)
    assert np.max(np.abs(m1 - m2)) <= 1e-15 * np.max(rms) and np.max(np.abs(v1 - v2)) <= 1e-15 * np.max(rms) ** 2


# ----------------------------------------------------------------------------- closed form, dense grid


def test_constant_drift_default_model_closed_form_to_30_days():
    """eps(t) = d [t - (1 - gamma) sin(ws t)/ws] for a constant drift d (report eq. 3.38; test_singleaxis.py).

    The default type-1 model, r = 6.4e6 m, g = 9.8 m/s², gamma = J_P/(m r h); the platform loop is
    fast (poles near 100 rad/s) and settles within a second, after which the closed form holds to
    rounding. Dense grid to 30 days plus the pairs 1 s apart around every Schuler multiple.
    """
    base = load_default()
    d = 0.01 * math.pi / 180 / 3600
    model = make("type1", [{"name": "d", "acts_on": "float_torque", "kind": "deterministic", "value": "0.01 deg/h"}],
                 earth={"radius": f"{base.earth.radius!r} m", "gravity": f"{base.earth.gravity!r} m/s^2"},
                 pendulum={"unbalance": f"{base.pendulum.unbalance!r} kg*m",
                           "moment_of_inertia": f"{base.pendulum.moment_of_inertia!r} kg*m^2"})
    ws = math.sqrt(base.earth.gravity / base.earth.radius)
    gamma = base.pendulum.moment_of_inertia / (base.pendulum.unbalance * base.earth.radius)
    period = 2 * math.pi / ws
    awkward = np.concatenate([[math.floor(k * period), math.floor(k * period) + 1.0]
                              for k in range(1, int(30 * DAY / period))])
    t = np.unique(np.concatenate([np.arange(60.0, 30 * DAY + 1, 60.0), awkward]))
    row = run_budget(model, t).contributions[0]
    expected = d * (t - (1 - gamma) * np.sin(ws * t) / ws)
    peak = float(np.max(np.abs(expected)))
    assert np.max(np.abs(row.response[:, 0] - expected)) <= 1e-10 * peak
    assert np.max(np.abs(row.rms[:, 0] - np.abs(expected))) <= 1e-10 * peak


def test_random_constant_is_a_response_not_a_covariance():
    """sigma |h x(t)| exactly: the random constant's rms equals the deterministic response with value sigma."""
    t = np.array([5077.0, 5078.0, 10154.0, 10155.0, 30 * DAY])
    rows = []
    for kind in ("deterministic", "random_constant"):
        model = make("type1", [{"name": "g", "acts_on": "float_torque", "kind": kind, "value": "0.02 deg/h"}])
        rows.append(run_budget(model, t).contributions[0])
    # sqrt(x^2) and |x| differ by at most one rounding
    np.testing.assert_allclose(rows[1].rms, np.abs(rows[0].response), rtol=4e-16, atol=0)


# ----------------------------------------------------------------------------- tolerance


def test_rounding_sized_negative_variance_is_zero():
    # an initial state whose variance is -1e-30 against a scale of 1: rounding, so zero
    p0 = np.diag([1.0, -1e-30])
    factor = psd_factor(p0)
    assert factor.shape == (2, 1)
    np.testing.assert_allclose(factor @ factor.T, np.diag([1.0, 0.0]), rtol=0, atol=1e-300)
    pr = propagate(np.zeros((2, 2)), np.zeros((2, 2)), np.eye(2), np.zeros(2), p0, [1.0, 2.0])
    assert np.all(pr.var[:, 1] == 0.0) and np.all(pr.var[:, 0] == 1.0)
    # a correlation that overshoots by rounding: [[1, 1+e], [1+e, 1]] is rank one up to tau
    e = 10 * np.finfo(float).eps
    assert psd_factor([[1.0, 1.0 + e], [1.0 + e, 1.0]]).shape == (2, 1)


@settings(max_examples=examples(40), deadline=None)
@given(exponents=st.lists(st.floats(-30, 0), min_size=3, max_size=8), seed=st.integers(0, 2**32 - 1),
       noise=st.floats(0, 4))
def test_rank_one_with_rounding_noise_below_the_small_variances_is_psd(exponents, seed, noise):
    """Q_d over a nanosecond step is g gᵀ up to rounding: states whose variances lie below the rounding
    level of M get noise entries whose "correlations" exceed 1. M is PSD up to rounding: factored, not
    refused, and the factor reproduces M to its own rounding level (the 1e-23 failure of a peak search
    over 0..24 h on the three-axis models)."""
    g = np.array([10.0 ** e for e in exponents])
    m = np.outer(g, g)
    rng = np.random.default_rng(seed)
    e = rng.standard_normal(m.shape)
    m = m + noise * np.finfo(float).eps * np.linalg.norm(m, 2) * 0.5 * (e + e.T) / m.shape[0]
    lf = psd_factor(m)
    assert np.linalg.norm(lf @ lf.T - m, 2) <= 2 * psd_tolerance(m)


def test_indefinite_beyond_rounding_is_refused_on_its_own_scale():
    g = np.array([1.0, 1e-20, 1e-30])
    for u in ([0.0, 1.0, 0.0], [0.0, 0.6, 0.8]):   # negative variance 1e-9, beyond tau = 7e-13
        m = np.outer(g, g) - 1e-9 * np.outer(u, u)
        with pytest.raises(NumericalError, match="not positive semi-definite"):
            psd_factor(m)
    m = np.outer(g, g) + 1e-9 * np.outer([0.0, 1.0, 0.0], [0.0, 1.0, 0.0])
    m[1, 2] = m[2, 1] = 1e-3   # |correlation| far above 1, and an eigenvalue of -1e-3
    with pytest.raises(NumericalError, match="not positive semi-definite"):
        psd_factor(m)


def test_tolerance_is_the_documented_one():
    m = np.diag([4.0, 1.0, 0.0])
    assert psd_tolerance(m) == pytest.approx(PSD_ROUNDING_FACTOR * 3 * np.finfo(float).eps * 4.0, rel=1e-12, abs=0)
    tau = psd_tolerance(m)
    assert psd_factor(np.diag([4.0, 1.0, -0.5 * tau])).shape == (3, 2)
    with pytest.raises(NumericalError, match="not positive semi-definite"):
        psd_factor(np.diag([4.0, 1.0, -2 * tau]))


def test_indefinite_initial_covariance_is_a_numerical_error():
    model = load_default()
    plant = build_plant(model)
    with pytest.raises(NumericalError, match="not positive semi-definite"):
        initial_condition_system(plant, plant.states[:2], [[1e-8, 2e-8], [2e-8, 1e-8]])
    with pytest.raises(NumericalError, match="not positive semi-definite"):
        propagate(np.zeros((2, 2)), np.zeros((2, 2)), np.eye(2), np.zeros(2), [[1.0, 2.0], [2.0, 1.0]], [1.0])


def test_non_finite_and_asymmetric_are_numerical_errors():
    with pytest.raises(NumericalError, match="not finite"):
        psd_factor([[np.nan, 0.0], [0.0, 1.0]])
    with pytest.raises(NumericalError, match="not symmetric"):
        psd_factor([[1.0, 0.5], [0.0, 1.0]])


def test_unstable_loop_with_random_source_names_what_to_change():
    f = np.array([[0.0, 1.0], [1e-4, 0.0]])     # poles +-1e-2 rad/s
    w = np.diag([0.0, 1.0])
    with pytest.raises(NumericalError, match=r"unstable \(pole at \+0\.01.*make the loop stable.*mistuning"):
        propagate(f, w, np.eye(2), np.zeros(2), np.zeros((2, 2)), [10.0])
    # a deterministic input through the same loop is a response: no error
    pr = propagate(f, np.zeros((2, 2)), np.eye(2), [1.0, 0.0], None, [10.0])
    assert np.all(np.isfinite(pr.mean))


def test_overflow_is_a_numerical_error():
    f = np.array([[1.0]])
    with np.errstate(over="ignore", invalid="ignore"), pytest.raises(NumericalError, match="overflow"):
        propagate(f, np.zeros((1, 1)), np.eye(1), [1.0], None, [1e3, 2e3])


def test_growth_allowance_admits_that_rate_and_no_more():
    f = np.array([[0.0, 1.0], [1e-4, 0.0]])     # poles +-1e-2 rad/s
    w = np.diag([0.0, 1.0])
    pr = propagate(f, w, np.eye(2), np.zeros(2), np.zeros((2, 2)), [10.0], growth_allowance=1e-2)
    def rhs(p):                                   # the independent recursion: classical Runge-Kutta on
        return f @ p + p @ f.T + w                # P' = F P + P F' + W, 1000 steps of 0.01 s (error ~1e-15)
    p, h = np.zeros((2, 2)), 0.01
    for _ in range(1000):
        k1 = rhs(p)
        k2 = rhs(p + h / 2 * k1)
        k3 = rhs(p + h / 2 * k2)
        p = p + h / 6 * (k1 + 2 * k2 + 2 * k3 + rhs(p + h * k3))
    np.testing.assert_allclose(pr.cov[0], p, rtol=1e-10)
    with pytest.raises(NumericalError, match=r"unstable \(pole at \+0\.01"):
        propagate(f, w, np.eye(2), np.zeros(2), np.zeros((2, 2)), [10.0], growth_allowance=0.99e-2)


def test_a_north_velocity_on_a_frozen_track_is_not_an_instability():
    """Type 2, three axes, 12 kn on course 45 deg at 41.4 N, undamped (lag 0): the frozen-track plant has the
    growth L' tan L / 2 of docs/three-axis.md (the closed form, from speed, course, latitude and radius here),
    an artefact of freezing tan L; with random sources the budget ran into 'the loop is unstable', exit 3.
    It runs, and a budget heading south (the east state's +|L' tan L|) too: over 3 h, the budget being a
    voyage (one plant per latitude step, 74 and 99 segments here, each checked) whose stability check is made
    on every segment's loop before any propagation, so that without the allowance both courses are refused
    at 1 h as at 26 h (the day-long voyage against a reference: test_voyage.py, test_voyage_cli.py)."""
    speed, lat, radius = 12 * 1852 / 3600, math.radians(41.4), 6378137.0
    for course in (45.0, 200.0):
        text = "\n".join([
            'name = "ferry"', 'mechanisation = "type2-3axis"',
            "[earth]", f'radius = "{radius} m"', 'gravity = "9.8 m/s^2"', 'latitude = "41.4 deg"',
            "[tuning]", "mistuning = 2e-4", 'lag = "0 s"',
            "[gyro]", 'coupling = "iii"',
            "[motion]", f'speed = "{speed} m/s"', f'course = "{course} deg"',
            "[[sources]]", 'name = "bias"', 'acts_on = "float_torque"', 'axis = "x"', 'kind = "random_constant"',
            'value = "0.005 deg/h"',
            "[[sources]]", 'name = "drift"', 'acts_on = "float_torque"', 'axis = "y"', 'kind = "white"',
            'value = "0.001 deg/sqrt(h)"', ""])
        model = loads(text, source="ferry.toml")
        ldot_tan = speed * math.cos(math.radians(course)) / radius * math.tan(lat)
        plant = build_plant(model)
        assert plant.growth_allowance == pytest.approx(abs(ldot_tan), rel=1e-9)
        growth = max(np.linalg.eigvals(plant.a).real)
        assert growth > 0 and growth <= abs(ldot_tan) * (1 + 1e-9)
        if course == 45.0:
            assert growth == pytest.approx(ldot_tan / 2, rel=1e-6)      # the 24-hour pair's
        result = run_budget(model, [3600.0, 10800.0])
        assert np.all(np.isfinite(result.total_rms)) and np.all(result.total_rms > 0)


@settings(max_examples=examples(30), deadline=None)
@given(mechanisation=st.sampled_from(["type1-3axis", "type2-3axis"]), speed=st.floats(0.0, 300.0),
       course=st.floats(0.0, 360.0), latitude=st.floats(-70.0, 70.0).filter(lambda x: abs(x) > 1.0),
       mistuning=st.sampled_from([0.0, 1e-4, -1e-3, 1e-3]), lag=st.sampled_from(["0 s", "0.01 s", "0.1 s"]))
def test_moving_three_axis_models_with_random_sources_run(mechanisation, speed, course, latitude, mistuning, lag):
    """Over vehicles, headings, latitudes and tunings: the frozen-track plant grows by no more than
    |L' tan L| (from speed, course, latitude and the sphere's radius, here), and a budget of a random constant
    runs, from rest and from the alignment's covariance (``--aligned``). Before the allowance about a third
    of such models ended in 'the loop is unstable' (exit 3); the aligned budget did so later still, until its
    initial-condition system carried the allowance too."""
    text = "\n".join([
        'name = "v"', f'mechanisation = "{mechanisation}"', "[earth]", f'latitude = "{latitude!r} deg"',
        "[tuning]", f"mistuning = {mistuning!r}", f'lag = "{lag}"',
        "[motion]", f'speed = "{speed!r} m/s"', f'course = "{course!r} deg"',
        "[alignment]", 'duration = "60 s"',       # (a short alignment: its covariance is all --aligned needs)
        "[[sources]]", 'name = "bias"', 'acts_on = "float_torque"', 'axis = "z"', 'kind = "random_constant"',
        'value = "0.01 deg/h"', ""])
    model = loads(text, source="v.toml")
    radius = model.earth.radius
    ldot_tan = speed * math.cos(math.radians(course)) / radius * math.tan(math.radians(latitude))
    plant = build_plant(model)
    assert plant.growth_allowance == pytest.approx(abs(ldot_tan), rel=1e-9, abs=1e-300)
    ev = np.linalg.eigvals(plant.a)
    assert max(ev.real) <= max(1e-9 * max(abs(ev)), 1e-12) + abs(ldot_tan) * (1 + 1e-6)
    # the start point's plant for the day (frozen=True, the frozen-coefficient model): the
    # budget follows the track instead (a voyage, tests/test_voyage.py), which at 300 m/s may reach a pole
    result = run_budget(model, [3600.0, 86400.0], frozen=True)
    assert np.all(np.isfinite(result.total_rms)) and np.all(result.total_rms >= 0)
    aligned_model, initial = budget_initial_condition(model)
    aligned = run_budget(aligned_model, [3600.0, 86400.0], initial_condition=initial, frozen=True)
    assert np.all(np.isfinite(aligned.total_rms)) and np.all(aligned.total_rms > 0)


def test_overflow_names_the_first_time_that_overflowed():
    # pinned by mutation testing (docs/testing.md): x = e^t passes the largest double (e^709.78) between
    # t = 700 s and 800 s, so the error names 800 s, not the grid's end
    f = np.array([[1.0]])
    with np.errstate(over="ignore", invalid="ignore"), pytest.raises(NumericalError, match=r"at t = 800 s"):
        propagate(f, np.zeros((1, 1)), np.eye(1), [1.0], None, [100.0 * k for k in range(1, 11)])


def test_compress_factor_keeps_the_covariance_and_the_plain_columns():
    """The one QR compression (also the closed loop's): S S' is unchanged, the kept columns untouched."""
    rng = np.random.default_rng(3)            # any seed: the identities below hold for every matrix
    s = rng.standard_normal((4, 11)) * np.array([[1e-9], [1.0], [1e6], [1e-3]])
    out = compress_factor(s, keep=2)
    assert out.shape == (4, 6)
    np.testing.assert_array_equal(out[:, :2], s[:, :2])
    p = s[:, 2:] @ s[:, 2:].T                 # P = S S', formed directly
    q = out[:, 2:] @ out[:, 2:].T
    np.testing.assert_allclose(q, p, rtol=1e-12, atol=1e-14 * np.abs(p).max())
    np.testing.assert_allclose(np.diag(q), np.diag(p), rtol=1e-12)   # state by state, scale kept
    narrow = s[:, :5]
    assert compress_factor(narrow, keep=1) is narrow                 # n columns or fewer: as it is
    # a deferred step only appends: [Phi S, L]
    phi, lq = rng.standard_normal((4, 4)), rng.standard_normal((4, 3))
    np.testing.assert_array_equal(factor_step(phi, s, lq, keep=2, defer=True), np.hstack([phi @ s, lq]))


def test_a_time_grid_out_of_order_is_refused_naming_the_times():
    from errbudget.errors import InputError
    from errbudget.stochastic.propagation import check_times

    with pytest.raises(InputError, match=r"strictly increasing times, found \[60.0, 30.0\]") as exc:
        check_times([60.0, 30.0])
    assert exc.value.field == "times"
