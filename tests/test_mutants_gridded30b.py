"""Tests written for the surviving mutants of the full mutmut run of stochastic/gridded.py (GridPass,
StatesAt, _start, _unit_noise, grid_rms).

Oracles: the per-step recursion of the exact discretisation written here, ``x_{k+1} = Φ x_k``,
``P_{k+1} = Φ P_k Φᵀ + Q_d``, with ``Φ = expm(F dt)`` and Q_d by Van Loan's block exponential, both from
scipy.linalg.expm (an implementation independent of errbudget's Padé and doubling); the scalar closed
form of x' = -k x + w, ``P(t) = e^{-2kt} P0 + q/(2k) (1 - e^{-2kt})``; an output orthogonal to a rank-one
initial covariance has variance exactly 0; and the documented contracts: the exact messages (the
caller's ``what`` at their head, "source" by default), the ``outputs`` rows selected, the shape of an
empty StatesAt, ``KEEP_POINTS`` (beyond, ``GridPass.states`` gives None), and ``states_at`` evaluating
from the pass's own states (its RMS at dt = 0 is the pass's RMS at that grid time).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm

from errbudget.errors import NumericalError
from errbudget.model.modelfile import resolve
from errbudget.plant.mechanisation import build_plant
from errbudget.stochastic.gridded import KEEP_POINTS, GridPass, StatesAt, grid_rms
from errbudget.stochastic.propagation import MIN_UNIFORM_RUN
from errbudget.stochastic.sources import SourceSystem, augment

# a stable, non-normal 2-state loop (Φ is not symmetric and does not commute with P0)
F2 = np.array([[-0.3, 1.2], [-0.4, -0.1]])
W2 = np.array([[0.5, 0.2], [0.2, 0.3]])
P02 = np.array([[2.0, 0.7], [0.7, 1.0]])
X02 = np.array([0.4, -1.1])
H2 = np.array([[1.0, 0.0], [0.5, -2.0]])


def _system(f, w, h, x0, p0, *, p0_factor=None, w_unit=None, scale=1.0, deterministic=False) -> SourceSystem:
    n = np.shape(f)[0]
    return SourceSystem(f=np.asarray(f, dtype=float), w=np.asarray(w, dtype=float), h=np.asarray(h, dtype=float),
                        x0=np.asarray(x0, dtype=float), p0=np.asarray(p0, dtype=float),
                        states=tuple(f"s{i}" for i in range(n)), deterministic=deterministic,
                        growth_allowance=0.0, p0_factor=p0_factor, w_unit=w_unit, noise_scale=scale)


def _step(f, w, dt):
    """Φ = expm(F dt) and Q_d by Van Loan, expm([[-F, W], [0, Fᵀ]] h) = [[., E12], [0, E22]], Q_h = E22ᵀ E12,
    over sub-steps h <= 1 s (Van Loan's e^{-F h} would lose every digit over a long step), composed by the
    same recursion P <- Φ_h P Φ_hᵀ + Q_h."""
    n = f.shape[0]
    if dt == 0:
        return np.eye(n), np.zeros((n, n))
    pieces = max(1, int(np.ceil(dt)))
    h = dt / pieces
    m = np.zeros((2 * n, 2 * n))
    m[:n, :n], m[:n, n:], m[n:, n:] = -f * h, w * h, f.T * h
    e = expm(m)
    phi_h, q_h = expm(f * h), e[n:, n:].T @ e[:n, n:]
    phi, qd = np.eye(n), np.zeros((n, n))
    for _ in range(pieces):
        phi, qd = phi_h @ phi, phi_h @ qd @ phi_h.T + q_h
    return phi, qd


def _recursion(f, w, x0, p0, times):
    """Mean and covariance at each time: x_{k+1} = Φ x_k, P_{k+1} = Φ P_k Φᵀ + Q_d, from (x0, P0) at t = 0."""
    x, p, t_prev, means, covs = np.asarray(x0, float), np.asarray(p0, float), 0.0, [], []
    steps = {}
    for t in times:
        dt = float(t - t_prev)
        if dt not in steps:
            steps[dt] = _step(f, w, dt)
        phi, qd = steps[dt]
        x, p, t_prev = phi @ x, phi @ p @ phi.T + qd, t
        means.append(x)
        covs.append(p)
    return np.array(means), np.array(covs)


def _rms(h, means, covs):
    """(T, p): sqrt(mean² + diag(H P Hᵀ))."""
    return np.sqrt((means @ h.T) ** 2 + np.einsum("pn,tnm,pm->tp", h, covs, h))


def _grid():
    """Irregular points, a run of MIN_UNIFORM_RUN + 8 steps of 2 s, then a run of steps of 5 s at once, then
    irregular points again (every time a multiple of 1/4 s: the steps are exact)."""
    runs = MIN_UNIFORM_RUN + 8
    first = 1.25 + 2.0 * np.arange(1, runs + 1)
    second = first[-1] + 5.0 * np.arange(1, runs + 1)
    return np.concatenate([[0.0, 0.5, 1.25], first, second, second[-1] + np.array([0.25, 1.75])])


# ----------------------------------------------------------------------------- _unit_noise, _start

def test_a_system_without_a_unit_intensity_or_an_initial_factor_follows_the_exact_recursion():
    """w_unit None (the noise is ``w`` itself, scale 1) and p0_factor None (the initial covariance is the
    matrix ``p0``): the RMS on a grid of irregular points and runs is the per-step recursion's, and so is
    StatesAt's."""
    system = _system(F2, W2, H2, X02, P02)
    t = _grid()
    want = _rms(H2, *_recursion(F2, W2, X02, P02, t))
    got = grid_rms([("s", system)], t)[:, :, 0]
    np.testing.assert_allclose(got, want, rtol=1e-10)
    at = StatesAt([("s", system)], 3.0).rms(np.array([0.0, 0.7, 6.0]))[:, :, 0]
    np.testing.assert_allclose(at, _rms(H2, *_recursion(F2, W2, X02, P02, [3.0, 3.7, 9.0])), rtol=1e-10)


def test_states_at_carries_an_initial_covariance_matrix_over_t_lo():
    """StatesAt at t_lo > 0 of a system whose initial covariance is a matrix (no factor), no noise:
    P(t) = Φ P0 Φᵀ with Φ = expm(F t), not symmetric (Φ P0 Φ differs)."""
    system = _system(F2, np.zeros((2, 2)), H2, np.zeros(2), P02, w_unit=np.zeros((2, 2)), scale=0.0)
    dts = np.array([0.0, 1.5])
    got = StatesAt([("s", system)], 4.0).rms(dts)[:, :, 0]
    want = []
    for t in 4.0 + dts:
        phi = expm(F2 * t)
        want.append(np.sqrt(np.diag(H2 @ phi @ P02 @ phi.T @ H2.T)))
    np.testing.assert_allclose(got, np.array(want), rtol=1e-10)


# ----------------------------------------------------------------------------- outputs

def test_the_outputs_wanted_are_the_rows_given():
    """outputs=[1]: grid_rms, GridPass.states_at(...).rms and StatesAt(...).rms give only row 1 (shape
    (.., 1, S)), equal to that row of the recursion's RMS."""
    w_unit = W2 / 4.0
    system = _system(F2, W2, H2, X02, P02, w_unit=w_unit, scale=2.0)
    systems = [("s", system)]
    t = _grid()
    want = _rms(H2, *_recursion(F2, W2, X02, P02, t))
    got = grid_rms(systems, t, outputs=[1])
    assert got.shape == (t.size, 1, 1)
    np.testing.assert_allclose(got[:, 0, 0], want[:, 1], rtol=1e-10)
    dts = np.array([0.0, 0.6])
    pass_ = GridPass(systems, t, outputs=[1])
    for index in (2, 10, t.size - 1):
        at = pass_.states_at(index, outputs=[1]).rms(dts)
        assert at.shape == (2, 1, 1)
        ref = _rms(H2, *_recursion(F2, W2, X02, P02, t[index] + dts))
        np.testing.assert_allclose(at[:, 0, 0], ref[:, 1], rtol=1e-10)
    direct = StatesAt(systems, 7.5, outputs=[1]).rms(dts)
    assert direct.shape == (2, 1, 1)
    np.testing.assert_allclose(direct[:, 0, 0], _rms(H2, *_recursion(F2, W2, X02, P02, 7.5 + dts))[:, 1],
                               rtol=1e-10)


# ----------------------------------------------------------------------------- messages

UNSTABLE = ("the loop is unstable (pole at +0.2+0j rad/s) and driven by a random source, whose variance then "
            "grows without bound; make the loop stable (check [tuning] mistuning, [pendulum], [gyro], "
            "[platform]) or remove the source")


def test_an_unstable_random_system_is_refused_naming_the_callers_what_or_source():
    system = _system([[0.2]], [[1.0]], [[1.0]], [0.0], [[0.0]], w_unit=np.array([[1.0]]))
    with pytest.raises(NumericalError) as exc:
        grid_rms([("g", system)], np.arange(1.0, 5.0), what="row gyro")
    assert str(exc.value) == f"row gyro 'g': {UNSTABLE}"
    with pytest.raises(NumericalError) as exc:
        GridPass([("g", system)], np.arange(1.0, 5.0))
    assert str(exc.value) == f"source 'g': {UNSTABLE}"


def test_an_overflowing_deterministic_response_is_refused_with_the_exact_message():
    """A deterministic source on an unstable loop (not refused: no random input) grows as e^{0.5 t}: past
    t = 1420 s its square overflows. GridPass names the caller's ``what``; StatesAt the time t_lo."""
    system = _system([[0.5]], [[0.0]], [[1.0]], [1.0], [[0.0]], deterministic=True)
    with np.errstate(over="ignore", invalid="ignore"):
        with pytest.raises(NumericalError) as exc:
            GridPass([("d", system)], np.arange(1.0, 2001.0), what="row d")
        assert str(exc.value) == ("row d: propagation overflowed; expected a stable loop (check [tuning], "
                                  "[pendulum], [gyro], [platform])")
        with pytest.raises(NumericalError) as exc:
            StatesAt([("d", system)], 1400.0).rms(np.array([0.0, 30.0]))
        assert str(exc.value) == "propagation overflowed after t = 1400 s; expected a stable loop"


# ----------------------------------------------------------------------------- StatesAt of no systems

def test_states_at_of_no_systems_gives_empty_arrays():
    at = StatesAt([], 3.0)
    assert at.rms(np.array([0.0, 1.0, 2.0])).shape == (3, 0, 0)
    assert at.rms(0.5).shape == (0, 0)


# ----------------------------------------------------------------------------- clipped variances

def test_an_output_orthogonal_to_a_rank_one_covariance_has_rms_zero_not_nan():
    """P0 = v vᵀ (v = (1, 3), exact in floats, positive semi-definite), F = 0, no noise, outputs
    c (3, -1) ⊥ v: the variance is exactly 0; rounded, some of the 40 rows' H P Hᵀ come out a few 1e-17
    below 0, which must give RMS 0 (clipped), not NaN, in the pass and in StatesAt."""
    v = np.array([1.0, 3.0])
    h = np.linspace(0.01, 4.0, 40)[:, None] * np.array([3.0, -1.0])
    system = _system(np.zeros((2, 2)), np.zeros((2, 2)), h, np.zeros(2), np.outer(v, v))
    bound = 1e-7 * np.linalg.norm(h, axis=1)
    got = GridPass([("s", system)], np.array([0.0, 1.0, 2.5])).rms[:, :, 0]
    assert np.all(np.isfinite(got)) and np.all(got >= 0) and np.all(got <= bound)
    at = StatesAt([("s", system)], 1.0).rms(np.array([0.0, 1.0]))[:, :, 0]
    assert np.all(np.isfinite(at)) and np.all(at >= 0) and np.all(at <= bound)


# ----------------------------------------------------------------------------- GridPass.states

def _mean_cov(state, index, n):
    """Mean and full covariance of system ``index`` from a pass's ``([x, S], noise covariance)``."""
    z, cov = state
    s = z[index, :n, 1:]
    return z[index, :n, 0], s @ s.T + cov[index, :n, :n]


def test_grid_pass_states_are_the_exact_states_at_every_grid_time():
    """At every time of a grid with irregular points, a run, a second run right after it (another step) and
    irregular points again: states(i) gives each system's mean and covariance of the recursion at t_i,
    for a system with an initial factor and a unit intensity, and one with neither (3 and 2 states, padded)."""
    f3 = np.array([[-0.2, 1.0, 0.0], [-0.5, -0.1, 0.3], [0.0, 0.0, -0.05]])
    w3 = np.zeros((3, 3))
    w3[2, 2] = 0.8
    s0 = np.array([[0.0], [0.0], [0.6]])
    x03 = np.array([0.3, 0.0, 0.0])
    with_factor = _system(f3, 4.0 * w3, np.array([[1.0, 0.0, 0.0]]), x03, s0 @ s0.T, p0_factor=s0, w_unit=w3,
                          scale=2.0)
    plain = _system(F2, W2, H2[:1], X02, P02)
    t = _grid()
    grid = GridPass([("a", with_factor), ("b", plain)], t)
    for k, (f, w, x0, p0, n) in enumerate([(f3, 4.0 * w3, x03, s0 @ s0.T, 3), (F2, W2, X02, P02, 2)]):
        means, covs = _recursion(f, w, x0, p0, t)
        for i in range(t.size):
            state = grid.states(i)
            assert state is not None, i
            mean, cov = _mean_cov(state, k, n)
            np.testing.assert_allclose(mean, means[i], rtol=1e-9, atol=1e-12 * np.abs(means[i]).max())
            np.testing.assert_allclose(cov, covs[i], rtol=1e-9, atol=1e-12 * np.abs(covs[i]).max())


def test_grid_pass_keeps_the_states_of_at_most_keep_points_irregular_points():
    """KEEP_POINTS + 2 irregular points (steps 0.5 s and 0.75 s alternating: no run): states(i) is the exact
    state (x' = -k x + w closed form) up to index KEEP_POINTS - 1, None beyond; states_at there is then
    evaluated from t = 0 and still gives the closed form."""
    k, q, p0, x0 = 0.01, 0.3, 2.0, 1.5
    system = _system([[-k]], [[q]], [[1.0]], [x0], [[p0]], w_unit=np.array([[q]]))
    t = np.cumsum(np.tile([0.5, 0.75], KEEP_POINTS // 2 + 1))
    grid = GridPass([("s", system)], t)

    def exact(time):
        return x0 * np.exp(-k * time), np.exp(-2 * k * time) * p0 + q / (2 * k) * (1 - np.exp(-2 * k * time))

    z, cov = grid.states(KEEP_POINTS - 1)
    mean, var = exact(t[KEEP_POINTS - 1])
    assert z[0, 0, 0] == pytest.approx(mean, rel=1e-9)
    assert cov[0, 0, 0] == pytest.approx(var, rel=1e-9)
    assert grid.states(KEEP_POINTS) is None
    mean, var = exact(t[KEEP_POINTS])
    assert grid.states_at(KEEP_POINTS).rms(0.0)[0, 0] == pytest.approx(np.sqrt(mean**2 + var), rel=1e-9)


def test_states_at_evaluates_from_the_passs_own_states():
    """states_at(i) starts from the pass's state at t_i (no discretisation over t_i), so its RMS at dt = 0 is
    the pass's RMS at t_i to rounding of a few products (~1e-15), where a fresh discretisation over t_i
    differs by the day-long recursion's accumulated rounding (~3e-12 on this grid)."""
    model = resolve("type2-3axis")
    plant = build_plant(model)
    systems = [(s.name, augment(plant, s)) for s in model.sources]
    t = np.concatenate([[0.0, 0.5], np.arange(5.0, 86401.0, 5.0)])
    grid = GridPass(systems, t)
    scale = np.abs(grid.rms).max(axis=(0, 1))
    for index in (t.size // 2, t.size - 1):
        got = grid.states_at(index).rms(0.0)
        assert np.all(np.abs(got - grid.rms[index]) <= 1e-13 * scale), index
