"""Tests written for the surviving mutants of plant/ (errbudget/plant/lti.py) of the seed-31 blind sample.

Oracles: LAPACK's xGEBAL (``scipy.linalg.matrix_balance(permute=False)``) on a matrix whose column 0, already
scaled by 2^-702, would need a further 2^-293 (below the underflow guard ``scale * f <= SFMIN1 = 2^-970``)
while column 1 still moves: xGEBAL skips column 0 for that sweep and goes on with column 1 (entries powers
of 2, so the scales and the balanced matrix compare exactly); and Python's own float conversion, which
refuses a complex number (``float(1j)`` is a TypeError): ``block_diag``'s matrix is a float64 one, and a block
of Python complex numbers is refused as ``float()`` refuses it, not turned into its real part.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from errbudget.plant.lti import block_diag, matrix_balance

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
