"""Tests written for the surviving mutants of engine/budget.py and engine/horizontal.py (docs/testing.md,
"Mutation testing"), each against an oracle of its own:

* the exact messages of the covariance checks (the project's CLI tests assert exact messages), the
  eigenvalues they quote being the closed form of a diagonal matrix;
* the probability inside a circle of an error with no covariance: the distribution function of a point
  mass, P(|e| <= r) = 1 for r >= |m| (r = 0 included), the same whether or not other rows carry an offset.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from errbudget.engine.horizontal import error_ellipse, probability_within, statistic
from errbudget.errors import InputError


@pytest.mark.parametrize("cov, message", [
    ([[1.0, math.nan], [math.nan, 1.0]], "expected finite variances, found NaN or inf"),
    ([[math.inf, 0.0], [0.0, 1.0]], "expected finite variances, found NaN or inf"),
    ([[1.0, 0.5], [0.0, 1.0]], "expected a symmetric covariance, found off-diagonal terms 0.5 and 0.0"),
    ([np.eye(2), [[1.0, 0.5], [0.0, 1.0]]],
     "expected a symmetric covariance, found off-diagonal terms 0.5 and 0.0 at index 1"),
    # diag(4, −1): eigenvalues 4 and −1
    ([[4.0, 0.0], [0.0, -1.0]], "expected a positive semi-definite covariance, found eigenvalues 4.0 and -1.0"),
    ([np.eye(2), [[4.0, 0.0], [0.0, -1.0]]],
     "expected a positive semi-definite covariance, found eigenvalues 4.0 and -1.0 at index 1"),
    (np.zeros((2, 3)), "expected shape (2, 2) or (T, 2, 2), found (2, 3)"),
])
@pytest.mark.parametrize("call", [error_ellipse, lambda c: probability_within(c, 1.0),
                                  lambda c: statistic("CEP50", c)])
def test_covariance_refusals_have_exact_messages(call, cov, message):
    """Each refusal names the field, what was expected and what was found, with an index only for a stack."""
    with pytest.raises(InputError) as exc:
        call(np.asarray(cov, dtype=float))
    assert (exc.value.field, exc.value.message) == ("cov2", message)


def test_no_covariance_is_a_point_mass_inside_every_circle_that_reaches_it():
    """e ≡ m: P(|e| <= r) = 1 for r >= |m| (r = 0 for m = 0 included: the distribution function is
    right-continuous), 0 below; the same for a row of a stack whose other rows carry an offset. A row with a
    covariance has no mass on a circle of radius 0, offset or not."""
    zero, eye = np.zeros((2, 2)), np.eye(2)
    assert probability_within(zero, 0.0) == 1.0
    assert probability_within(zero, 0.0, mean=[0.0, 0.0]) == 1.0
    np.testing.assert_array_equal(
        probability_within(np.stack([zero, zero, zero]), [0.0, 5.0, 4.999], mean=[[0.0, 0.0], [3.0, 4.0],
                                                                                  [3.0, 4.0]]), [1.0, 1.0, 0.0])
    np.testing.assert_array_equal(probability_within(np.stack([eye, eye]), [0.0, 0.0], mean=[[0.0, 0.0], [1.0, 0.0]]),
                                  [0.0, 0.0])
    assert probability_within(eye, 0.0) == 0.0
