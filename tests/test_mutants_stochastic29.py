"""Tests written for the surviving mutants of stochastic/ of the sixth sample (seed 29).

Oracles: the documented contracts: what is refused, with which exact message (naming what was being
computed: the ``what`` a caller passes, the initial condition covariance) and which field; and
:class:`~errbudget.stochastic.sources.SourceSystem`'s ``deterministic`` flag, a bool that is False for a
random source (the equatorial pair of white noise is random); and, for systems of different state sizes on
one grid, x' = -k x + u from x(0) = 0: white u of intensity q gives P(t) = q/(2k) (1 - e^{-2kt}), a random
constant u of factor sigma gives x(t) = u (1 - e^{-kt})/k, RMS sigma (1 - e^{-kt})/k.
"""

from __future__ import annotations

import numpy as np
import pytest

from modelhelpers import make
from errbudget.errors import ModelError, NumericalError
from errbudget.model.parameters import Source
from errbudget.plant.lti import LinearPlant
from errbudget.plant.mechanisation import build_plant
from errbudget.stochastic.gridded import grid_rms
from errbudget.stochastic.propagation import MIN_UNIFORM_RUN, discrete_step
from errbudget.stochastic.sources import augment, check_source, initial_condition_system


def _scalar_plant(a: float) -> LinearPlant:
    return LinearPlant(a=np.array([[a]]), b=np.array([[1.0]]), c=np.array([[1.0]]), d=np.zeros((1, 1)),
                       inputs=("u",), outputs=("y",), states=("x",))


# ----------------------------------------------------------------------------- stochastic.gridded._groups

def test_systems_of_different_state_sizes_on_one_grid_each_give_their_own_rms():
    """One padded stack (1 state for white noise, 2 for a random constant's shaping state): each system's
    RMS is its own closed form, on a grid with a uniform run and irregular points."""
    k, q_value, sigma = 0.05, 2.0, 0.3
    plant = _scalar_plant(-k)
    white = augment(plant, Source(name="w", acts_on="u", kind="white", value=q_value))
    const = augment(plant, Source(name="c", acts_on="u", kind="random_constant", value=sigma))
    assert white.f.shape[0] != const.f.shape[0]
    q = float(white.w[0, 0])
    t = np.r_[0.0, 0.3, 1.0 + 0.5 * np.arange(2 * MIN_UNIFORM_RUN), 200.0, 437.5]
    rms = grid_rms([("c", const), ("w", white)], t)[:, 0, :]
    np.testing.assert_allclose(rms[:, 0], sigma * (1.0 - np.exp(-k * t)) / k, rtol=1e-10, atol=1e-300)
    np.testing.assert_allclose(rms[:, 1], np.sqrt(q / (2.0 * k) * (1.0 - np.exp(-2.0 * k * t))), rtol=1e-10,
                               atol=1e-300)


# ----------------------------------------------------------------------------- stochastic.propagation.discrete_step

def test_a_scaled_step_whose_noise_is_indefinite_is_refused_naming_what_the_caller_said():
    """An indefinite intensity (w = -1) with noise_scale 2: the process noise over the step is negative,
    refused with the caller's ``what`` at the head of the message (as with noise_scale 1)."""
    for scale in (1.0, 2.0):
        with pytest.raises(NumericalError) as exc:
            discrete_step(np.array([[-0.1375]]), np.array([[-1.0]]), 1.0, what="my system", noise_scale=scale)
        assert str(exc.value).startswith("my system: process noise over 1 s: not positive semi-definite")


# ----------------------------------------------------------------------------- stochastic.sources

def test_an_equatorial_pair_of_white_noise_is_a_random_system():
    model = make("type1-3axis", sources=[{"name": "pair", "acts_on": "float_torque_inertial", "kind": "white",
                                          "value": "0.001 deg/sqrt(h)", "axis": "xy"}])
    system = augment(build_plant(model), model.sources[0])
    assert system.deterministic is False


def test_an_unknown_kind_is_refused_with_its_field():
    """A Source built in Python (the model file refuses unknown kinds first)."""
    with pytest.raises(ModelError) as exc:
        check_source(_scalar_plant(-0.1), Source(name="s", acts_on="u", kind="sinusoid", value=1.0))
    assert exc.value.message == "source 's': unknown kind 'sinusoid'"
    assert exc.value.field == "sources.kind"


def test_an_inertial_float_torque_on_a_plant_without_rot_states_is_refused_with_its_field():
    with pytest.raises(ModelError) as exc:
        check_source(_scalar_plant(-0.1), Source(name="s", acts_on="float_torque_inertial", kind="white",
                                                 value=1.0, axis="xy"))
    assert exc.value.message == "float_torque_inertial exists for type1-3axis only"
    assert exc.value.field == "sources.acts_on"


def test_an_indefinite_initial_covariance_is_refused_naming_it():
    with pytest.raises(NumericalError) as exc:
        initial_condition_system(_scalar_plant(-0.1), ("x",), [[-1.0]])
    assert str(exc.value).startswith("initial condition covariance: not positive semi-definite")
