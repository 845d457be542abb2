"""Tests written for the surviving mutants of plant/ and stochastic/ of the fifth sample (seed 28).

Oracles: the transfer function of a realisation, ``C (sI - A)^-1 B + D = num(s)/den(s)`` (np.polyval, written
here), and the documented types (``LinearPlant``'s matrices are real numpy arrays in SI units; ``array_like``
coefficients and factors, so Python numbers such as :class:`fractions.Fraction` are numbers); the variance of
a random walk, ``q t`` on any grid; that of a first-order Gauss-Markov state driven by white noise of intensity
``q`` from zero, ``q/(2k) (1 - e^{-2 k t})``; and that of a random constant of factor ``sigma``: ``sigma^2``.
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest

from errbudget.model.parameters import Source
from errbudget.plant.lti import LinearPlant, from_transfer_function
from errbudget.stochastic.gridded import grid_rms
from errbudget.stochastic.propagation import MIN_UNIFORM_RUN, propagate
from errbudget.stochastic.sources import augment

# ----------------------------------------------------------------------------- plant.lti.from_transfer_function


def _response(g: LinearPlant, s: complex) -> complex:
    n = g.a.shape[0]
    return complex((g.c @ np.linalg.solve(s * np.eye(n) - g.a, g.b) + g.d)[0, 0])


def test_exact_fraction_coefficients_give_a_float_plant_of_that_transfer_function():
    """num, den are array_like: Fractions (exact coefficients) are realised as the float64 plant of
    num(s)/den(s) (a real numpy plant, not one of Python objects)."""
    num, den = [Fraction(1, 3), Fraction(5, 2)], [1, Fraction(7, 4), Fraction(3, 8)]
    g = from_transfer_function(num, den, input_name="u", output_name="y", state_prefix="x")
    for name in ("a", "b", "c", "d"):
        assert getattr(g, name).dtype == np.float64, name
    for s in (0.3j, 1.0 + 2.0j, -0.1 + 5.0j):
        want = np.polyval([float(x) for x in num], s) / np.polyval([float(x) for x in den], s)
        assert abs(_response(g, s) - want) <= 1e-13 * abs(want)


def test_a_complex_numerator_is_refused_not_realised_as_a_complex_plant():
    """An error model's transfer function has real coefficients: a complex one is refused (TypeError),
    as numpy refuses complex numbers where it takes floats; no complex C or D comes out."""
    with pytest.raises(TypeError):
        from_transfer_function([1j], [1.0, 2.0], input_name="u", output_name="y", state_prefix="x")


# ----------------------------------------------------------------------------- stochastic.gridded._run

def _scalar_plant(a: float) -> LinearPlant:
    return LinearPlant(a=np.array([[a]]), b=np.array([[1.0]]), c=np.array([[1.0]]), d=np.zeros((1, 1)),
                       inputs=("u",), outputs=("y",), states=("x",))


def test_white_noise_from_zero_covariance_on_a_uniform_grid_from_the_first_step():
    """x' = -k x + w, P(0) = 0: P(t) = q/(2k) (1 - e^{-2kt}). The grid dt, 2 dt, ... is one uniform run from
    its first point, where the covariance so far is still zero (the noise alone makes it grow)."""
    k, value = 0.05, 2.0
    system = augment(_scalar_plant(-k), Source(name="w", acts_on="u", kind="white", value=value))
    q = float(system.w[0, 0])
    assert np.all(system.p0 == 0.0) and q > 0.0
    t = 0.5 * np.arange(1.0, 3 * MIN_UNIFORM_RUN + 1.0)
    rms = grid_rms([("w", system)], t)[:, 0, 0]
    want = np.sqrt(q / (2.0 * k) * (1.0 - np.exp(-2.0 * k * t)))
    np.testing.assert_allclose(rms, want, rtol=1e-10)


# ----------------------------------------------------------------------------- stochastic.propagation

def test_a_random_walk_on_a_grid_of_two_step_sizes_and_back_has_variance_q_t():
    """x' = w (a random walk): P(t) = q t on any grid. Runs of steps 1, 2, 1 s (each a uniform run longer
    than MIN_UNIFORM_RUN): each run is taken with its own step."""
    q = 3.0e-4
    dts = np.r_[np.full(MIN_UNIFORM_RUN + 8, 1.0), np.full(MIN_UNIFORM_RUN + 8, 2.0),
                np.full(MIN_UNIFORM_RUN + 8, 1.0)]
    t = np.cumsum(dts)
    pr = propagate(np.zeros((1, 1)), np.array([[q]]), np.eye(1), np.zeros(1), None, t)
    np.testing.assert_allclose(pr.cov[:, 0, 0], q * t, rtol=1e-12)
    np.testing.assert_allclose(pr.final_state_cov[0, 0], q * t[-1], rtol=1e-12)


def test_an_initial_factor_of_fractions_is_a_random_constant_of_that_sigma():
    """p0_factor is array_like: an exact Fraction sigma gives the random constant's variance sigma^2 at
    every time (x' = 0, no noise)."""
    sigma = Fraction(3, 7)
    pr = propagate(np.zeros((1, 1)), np.zeros((1, 1)), np.eye(1), np.zeros(1), None, [0.0, 1.0, 10.0],
                   p0_factor=[[sigma]])
    np.testing.assert_allclose(pr.cov[:, 0, 0], float(sigma) ** 2, rtol=1e-15)
