"""A marine type-2 three-axis INS under way with datasheet gyro g-sensitivity (issue: 'a realistic marine
model fails').

48 deg N on WGS84, 15 kn, gyro g-sensitivity on x and y. Every command ran into 'the loop is unstable'
(exit 3) on courses with a north velocity, naming another source, because the plant the g-sensitive
channels were appended to was rebuilt without the moving vehicle's growth allowance. Here every command
runs on courses 0, 45, 90 and 180 deg, and the g-drift row is checked against an independent oracle: at
constant velocity the specific force is constant, so the drift k f_j is a plain constant drift of the
gyro, whose row the budget computes through another channel. The specific force is written here from the
NED mechanisation's velocity equations (v' = 0 on a rhumb line at constant speed):

    f_N = (2 Omega + l') sin L v_E
    f_E = -(2 Omega + l') sin L v_N
    f_D = -gamma(L) + v_N^2 / R_M + v_E^2 / R_N + 2 Omega cos L v_E,    l' = v_E / (R_N cos L)

with Somigliana's normal gravity gamma(L) = gamma_e (1 + k sin^2 L) / sqrt(1 - e^2 sin^2 L) (WGS84 values
from NIMA TR8350.2, written out below), R_M = a (1 - e^2) / W^3, R_N = a / W, W = sqrt(1 - e^2 sin^2 L).
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import replace

import numpy as np
import pytest

from clihelpers import run
from errbudget.engine.budget import response_rows, run_budget
from errbudget.errors import ModelError, NumericalError
from errbudget.model.modelfile import loads
from errbudget.model.parameters import Source
from errbudget.plant.lti import LinearPlant
from errbudget.plant.mechanisation import build_plant
from errbudget.stochastic.sources import check_noise_stability

DEG = math.pi / 180.0
KNOT = 1852.0 / 3600.0
G0 = 9.80665
K_SI = 0.01 * DEG / 3600.0 / G0       # 0.01 deg/h/g0 in rad/s per m/s^2
# WGS84 (TR8350.2): semi-major axis, first eccentricity squared, rotation rate, Somigliana constants
A_WGS, E2_WGS, OMEGA_WGS = 6378137.0, 6.69437999014e-3, 7.292115e-5
GAMMA_E, K_SOMIGLIANA = 9.7803253359, 1.931852652458e-3
LAT = 48.0 * DEG
COURSES = (0.0, 45.0, 90.0, 180.0)


def marine_text(course: float, *, g_drift: bool = True, extra: str = "") -> str:
    """The marine model of the issue (a test model, not a shipped one)."""
    text = f"""
name = "marine"
mechanisation = "type2-3axis"
[earth]
model = "wgs84"
latitude = "48 deg"
[pendulum]
unbalance = "0.2 kg*m"
moment_of_inertia = "1e-2 kg*m^2"
[tuning]
mistuning = 0.0
lag = "0 s"
[gyro]
coupling = "iii"
[motion]
speed = "15 kn"
course = "{course!r} deg"
[alignment]
duration = "15 min"
[[sources]]
name = "accel bias x"
acts_on = "pendulum_torque"
axis = "x"
kind = "random_constant"
value = "50 dyn*cm"
[[sources]]
name = "gyro bias x"
acts_on = "float_torque"
axis = "x"
kind = "random_constant"
value = "0.01 deg/h"
[[sources]]
name = "gyro random drift y"
acts_on = "float_torque"
axis = "y"
kind = "white"
value = "0.001 deg/sqrt(h)"
[[requirements]]
output = "north"
limit = "5 nmi"
time = "4 h"
"""
    if g_drift:
        text += """
[[sources]]
name = "g drift x"
acts_on = "gyro_g_drift"
axis = "x"
kind = "random_constant"
value = "0.01 deg/h/g0"
[[sources]]
name = "g drift y"
acts_on = "gyro_g_drift"
axis = "y"
kind = "random_constant"
value = "0.01 deg/h/g0"
"""
    return text + extra


@pytest.fixture(scope="module", params=COURSES, ids=lambda c: f"course{c:g}")
def marine(request, tmp_path_factory):
    path = tmp_path_factory.mktemp("marine") / f"marine{request.param:g}.toml"
    path.write_text(marine_text(request.param))
    return path


def ned_specific_force(course: float) -> np.ndarray:
    """f in NED, m/s^2, at 15 kn on ``course`` (deg) at 48 N on WGS84, from the module docstring."""
    v_n, v_e = 15 * KNOT * math.cos(course * DEG), 15 * KNOT * math.sin(course * DEG)
    s, c = math.sin(LAT), math.cos(LAT)
    w = math.sqrt(1.0 - E2_WGS * s * s)
    r_m, r_n = A_WGS * (1.0 - E2_WGS) / w**3, A_WGS / w
    gamma = GAMMA_E * (1.0 + K_SOMIGLIANA * s * s) / w
    lon_rate = v_e / (r_n * c)
    return np.array([(2 * OMEGA_WGS + lon_rate) * s * v_e,
                     -(2 * OMEGA_WGS + lon_rate) * s * v_n,
                     -gamma + v_n**2 / r_m + v_e**2 / r_n + 2 * OMEGA_WGS * c * v_e])


@pytest.mark.parametrize("course", COURSES)
@pytest.mark.parametrize("force_axis", ["x", "y", "z"])
def test_g_drift_row_is_the_plain_drift_k_f(course, force_axis):
    """The g-drift row equals the row of a constant drift k f_j on the same gyro (f_j by hand, above).

    On the frozen plant (the start point's coefficients for the whole run), where f is constant: a course
    with a north component is a voyage whose latitude, and so f, changes along the track (0.4 % of the
    x row at 4 h on course 45), which the frozen oracle does not hold for."""
    f = ned_specific_force(course)["xyz".index(force_axis)]
    extra = f"""
[[sources]]
name = "g drift z"
acts_on = "gyro_g_drift"
axis = "x"
force_axis = "{force_axis}"
kind = "random_constant"
value = "0.01 deg/h/g0"
[[sources]]
name = "plain"
acts_on = "float_torque"
axis = "x"
kind = "random_constant"
value = "{float(abs(K_SI * f))!r} rad/s"
"""
    model = loads(marine_text(course, extra=extra), source="marine.toml")
    times = np.array([600.0, 3600.0, 4 * 3600.0, 12 * 3600.0, 24 * 3600.0])
    result = run_budget(model, times, frozen=True)
    g, plain = result.contribution("g drift z").rms, result.contribution("plain").rms
    if abs(f) < 1e-9:      # f_E on course 0 or 180, f_N on course 90 (where v_E = 0 or v_N = 0) is zero
        assert np.all(g <= 1e-12 * result.total_rms.max())
        return
    assert plain.max() > 0
    np.testing.assert_allclose(g, plain, rtol=1e-8, atol=1e-10 * plain.max())


@pytest.mark.parametrize("course", COURSES)
def test_appending_the_g_drift_channels_keeps_every_property_of_the_plant(course):
    """The plant with the g-sensitive channels is the plant without them plus columns: every other field
    (the growth allowance of the frozen track among them) is the same."""
    with_g = build_plant(loads(marine_text(course), source="m.toml"))
    without = build_plant(loads(marine_text(course, g_drift=False), source="m.toml"))
    for fld in dataclasses.fields(without):
        a, b = getattr(with_g, fld.name), getattr(without, fld.name)
        if fld.name in ("b", "d", "angle_d"):          # columns appended (the angle states read them too)
            np.testing.assert_array_equal(a[:, :b.shape[1]], b)
        elif fld.name in ("inputs", "input_units"):
            assert a[:len(b)] == b
        elif isinstance(b, np.ndarray):
            np.testing.assert_array_equal(a, b)
        else:
            assert a == b, fld.name
    # the allowance is the frozen track's |L' tan L| (docs/three-axis.md), by hand from the motion
    s = math.sin(LAT)
    r_m = A_WGS * (1.0 - E2_WGS) / (1.0 - E2_WGS * s * s) ** 1.5
    assert with_g.growth_allowance == pytest.approx(abs(15 * KNOT * math.cos(course * DEG) / r_m * math.tan(LAT)),
                                                    rel=1e-6, abs=1e-20)


# over 2 h (the gate: the model's requirement at 4 h): a loop refused as unstable is refused before any
# propagation, whatever the horizon
COMMANDS = {
    "budget": ["budget", "{m}", "--at", "1h,2h"],
    "budget --aligned": ["budget", "{m}", "--aligned", "--at", "1h,2h"],
    "validate": ["validate", "{m}"],
    "gate": ["gate", "{m}"],
    "filter": ["filter", "{m}", "--fix", "north,east 50 m every 1 h", "--at", "2h"],
    "allocate": ["allocate", "{m}", "--require", "north <= 1 nmi @ 2 h"],
    "sweep": ["sweep", "{m}", "--vary", "sources.g drift x.value=0.01 deg/h/g0,0.02 deg/h/g0",
              "--metric", "north @ 2 h", "--workers", "1"],
    "montecarlo": ["montecarlo", "{m}", "--runs", "20", "--at", "1h", "--workers", "1"],
    "plot": ["plot", "{m}", "-o", "{dir}/p.png", "--until", "2h"],
}


@pytest.mark.parametrize("command", list(COMMANDS))
def test_every_command_runs_on_the_marine_model(marine, command):
    args = [a.format(m=marine, dir=marine.parent) for a in COMMANDS[command]]
    r = run(*args)
    assert r.returncode == 0, r.stderr
    assert "unstable" not in r.stderr


def test_budget_json_g_drift_row_equals_the_plain_drift_row(tmp_path):
    """Through the CLI on course 90 (due east: the latitude, and so f, stays constant along the track): the
    g-drift x row of ``budget --format json`` equals the row of a plain constant drift k f_D on gyro x, f_D
    by hand (the module docstring)."""
    f_d = ned_specific_force(90.0)[2]
    extra = f"""
[[sources]]
name = "plain"
acts_on = "float_torque"
axis = "x"
kind = "random_constant"
value = "{float(abs(K_SI * f_d))!r} rad/s"
"""
    path = tmp_path / "m.toml"
    path.write_text(marine_text(90.0, extra=extra))
    r = run("budget", path, "--at", "1h,4h,24h", "--format", "json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    rows = {s["name"]: s for s in doc["sources"]}
    for out in ("north", "east", "azimuth"):
        g, plain = np.array(rows["g drift x"]["rms_rad"][out]), np.array(rows["plain"]["rms_rad"][out])
        np.testing.assert_allclose(g, plain, rtol=1e-8)


def _two_block_plant(growth_allowance=0.0):
    """Two independent loops: u1 -> a stable oscillator (poles -1e-3 +- 1e-2 j), u2 -> x'' = 1e-6 x (poles
    +-1e-3: unstable)."""
    a = np.zeros((4, 4))
    a[0, 1], a[1, 0], a[1, 1] = 1.0, -1e-4 - 1e-6, -2e-3
    a[2, 3], a[3, 2] = 1.0, 1e-6
    b = np.zeros((4, 2))
    b[1, 0] = b[3, 1] = 1.0
    c = np.array([[1.0, 0.0, 1.0, 0.0]])
    return LinearPlant(a=a, b=b, c=c, d=np.zeros((1, 2)), inputs=("u1", "u2"), outputs=("y",),
                       states=("p1", "v1", "p2", "v2"), growth_allowance=growth_allowance)


def test_the_stability_message_names_the_source_that_drives_the_unstable_loop():
    plant = _two_block_plant()
    stable = Source(name="stable one", acts_on="u1", kind="random_constant", value=1.0)
    unstable = Source(name="unstable one", acts_on="u2", kind="white", value=1.0)
    known = Source(name="known", acts_on="u2", kind="deterministic", value=1.0)
    with pytest.raises(ModelError, match=r"sources\.unstable one: the loop this white source drives is unstable "
                                         r"\(pole at \+0\.001\+0j rad/s\)"):
        check_noise_stability(plant, [stable, known, unstable])
    check_noise_stability(plant, [stable, known])            # a deterministic response may grow
    check_noise_stability(_two_block_plant(1e-3), [stable, unstable])   # within the plant's allowance
    with pytest.raises(NumericalError, match=r"source 'unstable one'"):    # the budget's own check agrees
        response_rows(plant, [stable, replace(unstable, kind="random_constant")], [10.0])


def test_validate_refuses_what_the_budget_refuses(tmp_path):
    """The model check makes the budget's stability test (the same poles, the same allowance): the marine
    model is valid and its budget runs; the plant with its allowance taken away is refused by the check,
    naming the first random source that drives the growing 24-hour pair (the refusal the budget made before
    the allowance was kept)."""
    model = loads(marine_text(45.0), source="m.toml")
    plant = build_plant(model)
    assert plant.growth_allowance > 0
    check_noise_stability(plant, model.sources)                       # with the allowance: runs
    with pytest.raises(ModelError, match=r"sources\.accel bias x: the loop this random_constant source"):
        check_noise_stability(replace(plant, growth_allowance=0.0), model.sources)
    path = tmp_path / "m.toml"
    path.write_text(marine_text(45.0))
    assert run("validate", path).returncode == 0
    assert run("budget", path, "--at", "4h").returncode == 0
