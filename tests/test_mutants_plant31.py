"""Tests written for the surviving mutants of plant/ of the seed-31 blind sample.

Oracles: the documented contracts: :func:`~errbudget.plant.gsensitive.row_drivers` maps a single-axis
g-drift (mechanisation ``type1`` or ``type2``, both single-axis) to the deterministic velocity steps it
multiplies; :func:`~errbudget.plant.gsensitive.add_three_axis_channels` gives ``gyro_g_drift_<i>_<j>``
the columns (``b``, ``d`` and ``angle_d``) of the gyro's drift channel times ``f_j``, with ``f_j`` from
the closed form at rest on a sphere, ``f = (r Omega^2 sin L cos L, 0, -(g - r Omega^2 cos^2 L))``; and,
for :func:`~errbudget.plant.kinematics.wgs84_corrections`, the derivatives of the linearised terms its
docstring names, ``(R_N/R_M) (w_x^2 - Omega^2 cos^2 L) tan L - w_x^2 tan L`` in ``w_x`` (X_y, with
``delta w_x = e_x``) and ``-(R_N - R_M)/R_N (2 Omega + l') sin L L'`` in ``L'`` and ``l'`` (X_x, with
``delta L' = -e_y``, ``delta l' = e_x / cos L``), taken in the test by the complex step
``Im F(z + i h) / h`` (exact to rounding), not by the library's formula.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from modelhelpers import make
from errbudget.model.parameters import Model, Source
from errbudget.plant.gsensitive import add_three_axis_channels, row_drivers
from errbudget.plant.kinematics import geometry, wgs84_corrections
from errbudget.plant.threeaxis import build_plant as build_three_axis


# ----------------------------------------------------------------------------- plant.gsensitive.row_drivers

@pytest.mark.parametrize("mechanisation", ["type1", "type2"])
def test_row_drivers_of_every_single_axis_mechanisation(mechanisation):
    """Both single-axis mechanisations (``SINGLE_AXIS = ("type1", "type2")``) have the bilinear g-drift row
    ``k V``: the g-drift is driven by the deterministic velocity steps (not the random one, nor another
    source); a three-axis g-drift multiplies the [motion]'s specific force and has none.
    Kills seed-31 gsensitive.row_drivers #4 ("TYPE1" for "type1": type 1 lost its drivers)."""
    sources = (
        Source(name="step", acts_on="velocity_step", kind="deterministic", value=400.0),
        Source(name="step2", acts_on="velocity_step", kind="deterministic", value=-50.0),
        Source(name="rstep", acts_on="velocity_step", kind="random_constant", value=1.0),
        Source(name="g", acts_on="gyro_g_drift", kind="random_constant", value=1e-8))
    assert row_drivers(Model(name="m", mechanisation=mechanisation, sources=sources)) == {"g": ("step", "step2")}
    three = Model(name="m", mechanisation=mechanisation + "-3axis", sources=(
        Source(name="g", acts_on="gyro_g_drift", kind="random_constant", value=1e-8, axis="x"),))
    assert row_drivers(three) == {}


# ----------------------------------------------------------------------------- plant.gsensitive.add_three_axis_channels

def _force_at_rest_on_sphere(model):
    """f_G at rest on the sphere: the centripetal acceleration minus gravitation, (x north, y east, z down)."""
    e = model.earth
    lat, r, w = e.latitude, e.radius, e.rotation_rate
    return {"x": r * w**2 * math.sin(lat) * math.cos(lat), "y": 0.0,
            "z": -(e.gravity - r * w**2 * math.cos(lat) ** 2)}


@pytest.mark.parametrize("axis", ["x", "y", "z"])
@pytest.mark.parametrize("force_axis", ["x", "z"])
def test_g_drift_channel_carries_f_j_times_the_drift_channels_angle_column(axis, force_axis):
    """add_three_axis_channels (public) on a plant whose drift channel reaches the angle states directly
    (a library caller's plant: ``angle_d`` column of ``float_torque_<i>`` non-zero): the g-drift's columns of
    ``b``, ``d`` and ``angle_d`` are f_j times the drift channel's, f_j the closed form at rest on the sphere.
    Kills seed-31 gsensitive.add_three_axis_channels #53 (angle columns dropped: zero instead of f_j times)."""
    model = make("type2-3axis", earth={"latitude": "40 deg"}, pendulum={"moment_of_inertia": "0.05 kg*m^2"},
                 sources=[dict(name="g", acts_on="gyro_g_drift", kind="random_constant", value="0.01 deg/h/g0",
                               axis=axis, force_axis=force_axis)])
    base = build_three_axis(model)
    j = base.channel(f"float_torque_{axis}")
    rng = np.random.default_rng(31)
    angle_d = np.array(base.angle_d, dtype=float)
    angle_d[:, j] = rng.normal(size=angle_d.shape[0])
    plant = replace(base, angle_d=angle_d)
    out = add_three_axis_channels(model, plant)
    g = out.channel(f"gyro_g_drift_{axis}_{force_axis}")
    f_j = _force_at_rest_on_sphere(model)[force_axis]
    assert abs(f_j) > 1e-3
    np.testing.assert_allclose(out.angle_d[:, g], f_j * angle_d[:, j], rtol=1e-9, atol=0.0)
    np.testing.assert_allclose(out.b[:, g], f_j * base.b[:, j], rtol=1e-9, atol=0.0)
    np.testing.assert_allclose(out.d[:, g], f_j * base.d[:, j], rtol=1e-9, atol=0.0)
    # the plant's own channels are kept as they were
    np.testing.assert_array_equal(out.angle_d[:, :plant.angle_d.shape[1]], angle_d)


# ----------------------------------------------------------------------------- plant.kinematics.wgs84_corrections

def _complex_step(func, z, h=1e-30):
    return (func(z + 1j * h)).imag / h


@pytest.mark.parametrize("lat_deg", [-60.0, 20.0, 48.0])
@pytest.mark.parametrize("speed,course", [(0.0, 0.0), (150.0, 30.0), (250.0, 200.0)])
def test_wgs84_corrections_input_rows_are_the_derivatives_of_the_compensation_terms(lat_deg, speed, course):
    """``dxu`` (and the non-latitude part of ``dxx``) are the derivatives of the docstring's terms along e:
    X_y: d/dw_x [(R_N/R_M)(w_x^2 - Omega^2 cos^2 L) tan L - w_x^2 tan L] e_x, e_y and e_z not in it;
    X_x: -(R_N - R_M)/R_N d[(2 Omega + l') sin L L'] with dL' = -e_y, dl' = e_x / cos L.
    Kills seed-31 kinematics.wgs84_corrections #46 (3 w_x for 2 w_x) and #47 (e_y for e_x in X_y's input part)."""
    model = make("type2-3axis", earth={"model": "wgs84", "latitude": f"{lat_deg} deg"},
                 motion={"speed": f"{speed} m/s", "course": f"{course} deg"},
                 sources=[dict(name="gx", acts_on="float_torque", axis="x", kind="deterministic", value="0.01 deg/h")])
    geo = geometry(model)
    lat = geo.latitude
    big = geo.inertial_lon_rate
    omega = big - geo.lon_rate                      # the Earth's rotation rate
    assert omega == pytest.approx(model.earth.rotation_rate, rel=1e-12)
    ratio = geo.r_east / geo.r_north
    k = (geo.r_east - geo.r_north) / geo.r_east
    wx, tl, sl, cl = geo.omega[0], math.tan(lat), math.sin(lat), math.cos(lat)

    def x_y(w):          # the X_y compensation on the ellipsoid minus the sphere's, as a function of w_x
        return ratio * (w * w - omega**2 * cl**2) * tl - w * w * tl

    def x_x(lat_rate, lon_rate):
        return -k * (2.0 * omega + lon_rate) * sl * lat_rate

    d_wx = _complex_step(x_y, wx)
    d_lat_rate = _complex_step(lambda z: x_x(z, geo.lon_rate), geo.lat_rate)
    d_lon_rate = _complex_step(lambda z: x_x(geo.lat_rate, z), geo.lon_rate)

    rng = np.random.default_rng(int(abs(lat_deg) * 10 + speed))
    n, m, lat_index = 7, 5, 5
    ex = rng.normal(size=(3, n))
    eu = rng.normal(size=(3, m))
    dxx, dxu = wgs84_corrections(geo, ex, eu, lat_index)
    for e, got in ((eu, dxu), (ex, dxx)):
        want_y = d_wx * e[0]
        want_x = d_lat_rate * (-e[1]) + d_lon_rate * e[0] / cl
        cols = [c for c in range(e.shape[1]) if not (got is dxx and c == lat_index)]
        scale_y = abs(d_wx) * np.abs(e[0]).max()
        scale_x = (abs(d_lat_rate) + abs(d_lon_rate) / cl) * np.abs(e[:2]).max()
        assert scale_y > 0.0
        np.testing.assert_allclose(got[1, cols], want_y[cols], rtol=0.0, atol=1e-12 * scale_y)
        if scale_x > 0.0:
            np.testing.assert_allclose(got[0, cols], want_x[cols], rtol=0.0, atol=1e-12 * scale_x)
        else:
            assert np.all(got[0, cols] == 0.0)
