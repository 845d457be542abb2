"""Tests written for the surviving mutants of stochastic/ (discretize.py, expm.py, psd.py) of the seed-30 blind
sample.

Oracles: :func:`scipy.linalg.expm` and Van Loan's block exponential computed in the test
(Φ = e^{A dt}, Q_d = F₂₂ᵀ F₁₂ of expm([[-A, W], [0, Aᵀ]] dt)), on the float64 values of the inputs (the
documented array_like contract: the inputs are read as float64 numbers, whatever their type); and the
closed form of the exponential of a nilpotent matrix, e^A = Σ_{k<n} A^k / k! (a finite sum, exact for
A^n = 0).
"""

from __future__ import annotations

import math
from decimal import Decimal

import numpy as np
import scipy.linalg

from errbudget.stochastic.discretize import discretize, discretize_many
from errbudget.stochastic.expm import expm


def _van_loan(a: np.ndarray, w: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    n = a.shape[0]
    m = np.zeros((2 * n, 2 * n))
    m[:n, :n] = -a * dt
    m[:n, n:] = w * dt
    m[n:, n:] = a.T * dt
    f = scipy.linalg.expm(m)
    return scipy.linalg.expm(a * dt), f[n:, n:].T @ f[:n, n:]


# ----------------------------------------------------------------------------- stochastic.discretize

def test_discretize_reads_a_float32_state_matrix_as_its_float64_values():
    """A float32 A (a damped oscillator) over dt = 0.3 s: Φ and Q_d are those of the same numbers in float64
    (scipy expm, Van Loan) to 1e-13, not of A h rounded to float32 (2e-9 off).
    Kills seed-30 discretize.discretize #5 (`dtype=float` dropped on a)."""
    a32 = np.array([[-0.3, 1.1], [-0.7, -0.2]], dtype=np.float32)
    a = a32.astype(float)
    w = np.array([[0.0, 0.0], [0.0, 2.0]])
    phi0, q0 = _van_loan(a, w, 0.3)
    phi, q = discretize(a32, w, 0.3)
    np.testing.assert_allclose(phi, phi0, rtol=0, atol=1e-13 * np.abs(phi0).max())
    np.testing.assert_allclose(q, q0, rtol=0, atol=1e-13 * np.abs(q0).max())


def test_discretize_many_reads_decimal_noise_intensities_as_numbers():
    """W given as decimal.Decimal entries (array_like numbers) for two systems over 3 s and 0.7 s: Q_d is Van
    Loan's of their float64 values (scipy expm) to 1e-13.
    Kills seed-30 discretize.discretize_many #10 (`dtype=float` dropped on w: Decimal * float raises)."""
    a = np.array([[[-0.3, 1.1], [-0.7, -0.2]], [[0.0, 1.0], [-0.04, -0.1]]])
    w = [[[Decimal("0"), Decimal("0")], [Decimal("0"), Decimal("2.5")]],
         [[Decimal("0.25"), Decimal("0")], [Decimal("0"), Decimal("1.5")]]]
    wf = np.array([[[0.0, 0.0], [0.0, 2.5]], [[0.25, 0.0], [0.0, 1.5]]])
    dt = [3.0, 0.7]
    phi, q = discretize_many(a, w, dt)
    for i in range(2):
        phi0, q0 = _van_loan(a[i], wf[i], dt[i])
        np.testing.assert_allclose(phi[i], phi0, rtol=0, atol=1e-13 * np.abs(phi0).max())
        np.testing.assert_allclose(q[i], q0, rtol=0, atol=1e-13 * np.abs(q0).max())


# ----------------------------------------------------------------------------- stochastic.expm._squared

def test_expm_of_a_large_nilpotent_matrix_of_index_7_or_8_is_its_finite_taylor_sum():
    """3 N (N the n x n shift, n = 7, 8): ||A^6||^(1/6) = 3 > theta_9, so the matrix is scaled and squared, but
    A^8 = 0 makes eta_5 = 0 (no squaring); e^A = sum_{k<n} A^k / k! (entries 3^k / k! on the k-th
    superdiagonal, zero below) to 1e-14 of its largest entry (a few units of roundoff, expm's documented accuracy).
    Kills seed-30 expm._squared #45 (`eta5 > 0` -> always: log2(0) raises)."""
    for n in (7, 8):
        a = 3.0 * np.eye(n, k=1)
        want = np.zeros((n, n))
        for k in range(n):
            want += np.eye(n, k=k) * (3.0 ** k / math.factorial(k))
        got = expm(a)
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-14 * np.abs(want).max())
