"""Tests written for the surviving mutants of the third sample (seed 26) in engine/budget.py,
engine/horizontal.py and filtering/ (docs/testing.md, "Mutation testing"), each against an oracle of its own:

* a voyage budget's Earth radius (BudgetResult.radius: "an angular error ε is a position error ε·r") is the
  model file's ``[earth] radius``, a value written in the test, the same as the time-invariant budget of the
  same model without its legs;
* the probability inside a circle for a circular covariance σ² I against the closed form
  P(|e| <= r) = 1 - exp(-r² / (2σ²)), whatever real number type the radius is given in (int, Fraction,
  Decimal, numpy scalars) and at any scale (the closed form depends on r/σ only: a radius of 2**32 m as an
  int included, beyond the square an int64 holds);
* the exact one-line messages and fields of refused inputs (the project's CLI tests pin them): a covariance
  that is not numbers, a mean that is not finite, an initial SD that is negative or NaN.
"""

from __future__ import annotations

import math
from decimal import Decimal
from fractions import Fraction

import numpy as np
import pytest

from errbudget.engine.budget import run_budget, voyage_budget
from errbudget.engine.horizontal import cep, probability_within
from errbudget.errors import InputError
from errbudget.filtering.system import build_system
from errbudget.model.modelfile import loads, resolve
from errbudget.plant.mechanisation import build_plant

from test_voyage import LEGS, voyage_model


# ----------------------------------------------------------------------------- engine/budget.py

def test_a_voyage_budget_carries_the_model_files_earth_radius():
    """The radius a voyage's result carries (what a Monte Carlo's or a gate's result copies, the metres of a
    length limit) is the one written in the model file, as the stationary budget of the same model has it."""
    radius = 6371.0e3                                   # not the default 6.4e6 m
    model = loads(voyage_model("type2-3axis", "sphere", legs=LEGS[:2], extra='radius = "6371 km"\n'))
    still = loads(voyage_model("type2-3axis", "sphere", legs=[], extra='radius = "6371 km"\n'))
    for result in (voyage_budget(model, [3600.0]), run_budget(model, [3600.0])):
        assert result.radius == pytest.approx(radius, rel=1e-15)
    assert run_budget(still, [3600.0]).radius == pytest.approx(radius, rel=1e-15)


# ----------------------------------------------------------------------------- engine/horizontal.py

@pytest.mark.parametrize("radius, sigma", [
    (3, 2.0), (Fraction(3, 2), 1.0), (Decimal("1.5"), 1.0), (np.int32(3), 2.0), (np.float32(1.5), 1.0),
    (2**32, 2.0**32),                                   # r² = 2**64: beyond an int64, not beyond a float
])
def test_a_radius_of_any_real_number_type_is_the_same_radius(radius, sigma):
    """P(|e| <= r) of e ~ N(0, σ² I) is 1 - exp(-r²/(2σ²)) (the Rayleigh distribution function), for a
    radius given as any real number (the docstring: a float or array_like; a number is read as a float)."""
    r = float(radius)
    want = 1.0 - math.exp(-r * r / (2.0 * sigma * sigma))
    got = probability_within(sigma * sigma * np.eye(2), radius)
    assert got == pytest.approx(want, rel=1e-12)
    # a zero offset is no offset: the same probability
    assert probability_within(sigma * sigma * np.eye(2), radius, mean=[0.0, 0.0]) == pytest.approx(want, rel=1e-12)


@pytest.mark.parametrize("cov2", ["north", [[1.0, 0.0], [0.0]], [["a", "b"], ["c", "d"]]])
@pytest.mark.parametrize("call", [lambda c: probability_within(c, 1.0), cep])
def test_a_covariance_that_is_not_numbers_is_refused_with_the_exact_message(cov2, call):
    """The message says what was expected and quotes what was found, under the field cov2."""
    with pytest.raises(InputError) as exc:
        call(cov2)
    assert (exc.value.field, exc.value.message) == (
        "cov2", f"expected a (2, 2) or (T, 2, 2) array of numbers, found {cov2!r}")


@pytest.mark.parametrize("mean", [[math.nan, 0.0], [0.0, math.inf], [[1.0, 0.0], [-math.inf, 1.0]]])
def test_a_mean_that_is_not_finite_is_refused_under_the_field_mean(mean):
    """A NaN or infinite offset is refused, naming the field ``mean`` (how the CLI names the offset)."""
    cov = np.eye(2) if np.ndim(mean) == 1 else np.stack([np.eye(2), np.eye(2)])
    with pytest.raises(InputError) as exc:
        probability_within(cov, 1.0, mean=mean)
    assert (exc.value.field, exc.value.message) == ("mean", "expected a finite mean, found NaN or inf")
    assert str(exc.value) == "mean: expected a finite mean, found NaN or inf"


# ----------------------------------------------------------------------------- filtering/system.py

@pytest.mark.parametrize("sd", [-1.0, math.nan, -math.inf])
def test_a_negative_or_nan_initial_sd_is_refused_with_the_exact_message(sd):
    """An initial SD must be a finite number >= 0; the message quotes it under initial_sd.<state>."""
    model = resolve("type2-3axis")
    with pytest.raises(InputError) as exc:
        build_system(build_plant(model), model.sources, initial_sd={"s_y": 1e-6, "s_x": sd})
    assert (exc.value.field, exc.value.message) == ("initial_sd.s_x", f"expected an SD >= 0, found {sd!r}")
    assert str(exc.value) == f"initial_sd.s_x: expected an SD >= 0, found {sd!r}"
