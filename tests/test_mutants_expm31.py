"""Tests written for the surviving mutants of stochastic/ (discretize.py, expm.py) of the seed-31 blind
sample.

Oracles: closed forms of the exponential (a rotation, e^{[[0, 1], [-1, 0]] t} = [[cos t, sin t], [-sin t,
cos t]]; a nilpotent matrix's finite Taylor sum), on the float64 values of the inputs (the documented
array_like contract: the inputs are read as float64 numbers, whatever their type); and e^A to 40 digits
by mpmath.
"""

from __future__ import annotations

import mpmath
import numpy as np

from errbudget.stochastic.expm import expm, expm_many


def _exact(a: np.ndarray) -> np.ndarray:
    """e^A of the float64 matrix a, to 40 digits (mpmath), rounded to float64."""
    with mpmath.workdps(40):
        return np.array(mpmath.expm(mpmath.matrix(a.tolist())).tolist(), dtype=float)


# ----------------------------------------------------------------------------- stochastic.expm.expm_many

def test_expm_many_reads_an_integer_stack_as_its_float64_values():
    """A stack of integer matrices (a nested list of ints, and an int64 array): rotations by 1 rad and
    2 rad (the 2 rad one above θ₉, handed to expm alone) and a nilpotent shear, e^A to 1e-15 of the closed
    forms, returned as float64, not truncated to integers (cos 1 -> 0).
    Kills seed-31 expm.expm_many #3 (`dtype=float` dropped: the int stack gives an int output)."""
    stack = [[[0, 1], [-1, 0]], [[0, 2], [-2, 0]], [[0, 3], [0, 0]]]
    exact = np.array([[[np.cos(1.0), np.sin(1.0)], [-np.sin(1.0), np.cos(1.0)]],
                      [[np.cos(2.0), np.sin(2.0)], [-np.sin(2.0), np.cos(2.0)]],
                      [[1.0, 3.0], [0.0, 1.0]]])
    for given in (stack, np.array(stack, dtype=np.int64)):
        got = expm_many(given)
        assert got.dtype == np.float64
        np.testing.assert_allclose(got, exact, rtol=0, atol=1e-15)


# ----------------------------------------------------------------------------- stochastic.expm._squared

def test_expm_near_theta_13_with_sign_cancelling_entries_takes_the_extra_squaring_it_needs():
    """200 matrices 5 % around [[5.5, 3.5], [-0.9, -1.65]] (eigenvalues about 5 and -1.2, ||A||_1 about 7,
    relative condition of e^A 7.5 by scipy.linalg.expm_cond): expm is within 1e-14 of the largest entry of
    e^A (about 12 condition x unit roundoff; the largest error found is 4.3e-15) for every one, against e^A
    to 40 digits (mpmath). For 149 of them the d_k are below theta_13 (no scaling for the norm), but the
    mixed signs make ||abs(A)^27||_1 large and Al-Mohy and Higham's l_13 asks for one squaring; without it
    the degree-13 evaluation rounds 5-10 times worse (1 in 5 of these matrices above 1e-14, up to 2.8e-14).
    Kills seed-31 expm._squared #74 (`_ell(..., 13)` -> `14`: the l_14 test, with the factor
    14!^2/(28! 29!) and ||abs(A)^29||_1, asks for no squaring on 144 of the 149)."""
    # the seed is not chosen: on seeds 1-5 as on this one the original's worst is at most 4.3e-15 and the
    # mutant's 2.2e-14 to 2.8e-14, each side about 2.3x from the bound (200 draws make the worst stable)
    rng = np.random.default_rng(31)
    centre = np.array([[5.5, 3.5], [-0.9, -1.65]])
    worst = 0.0
    for _ in range(200):
        a = centre * (1.0 + 0.05 * rng.standard_normal((2, 2)))
        exact = _exact(a)
        worst = max(worst, float(np.max(np.abs(expm(a) - exact)) / np.max(np.abs(exact))))
    assert worst < 1e-14
