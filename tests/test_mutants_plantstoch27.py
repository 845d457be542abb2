"""Tests written for the surviving mutants of plant/ and stochastic/ of the fourth sample (seed 27).

Oracles: the documented contracts (a series connection's input is its first plant's, so is its input unit;
every channel plant's input is in ``ACTS_ON_UNITS``; the plant state names a caller writes into an initial
condition, as ``test_montecarlo`` does; what is refused, with which exact message and field); the latitude
a leg starts from on a sphere, ``L0 + v_N t / r`` (the meridian arc of a sphere, written here); and
``Omega + v_E / (r cos L)`` > 0.1 / tau, the phase bound the docs state for a Gauss-Markov drift on a
type-1 equatorial gyro.
"""

from __future__ import annotations

import math
import re
from dataclasses import replace

import numpy as np
import pytest

from modelhelpers import make
from errbudget.errors import ModelError
from errbudget.model.modelfile import loads
from errbudget.model.parameters import Source
from errbudget.plant.channels import ACTS_ON_UNITS
from errbudget.plant.lti import from_transfer_function, series
from errbudget.plant.singleaxis import channel_plant
from errbudget.plant.threeaxis import check_sources
from errbudget.plant.voyage import MAX_SEGMENTS, segments
from errbudget.stochastic.sources import initial_condition_system

DEG = math.pi / 180.0
OMEGA = 7.292115e-5                     # rad/s, the Earth's rate (to 1e-6: the test keeps a 3 % margin)

# ----------------------------------------------------------------------------- plant.lti.series


def test_a_series_connection_takes_the_input_unit_of_its_first_plant():
    """y = G2 G1 u: the input is the first plant's, and so is its unit (not the second's, not none)."""
    first = from_transfer_function([1.0], [1.0, 0.0], input_name="drift", output_name="angle",
                                   state_prefix="a", input_unit="rad/s")
    second = from_transfer_function([2.0], [1.0, 3.0], input_name="angle", output_name="nav_error",
                                    state_prefix="b", input_unit="rad")
    both = series(first, second)
    assert both.inputs == ("drift",) and both.input_units == ("rad/s",)


# ----------------------------------------------------------------------------- plant.singleaxis.channel_plant

STATES = {  # the names the single-axis plants give their states (a caller's initial condition names them)
    ("type1", "pendulum_torque"): ("pen_pend0", "pen_pend1"),
    ("type1", "float_torque"): ("flo_int0", "flo_plat0", "flo_plat1", "flo_pend0", "flo_pend1"),
    ("type1", "gimbal_torque"): ("gim_plat0", "gim_plat1", "gim_pend0", "gim_pend1"),
    ("type1", "resolver"): ("res_pend0", "res_pend1"),
    ("type1", "initial_tilt"): ("ini_pend0", "ini_pend1"),
    ("type2", "pendulum_torque"): ("pen_pend0", "pen_pend1"),
    ("type2", "float_torque"): ("flo_int0", "flo_pend0", "flo_pend1"),
    ("type2", "initial_tilt"): ("ini_pend0", "ini_pend1"),
}
GYRO = [{"name": "g", "acts_on": "float_torque", "kind": "deterministic", "value": "0.01 deg/h"}]


@pytest.mark.parametrize("mech, channel", sorted(STATES))
def test_a_channel_plant_names_its_states_by_the_channel_and_takes_its_channels_unit(mech, channel):
    """channel_plant (called directly: build_plant keeps plants in a cache) names its states as documented
    callers rely on, and its input is in ACTS_ON_UNITS[channel] (through series connections too)."""
    plant = channel_plant(make(mech, sources=GYRO), channel)
    assert plant.states == STATES[mech, channel]
    assert plant.input_units == (ACTS_ON_UNITS[channel],)


@pytest.mark.parametrize("mech", ["type1", "type2"])
def test_an_initial_tilt_state_covariance_is_placed_on_the_states_a_caller_names(mech):
    """An initial condition on ("ini_pend0", "ini_pend1") (as test_montecarlo gives it) lands on those
    states: P0 holds the covariance in their rows and columns."""
    plant = channel_plant(make(mech, sources=GYRO), "initial_tilt")
    cov = np.diag([1e-8, 1e-14])
    system = initial_condition_system(plant, ("ini_pend0", "ini_pend1"), cov)
    idx = [plant.states.index("ini_pend0"), plant.states.index("ini_pend1")]
    np.testing.assert_array_equal(system.p0[np.ix_(idx, idx)], cov)


# ----------------------------------------------------------------------------- plant.threeaxis.check_sources

def test_a_kind_no_type1_equatorial_channel_takes_is_refused_saying_so():
    """A Source built in Python (the model file refuses unknown kinds first) of a kind neither one-gyro
    channel nor the equatorial pair takes: the exact message and field."""
    model = make("type1-3axis", sources=[{"name": "gx", "acts_on": "float_torque", "kind": "white",
                                          "value": "0.01 deg/h/sqrt(Hz)", "axis": "x"}])
    odd = Source(name="gx", acts_on="float_torque_inertial", kind="sinusoid", value=1e-8, axis="x")
    with pytest.raises(ModelError) as exc:
        check_sources(replace(model, sources=(odd,)))
    assert exc.value.message == (
        "a type-1 equatorial gyro is fixed in inertial space: float_torque_inertial on axis x takes kind "
        "'deterministic' or 'random_constant', found 'sinusoid'; no type-1 equatorial channel takes it "
        "(see docs/three-axis.md)")
    assert exc.value.field == "sources.gx.kind"


# ----------------------------------------------------------------------------- plant.voyage

def _voyage(legs: str, tau: float) -> str:
    return ('name = "voyage"\nmechanisation = "type1-3axis"\n[earth]\nlatitude = "48 deg"\n' + legs
            + '[[sources]]\nname = "gx"\nacts_on = "float_torque"\naxis = "x"\nkind = "gauss_markov"\n'
            f'value = "0.01 deg/h"\ncorrelation_time = "{tau!r} s"\n')


def test_a_leg_whose_plant_cannot_be_built_is_refused_naming_the_leg_and_its_start_latitude():
    """Leg 0 runs north 8 m/s for 6 h (on the sphere the latitude grows by v t / r), leg 1 runs east at
    20 m/s: there (Omega + v_E/(r cos L)) tau exceeds the 0.1 a type-1 equatorial Gauss-Markov drift may
    have, while Omega tau (leg 0) is 3 % below it. The model file is refused naming legs[1] and the
    latitude the leg starts from (4 decimals of a degree)."""
    tau = 0.97 * 0.1 / OMEGA
    legs = ('[[legs]]\nduration = "6 h"\nspeed = "8 m/s"\ncourse = "0 deg"\n'
            '[[legs]]\nduration = "6 h"\nspeed = "20 m/s"\ncourse = "90 deg"\n')
    with pytest.raises(ModelError) as exc:
        loads(_voyage(legs, tau), source="voyage.toml")
    radius = loads(_voyage("", tau), source="voyage.toml").earth.radius
    lat1 = 48.0 + 8.0 * 6.0 * 3600.0 / radius / DEG
    assert (OMEGA + 20.0 / (radius * math.cos(lat1 * DEG))) * tau > 0.1
    got = re.fullmatch(r"leg 1 \(from latitude (\S+) deg\): a gauss_markov drift on a type-1 equatorial gyro "
                       r"needs \(Omega \+ l'\) tau <= 0\.1 .*", exc.value.message)
    assert got is not None, exc.value.message
    assert abs(float(got.group(1)) - lat1) <= 5e-5 + 1e-9
    assert exc.value.field == "legs[1]"


@pytest.mark.parametrize("legs, field", [
    ('[[legs]]\nduration = "6 h"\nspeed = "8 m/s"\ncourse = "0 deg"\n', "legs"),
    ('[motion]\nspeed = "8 m/s"\ncourse = "0 deg"\n', "motion"),
])
def test_a_voyage_of_too_many_segments_is_refused_naming_its_legs_or_motion(legs, field):
    """More than MAX_SEGMENTS segments (a latitude step of 1e-9 rad over 6 h at 8 m/s north: ~2.7e7):
    refused with the message and the field of what moves, [[legs]] or [motion]."""
    model = loads(_voyage(legs, 600.0), source="voyage.toml")
    with pytest.raises(ModelError) as exc:
        segments(model, 6.0 * 3600.0, latitude_step=1e-9)
    assert exc.value.message == (f"the voyage needs more than {MAX_SEGMENTS} segments of 1e-09 rad latitude; "
                                 "take a shorter horizon or fewer north miles")
    assert exc.value.field == field
