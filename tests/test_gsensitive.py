"""g-sensitive gyro drift (acts_on = "gyro_g_drift") against closed forms and hand-computed specific forces.

Three-axis: the specific force is constant (at rest, or a constant-velocity [motion]), so a g-sensitive
drift k on gyro i along force axis j is exactly a constant drift k f_j on gyro i; f is computed here by
hand from the kinematics (report eq. 5.11 written out below), not from errbudget's code.

Single axis: the velocity step v at t = 0 has the acceleration v delta(t); the drift k v delta(t) through
the type-2 float-torque path G_ft = (J_P p^2 + m g h)/(p D), D = (J_P + A) p^2 + m g h, A = K (1 - delta),
gives eps(p) = k v (J_P p^2 + m g h)/(p D) = k v [gamma/p + (1 - gamma) w^2/(p (p^2 + w^2))], so

    eps(t) = k v [1 - (1 - gamma) cos(w t)],   gamma = J_P/(J_P + A),   w^2 = m g h/(J_P + A).
"""

import math

import numpy as np
import pytest

from clihelpers import run
from modelhelpers import make, model_text
from errbudget.engine.budget import run_budget
from errbudget.errors import InputError

DEG = math.pi / 180.0
H = 3600.0
G0 = 9.80665
K_DPHG = 0.01 * DEG / H / G0          # 0.01 deg/h/g0 in rad/s per m/s^2
TIMES = np.array([0.0, 60.0, 600.0, 1800.0, 3600.0, 7200.0, 14400.0])
EARTH = {"radius": "6.4e6 m", "gravity": "9.8 m/s^2", "latitude": "45 deg", "rotation_rate": "7.292115e-5 rad/s"}
R, GRAV, LAT, OMEGA = 6.4e6, 9.8, 45.0 * DEG, 7.292115e-5


def _src(name, acts_on, value, kind="deterministic", **extra):
    return {"name": name, "acts_on": acts_on, "kind": kind, "value": value, **extra}


def _specific_force_g(speed=0.0, course=0.0):
    """Specific force in G (x north, y east, z down) on a sphere, by hand: f = a - (0, 0, g).

    eq. 5.11 with r', r'', L'' = 0 on a rhumb line at constant speed:
      L' = v_N / r,  l' = v_E / (r cos L),  W = Omega + l',  l'' = l' tan L L'
      a_N = r W^2 sin L cos L
      a_E = r l'' cos L - 2 W r L' sin L
      a_D = r L'^2 + r W^2 cos^2 L
    """
    v_n, v_e = speed * math.cos(course), speed * math.sin(course)
    lat_rate = v_n / R
    lon_rate = v_e / (R * math.cos(LAT))
    w = OMEGA + lon_rate
    lon_acc = lon_rate * math.tan(LAT) * lat_rate
    a = (R * w**2 * math.sin(LAT) * math.cos(LAT),
         R * lon_acc * math.cos(LAT) - 2.0 * w * R * lat_rate * math.sin(LAT),
         R * lat_rate**2 + R * w**2 * math.cos(LAT) ** 2)
    return np.array([a[0], a[1], a[2] - GRAV])


def _response(model, name):
    return run_budget(model, TIMES).contribution(name).response


def _rms(model, name):
    return run_budget(model, TIMES).contribution(name).rms


@pytest.mark.parametrize("axis", ["x", "y", "z"])
@pytest.mark.parametrize("force_axis", ["x", "y", "z"])
def test_type2_at_rest_equals_a_plain_drift(axis, force_axis):
    f = _specific_force_g()["xyz".index(force_axis)]
    if abs(f) < 1e-12:       # f_y = 0 at rest: the drift is zero
        model = make("type2-3axis", earth=EARTH, sources=[
            _src("g", "gyro_g_drift", "0.01 deg/h/g0", axis=axis, force_axis=force_axis)])
        assert np.all(_response(model, "g") == 0.0)
        return
    model = make("type2-3axis", earth=EARTH, sources=[
        _src("g", "gyro_g_drift", "0.01 deg/h/g0", axis=axis, force_axis=force_axis),
        _src("plain", "float_torque", f"{float(K_DPHG * f)!r} rad/s", axis=axis)])
    g, plain = _response(model, "g"), _response(model, "plain")
    assert np.abs(plain).max() > 0
    np.testing.assert_allclose(g, plain, rtol=1e-9, atol=1e-12 * np.abs(plain).max())


def test_default_force_axis_is_the_vertical_and_at_rest_it_is_minus_g():
    model = make("type2-3axis", earth=EARTH, sources=[
        _src("g", "gyro_g_drift", "0.01 deg/h/g0", axis="z"),
        _src("plain", "float_torque", f"{float(-K_DPHG * (GRAV - R * OMEGA**2 * math.cos(LAT)**2))!r} rad/s", axis="z")])
    assert model.source("g").force_axis == "z"
    np.testing.assert_allclose(_response(model, "g"), _response(model, "plain"), rtol=1e-9, atol=1e-20)


def test_random_constant_rms_is_sigma_times_the_force():
    f = _specific_force_g()
    model = make("type2-3axis", earth=EARTH, sources=[
        _src("g", "gyro_g_drift", "0.02 deg/h/g0", kind="random_constant", axis="y"),
        _src("plain", "float_torque", f"{float(2 * K_DPHG * abs(f[2]))!r} rad/s", kind="random_constant", axis="y")])
    np.testing.assert_allclose(_rms(model, "g"), _rms(model, "plain"), rtol=1e-9, atol=1e-20)


@pytest.mark.parametrize("speed, course", [(250.0, 90.0 * DEG), (200.0, 30.0 * DEG)])
def test_type2_motion_uses_the_manoeuvre_acceleration(speed, course):
    f = _specific_force_g(speed, course)
    motion = {"speed": f"{speed} m/s", "course": f"{course / DEG} deg"}
    for force_axis, comp in (("x", 0), ("y", 1), ("z", 2)):
        model = make("type2-3axis", earth=EARTH, motion=motion, sources=[
            _src("g", "gyro_g_drift", "0.01 deg/h/g0", axis="x", force_axis=force_axis),
            _src("plain", "float_torque", f"{float(K_DPHG * f[comp])!r} rad/s", axis="x")])
        g, plain = _response(model, "g"), _response(model, "plain")
        np.testing.assert_allclose(g, plain, rtol=1e-9, atol=1e-9 * np.abs(plain).max())


def test_type1_polar_and_equatorial_gyros():
    f = _specific_force_g()
    sl, cl = math.sin(LAT), math.cos(LAT)
    f_polar = cl * f[0] - sl * f[2]            # z_Pi = (cos L, 0, -sin L) in G
    f_equatorial = -sl * f[0] - cl * f[2]      # x_Pi = (-sin L, 0, -cos L) in G
    model = make("type1-3axis", earth=EARTH, sources=[
        _src("g polar z", "gyro_g_drift", "0.01 deg/h/g0", axis="z", force_axis="z"),
        _src("plain polar", "float_torque", f"{float(K_DPHG * f_polar)!r} rad/s", axis="z"),
        _src("g polar x", "gyro_g_drift", "0.01 deg/h/g0", axis="z", force_axis="x"),
        _src("plain polar x", "float_torque", f"{float(K_DPHG * f_equatorial)!r} rad/s", axis="z"),
        _src("g equatorial", "gyro_g_drift", "0.01 deg/h/g0", axis="y", force_axis="z"),
        _src("plain equatorial", "float_torque_inertial", f"{float(K_DPHG * f_polar)!r} rad/s", axis="y")])
    result = run_budget(model, TIMES)
    for g, plain in (("g polar z", "plain polar"), ("g polar x", "plain polar x"),
                     ("g equatorial", "plain equatorial")):
        a, b = result.contribution(g).response, result.contribution(plain).response
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9 * np.abs(b).max())


def test_type1_equatorial_gyro_with_a_turning_force_is_refused():
    with pytest.raises(InputError, match=r"sources\.g\.force_axis: a type-1 equatorial gyro is fixed in inertial "
                                         r"space.*expected force_axis = 'z'"):
        make("type1-3axis", sources=[_src("g", "gyro_g_drift", "0.01 deg/h/g0", axis="x", force_axis="x")])


@pytest.mark.parametrize("mistuning", [0.0, 1e-3])
def test_single_axis_type2_closed_form(mistuning):
    model = make("type2", tuning={"mistuning": mistuning, "lag": "0 s"}, gyro={"coupling": "iii"},
                 pendulum={"unbalance": "0.2 kg*m", "moment_of_inertia": "1e-2 kg*m^2"},
                 earth={"radius": "6.4e6 m", "gravity": "9.8 m/s^2"},
                 sources=[_src("step", "velocity_step", "400 m/s"),
                          _src("g", "gyro_g_drift", "0.01 deg/h/g0")])
    mh, jp = 0.2, 1e-2
    a = (mh * R - jp) * (1.0 - mistuning)
    gamma = jp / (jp + a)
    w = math.sqrt(mh * GRAV / (jp + a))
    expected = K_DPHG * 400.0 * (1.0 - (1.0 - gamma) * np.cos(w * TIMES))
    got = _response(model, "g")[:, 0]
    np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-12 * abs(expected).max())


def test_single_axis_type1_matches_the_closed_form_after_the_platform_transient():
    # type 1: the platform loop T_p = (2 zeta beta p + beta^2)/(p^2 + 2 zeta beta p + beta^2) in front;
    # after ~1/beta it is 1 to (w/beta)^2 ~ 1e-10, so the type-2 closed form holds for t >= 60 s
    model = make("type1", tuning={"mistuning": 1e-3, "lag": "0 s"},
                 sources=[_src("step", "velocity_step", "300 m/s"), _src("step 2", "velocity_step", "100 m/s"),
                          _src("g", "gyro_g_drift", "0.05 deg/h/g0", kind="random_constant")])
    mh, jp = 0.2, 1e-2
    a = (mh * R - jp) * (1.0 - 1e-3)
    gamma = jp / (jp + a)
    w = math.sqrt(mh * GRAV / (jp + a))
    t = TIMES[1:]
    expected = 5 * K_DPHG * 400.0 * np.abs(1.0 - (1.0 - gamma) * np.cos(w * t))
    got = run_budget(model, t).contribution("g").rms[:, 0]
    np.testing.assert_allclose(got, expected, rtol=1e-7)


def test_single_axis_needs_a_manoeuvre():
    with pytest.raises(InputError, match=r"test\.toml: sources\.g\.acts_on: a single-axis g-sensitive drift "
                                         r"multiplies the manoeuvre's acceleration"):
        make("type2", sources=[_src("g", "gyro_g_drift", "0.01 deg/h/g0")])


@pytest.mark.parametrize("kind", ["white", "random_walk", "gauss_markov"])
def test_noise_kinds_are_refused(kind):
    extra = {"correlation_time": "1 h"} if kind == "gauss_markov" else {}
    with pytest.raises(InputError, match=r"sources\.g\.kind: a g-sensitive drift coefficient is a constant"):
        make("type2-3axis", sources=[_src("g", "gyro_g_drift", "0.01 deg/h/g0", kind=kind, axis="x", **extra)])


def test_force_axis_is_for_three_axis_g_drifts_only():
    with pytest.raises(InputError, match=r"sources\.g\.force_axis: force_axis applies to three-axis gyro_g_drift"):
        make("type2-3axis", sources=[_src("g", "float_torque", "0.01 deg/h", axis="x", force_axis="z")])
    with pytest.raises(InputError, match=r"sources\.g\.force_axis: expected one of 'x', 'y', 'z', found 'up'"):
        make("type2-3axis", sources=[_src("g", "gyro_g_drift", "0.01 deg/h/g0", axis="x", force_axis="up")])


def test_gram_in_a_coefficient_is_refused_with_the_g0_hint():
    with pytest.raises(InputError) as info:
        make("type2-3axis", sources=[_src("g", "gyro_g_drift", "0.01 deg/h/g", axis="x")])
    assert str(info.value) == ("test.toml: sources.g.value: expected 'rad*s/m', found '0.01 deg/h/g': pint's 'g' "
                               "is the gram; write '0.01 deg/h/g0' (g0 is the standard gravity, 9.80665 m/s^2)")


def test_coefficient_limit():
    with pytest.raises(InputError, match=r"sources\.g\.value: expected \|value\| <= 20\.6 deg/h/g0"):
        make("type2-3axis", sources=[_src("g", "gyro_g_drift", "30 deg/h/g0", axis="x")])


def test_models_without_g_drift_keep_their_plant():
    from errbudget.plant.mechanisation import build_plant

    model = make("type2", sources=[_src("step", "velocity_step", "400 m/s")])
    assert "gyro_g_drift" not in build_plant(model).inputs
    with_g = make("type2", sources=[_src("step", "velocity_step", "400 m/s"),
                                    _src("g", "gyro_g_drift", "0.01 deg/h/g0")])
    assert build_plant(with_g).inputs[-1] == "gyro_g_drift"


def test_cli_budget_with_a_g_drift(tmp_path):
    path = tmp_path / "g.toml"
    path.write_text(model_text("type2-3axis", [_src("g drift", "gyro_g_drift", "0.01 deg/h/g0", axis="x")],
                               earth=EARTH), encoding="utf-8")
    out = run("budget", str(path), "--format", "json")
    assert out.returncode == 0, out.stderr
    assert '"g drift"' in out.stdout
    bad = tmp_path / "bad.toml"
    bad.write_text(model_text("type2-3axis", [_src("g drift", "gyro_g_drift", "0.01 deg/h/g", axis="x")]),
                   encoding="utf-8")
    out = run("budget", str(bad))
    assert out.returncode == 2 and out.stdout == ""
    assert "write '0.01 deg/h/g0'" in out.stderr and out.stderr.count("\n") == 1


def test_cli_sweep_of_the_velocity_step_rescales_the_g_drift(tmp_path):
    # perfect tuning: the step itself gives no error, the g drift k v [1 - (1 - gamma) cos wt] is linear in v
    path = tmp_path / "g.toml"
    path.write_text(model_text("type2", [_src("step", "velocity_step", "400 m/s"),
                                         _src("g", "gyro_g_drift", "0.5 deg/h/g0", kind="random_constant")],
                               tuning={"mistuning": 0.0, "lag": "0 s"}), encoding="utf-8")
    out = run("sweep", str(path), "--vary", "sources.step.value=200 m/s,400 m/s", "--metric", "nav_error @ 30 min",
              "--format", "csv")
    assert out.returncode == 0, out.stderr
    lines = [ln.split(",") for ln in out.stdout.strip().splitlines()]
    col = next(i for i, h in enumerate(lines[0]) if h == "nav_error_at_30_min [rad]")
    low, high = float(lines[1][col]), float(lines[2][col])
    assert high == pytest.approx(2.0 * low, rel=1e-9)
