"""Voyages (``[[legs]]``): the segmented budget against an independent time-varying reference.

The reference (tests/voyage_reference.py) is the phi-angle NED error model written from the
textbook, with the latitude integrated along the track together with the errors by DOP853 at
rtol 1e-12 and the jump dv += ΔV x phi at each change of velocity — no errbudget code. The
voyage: 48 deg N, 6 h at 8 m/s on 030, 12 h at 6 m/s due north, 6 h at 8 m/s on 200, i.e.
0.09 rad of latitude over the day.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import voyage_reference as ref
from modelhelpers import make
from errbudget.engine.budget import InitialCondition, run_budget, voyage_budget
from errbudget.model.modelfile import loads
from errbudget.plant.mechanisation import build_plant
from errbudget.plant.voyage import DEFAULT_LATITUDE_STEP, legs_of, manoeuvre_jump, segments

DEG = math.pi / 180.0
DRIFT = 0.01 * DEG / 3600.0
TILT_Z = DEG / 60.0                                  # 1 arcmin
LEGS = [(6.0, 8.0, 30.0), (12.0, 6.0, 0.0), (6.0, 8.0, 200.0)]    # h, m/s, deg
DAY = np.arange(600.0, 86400.0 + 1.0, 600.0)


def legs_toml(legs, *, open_end=False) -> str:
    out = ""
    for i, (hours, speed, course) in enumerate(legs):
        out += "[[legs]]\n"
        if not (open_end and i == len(legs) - 1):
            out += f'duration = "{hours} h"\n'
        out += f'speed = "{speed} m/s"\ncourse = "{course} deg"\n'
    return out


def source_toml(name, acts_on, axis, value, kind="deterministic") -> str:
    return (f'[[sources]]\nname = "{name}"\nacts_on = "{acts_on}"\naxis = "{axis}"\nkind = "{kind}"\n'
            f'value = "{value}"\n')


def voyage_model(mech, earth, legs=LEGS, sources=None, extra="") -> str:
    wgs = 'model = "wgs84"\n' if earth == "wgs84" else ""
    if sources is None:
        if mech == "type2-3axis":
            sources = [("gx", "float_torque", "x", "0.01 deg/h"), ("gz", "float_torque", "z", "0.01 deg/h"),
                       ("tilt", "initial_tilt", "z", "1 arcmin")]
        else:
            sources = [("polar", "float_torque", "z", "0.01 deg/h"),
                       ("equatorial", "float_torque_inertial", "x", "0.01 deg/h"),
                       ("tilt", "initial_tilt", "z", "1 arcmin")]
    text = f'name = "voyage"\nmechanisation = "{mech}"\n[earth]\n{wgs}latitude = "48 deg"\n{extra}'
    text += legs_toml(legs) if legs else ""
    return text + "".join(source_toml(*s) for s in sources)


def reference_for(mech, model, times, legs=LEGS, *, jumps=True):
    earth = ref.Earth(model.earth.model, radius=model.earth.radius, gravity=model.earth.gravity)
    track = [(h * 3600.0, v * math.cos(c * DEG), v * math.sin(c * DEG)) for h, v, c in legs]
    if mech == "type2-3axis":
        return ref.simulate(earth, 48 * DEG, track, times, drifts=[("x", DRIFT), ("z", DRIFT)], tilt=(0, 0, TILT_Z),
                            jumps=jumps)
    return ref.simulate(earth, 48 * DEG, track, times, drifts=[("polar", DRIFT)], tilt=(0, 0, TILT_Z),
                        inertial_x=DRIFT, jumps=jumps)


def signed_total(result) -> np.ndarray:
    return sum(c.response for c in result.contributions)


@pytest.mark.parametrize("earth", ["sphere", "wgs84"])
@pytest.mark.parametrize("mech", ["type2-3axis", "type1-3axis"])
def test_three_legs_over_a_day_agree_with_the_time_varying_reference(mech, earth):
    model = loads(voyage_model(mech, earth))
    ours = signed_total(run_budget(model, DAY))
    theirs = reference_for(mech, model, DAY)
    peak = np.abs(theirs).max(axis=0)
    error = np.abs(ours - theirs).max(axis=0) / peak           # north, east, azimuth
    assert np.all(error < 1e-6), error                         # observed 1.6e-7 .. 3.5e-7
    if mech == "type2-3axis" and earth == "sphere":
        # the jump bites: without dv += ΔV x phi the reference is 1e-3 .. 2e-3 of the peak away
        without = reference_for(mech, model, DAY, jumps=False)
        assert np.all(np.abs(ours - without).max(axis=0) / peak > 1e-4)


def test_halving_the_step_changes_the_peak_by_less_than_1e_6():
    model = loads(voyage_model("type2-3axis", "wgs84", sources=[("gx", "float_torque", "x", "0.01 deg/h"),
                                                                ("tilt", "initial_tilt", "z", "1 arcmin")]))
    times = np.arange(1800.0, 86400.0 + 1.0, 1800.0)
    peaks = []
    for step in (2 * DEFAULT_LATITUDE_STEP, DEFAULT_LATITUDE_STEP, DEFAULT_LATITUDE_STEP / 2):
        peaks.append(voyage_budget(model, times, latitude_step=step).total_rms.max(axis=0))
    change = [np.abs(b - a).max() / np.abs(b).max() for a, b in zip(peaks, peaks[1:])]
    assert change[-1] < 1e-6, change                           # the default step against its half
    # the midpoint rule is second order: halving the step divides the change by about four
    assert 3.0 < change[0] / change[1] < 5.0, change


@pytest.mark.parametrize("earth", ["sphere", "wgs84"])
def test_white_gyro_noise_along_two_legs_against_the_reference_lyapunov_equation(earth):
    legs = [(2.0, 8.0, 30.0), (2.0, 8.0, 200.0)]
    model = loads(voyage_model("type2-3axis", earth, legs=legs,
                               sources=[("noise", "float_torque", "z", "0.01 deg/sqrt(h)", "white")]))
    times = np.arange(900.0, 4 * 3600.0 + 1.0, 900.0)
    ours = run_budget(model, times).total_rms ** 2
    e = ref.Earth(earth, radius=model.earth.radius, gravity=model.earth.gravity)
    track = [(h * 3600.0, v * math.cos(c * DEG), v * math.sin(c * DEG)) for h, v, c in legs]
    theirs = ref.covariance(e, 48 * DEG, track, times, kind="z", root_psd=0.01 * DEG / 60.0)
    error = np.abs(ours - theirs).max(axis=0) / theirs.max(axis=0)
    assert np.all(error < 1e-6), error


def test_a_voyage_s_random_constant_is_its_deterministic_response():
    """A random constant's rms is |response to sigma| through the jumps too (the factor goes as (I + J) S)."""
    det = loads(voyage_model("type2-3axis", "sphere", legs=LEGS[:2],
                             sources=[("t", "initial_tilt", "z", "1 arcmin")]))
    rnd = loads(voyage_model("type2-3axis", "sphere", legs=LEGS[:2],
                             sources=[("t", "initial_tilt", "z", "1 arcmin", "random_constant")]))
    times = np.arange(3600.0, 18 * 3600.0 + 1.0, 3600.0)
    np.testing.assert_allclose(run_budget(rnd, times).total_rms, np.abs(signed_total(run_budget(det, times))),
                               rtol=1e-12, atol=1e-18)


def test_one_leg_along_a_parallel_equals_motion_exactly():
    sources = [("g", "float_torque", "x", "0.01 deg/h"), ("n", "float_torque", "z", "0.01 deg/sqrt(h)", "white"),
               ("t", "initial_tilt", "z", "1 arcmin", "random_constant")]
    leg = loads(voyage_model("type2-3axis", "wgs84", legs=[(1.0, 7.7, 90.0)], sources=sources).replace(
        'duration = "1.0 h"\n', ""))
    motion = loads(voyage_model("type2-3axis", "wgs84", legs=None, sources=sources,
                                extra='[motion]\nspeed = "7.7 m/s"\ncourse = "90 deg"\n'))
    assert legs_of(leg) is None and legs_of(motion) is None          # constant coefficients: the LTI model
    a, b = run_budget(leg, DAY), run_budget(motion, DAY)
    for x, y in zip(a.contributions, b.contributions):
        assert np.array_equal(x.rms, y.rms) and np.array_equal(x.mean_square, y.mean_square)
    # the segmented path on the same track (one segment, no jump) is the same numbers
    forced = voyage_budget(leg, DAY)
    np.testing.assert_allclose(forced.total_rms, a.total_rms, rtol=1e-10)


def test_a_boundary_without_a_change_of_velocity_is_seamless():
    """Two legs of the same velocity are one: the boundary's state hand-over (mean, response columns and
    square-root factor, no jump) changes nothing."""
    sources = [("g", "float_torque", "y", "0.01 deg/h"), ("n", "float_torque", "x", "0.01 deg/sqrt(h)", "white"),
               ("t", "initial_tilt", "z", "1 arcmin")]
    two = loads(voyage_model("type2-3axis", "sphere", legs=[(5.0, 7.7, 90.0), (7.0, 7.7, 90.0)], sources=sources))
    one = loads(voyage_model("type2-3axis", "sphere", legs=[(12.0, 7.7, 90.0)], sources=sources))
    assert len(segments(two, 12 * 3600.0)) == 2
    times = np.arange(600.0, 12 * 3600.0 + 1.0, 600.0)
    np.testing.assert_allclose(run_budget(two, times).total_rms, run_budget(one, times).total_rms, rtol=1e-10)


def test_motion_with_a_north_component_follows_the_track_and_loses_the_frozen_growth():
    """[motion] is one leg whose latitude follows the track: it agrees with the reference where the frozen
    plant (L'tan L/2 growth of the 24-hour pair) is off by per cent."""
    text = voyage_model("type2-3axis", "sphere", legs=None, sources=[("gx", "float_torque", "x", "0.01 deg/h")],
                        extra='[motion]\nspeed = "20 m/s"\ncourse = "0 deg"\n')
    model = loads(text)
    times = np.arange(1800.0, 12 * 3600.0 + 1.0, 1800.0)
    ours = signed_total(run_budget(model, times))
    e = ref.Earth("sphere", radius=model.earth.radius, gravity=model.earth.gravity)
    theirs = ref.simulate(e, 48 * DEG, [(12 * 3600.0, 20.0, 0.0)], times, drifts=[("x", DRIFT)])
    peak = np.abs(theirs).max(axis=0)
    assert np.all(np.abs(ours - theirs).max(axis=0) / peak < 1e-6)
    frozen = build_plant(model)      # the start point's time-invariant plant, as before
    from errbudget.engine.budget import response_rows
    old = response_rows(frozen, model.sources, times)[0].response
    assert np.abs(old - theirs).max() / peak.max() > 1e-2


def test_segments_follow_the_track():
    model = loads(voyage_model("type2-3axis", "sphere"))
    segs = segments(model, 86400.0)
    assert segs[0].start == 0.0 and segs[-1].end == pytest.approx(86400.0, abs=1e-9)
    assert all(a.end == b.start for a, b in zip(segs, segs[1:]))
    assert max(abs(s.latitude_end - s.latitude_start) for s in segs) <= DEFAULT_LATITUDE_STEP * (1 + 1e-12)
    # closed form on the sphere: L = L0 + v_N t / r, the coefficients at each midpoint
    r = model.earth.radius
    lat_end = 48 * DEG + (8 * math.cos(30 * DEG) * 6 + 6 * 12 + 8 * math.cos(200 * DEG) * 6) * 3600 / r
    assert segs[-1].latitude_end == pytest.approx(lat_end, abs=1e-14)
    s = segs[5]
    mid = 48 * DEG + 8 * math.cos(30 * DEG) * 0.5 * (s.start + s.end) / r
    assert s.model.earth.latitude == pytest.approx(mid, abs=1e-14)


def test_a_frozen_budget_of_a_voyage_is_refused_naming_the_legs():
    # pinned by mutation testing (docs/testing.md): the error names the [[legs]] section
    from errbudget.errors import ModelError

    model = loads(voyage_model("type2-3axis", "sphere", legs=LEGS[:2]), source="voyage.toml")
    with pytest.raises(ModelError) as exc:
        run_budget(model, [3600.0], frozen=True)
    assert exc.value.field == "legs"


def test_the_segmented_path_takes_the_equatorial_pair():
    # pinned by mutation testing (docs/testing.md): the pair (axis "xy") drives both equatorial channels; on one
    # leg along a parallel the voyage's segmented propagation is the time-invariant budget (as above)
    pair = ("pair", "float_torque_inertial", "xy", "0.01 deg/h", "gauss_markov")
    text = voyage_model("type1-3axis", "sphere", legs=[(1.0, 7.7, 90.0)], sources=[pair]).replace(
        'duration = "1.0 h"\n', "").replace('kind = "gauss_markov"\n', 'kind = "gauss_markov"\ncorrelation_time = "2 h"\n')
    leg = loads(text)
    times = np.arange(600.0, 4 * 3600.0 + 1.0, 600.0)
    np.testing.assert_allclose(voyage_budget(leg, times).total_rms, run_budget(leg, times).total_rms, rtol=1e-9)


def test_voyage_rows_keep_their_sources_channel_and_axis():
    # pinned by mutation testing (docs/testing.md): noise-free and random rows alike
    sources = [("g", "float_torque", "x", "0.01 deg/h"), ("n", "float_torque", "z", "0.01 deg/sqrt(h)", "white"),
               ("t", "initial_tilt", "y", "1 arcmin", "random_constant")]
    model = loads(voyage_model("type2-3axis", "sphere", legs=LEGS[:2], sources=sources))
    result = voyage_budget(model, [3600.0, 7200.0])
    assert [(c.name, c.acts_on, c.axis) for c in result.contributions] == [
        ("g", "float_torque", "x"), ("n", "float_torque", "z"), ("t", "initial_tilt", "y")]
    # a known response y's mean square is y yᵀ (its diagonal rms²), the north-east term the product of the two
    g = result.contribution("g")
    north, east = result.output_index("north"), result.output_index("east")
    np.testing.assert_allclose(g.mean_square[:, north, east], g.response[:, north] * g.response[:, east], rtol=1e-12)
    for c in result.contributions:
        np.testing.assert_allclose(np.diagonal(c.mean_square, axis1=1, axis2=2), c.rms**2, rtol=1e-9)


def test_a_voyage_s_initial_condition_row_is_the_time_invariant_one_on_a_parallel():
    # pinned by mutation testing (docs/testing.md): the initial-condition row of the segmented path has its
    # kind and, on one leg along a parallel (constant coefficients), the numbers of the time-invariant budget
    leg = loads(voyage_model("type2-3axis", "sphere", legs=[(1.0, 7.7, 90.0)]).replace('duration = "1.0 h"\n', ""))
    ic = InitialCondition("ic", ("c_z", "s_x"), np.diag([TILT_Z**2, (1e-6) ** 2]))
    times = [3600.0, 7200.0, 10800.0]
    row = voyage_budget(leg, times, initial_condition=ic).contributions[-1]
    assert (row.name, row.acts_on, row.kind, row.axis) == ("ic", "initial_condition", "initial_condition", None)
    lti_result = run_budget(leg, times, initial_condition=ic)
    lti = lti_result.contributions[-1]
    assert lti_result.model == "voyage" and (lti.name, lti.acts_on, lti.kind) == ("ic", "initial_condition",
                                                                                   "initial_condition")
    np.testing.assert_allclose(row.rms, lti.rms, rtol=1e-9, atol=1e-18)
    # run_budget of a model with [[legs]] is the voyage's budget, its initial condition included
    legs = loads(voyage_model("type2-3axis", "sphere", legs=LEGS[:2]))
    np.testing.assert_array_equal(run_budget(legs, times, initial_condition=ic).contributions[-1].rms,
                                  voyage_budget(legs, times, initial_condition=ic).contributions[-1].rms)


def test_a_track_that_reaches_the_pole_is_refused_naming_it():
    # pinned by mutation testing (docs/testing.md): 100 m/s due north from 88.9 deg reaches the pole after
    # 1.1 deg × R ≈ 123 km, about 20 min; the segmented budget to 1 h refuses it, naming the [motion]
    from errbudget.errors import ModelError

    text = voyage_model("type2-3axis", "sphere", legs=None, extra='[motion]\nspeed = "100 m/s"\ncourse = "0 deg"\n')
    with pytest.raises(ModelError, match="reaches a pole") as exc:
        voyage_budget(loads(text.replace('latitude = "48 deg"', 'latitude = "88.9 deg"')), [1800.0, 3600.0])
    assert exc.value.field == "motion"


@pytest.mark.parametrize("mistuning", [0.0, 0.05])
def test_the_jump_at_a_turn_is_the_torque_impulse_through_the_plant(mistuning):
    # pinned by mutation testing (docs/testing.md). An impulsive ΔV acting through the azimuth error c_z is an
    # angular impulse m h ΔV c_z on the pendulum (about x for ΔV_N, about y for ΔV_E); the plant turns a
    # pendulum torque into s' through its own B column (1 / apparent inertia, mistuned or not), so the
    # jump of s is that impulse times B
    src = [{"name": "gz", "acts_on": "float_torque", "axis": "z", "kind": "random_constant", "value": "0.01 deg/h"}]
    model = make("type2-3axis", src, earth={"latitude": "40 deg"}, tuning={"mistuning": mistuning})
    plant = build_plant(model)
    ix = {s: i for i, s in enumerate(plant.states)}
    dv_n, dv_e = 3.0, -2.0
    jump = manoeuvre_jump(model, plant, (dv_n, dv_e))
    mh = model.pendulum.unbalance
    for state, channel, dv in (("s_x", "pendulum_torque_x", dv_n), ("s_y", "pendulum_torque_y", dv_e)):
        b = plant.b[ix[state], plant.channel(channel)]
        assert jump[ix[state], ix["c_z"]] == pytest.approx(mh * dv * b, rel=1e-12)
