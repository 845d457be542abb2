"""The WGS84 Earth model (``[earth] model = "wgs84"``) against an independent reference.

The reference is the standard linearised free-inertial error model of a local-level
navigator in the navigation frame (the phi-angle, "true frame" form of Titterton &
Weston, *Strapdown Inertial Navigation Technology*, 2nd ed., sec. 12.3; Groves,
*Principles of GNSS, Inertial and Multisensor Integrated Navigation*, 2nd ed., sec.
14.2.4), written out below from its textbook equations and nothing of errbudget's, on
the WGS84 ellipsoid, horizontal channels only (errbudget has no vertical channel:
dv_D = dh = 0), for a platform at rest or moving due east at v along a parallel (where
frozen coefficients are exact). Navigation frame n = NED at geodetic latitude L,
computed attitude ``C~ = (I - [phi x]) C``, gyro error ``d_ib`` (the gyro reads
``omega_ib + d_ib``), velocity ``v = (0, v, 0)``::

    phi'  = -omega_in x phi + d_omega_in - d_ib
            omega_ie   = Omega (cos L, 0, -sin L)
            omega_en   = (v_E / R_N, -v_N / R_M, -v_E tan L / R_N)
            omega_in   = omega_ie + omega_en
            d_omega_ie = Omega (-sin L, 0, -cos L) dL
            d_omega_en = (dv_E / R_N, -dv_N / R_M, -dv_E tan L / R_N - v_E dL / (R_N cos^2 L))
    dv'   = f x phi - (2 omega_ie + omega_en) x dv - (2 d_omega_ie + d_omega_en) x v + dg
            f = (2 omega_ie + omega_en) x v - (0, 0, gamma(L))    (specific force, constant v)
            dg_N = dg_E = 0                                       (normal gravity is along the normal)
    dL'   = dv_N / R_M,    dlon' = dv_E / (R_N cos L) + v_E sin L dL / (R_N cos^2 L)

(the radii taken constant, dR/dL neglected, as in the textbooks; at rest
``dv_N' = gamma phi_E - 2 Omega sin L dv_E``, ``dv_E' = -gamma phi_N + 2 Omega sin L dv_N``),
with R_M = a(1 - e^2)/(1 - e^2 sin^2 L)^1.5, R_N = a/(1 - e^2 sin^2 L)^0.5 and
Somigliana's gamma(L) = gamma_e (1 + k sin^2 L)/sqrt(1 - e^2 sin^2 L), each written
here from TR8350.2. errbudget's conventions (docs/three-axis.md) map onto it as:
its drift d = -d_ib (its gyro reads W - d), its misalignment c = -phi, its outputs
north = dL, east = dlon cos L, azimuth = c_z = -phi_D. The constant input is carried
as an extra state and the whole system integrated exactly with scipy's expm.
"""

from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.linalg import expm

from errbudget.engine.budget import run_budget
from errbudget.errors import InputError
from errbudget.model.earth import (WGS84_GAMMA_E, WGS84_GAMMA_P, meridian_radius, normal_gravity,
                                   prime_vertical_radius)
from errbudget.model.keys import parameter_keys, resolve_key
from errbudget.model.modelfile import loads
from errbudget.model.parameters import Earth, Model
from errbudget.plant.threeaxis import build_plant, geometry

from clihelpers import run
from hypothesis_profiles import examples

DEG = math.pi / 180.0
DRIFT = 0.01 * DEG / 3600.0          # 0.01 deg/h in rad/s
HOURS = (1.0, 4.0, 12.0, 24.0)

# WGS84, written out here (TR8350.2 table 3.1 and eqs. 4-1)
A_REF = 6378137.0
F_REF = 1.0 / 298.257223563
E2_REF = F_REF * (2.0 - F_REF)
B_REF = A_REF * (1.0 - F_REF)
OMEGA_REF = 7.292115e-5
GAMMA_E_REF = 9.7803253359            # published normal gravity on the equator, m/s^2
GAMMA_P_REF = 9.8321849378            # at the poles


def somigliana_ref(lat):
    s2 = math.sin(lat) ** 2
    k = B_REF * GAMMA_P_REF / (A_REF * GAMMA_E_REF) - 1.0
    return GAMMA_E_REF * (1.0 + k * s2) / math.sqrt(1.0 - E2_REF * s2)


def _skew(v):
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def reference_errors(lat, axis, times, speed=0.0):
    """north, east, azimuth (rad) of the phi-angle model above for drift d = DRIFT on ``axis``, shape (T, 3).

    ``axis`` is ``"x" | "y" | "z"`` (north, east, down) or ``"polar"``, the Earth's axis
    (cos L, 0, -sin L) in NED (the polar gyro of type 1); ``speed`` is v_E, m/s (due east).
    """
    w, v = OMEGA_REF, speed
    g = somigliana_ref(lat)
    den = 1.0 - E2_REF * math.sin(lat) ** 2
    rm, rn = A_REF * (1.0 - E2_REF) / den**1.5, A_REF / math.sqrt(den)
    sl, cl, tl = math.sin(lat), math.cos(lat), math.tan(lat)
    wie = np.array([w * cl, 0.0, -w * sl])
    wen = np.array([v / rn, 0.0, -v * tl / rn])
    vel = np.array([0.0, v, 0.0])
    f_sf = np.cross(2.0 * wie + wen, vel) - np.array([0.0, 0.0, g])
    # state: phi_N, phi_E, phi_D, dv_N, dv_E, dL, dlon, u (the constant d_ib)
    # d(omega_in) and d(2 omega_ie + omega_en) as rows over the state
    dwin = np.zeros((3, 8))
    dwin[:, 5] = w * np.array([-sl, 0.0, -cl]) + np.array([0.0, 0.0, -v / (rn * cl**2)])
    dwin[0, 4], dwin[1, 3], dwin[2, 4] = 1.0 / rn, -1.0 / rm, -tl / rn
    dw2 = dwin.copy()
    dw2[:, 5] += w * np.array([-sl, 0.0, -cl])                 # 2 d_omega_ie + d_omega_en
    f = np.zeros((8, 8))
    f[0:3, 0:3] = -_skew(wie + wen)                            # -omega_in x phi
    f[0:3] += dwin                                             # + d_omega_in
    direction = np.array([cl, 0.0, -sl]) if axis == "polar" else np.eye(3)["xyz".index(axis)]
    f[0:3, 7] = -direction                                     # - d_ib
    f[3:5, 0:3] = _skew(f_sf)[0:2]                             # f x phi
    f[3:5, 3:5] = -_skew(2.0 * wie + wen)[0:2, 0:2]            # -(2 omega_ie + omega_en) x dv
    f[3:5] += (_skew(vel) @ dw2)[0:2]                          # -(2 d_omega_ie + d_omega_en) x v = v x (...)
    f[5, 3] = 1.0 / rm                                         # dL' = dv_N / R_M
    f[6, 4] = 1.0 / (rn * cl)                                  # dlon' = dv_E/(R_N cos L) + v_E sin L dL/(R_N cos^2 L)
    f[6, 5] = v * sl / (rn * cl**2)
    x = np.zeros(8)
    x[7] = -DRIFT                                              # d_ib = -d
    out, now = [], 0.0
    for t in times:                                            # x(t) = e^{F (t - t_prev)} x(t_prev), exact
        x = expm(f * (t - now)) @ x
        now = t
        out.append([x[5], x[6] * cl, -x[2]])                   # north, east, azimuth = -phi_D
    return np.array(out)


def wgs84_model(lat_deg, axis, mech="type2-3axis", speed=0.0):
    if axis == "polar":                                       # type 1's polar gyro, fixed in the polar frame
        axis, mech = "z", "type1-3axis"
    text = f"""
name = "wgs84 {lat_deg} {axis}"
mechanisation = "{mech}"
[earth]
model = "wgs84"
latitude = "{lat_deg} deg"
[motion]
speed = "{speed} m/s"
course = "90 deg"
[[sources]]
name = "bias"
acts_on = "float_torque"
axis = "{axis}"
kind = "deterministic"
value = "0.01 deg/h"
"""
    return loads(text)


@pytest.mark.parametrize("lat_deg", [45.0, 60.0])
@pytest.mark.parametrize("axis", ["x", "y", "z", "polar"])
def test_constant_gyro_bias_against_navigation_frame_reference(lat_deg, axis):
    # x, y, z: type 2's gyros (on the pendulum: north, east, down); polar: type 1's polar gyro
    # peaks over a 10-minute grid of the whole day; the four report times checked to 0.5 % of each peak
    grid = np.arange(600.0, 24.0 * 3600.0 + 1.0, 600.0)
    ref = reference_errors(lat_deg * DEG, axis, grid)
    peak = np.abs(ref).max(axis=0)
    got = run_budget(wgs84_model(lat_deg, axis), grid).contribution("bias").response
    at = [int(round(h * 3600.0 / 600.0)) - 1 for h in HOURS]
    assert np.allclose(grid[at], np.array(HOURS) * 3600.0)
    rel = np.abs(got - ref) / peak
    assert rel[at].max() < 5e-3, (rel[at], got[at], ref[at])
    # the whole day on the grid, too (zero crossings are where the Earth model showed); observed
    # <= 8e-9 of the peak (the J_P/(m r h) of the pendulum), so the bound of what is seen is 1e-6
    assert rel.max() < 1e-6, rel.max(axis=0)


@pytest.mark.parametrize("axis", ["x", "y", "polar"])
def test_moving_east_along_a_parallel_against_the_reference(axis):
    # 200 m/s due east at 45 deg: Coriolis and transport with each velocity's own radius (observed <= 8e-9)
    grid = np.arange(1200.0, 12.0 * 3600.0 + 1.0, 1200.0)
    ref = reference_errors(45.0 * DEG, axis, grid, speed=200.0)
    got = run_budget(wgs84_model(45.0, axis, speed=200.0), grid).contribution("bias").response
    assert (np.abs(got - ref) / np.abs(ref).max(axis=0)).max() < 1e-6


def test_the_sphere_with_the_same_constants_misses_the_reference():
    # the test above can fail: the report's sphere (central gravitation + explicit centripetal term) with
    # a, f and gamma(L) of WGS84 leaves the plumb line ~6' off the normal and couples azimuth into the
    # channels; against the same reference it is off by more than 0.5 % of the peak
    grid = np.arange(1800.0, 24.0 * 3600.0 + 1.0, 1800.0)
    m = wgs84_model(45.0, "x")
    e = m.earth
    sphere = Earth(radius=e.radius, gravity=e.gravity, latitude=e.latitude, ellipticity=e.ellipticity)
    got = run_budget(Model(name="s", mechanisation=m.mechanisation, earth=sphere, sources=m.sources),
                     grid).contribution("bias").response
    ref = reference_errors(45.0 * DEG, "x", grid)
    assert (np.abs(got - ref) / np.abs(ref).max(axis=0)).max() > 5e-3


# ---- the closed forms and published values of the WGS84 functions -------------------------------

def test_published_normal_gravity_on_the_equator_and_at_the_poles():
    # TR8350.2 table 3.3: derived from a, f, GM, omega in closed form by errbudget, published to 1e-10
    assert WGS84_GAMMA_E == pytest.approx(9.7803253359, abs=1e-10)
    assert WGS84_GAMMA_P == pytest.approx(9.8321849378, abs=1e-10)
    assert normal_gravity(0.0) == pytest.approx(9.7803253359, abs=1e-10)
    assert normal_gravity(math.pi / 2) == pytest.approx(9.8321849378, abs=1e-10)
    assert normal_gravity(-math.pi / 2) == pytest.approx(9.8321849378, abs=1e-10)
    # the radii at the equator and the pole: R_M(0) = b^2/a, R_N(90 deg) = a^2/b (TR8350.2 table 3.2: c = a^2/b)
    assert meridian_radius(0.0) == pytest.approx(B_REF**2 / A_REF, rel=1e-15)
    assert prime_vertical_radius(math.pi / 2) == pytest.approx(6399593.6258, abs=1e-4)
    assert prime_vertical_radius(0.0) == A_REF


@settings(max_examples=examples(25))
@given(st.floats(-89.0, 89.0))
def test_radii_and_gravity_match_closed_forms(lat_deg):
    lat = lat_deg * DEG
    c2, s2 = math.cos(lat) ** 2, math.sin(lat) ** 2
    # the same radii from the semi-axes: R_M = a^2 b^2/(a^2 cos^2 + b^2 sin^2)^1.5, R_N = a^2/sqrt(...)
    q = A_REF**2 * c2 + B_REF**2 * s2
    assert meridian_radius(lat) == pytest.approx(A_REF**2 * B_REF**2 / q**1.5, rel=1e-13)
    assert prime_vertical_radius(lat) == pytest.approx(A_REF**2 / math.sqrt(q), rel=1e-13)
    assert meridian_radius(lat) <= prime_vertical_radius(lat)
    # Somigliana in its symmetric form (a gamma_e cos^2 + b gamma_p sin^2)/sqrt(a^2 cos^2 + b^2 sin^2)
    sym = (A_REF * GAMMA_E_REF * c2 + B_REF * GAMMA_P_REF * s2) / math.sqrt(q)
    assert normal_gravity(lat) == pytest.approx(sym, rel=1e-10)
    assert normal_gravity(lat) == pytest.approx(somigliana_ref(lat), rel=1e-10)
    # free-air gradient: d gamma/dh ~ -2 gamma/a (1 + f + m - 2 f sin^2 L), about -3.086e-6 s^-2
    grad = (normal_gravity(lat, 10.0) - normal_gravity(lat, -10.0)) / 20.0
    assert -3.09e-6 < grad < -3.07e-6
    # the f -> 0 limit of the radii is the sphere of radius a
    assert meridian_radius(lat, A_REF, 0.0) == A_REF and prime_vertical_radius(lat, A_REF, 0.0) == A_REF


# ---- the model ---------------------------------------------------------------------------------------

@settings(max_examples=examples(8))
@given(st.floats(-80.0, 80.0), st.sampled_from(["type1-3axis", "type2-3axis"]))
def test_without_earth_rotation_wgs84_is_the_sphere_with_its_constants(lat_deg, mech):
    # the two Earth models differ only in how the centripetal acceleration of the rotation enters:
    # with omega_ie = 0 (and the same a, f, gamma) the plants are identical, term by term
    wgs = Earth(model="wgs84", latitude=lat_deg * DEG, rotation_rate=0.0)
    sph = Earth(radius=wgs.radius, gravity=wgs.gravity, ellipticity=wgs.ellipticity, latitude=wgs.latitude,
                rotation_rate=0.0)
    a = build_plant(Model(name="w", mechanisation=mech, earth=wgs))
    b = build_plant(Model(name="s", mechanisation=mech, earth=sph))
    for name in ("a", "b", "c", "d"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


@settings(max_examples=examples(8))
@given(st.floats(-85.0, 85.0))
def test_wgs84_geometry_at_rest(lat_deg):
    lat = lat_deg * DEG
    geo = geometry(Model(name="w", mechanisation="type2-3axis", earth=Earth(model="wgs84", latitude=lat)))
    # no horizontal specific force at rest, the vertical one is the normal gravity, the radii R_M and R_N
    assert np.abs(geo.accel).max() < 1e-15
    assert geo.g_eff == pytest.approx(somigliana_ref(lat), rel=1e-10)
    assert geo.r_north == pytest.approx(meridian_radius(lat), rel=1e-15)
    assert geo.r_east == pytest.approx(prime_vertical_radius(lat), rel=1e-15)
    assert geo.normal_gravity
    # while the sphere keeps its centripetal term: a horizontal r Omega^2 sin L cos L
    sph = geometry(Model(name="s", mechanisation="type2-3axis", earth=Earth(latitude=lat)))
    assert sph.accel[0] == pytest.approx(6.4e6 * OMEGA_REF**2 * math.sin(lat) * math.cos(lat), rel=1e-14)


def earth_file(mech, earth_lines):
    return loads(f"""
name = "m"
mechanisation = "{mech}"
[earth]
{earth_lines}
[[sources]]
name = "bias"
acts_on = "float_torque"
axis = "z"
kind = "deterministic"
value = "0.01 deg/h"
""")


@settings(max_examples=examples(6))
@given(st.floats(-80.0, 80.0), st.sampled_from(["type1-3axis", "type2-3axis"]))
def test_sphere_unchanged_by_an_explicit_model_key(lat_deg, mech):
    # model = "sphere" is the default: the same Earth, the same plant, byte for byte (the committed
    # reports/, regenerated by tests/test_publish.py, pin the sphere's numbers themselves)
    default = earth_file(mech, f'latitude = "{lat_deg} deg"')
    explicit = earth_file(mech, f'model = "sphere"\nlatitude = "{lat_deg} deg"')
    assert default.earth == explicit.earth and explicit.earth.model == "sphere"
    a, b = build_plant(default), build_plant(explicit)
    assert np.array_equal(a.a, b.a) and np.array_equal(a.b, b.b)
    assert default.earth.radius == 6.4e6 and default.earth.gravity == 9.8
    assert not geometry(default).normal_gravity


def test_latitude_change_rederives_gravity():
    e = Earth(model="wgs84", latitude=10 * DEG)
    moved = replace(e, latitude=70 * DEG)
    assert moved.gravity == pytest.approx(normal_gravity(70 * DEG), rel=1e-15) and moved.radius == A_REF
    with pytest.raises(InputError, match=r"earth\.model: expected one of 'sphere', 'wgs84', found 'geoid'"):
        Earth(model="geoid")


# ---- the CLI -------------------------------------------------------------------------------------------

WGS84_FILE = """name = "w"
mechanisation = "type2-3axis"
[earth]
model = "wgs84"
latitude = "45 deg"
{extra}
[[sources]]
name = "bias x"
acts_on = "float_torque"
axis = "x"
kind = "random_constant"
value = "0.01 deg/h"
"""


@pytest.mark.parametrize("key,value", [("radius", '"6.4e6 m"'), ("gravity", '"9.8 m/s^2"'), ("ellipticity", "0.003")])
def test_cli_refuses_a_derived_key(tmp_path, key, value):
    path = tmp_path / "w.toml"
    path.write_text(WGS84_FILE.format(extra=f"{key} = {value}"))
    r = run("validate", str(path))
    assert r.returncode == 2 and r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "w.toml" in lines[0] and f"earth.{key}" in lines[0] and "wgs84" in lines[0], r.stderr
    r = run("budget", str(path), "--at", "1h")
    assert r.returncode == 2 and r.stdout == "" and f"earth.{key}" in r.stderr


def test_cli_budget_metres_use_the_radii_of_curvature(tmp_path):
    path = tmp_path / "w.toml"
    path.write_text(WGS84_FILE.format(extra=""))
    assert run("validate", str(path)).returncode == 0
    r = run("budget", str(path), "--at", "1h,4h", "--format", "json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    rm, rn = meridian_radius(45 * DEG), prime_vertical_radius(45 * DEG)
    assert doc["radii_m"] == {"north": pytest.approx(rm, rel=1e-15), "east": pytest.approx(rn, rel=1e-15)}
    src = doc["sources"][0]
    assert set(src["rms_m"]) == {"north", "east"} and set(doc["total_rms_m"]) == {"north", "east"}
    for out, radius in (("north", rm), ("east", rn)):
        assert src["rms_m"][out] == pytest.approx([v * radius for v in src["rms_rad"][out]], rel=1e-15)
        assert doc["total_rms_m"][out] == pytest.approx([v * radius for v in doc["total_rms_rad"][out]], rel=1e-15)
    # CSV: position [m] with the same radius per output, empty for the azimuth
    rows = list(csv.DictReader(io.StringIO(run("budget", str(path), "--at", "1h", "--format", "csv").stdout)))
    for row in rows:
        if row["output"] == "azimuth":
            assert math.isnan(float(row["position [m]"]) if row["position [m]"] else float("nan"))
        else:
            radius = rm if row["output"] == "north" else rn
            assert float(row["position [m]"]) == pytest.approx(float(row["rms [rad]"]) * radius, rel=1e-14)
    md = run("budget", str(path), "--at", "1h").stdout
    north_m = src["rms_m"]["north"][0]
    assert f"{north_m:.4g}" in md.split("## north [m]")[1].split("##")[0]


def test_cli_sphere_json_metres_are_the_radius():
    doc = json.loads(run("budget", "type1-3axis", "--at", "1h", "--format", "json").stdout)
    assert doc["radii_m"] == {"north": 6.4e6, "east": 6.4e6}
    for src in doc["sources"]:
        assert src["rms_m"]["north"] == [v * 6.4e6 for v in src["rms_rad"]["north"]]


def test_sweep_refuses_to_vary_a_derived_key():
    model = wgs84_model(45.0, "x")
    assert "earth.gravity" not in parameter_keys(model) and "earth.latitude" in parameter_keys(model)
    with pytest.raises(InputError, match=r"earth\.gravity: .*wgs84.*vary earth\.latitude"):
        resolve_key(model, "earth.gravity")


def test_single_axis_model_on_wgs84_uses_a_and_normal_gravity(tmp_path):
    text = """name = "s"
mechanisation = "type1"
[earth]
model = "wgs84"
latitude = "30 deg"
[[sources]]
name = "drift"
acts_on = "float_torque"
kind = "white"
value = "0.001 deg/sqrt(h)"
"""
    model = loads(text)
    assert model.earth.radius == A_REF and model.earth.gravity == pytest.approx(somigliana_ref(30 * DEG), rel=1e-10)
    path = tmp_path / "s.toml"
    path.write_text(text)
    r = run("validate", str(path))
    assert r.returncode == 0 and "normal gravity at earth.latitude" in r.stderr
    doc = json.loads(run("budget", str(path), "--at", "1h", "--format", "json").stdout)
    assert doc["radii_m"] == {"nav_error": A_REF}
