"""Tests written for the surviving mutants of stochastic/ (discretize.py, expm.py) of the seed-31 blind
sample.

Oracles: closed forms of the exponential (a rotation, e^{[[0, 1], [-1, 0]] t} = [[cos t, sin t], [-sin t,
cos t]]; a nilpotent matrix's finite Taylor sum), on the float64 values of the inputs (the documented
array_like contract: the inputs are read as float64 numbers, whatever their type); and e^A to 40 digits
by mpmath.
"""

from __future__ import annotations

import numpy as np

from errbudget.stochastic.expm import expm_many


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
