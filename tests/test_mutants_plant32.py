"""Tests written for the surviving mutants of plant/ of the seed-32 blind sample.

Oracles: for the three-axis plant's pendulum torque, the closed form of the report's loop (eqs. 4.24-4.25,
the pendulum equation ``(J_P + K) s' = m h r X + M`` with ``K = m h r - J_P``, written out on a
non-rotating sphere at the equator where ``X = (g/r) c``): a constant torque M tilts the pendulum by
``c = -M/(m g h) (1 - cos w t)``, ``w^2 = g/r``, whatever J_P, and the position error follows it
(``east = -c_x``, ``north = c_y``); the plant's own response is taken by scipy's matrix exponential of the
augmented system. For :func:`~errbudget.plant.kinematics.wgs84_corrections`, the derivatives of the
compensation terms its docstring names, taken along each state direction by the complex step
``Im F(x0 + i h) / h`` with ``e = ex x`` for a general ``ex`` (its lat column too) and ``L = L0 + lat``.
For :func:`~errbudget.plant.singleaxis.channel_plant`, the documented state names (``f"{prefix}{k}"``,
the prefix the channel's tag and the block: ``plat`` the space-reference loop, ``pend`` the pendulum loop),
checked against the poles the test computes from the platform loop ``p^2 + 2 zeta beta p + beta^2``.
For :func:`~errbudget.plant.singleaxis.tuning_polynomials` / ``loop_polynomials``, the polynomials of the
module docstring, ``A(p) = K (1 - delta)/(1 + pT)`` and ``D(p) D_A(p)`` with ``D = (J_P + A) p^2 + m g h``,
written in the test: with T = 0, D_A = 1 (degree 0) and ``dn = (J_P + K(1 - delta), 0, m g h)``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from filter_oracle import constant_input_states

from modelhelpers import make
from errbudget.plant.kinematics import geometry, wgs84_corrections
from errbudget.plant.mechanisation import build_plant
from errbudget.plant.singleaxis import channel_plant, loop_polynomials, tuning_polynomials


# ----------------------------------------------------------------------------- plant.threeaxis._plant

@pytest.mark.parametrize("mechanisation", ["type1-3axis", "type2-3axis"])
@pytest.mark.parametrize("jp", [250.0, 800.0])
def test_constant_pendulum_torque_with_a_heavy_pendulum_is_the_closed_form(mechanisation, jp):
    """Both three-axis mechanisations without a lag (T = 0), Omega = 0, L = 0, at rest on a sphere of
    r = 1e5 m, m h = 0.01 kg m, J_P = 250 or 800 kg m^2 (kappa = J_P/(m h r) = 0.25, 0.8): the report's
    pendulum loop with a constant torque M about x (y) gives c_x (c_y) = -M/(m g h)(1 - cos w t), w^2 = g/r,
    independent of J_P (J_P + K = m h r), and east = -c_x, north = c_y (lat' = -s_y, east' = s_x,
    c' = -s). The default J_P/(m h r) = 8e-9 hides how the torque column is scaled (and a RMS hides
    its sign); here the mutant's 1/(J_P - K) scales the response by 1/(2 kappa - 1) = -2 or 1/0.6.
    Kills seed-32 threeaxis._plant #448 (``b[s] = torque_u / (jp - synth[k])``: the pendulum-rate row's
    inputs divided by J_P - K(1 - delta) instead of the apparent inertia J_P + K(1 - delta))."""
    r, g, mh, m_torque = 1e5, 9.8, 0.01, 1e-6
    model = make(mechanisation,
                 sources=[dict(name="mx", acts_on="pendulum_torque", axis="x", kind="deterministic",
                               value=f"{m_torque} N*m")],
                 earth={"radius": f"{r} m", "gravity": f"{g} m/s**2", "rotation_rate": "0 rad/s",
                        "latitude": "0 deg"},
                 pendulum={"unbalance": f"{mh} kg*m", "moment_of_inertia": f"{jp} kg*m**2"})
    plant = build_plant(model)
    assert "lag_x" not in plant.states
    w, tilt = math.sqrt(g / r), m_torque / (mh * g)
    for axis, output, sign in (("x", "east", -1.0), ("y", "north", 1.0)):
        angle = plant.angles.index(f"c_{axis}")
        for t in (60.0, 200.0, 333.0, 900.0):
            x = constant_input_states(plant, f"pendulum_torque_{axis}", m_torque, t)
            want_c = -tilt * (1.0 - math.cos(w * t))
            got_c = plant.angle_c[angle] @ x
            got_pos = plant.c[plant.outputs.index(output)] @ x
            assert got_c == pytest.approx(want_c, rel=1e-9, abs=1e-12 * tilt), (axis, t)
            assert got_pos == pytest.approx(sign * want_c, rel=1e-9, abs=1e-12 * tilt), (axis, t)


# ----------------------------------------------------------------------------- plant.kinematics.wgs84_corrections

def _complex_step(func, h=1e-30):
    return func(1j * h).imag / h


@pytest.mark.parametrize("lat_deg", [-60.0, 20.0, 48.0])
@pytest.mark.parametrize("speed,course", [(0.0, 0.0), (150.0, 30.0), (250.0, 200.0)])
def test_wgs84_corrections_rows_are_the_derivatives_along_every_state_lat_column_included(lat_deg, speed, course):
    """The documented contract of the public function: ``e = ex x`` for any ``ex``, and the rows are the
    linearised compensation terms, so ``dxx[:, j]`` is the derivative along state j of
    X_x = -(R_N - R_M)/R_N (2 Omega + l') sin L L' with L = L0 + lat, L' = L0' - e_y,
    l' = l0' + (e_x + (Omega + l') sin L lat)/cos L, and of
    X_y = (R_N/R_M)(w_x^2 - Omega^2 cos^2 L) tan L - w_x^2 tan L with w_x = w_x0 + e_x, L = L0 + lat,
    the lat column included: an ``ex`` with a lat column (e depending on lat) adds the e-part there too.
    The complex step differentiates these functions in the test (not the library's formula). (The plant
    itself passes an ``ex`` whose x and y rows are zero in the lat column, e_x and e_y being the pendulum
    rates less kappa d, so in every plant the entry is the explicit lat term alone.) ``ex`` is a normal draw: the identity is linear in ``ex``, so any
    draw with non-zero entries checks it. Kills seed-32 kinematics.wgs84_corrections #91 (``=`` for ``+=``
    in ``dxx[0, lat_index]``: the e-part of the lat column of X_x dropped)."""
    model = make("type2-3axis", earth={"model": "wgs84", "latitude": f"{lat_deg} deg"},
                 motion={"speed": f"{speed} m/s", "course": f"{course} deg"},
                 sources=[dict(name="gx", acts_on="float_torque", axis="x", kind="deterministic", value="0.01 deg/h")])
    geo = geometry(model)
    lat0 = geo.latitude
    big = geo.inertial_lon_rate
    omega = model.earth.rotation_rate
    ratio = geo.r_east / geo.r_north
    k = (geo.r_east - geo.r_north) / geo.r_east
    n, m, lat_index = 7, 5, 5
    rng = np.random.default_rng(32)
    ex = rng.normal(size=(3, n))
    eu = rng.normal(size=(3, m))
    dxx, _ = wgs84_corrections(geo, ex, eu, lat_index)

    def x_x(x):
        e, lat = ex @ x, x[lat_index]
        lat_rate = geo.lat_rate - e[1]
        lon_rate = geo.lon_rate + (e[0] + big * math.sin(lat0) * lat) / math.cos(lat0)
        return -k * (2.0 * omega + lon_rate) * np.sin(lat0 + lat) * lat_rate

    def x_y(x):
        e, lat = ex @ x, x[lat_index]
        wx, big_l = geo.omega[0] + e[0], lat0 + lat
        return ratio * (wx * wx - omega**2 * np.cos(big_l) ** 2) * np.tan(big_l) - wx * wx * np.tan(big_l)

    for row, func in ((0, x_x), (1, x_y)):
        want = np.array([_complex_step(lambda z, j=j: func(z * np.eye(n)[j])) for j in range(n)])
        scale = np.abs(want).max()
        assert scale > 0.0 and want[lat_index] != 0.0
        np.testing.assert_allclose(dxx[row], want, rtol=0.0, atol=1e-12 * scale)


# ----------------------------------------------------------------------------- plant.singleaxis.channel_plant

def test_type1_g_drift_channel_names_its_platform_and_pendulum_states():
    """The type-1 g-sensitive channel is the platform loop T_p = (2 zeta beta p + beta^2)/(p^2 + 2 zeta
    beta p + beta^2) in series with the pendulum loop, and names its states as every type-1 channel does
    (``f"{prefix}{k}"``, prefix the channel's tag and the block, as for float_torque's ``flo_plat0``,
    ``flo_plat1``, which a caller's ``initial_sd`` names): ``gyr_plat0, gyr_plat1, gyr_pend0, gyr_pend1``.
    The states named ``gyr_plat*`` are the platform loop's: their block of ``a`` has the roots of
    p^2 + 2 zeta beta p + beta^2 (computed here from [platform]), the ``gyr_pend*`` block the Schuler pair
    +-j sqrt(g/r) (T = 0: J_P + K(1 - delta) = m h r (1 - delta) + J_P delta, D = that p^2 + m g h).
    Kills seed-32 singleaxis.channel_plant #101 (the platform block's prefix None: states ``None0, None1``)."""
    model = make("type1", tuning={"mistuning": 0.0, "lag": "0 s"},
                 sources=[dict(name="step", acts_on="velocity_step", kind="deterministic", value="300 m/s"),
                          dict(name="g", acts_on="gyro_g_drift", kind="random_constant", value="0.05 deg/h/g0")])
    plant = channel_plant(model, "gyro_g_drift")
    assert plant.states == ("gyr_plat0", "gyr_plat1", "gyr_pend0", "gyr_pend1")
    beta, zeta = model.platform.bandwidth, model.platform.damping
    e = model.earth
    blocks = {"gyr_plat": np.roots([1.0, 2.0 * zeta * beta, beta**2]),
              "gyr_pend": np.array([1j, -1j]) * math.sqrt(e.gravity / e.radius)}
    for prefix, want in blocks.items():
        idx = [i for i, name in enumerate(plant.states) if name.startswith(prefix)]
        got = np.linalg.eigvals(plant.a[np.ix_(idx, idx)])
        np.testing.assert_allclose(np.sort_complex(got), np.sort_complex(want), rtol=1e-9,
                                   atol=1e-12 * np.abs(want).max())


# ----------------------------------------------------------------------------- plant.singleaxis.tuning_polynomials

@pytest.mark.parametrize("mechanisation,coupling", [("type1", None), ("type2", "ii"), ("type2", "iii")])
@pytest.mark.parametrize("mistuning", [0.0, 0.01])
def test_without_a_lag_the_synthesised_inertia_is_a_constant_and_dn_has_degree_two(mechanisation, coupling,
                                                                                   mistuning):
    """With T = 0 the module docstring's A(p) = K (1 - delta)/(1 + pT) is the constant K (1 - delta):
    tuning_polynomials returns num = (K (1 - delta),), den = (1,) (coefficients highest power first, so the
    leading one is the p^0 one, degree 0), and loop_polynomials' characteristic polynomial D(p) D_A(p) =
    (J_P + K(1 - delta)) p^2 + m g h has degree 2 with that leading coefficient (as test_singleaxis reads
    ``dn[0]`` as the p^3 coefficient J_P T with a lag). K = m h r - J_P written here from [pendulum], [earth].
    The plants do not change (from_transfer_function trims leading zeros), the polynomials' degree does.
    Kills seed-32 singleaxis.tuning_polynomials #5 (den = (T, 1) = (0, 1) also for T = 0: a leading zero,
    dn = (0, J_P + K(1 - delta), 0, m g h))."""
    gyro = {"coupling": coupling} if coupling else {}
    model = make(mechanisation, tuning={"mistuning": mistuning, "lag": "0 s"}, gyro=gyro,
                 sources=[dict(name="step", acts_on="velocity_step", kind="deterministic", value="300 m/s")])
    mh, jp = model.pendulum.unbalance, model.pendulum.moment_of_inertia
    r, g = model.earth.radius, model.earth.gravity
    k_eff = (mh * r - jp) * (1.0 - mistuning)
    num, den = tuning_polynomials(model)
    np.testing.assert_allclose(num, [k_eff], rtol=1e-12, atol=0.0)
    assert den.tolist() == [1.0]
    poly = loop_polynomials(model)
    assert len(poly["dn"]) == 3 and len(poly["gyro_num"]) == 3
    np.testing.assert_allclose(poly["dn"], [jp + k_eff, 0.0, mh * g], rtol=1e-12, atol=0.0)
    np.testing.assert_allclose(poly["gyro_num"], [jp, 0.0, mh * g], rtol=1e-12, atol=0.0)
