"""Tests written for the surviving mutants of stochastic/ (propagation.py, sources.py) of the seed-32 blind sample.

Oracles: the documented refusal of :func:`~errbudget.stochastic.propagation.check_times` ("finite, >= 0,
strictly increasing") as every grid check of the package states it, an
:class:`~errbudget.errors.InputError` naming ``field="times"``, through ``check_times`` itself and its public
callers :func:`~errbudget.stochastic.propagation.propagate` and
:func:`~errbudget.stochastic.propagation.propagate_responses`; and the documented shapes of
:func:`~errbudget.stochastic.sources.augment`'s system (:class:`~errbudget.stochastic.sources.SourceSystem`:
``p0_factor`` (n, r) is "σ e_u for a random constant or a Gauss–Markov input", one column), against the
augmented system [[A, b], [0, f_u]], H = [C, d] written in the test from the module's table.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from errbudget.errors import InputError
from errbudget.model.parameters import Source
from errbudget.plant.lti import LinearPlant
from errbudget.stochastic.propagation import check_times, propagate, propagate_responses
from errbudget.stochastic.sources import augment

# ----------------------------------------------------------------------------- stochastic.propagation.check_times

_BAD_TIMES = [[-1.0, 2.0], [0.0, math.nan], [1.0, math.inf], [-math.inf], [0.5, -0.0 - 1e-300]]


@pytest.mark.parametrize("times", _BAD_TIMES)
def test_a_negative_or_non_finite_time_is_refused_naming_the_times_field(times):
    """kills seed-32 propagation.check_times #29 (the `field="times"` of the finite/>= 0 refusal dropped).

    The refusal's documented form, an InputError with field ``times`` (as its two sibling refusals, empty and
    not increasing, give it), checked on check_times and on both public callers that validate a grid with it;
    the oracle is the contract (type, field and what the message says), not an output of the code."""
    f, w, h = np.array([[-1.0]]), np.array([[1.0]]), np.array([[1.0]])
    calls = [lambda: check_times(times),
             lambda: propagate(f, w, h, np.zeros(1), np.zeros((1, 1)), times),
             lambda: propagate_responses(f, h, np.ones(1), times)]
    for call in calls:
        with pytest.raises(InputError) as info:
            call()
        assert info.value.field == "times"
        assert info.value.message.startswith("expected finite times >= 0 s")
        assert str(info.value).startswith("times: ")        # one_line(): the field leads the message


# ----------------------------------------------------------------------------- stochastic.sources.augment

def _plant(a11: float, a12: float, a21: float, a22: float) -> LinearPlant:
    """Two states driven by input u (b = [1, 0.5]), a third state not reachable from it, feedthrough d = 0.25."""
    a = np.array([[a11, a12, 0.0], [a21, a22, 0.0], [0.0, 0.0, -3.0]])
    b = np.array([[1.0], [0.5], [0.0]])
    c = np.array([[1.0, -2.0, 7.0]])
    return LinearPlant(a=a, b=b, c=c, d=np.array([[0.25]]), inputs=("u",), outputs=("y",),
                       states=("s1", "s2", "s3"))


@settings(max_examples=40, deadline=None)
@given(kind=st.sampled_from(["random_constant", "gauss_markov"]),
       sigma=st.floats(1e-9, 1e3), tau=st.floats(0.1, 1e4),
       a12=st.floats(-2.0, 2.0), a21=st.floats(-2.0, 2.0))
def test_a_random_constant_or_gauss_markov_source_starts_from_one_response_column(kind, sigma, tau, a12, a21):
    """kills seed-32 sources.augment #124 (`unit = np.zeros((n + 1, 2))`: the initial factor of a random
    constant or a Gauss–Markov input gets a second, zero column).

    Oracle: SourceSystem's documented p0_factor for these kinds, "σ e_u", the one column of shape (n + 1, 1)
    on the augmented system written here from the module's table (kept states s1, s2, then u; F = [[A, b],
    [0, f_u]] with f_u = 0 or -1/τ, H = [C, d], P0 = σ² e_u e_uᵀ); initial_factor() returns that column."""
    plant = _plant(-1.0, a12, a21, -0.5)
    src = Source(name="s", acts_on="u", kind=kind, value=sigma, correlation_time=tau if kind == "gauss_markov"
                 else None)
    sys = augment(plant, src)
    fu = -1.0 / tau if kind == "gauss_markov" else 0.0
    f = np.array([[-1.0, a12, 1.0], [a21, -0.5, 0.5], [0.0, 0.0, fu]])
    e_u = np.array([[0.0], [0.0], [1.0]])
    assert sys.states == ("s1", "s2", "s:u")
    np.testing.assert_allclose(sys.f, f, rtol=1e-15, atol=0)
    np.testing.assert_array_equal(sys.h, [[1.0, -2.0, 0.25]])
    np.testing.assert_allclose(sys.p0, sigma**2 * (e_u @ e_u.T), rtol=1e-15, atol=0)
    assert sys.p0_factor.shape == (3, 1)
    np.testing.assert_array_equal(sys.p0_factor, sigma * e_u)
    assert sys.initial_factor().shape == (3, 1)
