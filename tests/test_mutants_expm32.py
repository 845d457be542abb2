"""Tests written for the surviving mutants of stochastic/ (expm.py) of the seed-32 blind sample.

Oracle: the exponential of a nilpotent matrix, its finite Taylor sum, written entry by entry in exact
rational arithmetic on the float64 value of the input (then rounded once to float64).
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
from hypothesis import given, settings, strategies as st
from hypothesis_profiles import examples

from errbudget.stochastic.expm import _THETA, expm_many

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
