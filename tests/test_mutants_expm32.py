"""Tests written for the surviving mutants of stochastic/ (expm.py) of the seed-32 blind sample.

Oracle: the exponential of nilpotent matrices, their finite Taylor sums, written entry by entry in exact
rational arithmetic on the float64 value of the input (then rounded once to float64).
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
from hypothesis import given, settings, strategies as st
from hypothesis_profiles import examples

from errbudget.stochastic.expm import _THETA, expm, expm_many

_CHAIN = 10   # states 0 -> 1 -> ... -> 9 of the chain; state 10 is fed by state 0 only


def _heavy_column_chain(c: float) -> tuple[np.ndarray, np.ndarray]:
    """N with N[i+1, i] = c (i = 0..8) and N[10, 0] = c, and e^N by its finite Taylor sum (N^10 = 0).

    Every row holds one entry c (||N||_inf = c) but column 0 holds two (||N||_1 = 2c): the heavy
    column. e^N[j, i] = c^(j-i) / (j-i)! on the chain, e^N[10, 0] = c, the identity on the diagonal.
    """
    n = _CHAIN + 1
    a = np.zeros((n, n))
    for i in range(_CHAIN - 1):
        a[i + 1, i] = c
    a[_CHAIN, 0] = c
    exact = np.eye(n)
    for j in range(_CHAIN):
        for i in range(j):
            exact[j, i] = float(Fraction(c) ** (j - i) / math.factorial(j - i))
    exact[_CHAIN, 0] = c
    return a, exact


# ----------------------------------------------------------------------------- stochastic.expm.expm_many

@settings(max_examples=examples(30), deadline=None)
@given(st.floats(min_value=_THETA[3] / 2, max_value=_THETA[3], exclude_min=True))
def test_expm_many_takes_the_pade_degree_from_the_1_norm_of_a_heavy_column(c):
    """expm_many chooses one Padé degree from the largest ||A||_1 of the stack (its docstring). For the
    nilpotent chain above with θ₃/2 < c <= θ₃, ||N||_1 = 2c is above θ₃, so the [5/5] approximant is
    used, and it reproduces the Taylor series through the 10th power: e^N comes out exact to rounding,
    entry by entry, down to the c^9 / 9! ≈ 1e-24 of the chain's end (every non-zero entry within 1e-12
    relatively; the largest found on 2000 values of c is 3.9e-14, 25x inside; the zeros exact). The entrywise bound is this
    test's, for this matrix: it holds because [5/5] matches the series to x^10, not as a claim for every
    matrix.
    Kills seed-32 expm.expm_many #33 (`sum(axis=1)` -> `sum(axis=2)`: the row sums, ||N||_inf = c <= θ₃,
    pick the [3/3] approximant, which matches the series only to x^6: the entries c^k / k! with k >= 7
    are 5 % to 194 % off, the worst 1.94 for every c)."""
    a, exact = _heavy_column_chain(c)
    got = expm_many(a[None])[0]
    nonzero = exact != 0
    assert np.all(got[~nonzero] == 0)
    assert np.max(np.abs(got[nonzero] - exact[nonzero]) / exact[nonzero]) < 1e-12


# ----------------------------------------------------------------------------- stochastic.expm.expm

@settings(max_examples=examples(30), deadline=None)
@given(st.floats(min_value=0.005, max_value=0.012), st.floats(min_value=0.0155, max_value=0.022))
def test_expm_takes_al_mohy_higham_ell_from_the_1_norm(c, sigma):
    """The block-diagonal nilpotent matrix chain(c) ⊕ M ⊕ R, e^A = e^chain ⊕ (I + M) ⊕ (I + R): the chain
    of :func:`_heavy_column_chain` without its state 10; M = (σ/2) [[1, 1], [-1, -1]] (M² = 0 but
    abs(M)^k = σ^(k-1) abs(M): its powers cancel, their absolute values do not); R one row of 40 entries
    0.01 (R² = 0; it adds 0.4 to the sum of all |entries| and 0.01 to ||A||_1 = σ). The d_k of the powers
    are c <= θ₃, but Al-Mohy and Higham's l_3 check, c_7 ||abs(A)^7||_1 / ||A||_1 = c_7 σ^6 > u (σ >
    0.01496), turns the [3/3] approximant down, and the [5/5] one, exact through the 10th power, makes
    the chain's entries c^k / k! exact to rounding (within 1e-12 relatively; the largest found on 300
    draws is 3.8e-14, 26x inside) and the rest within 1e-15 of the closed form (largest 2.2e-16). Entrywise exactness is
    this test's bound, for this matrix, not a claim for every matrix: a lone chain is given [3/3].
    Kills seed-32 expm.expm #40 and #42 (||A||_1 -> the sum of all |entries|, about 0.5: the check's
    ratio falls below u for σ <= 0.024 and [3/3] is used, the chain's c^9 / 9! entry 194 % off)."""
    nch, rest = _CHAIN, 40
    n = nch + 2 + 1 + rest
    a, exact = np.zeros((n, n)), np.eye(n)
    chain, chain_exact = _heavy_column_chain(c)
    a[:nch, :nch], exact[:nch, :nch] = chain[:nch, :nch], chain_exact[:nch, :nch]
    m = 0.5 * sigma * np.array([[1.0, 1.0], [-1.0, -1.0]])
    a[nch:nch + 2, nch:nch + 2] = m
    exact[nch:nch + 2, nch:nch + 2] += m
    a[nch + 2, nch + 3:] = exact[nch + 2, nch + 3:] = 0.01
    got = expm(a)
    block, want = got[:nch, :nch], exact[:nch, :nch]
    nonzero = want != 0
    assert np.max(np.abs(block[nonzero] - want[nonzero]) / want[nonzero]) < 1e-12
    assert np.max(np.abs(got - exact)) < 1e-15
