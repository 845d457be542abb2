"""Units at the edge: every alias, angle as a dimension, error messages."""

import math

import pytest

from errbudget import units
from errbudget.errors import UnitError

DEG = math.pi / 180
H = 3600.0


@pytest.mark.parametrize("text, expected, si", [
    ("0.01 deg/h", "rad/s", 0.01 * DEG / H),
    ("0.01 deg/hour", "rad/s", 0.01 * DEG / H),
    ("0.001 deg/sqrt(h)", "rad/s**0.5", 0.001 * DEG / math.sqrt(H)),
    ("0.001 deg/√h", "rad/s**0.5", 0.001 * DEG / math.sqrt(H)),
    ("0.001 deg/√(h)", "rad/s**0.5", 0.001 * DEG / math.sqrt(H)),
    ("0.001 deg/h**0.5", "rad/s**0.5", 0.001 * DEG / math.sqrt(H)),
    ("0.01 deg/h/sqrt(h)", "rad/s**1.5", 0.01 * DEG / H**1.5),
    ("1 dyn*cm", "N*m", 1e-7),
    ("50 dyn cm", "N*m", 5e-6),
    ("5 arcsec", "rad", 5 * DEG / 3600),
    ("1 arcmin", "rad", DEG / 60),
    ("1 nmi", "m", 1852.0),
    ("1 h", "s", 3600.0),
    ("10 min", "s", 600.0),
    ("600s", "s", 600.0),
    ("9.8 m/s^2", "m/s**2", 9.8),
    ("1 g0", "m/s**2", 9.80665),
    ("10 ug0", "m/s**2", 9.80665e-5),
    ("10 microg0", "m/s**2", 9.80665e-5),
    ("2 mg0", "m/s**2", 2 * 9.80665e-3),
    ("1 meru", "rad/s", 7.2921e-8),
    ("1e5 g*cm^2/s", "kg*m**2/s", 1e-2),
    ("3 ppm", "", 3e-6),
    ("1 rpm", "rad/s", 2 * math.pi / 60),
    ("0.2 kg*m", "kg*m", 0.2),
])
def test_aliases(text, expected, si):
    value, unit = units.parse(text, expected)
    assert unit == expected
    assert value == pytest.approx(si, rel=1e-12, abs=0)


def test_hertz_is_not_a_drift_rate():
    with pytest.raises(UnitError, match=r"field: expected 'rad/s', found '1 Hz'"):
        units.parse("1 Hz", "rad/s", field="field")


def test_sqrt_is_not_silently_dropped():
    # a bad alias could turn sqrt(h) into h: the two must differ by sqrt(3600)
    a = units.parse("1 deg/sqrt(h)", "rad/s**0.5")[0]
    with pytest.raises(UnitError):
        units.parse("1 deg/h", "rad/s**0.5")
    assert a == pytest.approx(DEG / 60.0)


def test_bare_number_needs_dimensionless_field():
    assert units.parse(0.5, "")[0] == 0.5
    with pytest.raises(UnitError, match="bare number"):
        units.parse(0.5, "m")
    with pytest.raises(UnitError, match="a unit is missing"):
        units.parse("0.5", "m")


def test_unknown_unit_names_the_field():
    with pytest.raises(UnitError, match=r"^x\.y: cannot read '1 furlongz'"):
        units.parse("1 furlongz", "m", field="x.y")


def test_first_matching_alternative_wins():
    assert units.parse("1 dyn*cm", ("rad/s", "N*m")) == (pytest.approx(1e-7), "N*m")


def test_convert_round_trip():
    assert units.convert(units.parse("7 arcsec", "rad")[0], "rad", "arcsec") == pytest.approx(7.0, rel=1e-14, abs=0)
