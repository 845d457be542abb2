"""Swept values (--vary, --param) mean exactly what the same text means in a model file, and obey the same ranges."""

import pytest
from modelhelpers import make

from errbudget.errors import InputError
from errbudget.plant.mechanisation import acts_on_axes
from errbudget.model.keys import parse_value, resolve_key, with_value
from errbudget.model.parameters import MECHANISATIONS, SOURCE_KINDS

#: A value as a model file would write it, per channel SI unit, for a constant (and the white and random-walk forms).
TEXT = {
    "rad/s": ("0.01 deg/h", "0.001 deg/sqrt(h)", "0.001 deg/h/sqrt(h)"),
    "N*m": ("5 dyn*cm", "5 dyn*cm*sqrt(s)", "5 dyn*cm/sqrt(s)"),
    "rad": ("5 arcsec", "5 arcsec*sqrt(s)", "5 arcsec/sqrt(s)"),
    "m/s": ("20 m/s", "20 m/s*sqrt(s)", "20 m/s/sqrt(s)"),
    "rad*s/m": ("0.01 deg/h/g0", "0.001 deg/h/g0*sqrt(s)", "0.001 deg/h/g0/sqrt(s)"),   # gyro_g_drift
}
FLOAT_TORQUE_AS_TORQUE = ("5 dyn*cm", "5 dyn*cm*sqrt(s)", "5 dyn*cm/sqrt(s)")


def _text(channel_unit: str, kind: str, *, torque: bool = False) -> str:
    forms = FLOAT_TORQUE_AS_TORQUE if torque else TEXT[channel_unit]
    return forms[1] if kind == "white" else forms[2] if kind == "random_walk" else forms[0]


def _cases():
    from errbudget.plant.mechanisation import ACTS_ON_UNITS

    for mech in MECHANISATIONS:
        for acts_on, axes in acts_on_axes(mech).items():
            for kind in SOURCE_KINDS:
                for torque in ((False, True) if acts_on.startswith("float_torque") else (False,)):
                    yield mech, acts_on, axes[0] if axes else None, kind, _text(ACTS_ON_UNITS[acts_on], kind,
                                                                                   torque=torque)


def _model(mech, acts_on, axis, kind, value):
    source = {"name": "s", "acts_on": acts_on, "kind": kind, "value": value}
    if axis:
        source["axis"] = axis
    if kind == "gauss_markov":
        source["correlation_time"] = "10 min"
    other = {"name": "other", "acts_on": "initial_tilt" if "3axis" in mech else "velocity_step",
             "kind": "random_constant", "value": "10 arcsec" if "3axis" in mech else "1 m/s"}
    if "3axis" in mech:
        other["axis"] = "x"
    return make(mech, [source, other], gyro={"angular_momentum": "2e5 g*cm^2/s"})


def test_swept_source_value_equals_the_model_files_for_every_channel_and_kind():
    checked = 0
    for mech, acts_on, axis, kind, text in _cases():
        try:
            m = _model(mech, acts_on, axis, kind, text)
        except InputError:
            continue  # a combination the model file refuses (e.g. a white velocity step)
        # the same source written with another value, then swept to ``text``
        base = _model(mech, acts_on, axis, kind, text.replace("5 ", "7 ", 1).replace("20 ", "30 ", 1)
                      .replace("0.01 ", "0.02 ", 1).replace("0.001 ", "0.002 ", 1))
        pk = resolve_key(base, "sources.s.value")
        swept = parse_value(base, pk, text)
        assert swept == m.source("s").value, (mech, acts_on, kind, text)
        assert with_value(base, pk, swept).source("s").value == m.source("s").value
        checked += 1
    assert checked >= 60, checked   # every channel of every mechanisation, every kind it takes


def test_swept_pendulum_torque_is_not_divided_by_H():
    m = make("type1", [{"name": "f", "acts_on": "pendulum_torque", "kind": "random_constant", "value": "50 dyn*cm"}])
    pk = resolve_key(m, "sources.f.value")
    assert parse_value(m, pk, "5 dyn*cm") == pytest.approx(5e-7, rel=1e-15, abs=0)


@pytest.mark.parametrize("key, text, message", [
    ("tuning.mistuning", "1", r"^tuning.mistuning: expected -1 < value < 1, found '1'$"),
    ("platform.damping", "inf", r"^platform.damping: expected a finite value"),
    ("platform.bandwidth", "1e300 rad/s", r"^platform.bandwidth: expected 0.1 rad/s .. 10000 rad/s"),
    ("earth.latitude", "91 deg", r"^earth.latitude: expected -89 deg .. 89 deg, found '91 deg'$"),
    ("tuning.lag", "1e-300 s", r"^tuning.lag: expected 0 or 0.001 s .. 100 s"),
    ("sources.gyro unbalance.value", "1e300 deg/h", r"^sources.gyro unbalance.value: expected \|value\| <= 20.6 deg/h"),
    # in the unit written: 1e-4 rad/s times H = 0.01 kg m^2/s is 1e-6 N m = 10 dyn cm
    ("sources.gyro unbalance.value", "1e300 dyn*cm",
     r"^sources.gyro unbalance.value: expected \|value\| <= 10 dyn\*cm \(20.6 deg/h\)"),
    ("sources.pendulum friction.value", "1e300 dyn*cm", r"^sources.pendulum friction.value: expected \|value\| <= 1e\+07 dyn\*cm"),
    ("sources.velocity step.value", "3e8 m/s", r"^sources.velocity step.value: expected \|value\| <= 1.58e\+03 m/s"),
])
def test_swept_values_have_the_model_files_ranges(key, text, message):
    from errbudget.model.modelfile import load_default

    m = load_default()
    with pytest.raises(InputError, match=message):
        parse_value(m, resolve_key(m, key), text)
