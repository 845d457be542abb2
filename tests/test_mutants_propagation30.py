"""Tests written for the surviving mutants of the full mutation run of stochastic/propagation.py (issue 24).

Oracles: the per-step recursion P_{k+1} = Φ P_k Φᵀ + Q_d, x_{k+1} = Φ x_k written here with
filter_oracle.van_loan on :func:`scipy.linalg.expm` (Φ = e^{FΔt}, Q_d from Van Loan's block exponential of [[-F, W], [0, Fᵀ]] Δt),
the closed forms of a random walk (variance P0 + q t) and of a first-order Gauss-Markov process
(σ² + (P0 - σ²) e^{-2t/τ}); and the documented contracts: :func:`propagate_uniform` takes any grid of one
positive step (a single time included) and returns a :class:`Propagation` whose ``times`` are the grid and
whose ``final_state_cov`` is the state covariance at the last time; a refused process noise names the
caller's ``what``.
"""

from __future__ import annotations

import numpy as np
import pytest

from errbudget.errors import NumericalError
from errbudget.stochastic.propagation import propagate, propagate_uniform
from filter_oracle import van_loan as _van_loan




def _recursion(f, w, h, x0, p0, dts):
    """Output means and covariances, final state mean and covariance, step by step (the oracle)."""
    x, p = np.array(x0, dtype=float), np.array(p0, dtype=float)
    means, covs = [], []
    for dt in dts:
        if dt > 0:
            phi, qd = _van_loan(f, w, dt)
            x, p = phi @ x, phi @ p @ phi.T + qd
        means.append(h @ x)
        covs.append(h @ p @ h.T)
    return np.array(means), np.array(covs), x, p


# an oscillator with damping (2 states), a Gauss-Markov state and a random walk: 3 states, 2 outputs
F3 = np.array([[0.0, 1.0, 0.0], [-4e-3, -2e-3, 1.0], [0.0, 0.0, -1.0 / 300.0]])
W3 = np.diag([0.0, 1e-6, 2.0 * 0.04 / 300.0])
H3 = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
X3 = np.array([0.3, -0.01, 0.05])
S3 = np.array([[0.1, 0.0], [0.02, 0.001], [0.0, 0.2]])

GRIDS = {                                   # (times, steps before each): one positive step, or 0 at t = 0
    "one time": (np.array([25.0]), np.array([25.0])),
    "start and one step": (np.array([0.0, 25.0]), np.array([0.0, 25.0])),
    "40 steps from 0": (25.0 * np.arange(0, 41), np.diff(25.0 * np.arange(0, 41), prepend=0.0)),
    "33 steps": (25.0 * np.arange(1, 34), np.full(33, 25.0)),
}


@pytest.mark.parametrize("grid", GRIDS)
def test_propagate_uniform_equals_the_van_loan_recursion_on_any_grid_of_one_step(grid):
    """Every attribute of the result: times (the grid itself), output means and covariances, the final state
    mean, covariance and a factor of it, against P_{k+1} = Φ P Φᵀ + Q_d from scipy's expm."""
    t, dts = GRIDS[grid]
    z = np.hstack([X3.reshape(3, 1), S3])
    pr = propagate_uniform(F3, W3, H3, z, t, dts, "oscillator")
    means, covs, xf, pf = _recursion(F3, W3, H3, X3, S3 @ S3.T, dts)
    assert isinstance(pr.times, np.ndarray)
    np.testing.assert_array_equal(pr.times, t)
    # to 1e-11 of each quantity's peak (an oscillating mean passes through zero)
    np.testing.assert_allclose(pr.mean, means, rtol=0, atol=1e-11 * np.max(np.abs(means)))
    np.testing.assert_allclose(pr.cov, covs, rtol=0, atol=1e-11 * np.max(np.abs(covs)))
    np.testing.assert_allclose(pr.final_mean, xf, rtol=0, atol=1e-11 * np.max(np.abs(xf)))
    assert isinstance(pr.final_state_cov, np.ndarray) and pr.final_state_cov.shape == (3, 3)
    np.testing.assert_allclose(pr.final_state_cov, pf, rtol=0, atol=1e-11 * np.max(np.abs(pf)))
    np.testing.assert_allclose(pr.final_factor @ pr.final_factor.T, pf, rtol=0, atol=1e-11 * np.max(np.abs(pf)))


@pytest.mark.parametrize("grid", ["one time", "start and one step", "33 steps"])
def test_propagate_uniform_of_a_random_walk_and_a_gauss_markov_state_is_their_closed_form(grid):
    """Random walk x' = w (q): P(t) = P0 + q t; Gauss-Markov x' = -x/τ + w (2σ²/τ):
    P(t) = σ² + (P0 - σ²) e^{-2t/τ}; the means are x0 and x0 e^{-t/τ}."""
    t, dts = GRIDS[grid]
    q, tau, sigma = 3e-4, 120.0, 0.7
    f = np.diag([0.0, -1.0 / tau])
    w = np.diag([q, 2.0 * sigma**2 / tau])
    x0, s0 = np.array([0.4, -1.5]), np.diag([0.2, 0.1])
    pr = propagate_uniform(f, w, np.eye(2), np.hstack([x0.reshape(2, 1), s0]), t, dts, "closed forms")
    decay = np.exp(-2.0 * t / tau)
    np.testing.assert_allclose(pr.times, t, rtol=0, atol=0)
    np.testing.assert_allclose(pr.mean[:, 0], 0.4, rtol=1e-14)
    np.testing.assert_allclose(pr.mean[:, 1], -1.5 * np.exp(-t / tau), rtol=1e-12)
    np.testing.assert_allclose(pr.cov[:, 0, 0], 0.04 + q * t, rtol=1e-12)
    np.testing.assert_allclose(pr.cov[:, 1, 1], sigma**2 + (0.01 - sigma**2) * decay, rtol=1e-12)
    np.testing.assert_allclose(pr.cov[:, 0, 1], 0.0, atol=1e-15)
    np.testing.assert_allclose(pr.final_state_cov, np.diag([0.04 + q * t[-1], sigma**2 + (0.01 - sigma**2)
                                                            * decay[-1]]), rtol=1e-12, atol=1e-15)


def test_a_refused_process_noise_of_a_uniform_run_names_the_callers_label():
    """An indefinite noise intensity is refused when its step is factorised, and the message names what the
    caller was computing (``what``), through :func:`propagate` (a uniform run of 40 steps from the first
    time) and :func:`propagate_uniform` alike."""
    f = np.array([[-0.013, 0.0], [0.0, -0.021]])
    w = np.diag([1.0, -1.0])                 # not a covariance intensity
    t = 10.0 * np.arange(1, 41)
    with pytest.raises(NumericalError, match=r"^gyro budget: process noise over 10 s: not positive semi-definite"):
        propagate(f, w, np.eye(2), np.zeros(2), None, t, what="gyro budget")
    with pytest.raises(NumericalError, match=r"^my loop: process noise over 10 s: not positive semi-definite"):
        propagate_uniform(f, w, np.eye(2), np.zeros((2, 1)), t, np.full(40, 10.0), "my loop")
