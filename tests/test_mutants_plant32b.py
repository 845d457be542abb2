"""Tests written for the surviving mutants of plant/ of the seed-32 blind sample (second batch).

Oracles: for :func:`~errbudget.plant.kinematics.geometry` on ``earth.model = "wgs84"``, the normal gravity
of NIMA TR8350.2 written in the test from its published constants (Somigliana's closed formula, eq. 4-1,
with gamma_e = 9.7803253359, gamma_p = 9.8321849378 m/s^2, and the second-order height expansion of
eq. 4-3 with a = 6378137 m, f = 1/298.257223563, m = omega^2 a^2 b/GM = 0.00344978650684), and the
vertical acceleration of a rhumb line written out in NED (``v_N^2/(R_M + h) + (2 Omega + l') cos L v_E``).
For :func:`~errbudget.plant.voyage.segments`, its documented cut of a last leg without a duration: equal
times of ``latitude_step (a (1 - e^2) + h)/|v_N|``, at most ``OPEN_LEG_SEGMENT``, with the WGS84 defining
first eccentricity squared e^2 = 6.69437999014e-3 of TR8350.2 (table 3.3).
"""

from __future__ import annotations

import math
from dataclasses import replace

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from modelhelpers import make
from errbudget.plant.kinematics import Motion, geometry
from errbudget.plant.voyage import OPEN_LEG_SEGMENT, segments

# NIMA TR8350.2 (3rd ed., 2000): defining and derived WGS84 parameters
A = 6378137.0                                   # semi-major axis, m
F = 1.0 / 298.257223563                         # flattening
B = 6356752.3142                                # semi-minor axis, m (table 3.3)
E2 = 6.69437999014e-3                           # first eccentricity squared (table 3.3)
M_RATIO = 0.00344978650684                      # m = omega^2 a^2 b / GM (table 3.3)
GAMMA_E, GAMMA_P = 9.7803253359, 9.8321849378  # normal gravity at the equator and the poles, m/s^2 (table 3.4)


def _wgs84_model(latitude_deg: float = 30.0):
    return make("type2-3axis",
                sources=[dict(name="tilt", acts_on="initial_tilt", axis="x", kind="random_constant",
                              value="1e-4 rad")],
                earth={"model": "wgs84", "latitude": f"{latitude_deg} deg"})


BASE = _wgs84_model()


def _gamma(lat: float, h: float) -> float:
    """TR8350.2 eq. 4-1 (Somigliana) and eq. 4-3 (the height expansion to second order)."""
    s2 = math.sin(lat) ** 2
    k = B * GAMMA_P / (A * GAMMA_E) - 1.0
    gamma0 = GAMMA_E * (1.0 + k * s2) / math.sqrt(1.0 - E2 * s2)
    return gamma0 * (1.0 - 2.0 / A * (1.0 + F + M_RATIO - 2.0 * F * s2) * h + 3.0 * h * h / (A * A))


# ----------------------------------------------------------------------------- plant.kinematics.geometry

@settings(max_examples=60, deadline=None)
@given(lat=st.floats(-1.5, 1.5), height=st.floats(-500.0, 30000.0),
       speed=st.floats(0.0, 300.0), course=st.floats(-math.pi, math.pi))
@example(lat=0.7, height=10000.0, speed=0.0, course=0.0)
@example(lat=-0.2, height=1500.0, speed=250.0, course=1.0)
def test_wgs84_vertical_specific_force_is_tr8350_normal_gravity_at_the_height(lat, height, speed, course):
    """On WGS84 the pendulum feels ``g_eff = gamma(L, h) - a_z`` (Geometry's docstring), gamma the normal
    gravity at the latitude *and height* (geometry's docstring: "the Somigliana normal gravity at the latitude
    and height"); here gamma is TR8350.2's formula written in the test from its published constants, and a_z
    the NED vertical acceleration of the rhumb line (``v_N^2/(R_M + h) + (2 Omega + l') cos L v_E``,
    ``l' = v_E/((R_N + h) cos L)``, the radii of curvature from the same e^2), so nothing is taken from
    errbudget's earth module. The height term is 2 g h/a = 3.1e-7 g per metre, against the 1e-10 tolerance.
    Kills seed-32 kinematics.geometry #158 (``normal_gravity(lat)``: the motion's height dropped from the
    gravity, which is then that on the ellipsoid at any height)."""
    model = replace(BASE, earth=replace(BASE.earth, latitude=lat))
    assert (model.earth.radius, model.earth.ellipticity) == (A, pytest.approx(F, rel=1e-15))
    geo = geometry(model, Motion(speed=speed, course=course, height=height))
    w = 1.0 - E2 * math.sin(lat) ** 2
    r_m, r_n = A * (1.0 - E2) / w**1.5 + height, A / math.sqrt(w) + height
    v_n, v_e = speed * math.cos(course), speed * math.sin(course)
    lon_rate = v_e / (r_n * math.cos(lat))
    a_z = v_n**2 / r_m + (2.0 * model.earth.rotation_rate + lon_rate) * math.cos(lat) * v_e
    want = _gamma(lat, height) - a_z
    assert geo.normal_gravity
    # rel 1e-10: TR8350.2 prints b to 0.1 mm (1.6e-11 of it) and e^2 to 12 digits; the height term is 3.1e-7 g per metre
    assert geo.g_eff == pytest.approx(want, rel=1e-10, abs=0.0)


# ----------------------------------------------------------------------------- plant.voyage.segments

@settings(max_examples=40, deadline=None)
@given(lat=st.floats(-1.2, 1.2), speed=st.floats(0.5, 300.0), course=st.floats(-1.3, 1.3),
       south=st.booleans(), height=st.floats(-300.0, 12000.0),
       step=st.sampled_from([1e-5, 1e-4, 3e-4]), whole=st.integers(1, 5), part=st.floats(0.05, 0.95))
@example(lat=0.5, speed=5.0, course=0.3, south=False, height=0.0, step=1e-4, whole=3, part=0.5)
def test_an_open_legs_segments_are_the_documented_equal_times_of_the_wgs84_meridian_bound(
        lat, speed, course, south, height, step, whole, part):
    """A ``[motion]`` with a north component on WGS84 is one leg without end; segments' docstring: it is cut
    "into equal times of ``latitude_step (a (1 - e²) + h)/|v_N|`` ..., at most OPEN_LEG_SEGMENT", and the
    segment ``until`` falls in ends there. The oracle is that time with TR8350.2's defining e^2 =
    6.69437999014e-3 and a = 6378137 m written in the test: every segment but the last lasts it (relative
    1e-12), the last ends at ``until`` (drawn between whole multiples), and there are ceil(until/step) of them. Kills seed-32
    voyage.segments #32 (``e2 = 2f - f**3``: e^2 too large by f^2 - f^3 = 1.12e-5, so a(1 - e^2) is 72 m
    short and each segment 1.1e-5 shorter than documented)."""
    course = course + math.pi if south else course
    model = replace(BASE, earth=replace(BASE.earth, latitude=lat),
                    extra=BASE.extra | {"motion": Motion(speed=speed, course=course, height=height)})
    v_n = abs(speed * math.cos(course))
    want = min(step * (A * (1.0 - E2) + height) / v_n, OPEN_LEG_SEGMENT)
    until = (whole + part) * want          # not near a whole number of segments (e^2 is given to 12 digits)
    segs = segments(model, until, latitude_step=step)
    assert len(segs) == whole + 1
    assert segs[0].start == 0.0 and segs[-1].end == until
    for k, seg in enumerate(segs[:-1]):
        assert seg.end - seg.start == pytest.approx(want, rel=1e-12), k
        assert segs[k + 1].start == seg.end
