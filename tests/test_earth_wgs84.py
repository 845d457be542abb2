"""The WGS84 Earth model (``[earth] model = "wgs84"``) against an independent reference.

The reference is the standard linearised free-inertial error model of a local-level
navigator in the navigation frame (the phi-angle, "true frame" form of Titterton &
Weston, *Strapdown Inertial Navigation Technology*, 2nd ed., sec. 12.3; Groves,
*Principles of GNSS, Inertial and Multisensor Integrated Navigation*, 2nd ed., sec.
14.2.4), written out below from its textbook equations and nothing of errbudget's, for
a stationary platform on the WGS84 ellipsoid, horizontal channels only (errbudget has no
vertical channel). Navigation frame n = NED at geodetic latitude L, computed attitude
``C~ = (I - [phi x]) C``, gyro error ``d_ib`` (the gyro reads ``omega_ib + d_ib``)::

    phi'  = -omega_ie x phi + d_omega_in - d_ib
            omega_ie   = Omega (cos L, 0, -sin L)
            d_omega_in = d_omega_ie + d_omega_en
            d_omega_ie = Omega (-sin L, 0, -cos L) dL
            d_omega_en = (dv_E / R_N, -dv_N / R_M, -dv_E tan L / R_N)          (v = 0)
    dv'   = f x phi - 2 omega_ie x dv + dg,   f = (0, 0, -gamma(L)),  dg_N = dg_E = 0
            i.e. dv_N' =  gamma phi_E - 2 Omega sin L dv_E
                 dv_E' = -gamma phi_N + 2 Omega sin L dv_N
    dL'   = dv_N / R_M,    dlon' = dv_E / (R_N cos L)

with R_M = a(1 - e^2)/(1 - e^2 sin^2 L)^1.5, R_N = a/(1 - e^2 sin^2 L)^0.5 and
Somigliana's gamma(L) = gamma_e (1 + k sin^2 L)/sqrt(1 - e^2 sin^2 L), each written
here from TR8350.2. errbudget's conventions (docs/three-axis.md) map onto it as:
its drift d = -d_ib (its gyro reads W - d), its misalignment c = -phi, its outputs
north = dL, east = dlon cos L, azimuth = c_z = -phi_D. The constant input is carried
as an extra state and the whole system integrated exactly with scipy's expm.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.linalg import expm

from errbudget.analysis.budget import run_budget
from errbudget.errors import InputError
from errbudget.model.earth import (WGS84_GAMMA_E, WGS84_GAMMA_P, meridian_radius, normal_gravity,
                                   prime_vertical_radius)
from errbudget.model.modelfile import loads
from errbudget.model.parameters import Earth, Model
from errbudget.plant.threeaxis import build_plant, geometry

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


def reference_errors(lat, axis, times):
    """north, east, azimuth (rad) of the phi-angle model above for drift d = DRIFT on ``axis``, shape (T, 3)."""
    w = OMEGA_REF
    g = somigliana_ref(lat)
    den = 1.0 - E2_REF * math.sin(lat) ** 2
    rm, rn = A_REF * (1.0 - E2_REF) / den**1.5, A_REF / math.sqrt(den)
    sl, cl, tl = math.sin(lat), math.cos(lat), math.tan(lat)
    # state: phi_N, phi_E, phi_D, dv_N, dv_E, dL, dlon, u (the constant d_ib)
    f = np.zeros((8, 8))
    wie = np.array([w * cl, 0.0, -w * sl])
    skew = np.array([[0.0, -wie[2], wie[1]], [wie[2], 0.0, -wie[0]], [-wie[1], wie[0], 0.0]])
    f[0:3, 0:3] = -skew                                      # -omega_ie x phi
    f[0, 5] += -w * sl                                       # d_omega_ie
    f[2, 5] += -w * cl
    f[0, 4] += 1.0 / rn                                      # d_omega_en
    f[1, 3] += -1.0 / rm
    f[2, 4] += -tl / rn
    f["xyz".index(axis), 7] = -1.0                           # - d_ib
    f[3, 1] = g                                              # dv_N' = g phi_E - 2 W sin L dv_E
    f[3, 4] = -2.0 * w * sl
    f[4, 0] = -g                                             # dv_E' = -g phi_N + 2 W sin L dv_N
    f[4, 3] = 2.0 * w * sl
    f[5, 3] = 1.0 / rm                                       # dL' = dv_N / R_M
    f[6, 4] = 1.0 / (rn * cl)                                # dlon' = dv_E / (R_N cos L)
    x0 = np.zeros(8)
    x0[7] = -DRIFT                                           # d_ib = -d
    out = []
    for t in times:
        x = expm(f * t) @ x0
        out.append([x[5], x[6] * cl, -x[2]])                 # north, east, azimuth = -phi_D
    return np.array(out)


def wgs84_model(lat_deg, axis, mech="type2-3axis"):
    text = f"""
name = "wgs84 {lat_deg} {axis}"
mechanisation = "{mech}"
[earth]
model = "wgs84"
latitude = "{lat_deg} deg"
[[sources]]
name = "bias"
acts_on = "float_torque"
axis = "{axis}"
kind = "deterministic"
value = "0.01 deg/h"
"""
    return loads(text)


@pytest.mark.parametrize("lat_deg", [45.0, 60.0])
@pytest.mark.parametrize("axis", ["x", "y", "z"])
def test_constant_gyro_bias_against_navigation_frame_reference(lat_deg, axis):
    # peaks over a 10-minute grid of the whole day; the four report times checked to 0.5 % of each peak
    grid = np.arange(0.0, 24.0 * 3600.0 + 1.0, 600.0)
    ref_grid = reference_errors(lat_deg * DEG, axis, grid)
    peak = np.abs(ref_grid).max(axis=0)
    times = np.array(HOURS) * 3600.0
    result = run_budget(wgs84_model(lat_deg, axis), times)
    got = result.contribution("bias").response
    ref = reference_errors(lat_deg * DEG, axis, times)
    rel = np.abs(got - ref) / peak
    assert rel.max() < 5e-3, (rel, got, ref)
    # the whole day on the grid, too (zero crossings are where the Earth model showed)
    full = run_budget(wgs84_model(lat_deg, axis), grid[1:]).contribution("bias").response
    assert (np.abs(full - ref_grid[1:]) / peak).max() < 5e-3


def test_the_sphere_with_the_same_constants_misses_the_reference():
    # the test above can fail: the report's sphere (central gravitation + explicit centripetal term) with
    # a, f and gamma(L) of WGS84 leaves the plumb line ~6' off the normal and couples azimuth into the
    # channels; against the same reference it is off by more than 0.5 % of the peak
    grid = np.arange(600.0, 24.0 * 3600.0 + 1.0, 600.0)
    worst = 0.0
    for axis in "xy":
        m = wgs84_model(45.0, axis)
        e = m.earth
        sphere = Earth(radius=e.radius, gravity=e.gravity, latitude=e.latitude, ellipticity=e.ellipticity)
        got = run_budget(Model(name="s", mechanisation=m.mechanisation, earth=sphere, sources=m.sources),
                         grid).contribution("bias").response
        ref = reference_errors(45.0 * DEG, axis, np.concatenate([[0.0], grid]))
        worst = max(worst, (np.abs(got - ref[1:]) / np.abs(ref).max(axis=0)).max())
    assert worst > 5e-3
