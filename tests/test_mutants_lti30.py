"""Tests written for the surviving mutants of plant/ (errbudget/plant/lti.py) of the seed-30 blind sample.

Oracles: the documented contract of ``from_transfer_function`` (a transfer function whose denominator is
identically zero is no proper transfer function: refused with ValueError naming the path, as 1/0 is);
LAPACK's xGEBAL (``scipy.linalg.matrix_balance(permute=False)``) on a matrix with an exact tie
``c = 2 r`` in the scale-down loop (column norm 8 times the row norm, entries that are powers of 2) and on
one whose scale-down loop ends exactly at the underflow guard ``g = SFMIN2 = 2^-969`` (subnormal and tiny
entries, powers of 2), and on the companion matrix of ``1/(p^2 + 1/8)``, which ``from_transfer_function``
documents it balances with :func:`scipy.linalg.matrix_balance`; ``unstable_root``'s documented rule
evaluated on the exact float64 values of float32 roots (a real part above the limit by 1e-8 relative, far
more than a float64 rounding, less than a float32 one); and ``LinearPlant.with_inputs`` with exact
(``Fraction``) angle columns, whose ``angle_d`` is the float64 matrix of ``float(Fraction)`` (the plant's
matrices are numeric arrays, as its a, b, c, d), so its angle plant works with float inputs.
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest
import scipy.linalg

from errbudget.plant.lti import LinearPlant, from_transfer_function, matrix_balance, unstable_root

# ----------------------------------------------------------------------------- plant.lti.from_transfer_function


@pytest.mark.parametrize("num", [[0.0], [0.0, 0.0], []])
def test_a_zero_over_zero_transfer_function_is_refused(num):
    """den identically zero (0/0 with a zero numerator): not a transfer function, refused with the path
    named, as a non-zero numerator over a zero den is (kills seed-30 lti.from_transfer_function #16)."""
    for n in (num, [1.0]):
        with pytest.raises(ValueError, match=r"^transfer function to y from u is improper$"):
            from_transfer_function(n, [0.0], input_name="u", output_name="y", state_prefix="x")
    with pytest.raises(ValueError, match=r"^transfer function to y from u is improper$"):
        from_transfer_function(num, [0.0, 0.0], input_name="u", output_name="y", state_prefix="x")


# ----------------------------------------------------------------------------- plant.lti.matrix_balance

def _lapack(a):
    b, t = scipy.linalg.matrix_balance(a, permute=False)
    return b, np.diag(t)


def test_an_exact_tie_of_row_and_column_norm_scales_down_as_lapack():
    """Column 0's norm is exactly 8 times row 0's: after one halving c = 2 r exactly (g = c/2 = r), which is
    not g < r, so xGEBAL halves once more (scale 1/4, not 1/2); the same powers of 2 as scipy's and the same
    balanced matrix (kills seed-30 lti.matrix_balance #87)."""
    a = np.array([[0.0, 1.0], [8.0, 0.0]])
    b, d = matrix_balance(a)
    want_b, want_d = _lapack(a)
    assert d.tolist() == want_d.tolist() == [0.25, 1.0]
    assert b.tolist() == want_b.tolist() == [[0.0, 4.0], [2.0, 0.0]]


def test_a_transfer_function_with_a_tie_is_balanced_as_scipy_balances_it():
    """1/(p^2 + 1/8): the companion A = [[0, -1/8], [1, 0]] has column norm 8 times its row norm; the
    realisation is D^-1 A D, B scaled by D^-1, C by D, with scipy's D (powers of 2: exact), and keeps the
    transfer function (kills seed-30 lti.matrix_balance #87)."""
    g = from_transfer_function([1.0], [1.0, 0.0, 0.125], input_name="u", output_name="y", state_prefix="x")
    a = np.array([[0.0, -0.125], [1.0, 0.0]])
    want_a, want_d = _lapack(a)
    assert g.a.tolist() == want_a.tolist()
    assert g.b[:, 0].tolist() == (np.array([1.0, 0.0]) / want_d).tolist()
    assert g.c[0].tolist() == (np.array([0.0, 1.0]) * want_d).tolist()
    for s in (0.3j, 1.0 + 2.0j):
        got = complex((g.c @ np.linalg.solve(s * np.eye(2) - g.a, g.b) + g.d)[0, 0])
        assert abs(got - 1.0 / (s * s + 0.125)) <= 1e-14 * abs(1.0 / (s * s + 0.125))


# scipy casts xGEBAL's permutation output (unused with permute=False) to int, which may warn on such matrices
@pytest.mark.filterwarnings("ignore:invalid value encountered in cast:RuntimeWarning")
def test_scaling_down_stops_at_the_underflow_guard_as_lapack():
    """Column 0 = 2^-900, row 0 = 2^-1060 (subnormal): the scale-down loop halves until g = c/2 reaches
    exactly SFMIN2 = 2^-969, where xGEBAL stops (min(f, c, g, ca) <= SFMIN2): scale 2^-68, not 2^-69, as
    scipy's (kills seed-30 lti.matrix_balance #101)."""
    a = np.array([[0.0, 2.0 ** -1060], [2.0 ** -900, 0.0]])
    b, d = matrix_balance(a)
    want_b, want_d = _lapack(a)
    assert d.tolist() == want_d.tolist() == [2.0 ** -68, 1.0]
    assert b.tolist() == want_b.tolist() == [[0.0, 2.0 ** -992], [2.0 ** -968, 0.0]]


# ----------------------------------------------------------------------------- plant.lti.unstable_root

@pytest.mark.parametrize("dtype", [np.float32, np.complex64])
def test_float32_roots_are_judged_on_their_values(dtype):
    """A float32 root v = float32(1e-3) and an allowance that puts the limit 1e-8 v below v (the documented
    limit max(tol |r|max, 1e-12) + allowance (1 + 1e-6), |r|max = 2, written here in float64): v is
    unstable, as it is given in float64; the limit is not rounded to float32, where it would equal v
    (kills seed-30 lti.unstable_root #4)."""
    v = float(np.float32(1e-3))
    roots = np.array([-2.0, v, -v], dtype=dtype)  # |r|max = 2
    limit = v * (1.0 - 1e-8)
    allowance = (limit - max(1e-9 * 2.0, 1e-12)) / (1.0 + 1e-6)
    assert v > max(1e-9 * 2.0, 1e-12) + allowance * (1.0 + 1e-6)
    assert np.float32(limit) == np.float32(v)  # the case: the margin is below float32's resolution
    assert unstable_root(roots, allowance=allowance) == complex(v)
    assert unstable_root(roots, allowance=allowance * 1.0001) is None


# ----------------------------------------------------------------------------- plant.lti.LinearPlant.with_inputs

def test_exact_fraction_angle_columns_give_a_float_angle_d():
    """angle_columns are array_like: Fractions (exact coefficients, like those from_transfer_function
    takes) give the float64 angle_d of their values, not an array of Python objects, so the angle plant
    maps a float input with float arithmetic (kills seed-30 lti.LinearPlant.with_inputs #58)."""
    g = LinearPlant(a=-np.eye(2), b=np.ones((2, 1)), c=np.ones((1, 2)), d=np.zeros((1, 1)),
                    inputs=("u",), outputs=("y",), states=("x0", "x1"), angles=("t0", "t1"),
                    angle_c=np.eye(2), angle_d=np.zeros((2, 1)))
    cols = [[Fraction(1, 3), Fraction(-5, 7)], [Fraction(2), Fraction(1, 8)]]
    h = g.with_inputs([[1.0, 0.0], [0.0, 1.0]], [[0.0], [0.0]], ["u2", "u3"], ["rad", "rad"],
                      angle_columns=cols)
    assert h.angle_d.dtype == np.float64
    assert h.angle_d.tolist() == [[0.0, 1 / 3, 2.0], [0.0, -5 / 7, 0.125]]
    ap = h.angle_plant()
    assert ap.d.dtype == np.float64
    y = ap.d @ np.array([0.5, 3.0, 1.5])
    assert y.dtype == np.float64
    assert y.tolist() == [3.0 * (1 / 3) + 1.5 * 2.0, 3.0 * (-5 / 7) + 1.5 * 0.125]


def test_exact_fraction_d_columns_give_a_float_d():
    """d_columns are array_like too: Fractions give the float64 D of their values, not an array of Python
    objects (kills seed-25 lti.LinearPlant.with_inputs #32, listed as equivalent before: the hstack onto the
    float64 D keeps the objects' dtype, found while killing #58)."""
    g = LinearPlant(a=-np.eye(2), b=np.ones((2, 1)), c=np.ones((1, 2)), d=np.zeros((1, 1)),
                    inputs=("u",), outputs=("y",), states=("x0", "x1"))
    h = g.with_inputs([[1.0, 0.0], [0.0, 1.0]], [[Fraction(1, 3)], [Fraction(-5, 7)]], ["u2", "u3"],
                      ["rad", "rad"])
    assert h.d.dtype == np.float64
    assert h.d.tolist() == [[0.0, 1 / 3, -5 / 7]]
