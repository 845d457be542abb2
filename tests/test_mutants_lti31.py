"""Tests written for the surviving mutants of plant/ (errbudget/plant/lti.py) of the seed-31 blind sample.

Oracles: LAPACK's xGEBAL (``scipy.linalg.matrix_balance(permute=False)``) on a matrix whose column 0, already
scaled by 2^-702, would need a further 2^-293 (below the underflow guard ``scale * f <= SFMIN1 = 2^-970``)
while column 1 still moves: xGEBAL skips column 0 for that sweep and goes on with column 1 (entries powers
of 2, so the scales and the balanced matrix compare exactly); and Python's own float conversion, which
refuses a complex number (``float(1j)`` is a TypeError): ``block_diag``'s matrix is a float64 one, and a block
of Python complex numbers is refused as ``float()`` refuses it, not turned into its real part.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import scipy.linalg
from hypothesis import example, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from errbudget.plant.lti import block_diag, from_transfer_function, matrix_balance

# ----------------------------------------------------------------------------- plant.lti.matrix_balance


# scipy casts xGEBAL's permutation output (unused with permute=False) to int, which may warn on such matrices
@pytest.mark.filterwarnings("ignore:invalid value encountered in cast:RuntimeWarning")
def test_a_column_at_the_underflow_guard_is_skipped_and_the_sweep_goes_on_as_lapack():
    """A = [[2^-459, 0], [2^944, 2^9]]: sweep 1 scales column 0 by 2^-702 and column 1 by 2^116; in sweep 2
    column 0 would take 2^-293 more (2^-995 <= SFMIN1 = 2^-970), which xGEBAL skips (``GO TO 200``: on to
    the next column), so column 1 still moves by 2^58 and sweep 3 scales column 0 by 2^-264: scales
    2^-966 and 2^174, scipy's, not the 2^-702 and 2^116 of a sweep cut off at the guard (kills seed-31
    lti.matrix_balance #127)."""
    a = np.array([[2.0 ** -459, 0.0], [2.0 ** 944, 2.0 ** 9]])
    b, d = matrix_balance(a)
    want_b, t = scipy.linalg.matrix_balance(a, permute=False)
    assert d.tolist() == np.diag(t).tolist() == [2.0 ** -966, 2.0 ** 174]
    assert b.tolist() == want_b.tolist()
    assert b.tolist() == [[2.0 ** -459, 0.0], [2.0 ** (944 - 966 - 174), 2.0 ** 9]]


# ----------------------------------------------------------------------------- plant.lti.block_diag

@pytest.mark.parametrize("block", [[[1j]], [[1.0, 2.0 + 0.0j]], [[0.5], [3.0 - 1.0j]], 1j])
def test_a_block_of_python_complex_numbers_is_refused_as_float_refuses_it(block):
    """block_diag's matrix is float64 (its doctest); a block of Python complex numbers has no float value,
    so it is refused with the TypeError of ``float(z)``, whether or not its imaginary part is zero, and
    not cast to its real part under a ComplexWarning (kills seed-31 lti.block_diag #4)."""
    for z in np.ravel(np.array(block, dtype=complex)).tolist():
        with pytest.raises(TypeError):
            float(z)
    with pytest.raises(TypeError):
        block_diag(block)
    with pytest.raises(TypeError):
        block_diag(np.eye(2), block)


# ----------------------------------------------------------------------------- norms beyond the largest float

@settings(max_examples=200, deadline=None)
@given(arrays(float, st.tuples(st.integers(1, 4)).map(lambda t: (t[0], t[0])),
              elements=st.one_of(st.just(0.0), st.floats(-1.7e308, 1.7e308, allow_nan=False, allow_infinity=False),
                                 st.floats(1e300, 1.7e308), st.floats(-1e-300, 1e-300))))
@example(np.array([[6e307]]))
@example(np.array([[1.7e308, 1.7e308], [1.0, 2.0]]))
def test_a_finite_matrix_whose_norms_overflow_is_balanced_as_lapack_balances_it(a):
    """Every entry finite, the row and column norms (or their sum) beyond the largest float: xGEBAL only
    refuses a NaN sum (``DISNAN(C+CA+R+RA)``), so scipy balances these, and so must matrix_balance (it refused
    them as 'non-finite entries': the bug seed-31 lti.matrix_balance #41 showed; with the finiteness checked on
    the entries, that mutant's line is gone)."""
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        want_b, (want_scale, _) = scipy.linalg.matrix_balance(a, permute=False, separate=True)
    b, scale = matrix_balance(a)
    assert np.array_equal(scale, want_scale)
    assert np.array_equal(b, want_b)


@pytest.mark.parametrize("bad", [np.inf, -np.inf, np.nan])
def test_a_non_finite_entry_is_refused(bad):
    a = np.array([[1.0, 2.0], [bad, 0.0]])
    with pytest.raises(ValueError, match=r"^matrix_balance: the matrix has non-finite entries$"):
        matrix_balance(a)


def test_a_transfer_function_with_a_coefficient_near_the_largest_float_is_realised():
    """1/(p + 6e307): one pole at -6e307 (the companion matrix [[-6e307]], balanced as itself)."""
    plant = from_transfer_function([1.0], [1.0, 6e307], input_name="u", output_name="y", state_prefix="x")
    assert plant.a.tolist() == [[-6e307]]
