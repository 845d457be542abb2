"""Exact discretisation: closed forms, identities, stiffness."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis_profiles import examples
from scipy.linalg import expm

from errbudget.stochastic.discretize import Discretizer, discretize


def test_double_integrator_closed_form():
    # x'' = w, E[w w] = q delta:  Qd = q [[dt^3/3, dt^2/2], [dt^2/2, dt]]  (exact)
    q, dt = 2.5, 7.0
    phi, qd = discretize([[0, 1], [0, 0]], [[0, 0], [0, q]], dt)
    assert np.allclose(phi, [[1, dt], [0, 1]], rtol=0, atol=1e-14)
    assert np.allclose(qd, q * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]]), rtol=1e-13, atol=0)


def test_first_order_lag_closed_form():
    # x' = -x/tau + w:  Qd = q tau/2 (1 - exp(-2 dt/tau))
    tau, q, dt = 30.0, 0.7, 45.0
    phi, qd = discretize([[-1 / tau]], [[q]], dt)
    assert phi[0, 0] == pytest.approx(np.exp(-dt / tau), rel=1e-14, abs=0)
    assert qd[0, 0] == pytest.approx(q * tau / 2 * (1 - np.exp(-2 * dt / tau)), rel=1e-13, abs=0)


def test_schuler_oscillator_beside_a_1e8_pole():
    # The slow block must stay exact although the fast pole forces 2^35 sub-steps:
    # Phi_slow = [[cos wt, sin wt / w], [-w sin wt, cos wt]]  (closed form)
    ws, dt = 1 / 800, 60.0
    a = np.array([[0, 1, 0], [-ws**2, 0, 1], [0, 0, -1.6e8]])
    phi, _ = discretize(a, np.diag([0, 0, 1.0]), dt)
    c, s = np.cos(ws * dt), np.sin(ws * dt)
    assert np.allclose(phi[:2, :2], [[c, s / ws], [-ws * s, c]], rtol=1e-13, atol=1e-15)


@st.composite
def stable_systems(draw):
    n = draw(st.integers(1, 4))
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(n, n)) - 1.5 * np.eye(n) * draw(st.floats(0.1, 3.0))
    g = rng.normal(size=(n, n))
    return a, g @ g.T, draw(st.floats(0.01, 5.0))


@settings(max_examples=examples(40))
@given(stable_systems())
def test_two_half_steps_equal_one_step(system):
    # Phi(2h) = Phi(h)^2 and Q(2h) = Q(h) + Phi(h) Q(h) Phi(h)^T  (semigroup identity)
    a, w, h = system
    p1, q1 = discretize(a, w, h)
    p2, q2 = discretize(a, w, 2 * h)
    assert np.allclose(p2, p1 @ p1, rtol=1e-11, atol=1e-13)
    assert np.allclose(q2, q1 + p1 @ q1 @ p1.T, rtol=1e-10, atol=1e-12 * np.abs(q2).max())


@settings(max_examples=examples(30))
@given(stable_systems())
def test_van_loan_identity_on_well_conditioned_steps(system):
    # For small ||A dt|| a single Van Loan exponential is accurate: the two must agree.
    a, w, dt = system
    dt = 0.1 / max(1.0, np.abs(a).sum(axis=0).max())
    n = a.shape[0]
    m = np.block([[-a, w], [np.zeros((n, n)), a.T]]) * dt
    f = expm(m)
    q_vl = f[n:, n:].T @ f[:n, n:]
    phi, qd = discretize(a, w, dt)
    assert np.allclose(phi, expm(a * dt), rtol=1e-13, atol=1e-15)
    assert np.allclose(qd, 0.5 * (q_vl + q_vl.T), rtol=1e-11, atol=1e-15)


def test_qd_symmetric_psd_and_cache():
    rng = np.random.default_rng(3)
    a = rng.normal(size=(5, 5)) - 2 * np.eye(5)
    g = rng.normal(size=(5, 2))
    d = Discretizer(a, g @ g.T)
    phi, qd = d(10.0)
    assert d(10.0)[1] is qd
    assert np.array_equal(qd, qd.T)
    assert np.linalg.eigvalsh(qd).min() > -1e-12 * np.abs(qd).max()


def test_zero_step_is_identity():
    phi, qd = discretize(np.ones((2, 2)), np.eye(2), 0.0)
    assert np.array_equal(phi, np.eye(2)) and not qd.any()
