"""Tests written for the surviving mutants of plant/ of the seed-30 blind sample.

Oracles: the documented contracts: what is refused, with which exception type and which field
(``platform`` for an unstable type-1 platform loop given by a library caller; ``legs[i].duration`` for a
leg without a duration that is not the last; ``legs[i].duration`` for a track that reaches the pole
margin |L| >= pi/2 - 1e-6 rad, the margin :func:`errbudget.plant.voyage.segments` refuses too, with the
end latitude computed in the test from the sphere's closed form L0 + v_N t / r); and, for the three-axis
plant on a non-rotating sphere at the equator, the single-axis transfer function of eq. 3.38,
lat = (J_P p^2 + m g h) / (D p) d with D = (J_P + K) p^2 + m g h, K = m h r - J_P, whose step response
is d (t - (1 - kappa) sin(w t) / w), kappa = J_P / (m h r), w = sqrt(g / r), against the plant's own
step response by scipy's matrix exponential of the augmented system.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from filter_oracle import constant_input_states

from modelhelpers import make
from errbudget.errors import ModelError
from errbudget.model.modelfile import loads
from errbudget.plant.mechanisation import build_plant
from errbudget.plant.voyage import check_legs, parse_legs, segments


# ----------------------------------------------------------------------------- plant.singleaxis._check_loop

@pytest.mark.parametrize("key", ["bandwidth", "damping"])
@pytest.mark.parametrize("value", [0.0, -1.0])
def test_unstable_type1_platform_loop_from_a_library_caller_names_platform(key, value):
    """A model file cannot give bandwidth or damping <= 0 (the schema refuses them), a library caller can
    (``dataclasses.replace``): build_plant refuses it as build_plant's docstring says, a ModelError naming
    the section ``platform``. Kills seed-30 singleaxis._check_loop #41 (field "XXplatformXX")."""
    model = make("type1", sources=[dict(name="ft", acts_on="float_torque", kind="deterministic", value="1e-6 rad/s")])
    bad = replace(model, platform=replace(model.platform, **{key: value}))
    with pytest.raises(ModelError) as info:
        build_plant(bad)
    assert info.value.field == "platform"
    assert "platform loop is unstable" in info.value.message


# ----------------------------------------------------------------------------- plant.threeaxis._plant

def _step_output(plant, channel: str, value: float, t: float) -> np.ndarray:
    """y(t) for a constant input ``value`` on ``channel`` from x(0) = 0: expm of [[A, b], [0, 0]] t."""
    x = constant_input_states(plant, channel, value, t)
    return plant.c @ x + plant.d[:, plant.inputs.index(channel)] * value


def test_drift_response_with_a_heavy_pendulum_is_the_single_axis_closed_form():
    """Type 2 three-axis, Omega = 0, L = 0, sphere of r = 1e5 m, m h = 0.01 kg m, J_P = 500 kg m^2
    (kappa = J_P/(m h r) = 0.5: the J_P p^2 term of eq. 3.38 is half the response): a constant drift d of
    the y gyro gives north = d (t - (1 - kappa) sin(w t)/w), of the x gyro east = -d (t - ...), w^2 = g/r.
    The default J_P/(m h r) = 8e-9 hides the sign of the kappa d term of e_k = s_k - kappa d_k; the mutant's
    +kappa d gives d (t - (1 + kappa) sin(w t)/w). Kills seed-30 threeaxis._plant #214
    (``eu[row] -= kappa du`` -> ``eu[row] = kappa du``)."""
    r, g, mh, jp = 1e5, 9.8, 0.01, 500.0
    model = make("type2-3axis",
                 sources=[dict(name="gx", acts_on="float_torque", axis="x", kind="deterministic", value="0.01 deg/h")],
                 earth={"radius": f"{r} m", "gravity": f"{g} m/s**2", "rotation_rate": "0 rad/s", "latitude": "0 deg"},
                 pendulum={"unbalance": f"{mh} kg*m", "moment_of_inertia": f"{jp} kg*m**2"})
    plant = build_plant(model)
    kappa, w, d = jp / (mh * r), math.sqrt(g / r), 1e-7
    for axis, output, sign in (("y", "north", 1.0), ("x", "east", -1.0)):
        for t in (100.0, 250.0, 400.0, 900.0, 3000.0):
            got = _step_output(plant, f"float_torque_{axis}", d, t)[plant.outputs.index(output)]
            expected = sign * d * (t - (1.0 - kappa) * math.sin(w * t) / w)
            assert got == pytest.approx(expected, rel=1e-9, abs=1e-12 * d * t), (axis, t)


# ----------------------------------------------------------------------------- plant.voyage.parse_legs

def test_missing_duration_on_a_leg_but_the_last_names_that_legs_duration():
    """parse_legs's contract: a duration is required on every leg but the last; the refusal is a ModelError
    naming ``legs[i].duration`` (also under another prefix). Kills seed-30 voyage.parse_legs #37
    (the field dropped)."""
    with pytest.raises(ModelError) as info:
        parse_legs([{"speed": "5 m/s"}, {"speed": "6 m/s"}])
    assert info.value.field == "legs[0].duration"
    with pytest.raises(ModelError) as info:
        parse_legs([{"duration": "1 h"}, {"speed": "5 m/s"}, {"course": "90 deg"}], field_prefix="route")
    assert info.value.field == "route[1].duration"
    text = ('name = "v"\nmechanisation = "type2-3axis"\n[[legs]]\nspeed = "5 m/s"\n[[legs]]\nspeed = "6 m/s"\n'
            '[[sources]]\nname = "gx"\nacts_on = "float_torque"\naxis = "x"\nkind = "deterministic"\n'
            'value = "0.01 deg/h"\n')
    with pytest.raises(ModelError) as info:
        loads(text)
    assert info.value.field == "legs[0].duration"


# ----------------------------------------------------------------------------- plant.voyage.check_legs

def _north_leg_model(duration: float):
    return loads('name = "v"\nmechanisation = "type2-3axis"\n[earth]\nlatitude = "89 deg"\n'
                 f'[[legs]]\nduration = "{duration!r} s"\nspeed = "10 m/s"\ncourse = "0 deg"\n'
                 '[[sources]]\nname = "gx"\nacts_on = "float_torque"\naxis = "x"\nkind = "deterministic"\n'
                 'value = "0.01 deg/h"\n')


def test_a_track_ending_exactly_at_the_pole_margin_is_refused_like_the_budget_refuses_it():
    """One leg due north at 10 m/s from 89 deg on the default sphere (r = 6.4e6 m): its end latitude is
    L0 + (v/r) t (the closed form on a sphere). The duration t is found in the test, ulp by ulp, so that
    the end is exactly pi/2 - 1e-6 rad, the pole margin. The budget's segments (one segment: latitude_step
    1 rad) refuses that track; so must the model file's check, naming ``legs[0].duration`` (the mutant's
    ``>`` lets the model validate and its budget then fail). One duration below the margin both accept.
    Kills seed-30 voyage.check_legs #56 (``>=`` -> ``>``)."""
    margin = math.pi / 2 - 1e-6
    probe = _north_leg_model(3600.0)
    lat0, rate = probe.earth.latitude, 10.0 / probe.earth.radius
    t = (margin - lat0) / rate
    for _ in range(1000):
        if lat0 + rate * t == margin:
            break
        t = math.nextafter(t, math.inf if lat0 + rate * t < margin else -math.inf)
    assert lat0 + rate * t == margin
    below = t
    while lat0 + rate * below >= margin:
        below = math.nextafter(below, 0.0)

    model = _north_leg_model(below)          # validates: the end is below the margin
    assert segments(model, below, latitude_step=1.0)[-1].latitude_end < margin
    at_margin = replace(model, extra={**model.extra, "legs": (replace(model.extra["legs"][0], duration=t),)})
    with pytest.raises(ModelError):
        segments(at_margin, t, latitude_step=1.0)
    with pytest.raises(ModelError) as info:
        check_legs(at_margin)
    assert info.value.field == "legs[0].duration"
    with pytest.raises(ModelError) as info:
        _north_leg_model(t)
    assert info.value.field == "legs[0].duration"
