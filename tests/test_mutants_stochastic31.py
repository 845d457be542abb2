"""Tests written for the surviving mutants of stochastic/ of the seed-31 blind sample.

Oracles: the documented contract of :func:`~errbudget.stochastic.psd.psd_factors` (":func:`psd_factor` of
each matrix of a stack (B, n, n)") and of :func:`~errbudget.stochastic.psd.psd_factor` (a factor L of shape
(n, r) with L Lᵀ = M, r the numerical rank, 0 for a zero matrix): a stack of B empty (0 x 0) matrices is
B factors of shape (0, 0), not a refusal.
"""

from __future__ import annotations

import numpy as np
import pytest

from errbudget.stochastic.psd import psd_factors


# ----------------------------------------------------------------------------- stochastic.psd.psd_factors

@pytest.mark.parametrize("count", [1, 3])
def test_psd_factors_of_a_stack_of_empty_matrices_are_empty_factors(count):
    """A stack (B, 0, 0): B factors of shape (n, r) = (0, 0) (n = 0 states, rank 0), each with L Lᵀ the
    empty matrix; kills seed-31 psd.psd_factors #13 (`count == 0 and n == 0`: the batched path's max over
    an empty axis raises ValueError) and #18 (`np.zeros(None)`: TypeError)."""
    for stack in (np.zeros((count, 0, 0)), [np.zeros((0, 0))] * count):
        got = psd_factors(stack, what="test")
        assert isinstance(got, list) and len(got) == count
        for factor in got:
            assert isinstance(factor, np.ndarray) and factor.shape == (0, 0)
            assert (factor @ factor.T).shape == (0, 0)


def test_psd_factors_of_an_empty_stack_is_an_empty_list():
    """B = 0 matrices of any n: no factor (the boundary of the guard of #13/#18, both forms agree here)."""
    assert psd_factors(np.zeros((0, 4, 4))) == []
    assert psd_factors(np.zeros((0, 0, 0))) == []
