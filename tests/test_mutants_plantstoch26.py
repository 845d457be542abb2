"""Tests written for the surviving mutants of plant/ and stochastic/ of the third sample (seed 26).

Oracles: the meridian arc length by quadrature (``scipy.integrate.quad``; ``M(L) + h L = v_N t`` on a rhumb
line, the latitude inverted by ``scipy.optimize.brentq``) for the track's latitude and for the latitude of a
leg boundary; the closed forms of the WGS84 radii (a = 6378137 m, f = 1/298.257223563 written here) and of the
apparent inertia ``J_P + K (1 - delta) = m h r (1 - delta) + J_P delta``; the closed form ``e^{a t}`` of a
scalar growing mode (the first grid time whose variance ``e^{2 a t}`` is beyond the largest float); and the
contracts the docstrings state (what is refused, with which exact message and field; a random system's
unstable loop refused; a segment's model is the model with the leg's motion and the frozen latitude).
"""

from __future__ import annotations

import math
import re
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad
from scipy.optimize import brentq

from modelhelpers import make
from errbudget.errors import ModelError, NumericalError
from errbudget.model.modelfile import loads
from errbudget.model.parameters import Earth, Source
from errbudget.plant.kinematics import track_latitude
from errbudget.plant.lti import LinearPlant
from errbudget.plant.mechanisation import build_plant
from errbudget.plant.voyage import parse_legs, segments, voyage_pieces
from errbudget.stochastic.gridded import grid_rms
from errbudget.stochastic.propagation import propagate_uniform
from errbudget.stochastic.psd import psd_factors
from errbudget.stochastic.sources import augment, initial_condition_system

A_WGS84 = 6378137.0                       # m
F_WGS84 = 1.0 / 298.257223563
E2_WGS84 = F_WGS84 * (2.0 - F_WGS84)


def _arc(l0: float, l1: float, height: float) -> float:
    """The meridian arc from l0 to l1 at ``height``: integral of (R_M(L) + h) dL, m (quadrature)."""
    return quad(lambda p: A_WGS84 * (1.0 - E2_WGS84) / (1.0 - E2_WGS84 * math.sin(p) ** 2) ** 1.5 + height,
                l0, l1, epsabs=0.0, epsrel=1e-13, limit=200)[0]


def _latitude_after(l0: float, v_north: float, height: float, t: float) -> float:
    """The latitude reached on a rhumb line: the root of arc(l0, L) = v_N t (R_M + h > 0: monotone in L)."""
    dl = v_north * t / (A_WGS84 * (1.0 - E2_WGS84))          # an upper bound of |L - l0| (R_M >= a (1 - e^2))
    lo, hi = sorted((l0, l0 + 2.0 * dl))
    return brentq(lambda x: _arc(l0, x, height) - v_north * t, lo, hi, xtol=1e-15, rtol=4 * np.finfo(float).eps)


# ----------------------------------------------------------------------------- plant.kinematics.track_latitude

@settings(max_examples=40, deadline=None)
@given(st.floats(0.2, 1.3), st.sampled_from([-1.0, 1.0]), st.floats(1.0, 20.0), st.floats(0.0, 100.0),
       st.floats(3600.0, 86400.0))
def test_track_latitude_on_wgs84_covers_the_meridian_arc_of_the_distance_run_north(lat0, sign, v, height, t):
    """On a rhumb line L' = v_N/(R_M(L) + h), so the meridian arc from the start, integral of (R_M + h) dL
    (quadrature), equals v_N t. The docstring promises ~1e-13 of the increment over a day at ship speeds;
    held here to 1e-10 of v_N t (quad's own accuracy is ~1e-13), away from the equator where R_M is flat."""
    lat0 *= sign
    earth = Earth(model="wgs84", latitude=lat0)
    lat = track_latitude(earth, lat0, sign * v, height, t)
    assert abs(_arc(lat0, lat, height) - sign * v * t) <= 1e-10 * v * t


# ----------------------------------------------------------------------------- plant.threeaxis

SOURCE = [{"name": "gx", "acts_on": "float_torque", "kind": "deterministic", "value": "0.01 deg/h", "axis": "x"}]


@pytest.mark.parametrize("jp, delta", [(1e9, -0.5), (5e6, -0.9)])
def test_a_non_positive_apparent_inertia_is_refused_with_its_value(jp, delta):
    """A Model built in Python (past the model file's m r h > J_P check) whose apparent inertia
    J_P + K (1 - delta) = m h r (1 - delta) + J_P delta is negative: refused under tuning.mistuning, the
    message giving that inertia (sphere at rest: r = the radius)."""
    model = make("type2-3axis", sources=SOURCE)
    model = replace(model, pendulum=replace(model.pendulum, moment_of_inertia=jp),
                    tuning=replace(model.tuning, mistuning=delta))
    want = model.pendulum.unbalance * model.earth.radius * (1.0 - delta) + jp * delta
    assert want < 0
    with pytest.raises(ModelError) as exc:
        build_plant(model)
    assert exc.value.field == "tuning.mistuning"
    found = re.fullmatch(r"apparent inertia J_P \+ A about x is (\S+) kg m\^2; expected > 0", exc.value.message)
    assert found, exc.value.message
    assert float(found.group(1)) == pytest.approx(want, rel=1e-12)


def test_a_gimbal_torque_on_type2_is_refused_saying_what_to_use():
    with pytest.raises(ModelError) as exc:
        make("type2-3axis", sources=[{"name": "g", "acts_on": "gimbal_torque", "kind": "deterministic",
                                      "value": "1 N*m", "axis": "x"}])
    assert exc.value.field == "sources.g.acts_on"
    assert exc.value.message == ("gimbal_torque exists for type1-3axis only (type 2 has no separate space "
                                 "reference; a torque on its gimbals acts on the pendulum: use 'pendulum_torque')")


# ----------------------------------------------------------------------------- plant.voyage

def test_a_leg_that_is_not_a_table_is_refused_naming_its_index():
    with pytest.raises(ModelError) as exc:
        parse_legs([{"duration": "1 h", "speed": "5 m/s"}, 5])
    assert exc.value.field == "legs[1]"
    assert exc.value.message == "expected a table [[legs]], found 5"
    with pytest.raises(ModelError) as exc:
        parse_legs(["north"], field_prefix="route")
    assert exc.value.field == "route[0]"
    assert str(exc.value) == "route[0]: expected a table [[route]], found 'north'"


VOYAGE = """name = "voyage"
mechanisation = "type2-3axis"
[earth]
model = "wgs84"
latitude = "48 deg"
[tuning]
mistuning = 0.01
[output]
times = ["1 h", "3 h"]
[[legs]]
duration = "2 h"
speed = "10 m/s"
course = "0 deg"
[[legs]]
duration = "1 h"
speed = "10 m/s"
course = "90 deg"
[[sources]]
name = "gx"
acts_on = "float_torque"
axis = "x"
kind = "deterministic"
value = "0.01 deg/h"
"""


def test_a_segments_model_is_the_model_with_the_legs_motion_keeping_its_other_sections():
    """Segment.model: the model frozen at the segment's latitude with [motion] = the leg's; its other
    sections (here [output]) are the model's, and it has no [[legs]] of its own."""
    model = loads(VOYAGE, source="voyage.toml")
    legs = model.extra["legs"]
    segs = segments(model, 3 * 3600.0)
    assert {s.leg for s in segs} == {0, 1}
    for seg in segs:
        extra = seg.model.extra
        assert set(extra) == {"output", "motion"}
        assert extra["output"] == model.extra["output"]
        assert extra["motion"] == legs[seg.leg].motion


def test_the_manoeuvre_jump_is_that_at_the_leg_boundary_latitude():
    """The jump between legs is the turn's x+ = (I + J) x at the boundary (module docstring):
    s_x += m h dV_N c_z / (J_P + K_x (1 - delta)), K_x = m h r_x - J_P, r_x = R_N(L_b) + h, and s_y alike with
    dV_E and r_y = R_M(L_b) + h, at the boundary latitude L_b, here from the meridian arc of 2 h at 10 m/s
    north (quadrature). On WGS84 the radii change with latitude: the segment's midpoint is ~0.003 rad away
    (latitude step 0.01 rad), ~5e-6 in the jump."""
    model = loads(VOYAGE, source="voyage.toml")
    pieces = voyage_pieces(model, 3 * 3600.0, latitude_step=1e-2)
    turns = [p for p in pieces if p.jump is not None]
    assert len(turns) == 1
    piece = turns[0]
    assert piece.segment.leg == 0 and piece.segment.end == pytest.approx(7200.0, rel=1e-15)
    lat_b = _latitude_after(48.0 * math.pi / 180.0, 10.0, 0.0, 7200.0)
    w = 1.0 - E2_WGS84 * math.sin(lat_b) ** 2
    r_x, r_y = A_WGS84 / math.sqrt(w), A_WGS84 * (1.0 - E2_WGS84) / w**1.5
    mh, jp, delta = model.pendulum.unbalance, model.pendulum.moment_of_inertia, 0.01
    dv_n, dv_e = 10.0 * math.cos(math.pi / 2) - 10.0, 10.0
    ix = {s: i for i, s in enumerate(piece.plant.states)}
    got = piece.jump
    assert got[ix["s_x"], ix["c_z"]] == pytest.approx(mh * dv_n / (jp + (mh * r_x - jp) * (1.0 - delta)), rel=1e-9)
    assert got[ix["s_y"], ix["c_z"]] == pytest.approx(mh * dv_e / (jp + (mh * r_y - jp) * (1.0 - delta)), rel=1e-9)
    others = np.ones_like(got, dtype=bool)
    others[ix["s_x"], ix["c_z"]] = others[ix["s_y"], ix["c_z"]] = False
    assert not np.any(got[others])


# ----------------------------------------------------------------------------- stochastic

def _scalar_plant(a: float) -> LinearPlant:
    return LinearPlant(a=np.array([[a]]), b=np.array([[1.0]]), c=np.array([[1.0]]), d=np.zeros((1, 1)),
                       inputs=("u",), outputs=("y",), states=("x",))


def test_an_unstable_loop_driven_by_white_noise_is_refused_on_the_grid():
    """grid_rms's contract: a random system's unstable loop is refused (NumericalError naming the row and
    the pole, here +0.001 rad/s), whatever the noise's magnitude (a white source's noise is its unit
    intensity scaled by its value)."""
    system = augment(_scalar_plant(1e-3), Source(name="w", acts_on="u", kind="white", value=2.0))
    with pytest.raises(NumericalError, match=r"^source 'w': the loop is unstable \(pole at \+0\.001\+0j rad/s\)"):
        grid_rms([("w", system)], np.arange(1.0, 11.0))


def test_an_overflow_on_the_uniform_path_is_a_numerical_error_naming_the_first_time():
    """x' = x from x0 = 1 with P0 = 1: P(t) = e^{2t}, beyond the largest float first at the grid time
    t = floor(ln(max)/2) + 1 = 355 s (the mean e^t is still finite there)."""
    t = np.arange(0.0, 401.0)
    dts = np.diff(t, prepend=0.0)
    first = math.floor(math.log(np.finfo(float).max) / 2.0) + 1.0
    assert first == 355.0
    with np.errstate(over="ignore", invalid="ignore"):
        with pytest.raises(NumericalError) as exc:
            propagate_uniform(np.array([[1.0]]), np.zeros((1, 1)), np.eye(1), np.array([[1.0, 1.0]]), t, dts, "run")
    assert str(exc.value) == (f"run: propagation overflowed at t = {first:g} s; expected a stable loop "
                              "(check [tuning], [pendulum], [gyro], [platform])")


def test_psd_factors_refuse_an_indefinite_matrix_with_the_callers_label():
    stack = np.array([np.eye(2), [[1.0, 0.0], [0.0, -1.0]]])
    with pytest.raises(NumericalError, match=r"^truth model: process noise: not positive semi-definite"):
        psd_factors(stack, what="truth model: process noise")


def test_an_initial_condition_correlated_with_a_white_source_is_refused_saying_the_kinds():
    plant = _scalar_plant(-1.0)
    white = Source(name="n", acts_on="u", kind="white", value=1.0)
    with pytest.raises(ValueError) as exc:
        initial_condition_system(plant, ("x",), np.eye(2), sources=[white], scales=[1.0])
    assert str(exc.value) == ("initial_condition_system: source 'n' of kind 'white' cannot be correlated with an "
                              "initial state; expected random_constant or gauss_markov")
