"""Datasheet unit spellings: every accepted one against a hand-computed SI factor, every refused one with its hint.

The factors are written out here from the definitions (1 deg = pi/180 rad, 1 h = 3600 s, g0 = 9.80665 m/s^2),
not taken from errbudget.units, so that a wrong alias cannot agree with itself.
"""

import math
import shutil

import pytest

from errbudget import units
from errbudget.errors import UnitError

DEG = math.pi / 180.0          # rad
H = 3600.0                     # s
G0 = 9.80665                   # m/s^2 (CGPM 1901)
ROOT_H = math.sqrt(H)          # sqrt(s) in one sqrt(h): 60

# (text, expected SI unit(s), hand-computed SI value, matched unit)
ACCEPTED = [
    # angle random walk: deg/sqrt(h) = (pi/180)/60 rad/sqrt(s)
    ("0.05 deg/rt-hr", "rad/s**0.5", 0.05 * DEG / ROOT_H, "rad/s**0.5"),
    ("0.05 deg/rt-h", "rad/s**0.5", 0.05 * DEG / ROOT_H, "rad/s**0.5"),
    ("0.05 deg/rthr", "rad/s**0.5", 0.05 * DEG / ROOT_H, "rad/s**0.5"),
    ("0.05 deg/√hr", "rad/s**0.5", 0.05 * DEG / ROOT_H, "rad/s**0.5"),
    ("0.05 deg/√h", "rad/s**0.5", 0.05 * DEG / ROOT_H, "rad/s**0.5"),
    ("0.05 deg/sqrt(hr)", "rad/s**0.5", 0.05 * DEG / ROOT_H, "rad/s**0.5"),
    # rate noise density: 1 deg/h/sqrt(Hz) = (pi/180)/3600 rad/s * sqrt(s) = (pi/180)/3600 rad/sqrt(s)
    ("3 deg/h/√Hz", "rad/s**0.5", 3 * DEG / H, "rad/s**0.5"),
    ("3 deg/hr/rtHz", "rad/s**0.5", 3 * DEG / H, "rad/s**0.5"),
    ("3 deg/hr/rt-Hz", "rad/s**0.5", 3 * DEG / H, "rad/s**0.5"),
    ("3 deg/h/sqrt(Hz)", "rad/s**0.5", 3 * DEG / H, "rad/s**0.5"),
    # bias: degree per hour
    ("0.01 dph", "rad/s", 0.01 * DEG / H, "rad/s"),
    ("0.01 deg/hr", "rad/s", 0.01 * DEG / H, "rad/s"),
    # rate random walk written the datasheet way: deg/h/rt-hr = (pi/180)/3600^1.5 rad/s^1.5
    ("0.002 deg/hr/rt-hr", "rad/s**1.5", 0.002 * DEG / H**1.5, "rad/s**1.5"),
    ("0.002 dph/√h", "rad/s**1.5", 0.002 * DEG / H**1.5, "rad/s**1.5"),
    ("5 arcsec", "rad", 5 * DEG / 3600.0, "rad"),
    ("3 ppm", "", 3e-6, ""),
    # accelerations: g-words are fractions of g0 where an acceleration is expected
    ("20 µg", "m/s**2", 20e-6 * G0, "m/s**2"),     # U+00B5 MICRO SIGN
    ("20 μg", "m/s**2", 20e-6 * G0, "m/s**2"),     # U+03BC GREEK SMALL LETTER MU
    ("20 ug", "m/s**2", 20e-6 * G0, "m/s**2"),
    ("2 mg", "m/s**2", 2e-3 * G0, "m/s**2"),
    ("1 g", "m/s**2", G0, "m/s**2"),
    ("20 ug0", "m/s**2", 20e-6 * G0, "m/s**2"),
    ("20 µg0", "m/s**2", 20e-6 * G0, "m/s**2"),
    ("20 ug", ("N*m", "m/s**2"), 20e-6 * G0, "m/s**2"),    # a pendulum torque given as an acceleration
    ("50 ug/√Hz", "(m/s**2)*s**0.5", 50e-6 * G0, "(m/s**2)*s**0.5"),
    ("50 µg/rtHz", "(m/s**2)*s**0.5", 50e-6 * G0, "(m/s**2)*s**0.5"),
    # g-sensitive drift coefficients: deg/h per g0 = (pi/180)/3600 / 9.80665 rad s / m
    ("0.01 deg/h/g0", "rad*s/m", 0.01 * DEG / H / G0, "rad*s/m"),
    ("0.01 dph/g0", "rad*s/m", 0.01 * DEG / H / G0, "rad*s/m"),
    ("0.01 deg/hr/g0", "rad*s/m", 0.01 * DEG / H / G0, "rad*s/m"),
    # grams stay grams where a mass is meant
    ("1e5 g*cm^2/s", "kg*m**2/s", 1e-2, "kg*m**2/s"),
    ("1000 g*cm^2", "kg*m**2", 1e-4, "kg*m**2"),
    ("5 mg", "kg", 5e-6, "kg"),
]


@pytest.mark.parametrize("text, expected, si, matched", ACCEPTED)
def test_accepted_spelling(text, expected, si, matched):
    value, unit = units.parse(text, expected)
    assert unit == matched
    assert value == pytest.approx(si, rel=1e-12, abs=0)


def test_noise_density_is_one_sixtieth_of_deg_per_root_hour():
    # 1 deg/h/sqrt(Hz) = deg/(3600 s) * sqrt(s) = deg/(60 sqrt(s)) / 60 = (1/60) deg/sqrt(h)
    density = units.parse("1 deg/h/√Hz", "rad/s**0.5")[0]
    arw = units.parse("1 deg/√h", "rad/s**0.5")[0]
    assert density == pytest.approx(arw / 60.0, rel=1e-14, abs=0)


# (text, expected SI unit(s), message fragment)
REFUSED = [
    ("0.01 deg/h/g", "rad*s/m", "pint's 'g' is the gram; write '0.01 deg/h/g0' (g0 is the standard gravity"),
    ("0.01 deg/hr/g", "rad*s/m", "write '0.01 deg/hr/g0'"),
    ("0.01 dph/g", "rad*s/m", "write '0.01 dph/g0'"),
    ("10 deg/h/mg", "rad*s/m", "write '10 deg/h/mg0'"),
    ("0.1 deg/h/µg", "rad*s/m", "write '0.1 deg/h/µg0'"),
    ("0.1 deg/h/ug", "rad*s/m", "write '0.1 deg/h/ug0'"),
]


@pytest.mark.parametrize("text, expected, fragment", REFUSED)
def test_refused_spelling_has_its_hint(text, expected, fragment):
    with pytest.raises(UnitError) as info:
        units.parse(text, expected, field="sources.g drift.value")
    message = str(info.value)
    assert message.startswith("sources.g drift.value: expected 'rad*s/m', found ")
    assert fragment in message
    assert "\n" not in message


@pytest.mark.parametrize("text, expected", [
    ("20 ug", "N*m"),            # a torque-only field: no acceleration reading, the usual dimension message
    ("1 deg/h", "rad/s**0.5"),   # a bias where a root PSD is expected
    ("1 deg/hr/Hz", "rad/s**0.5"),
    ("20 kg", "m/s**2"),         # kg is no g-word
])
def test_gram_words_are_not_accelerations_elsewhere(text, expected):
    with pytest.raises(UnitError, match="its dimension is"):
        units.parse(text, expected)


def test_rt_is_not_taken_inside_words():
    # 'rt' starts a root only as a word of its own: 'ppm' and 'dph' are untouched, and 'rt' alone is refused
    assert units._rewrite_sqrt("1 deg/rt-hr") == "1 deg/(hr)**0.5"
    assert units._rewrite_sqrt("1 deg/hr/rtHz") == "1 deg/hr/(Hz)**0.5"
    assert units._rewrite_sqrt("1 quart") == "1 quart"


def test_definitions_cache_key_follows_the_definitions(tmp_path, monkeypatch):
    pint = units._import_pint()
    own = units.default_cache_dir()           # this process's folder (conftest), built by its registry
    for folder in own.glob("pint-*") if own is not None else ():
        shutil.copytree(folder, tmp_path / folder.name)
    units.build_registry(tmp_path)             # reads the copy, or fills the folder where there was none
    before = {p.name for p in tmp_path.iterdir() if p.is_dir()}
    monkeypatch.setattr(units, "_EXTRA_DEFINITIONS", units._EXTRA_DEFINITIONS + ["quux = 2 * meter"])
    ureg = units.build_registry(tmp_path)
    after = {p.name for p in tmp_path.iterdir() if p.is_dir()}
    assert len(after - before) == 1 and before < after       # a new folder: the old cache is not reused
    assert ureg.Quantity("1 quux").to("m").magnitude == 2.0
    assert all(name.startswith(f"pint-{pint.__version__}-") for name in after)
    # the cached registry knows the datasheet units
    cached = units.build_registry(tmp_path)
    assert cached.Quantity("1 dph").to("rad/s").magnitude == pytest.approx(DEG / H, rel=1e-14)
