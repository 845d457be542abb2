"""A window requirement's maximum on a voyage: the dense grid plus a refinement around each local maximum
(errbudget.engine.peaks, across the voyage's segment boundaries and leg changes), against the independent
dense evaluation of windowhelpers (the voyage budget on every second of the window, then every 5 ms within
a second of each 1-s local maximum).

The voyage (written here): a type-2 marine INS at 50 deg N on a sphere, 1.5 h at 10 m/s on 090, 1.5 h at
8 m/s due north (0.0068 rad: 68 segments), 1.5 h at 10 m/s on 250; a deterministic initial tilt (a Schuler
hump inside most windows), a deterministic gyro bias, a random-constant azimuth error and white gyro noise.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from errbudget.design.prediction import window_peak
from errbudget.engine.budget import run_budget
from errbudget.engine.horizontal import output_radius
from errbudget.engine.peaks import window_peaks
from errbudget.model.modelfile import loads
from errbudget.model.requirements import parse_requirement

from hypothesis_profiles import examples
from windowhelpers import dense_maximum, requirement_values

HOUR = 3600.0
LEGS = [(1.5, 10.0, 90.0), (1.5, 8.0, 0.0), (1.5, 10.0, 250.0)]     # h, m/s, deg
END = 4.5 * HOUR

VOYAGE = """\
name = "coaster"
mechanisation = "type2-3axis"
[earth]
latitude = "50 deg"
""" + "".join(f'[[legs]]\nduration = "{h} h"\nspeed = "{v} m/s"\ncourse = "{c} deg"\n' for h, v, c in LEGS) + """\
[[sources]]
name = "tilt x"
acts_on = "initial_tilt"
axis = "x"
kind = "deterministic"
value = "20 arcsec"
[[sources]]
name = "gyro bias y"
acts_on = "float_torque"
axis = "y"
kind = "deterministic"
value = "0.005 deg/h"
[[sources]]
name = "azimuth"
acts_on = "initial_tilt"
axis = "z"
kind = "random_constant"
value = "2 arcmin"
[[sources]]
name = "gyro noise x"
acts_on = "float_torque"
axis = "x"
kind = "white"
value = "0.003 deg/sqrt(h)"
"""


@pytest.fixture(scope="module")
def coaster():
    return loads(VOYAGE, source="coaster.toml")


OUTPUTS = ["north", "east", "azimuth", "horizontal CEP50", "horizontal 2DRMS"]


def _requirement(choice: int, t0: float, t1: float):
    head = OUTPUTS[choice % len(OUTPUTS)]
    unit = "arcmin" if head == "azimuth" else "nmi"
    return parse_requirement(f"{head} <= 1 {unit} over {t0!r} s..{t1!r} s")


@settings(max_examples=examples(5), suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(choice=st.integers(0, len(OUTPUTS) - 1), t0=st.floats(0.0, END - 700.0), span=st.floats(60.0, 0.3 * HOUR))
def test_voyage_window_maximum_against_a_dense_evaluation(coaster, choice, t0, span):
    r = _requirement(choice, t0, min(t0 + span, END))
    found = window_peak(coaster, r)
    every_second, refined = dense_maximum(coaster, r)
    assert found.value >= every_second * (1 - 1e-12)          # never below the 1-s maximum (but rounding)
    assert found.value == pytest.approx(refined, rel=1e-9, abs=0)
    assert r.start <= found.time <= r.time
    assert requirement_values(coaster, r, [found.time])[0] == pytest.approx(found.value, rel=1e-9, abs=0)


@pytest.mark.parametrize("text, inside", [
    ("north <= 1 nmi over 1.3..1.7 h", False),      # across the first leg change (a corner of the curves)
    ("east <= 1 nmi over 2.9..3.2 h", False),       # across the second
    ("horizontal CEP50 <= 1 nmi over 1.35..1.6 h", False),
    ("east <= 1 nmi over 2..2.5 h", True),          # a hump at 7716.3 s on the north leg (segments of 79 s)
    ("azimuth <= 1 arcmin over 1.9..2.3 h", True),  # a hump at 7383.9 s, 1.4 s before a segment end
])
def test_a_hump_between_seconds_across_a_leg_change_is_found(coaster, text, inside):
    r = parse_requirement(text)
    found = window_peak(coaster, r)
    every_second, refined = dense_maximum(coaster, r)
    assert found.value >= every_second * (1 - 1e-12)
    assert found.value == pytest.approx(refined, rel=1e-9, abs=0)
    if inside:                           # the maximum is between two seconds: the 1-s grid misses it
        assert r.start < found.time < r.time and found.value > every_second * (1 + 1e-10)


def test_each_source_alone_is_refined_on_the_voyage(coaster):
    # allocation's per-source maxima: each source's own curve searched, against its own dense evaluation
    r = parse_requirement("north <= 1 nmi over 0.5..2.5 h")
    found = window_peaks(coaster, "north", r.start, r.time, sources=True)
    radius = output_radius(coaster, "north")
    for source, own in zip(coaster.sources, found.sources):
        alone = dataclasses.replace(coaster, sources=(source,))
        every_second, refined = dense_maximum(alone, r)
        assert own.value * radius >= every_second * (1 - 1e-12)
        assert own.value * radius == pytest.approx(refined, rel=1e-9, abs=0)


@pytest.mark.parametrize("until", [5400.0, 5400.5, 7000.0, END])
def test_the_segments_do_not_depend_on_the_horizon(coaster, until):
    # the cut of the voyage is the same whatever the last time asked for: a value at 4000 s does not move when
    # the horizon does (it moved by 4e-9 of itself when each run cut its own segments up to its horizon)
    from errbudget.plant.voyage import segments

    short = segments(coaster, until)
    full = segments(coaster, END)
    for a, b in zip(short[:-1], full):
        assert (a.start, a.end, a.model.earth.latitude) == (b.start, b.end, b.model.earth.latitude)
    last = short[-1]
    twin = next(b for b in full if b.start == last.start)
    assert last.end == until and last.model.earth.latitude == twin.model.earth.latitude
    times = [1000.0, 4000.0, min(5000.0, until)]
    np.testing.assert_allclose(run_budget(coaster, times + [until] if until > 5000.0 else times).total_rms[:3],
                               run_budget(coaster, times + [END]).total_rms[:3], rtol=1e-13, atol=0)
