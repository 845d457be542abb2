"""Tests of errbudget.plant.threeaxis: the linear three-axis model of report section 5."""

from __future__ import annotations

import cmath
import math
from dataclasses import replace

import numpy as np
import pytest

from errbudget.engine.budget import run_budget
from errbudget.stochastic.discretize import discretize
from errbudget.errors import ModelError
from errbudget.model.modelfile import resolve
from errbudget.model.parameters import SOURCE_KINDS, Earth, Model, Pendulum, Source, Tuning
from errbudget.plant.channels import SINGLE_AXIS_CHANNELS, THREE_AXIS_AXES
from errbudget.plant.threeaxis import Motion, build_plant, geometry, parse_motion, polar_axes

MECHS = ("type1-3axis", "type2-3axis")
DEG_H = math.radians(1.0) / 3600.0     # 1 deg/h in rad/s
HOURS = (1, 4, 12, 24)


def model(mech="type2-3axis", **kw) -> Model:
    earth = kw.pop("earth", Earth())
    motion = kw.pop("motion", None)
    extra = {"motion": motion} if motion is not None else {}
    return Model(name="t", mechanisation=mech, earth=earth, extra=extra, **kw)


def step_response(plant, channel: str, value: float, times) -> np.ndarray:
    """Outputs for a constant input from t = 0, zero initial state, by exact discretisation
    of the augmented system [x; u]' = [[A, B], [0, 0]] [x; u]."""
    n, m = plant.a.shape[0], plant.b.shape[1]
    aug = np.zeros((n + m, n + m))
    aug[:n, :n] = plant.a
    aug[:n, n:] = plant.b
    u = np.zeros(m)
    u[plant.channel(channel)] = value
    out = []
    for t in times:
        phi, _ = discretize(aug, np.zeros_like(aug), float(t))
        out.append(plant.c @ (phi[:n, n:] @ u) + plant.d @ u)     # y = C x + D u
    return np.array(out)


# ---------------------------------------------------------------- structure

@pytest.mark.parametrize("mech", MECHS)
def test_plant_labels(mech):
    p = build_plant(model(mech))
    assert p.outputs == ("north", "east", "azimuth")
    for ch in ("float_torque_x", "float_torque_y", "float_torque_z", "pendulum_torque_x", "pendulum_torque_y"):
        p.channel(ch)
    assert dict(zip(p.inputs, p.input_units))["pendulum_torque_x"] == "N*m"
    assert dict(zip(p.inputs, p.input_units))["float_torque_z"] == "rad/s"
    assert ("float_torque_inertial_x" in p.inputs) == (mech == "type1-3axis")
    p.check_stable()


def test_rejects_other_mechanisation():
    with pytest.raises(ModelError, match="type1-3axis"):
        build_plant(model("type1"))


def test_rejects_pole_and_algebraic_lag():
    with pytest.raises(ModelError) as err:
        build_plant(model(earth=Earth(latitude=math.pi / 2)))
    assert err.value.field == "earth.latitude"
    with pytest.raises(ModelError) as err:
        build_plant(model(pendulum=Pendulum(moment_of_inertia=0.0), tuning=Tuning(lag=0.01)))
    assert err.value.field == "pendulum.moment_of_inertia"


def test_polar_frame_is_right_handed_and_polar():
    lat = math.radians(40.0)
    pi = polar_axes(lat)
    assert np.allclose(pi.T @ pi, np.eye(3), atol=1e-15)
    assert np.isclose(np.linalg.det(pi), 1.0)
    # z_Π is the Earth's rotation axis: omega_G at rest = Omega z_Π (eq. 5.12)
    geo = geometry(model(earth=Earth(latitude=lat)))
    assert np.allclose(geo.omega, Earth().rotation_rate * pi[:, 2], rtol=0, atol=1e-20)


# ---------------------------------------------------------------- motion section

def test_parse_motion_values_and_defaults():
    assert parse_motion({}) == Motion()
    mo = parse_motion({"speed": "360 km/h", "course": "90 deg", "height": "1 km"})
    assert mo.speed == pytest.approx(100.0)
    assert mo.course == pytest.approx(math.pi / 2)
    assert mo.height == pytest.approx(1000.0)


@pytest.mark.parametrize("table, field, text", [
    ({"speed": "1 deg"}, "motion.speed", "m/s"),
    ({"speed": 3.0}, "motion.speed", "unit"),
    ({"course": "1 m"}, "motion.course", "rad"),
    ({"speed": "-1 m/s"}, "motion.speed", ">= 0"),
    ({"velocity": "1 m/s"}, "motion.velocity", "speed, course, height"),
])
def test_parse_motion_errors(table, field, text):
    with pytest.raises(ModelError) as err:
        parse_motion(table)
    assert err.value.field == field
    assert text in str(err.value)


# ---------------------------------------------------------------- eigenvalues

@pytest.mark.parametrize("mech", MECHS)
@pytest.mark.parametrize("lat_deg", [59.35, 30.0, -45.0])
def test_stationary_eigenvalues(mech, lat_deg):
    """Modes at rest: the longitude integrator (0), the 24-hour mode ±iΩ and the
    Foucault-split Schuler pair ±i(ω_s ± Ω sin L), ω_s = sqrt(g/r).

    The classical characteristic polynomial (s² + Ω²)((s² + ω_s²)² + 4 s² Ω² sin² L)
    is first order in Ω/ω_s; the model keeps the centripetal terms (order
    Ω²/ω_s² = 3.5e-3: the product of the pair is ω_s² - Ω²(sin² L + cos² L / 2)
    instead of ω_s², as the nonlinear simulation confirms), so the Schuler
    frequencies agree to (Ω/ω_s)² relative and the Foucault split Ω sin L to 2e-3
    relative (observed 1e-5 at 59 deg, 1.4e-3 at 15 deg). Type 1 has a second ±iΩ
    pair: the inertially fixed gyros turning relative to the polar frame.
    """
    earth = Earth(latitude=math.radians(lat_deg))
    ev = build_plant(model(mech, earth=earth)).poles()
    if mech == "type1-3axis":
        # the three space-reference loops p^2 + 2 zeta beta p + beta^2 (gimbal-torque channels)
        plat = Model(name="p", mechanisation=mech).platform
        fast = ev[np.abs(ev) > 1.0]
        beta, zeta = plat.bandwidth, plat.damping
        np.testing.assert_allclose(np.sort_complex(fast), np.sort_complex(np.repeat(
            [beta * complex(-zeta, -math.sqrt(1 - zeta**2)), beta * complex(-zeta, math.sqrt(1 - zeta**2))], 3)),
            rtol=1e-9)
        ev = ev[np.abs(ev) <= 1.0]
    om, ws, oz = earth.rotation_rate, earth.schuler_rate, earth.rotation_rate * abs(math.sin(earth.latitude))
    assert np.max(np.abs(ev.real)) < 1e-12
    freqs = np.sort(ev.imag[ev.imag > 1e-7])
    n_earth = 2 if mech == "type1-3axis" else 1
    assert len(freqs) == n_earth + 2
    assert np.sum(np.abs(ev) < 1e-12) == 1                                     # longitude integrator
    np.testing.assert_allclose(freqs[:n_earth], om, rtol=1e-9)                 # 24-hour mode
    np.testing.assert_allclose(freqs[n_earth:], [ws - oz, ws + oz], rtol=(om / ws) ** 2)  # Schuler ± Foucault
    assert (freqs[-1] - freqs[-2]) / 2 == pytest.approx(oz, rel=2e-3, abs=0)
    product = freqs[-1] * freqs[-2]
    assert product == pytest.approx(ws**2 - om**2 * (math.sin(earth.latitude) ** 2
                                                     + 0.5 * math.cos(earth.latitude) ** 2), rel=2e-5)


def test_moving_east_eigenvalues_use_inertial_longitude_rate():
    """Moving east at v along a parallel the Earth rate becomes Ω + l' = Ω + v/(r cos L)
    in the 24-hour mode and in the Foucault split (sin L (Ω + l'))."""
    earth = Earth()
    v = 250.0
    p = build_plant(model(earth=earth, motion=Motion(speed=v, course=math.pi / 2)))
    big = earth.rotation_rate + v / (earth.radius * math.cos(earth.latitude))
    freqs = np.sort(p.poles().imag)
    freqs = freqs[freqs > 1e-7]
    assert freqs[0] == pytest.approx(big, rel=1e-9, abs=0)
    assert (freqs[2] - freqs[1]) / 2 == pytest.approx(big * math.sin(earth.latitude), rel=2e-3, abs=0)


def test_elliptic_earth_schuler_frequencies():
    """At the equator (no Foucault coupling) an ellipsoid of flattening e gives two
    Schuler frequencies (report 5.4: the channel radii differ):

        north (tilt c_y, latitude):   ω_N² = g'/R_M + Ω²     (the Ω² δL transport term)
        east  (tilt c_x, longitude):  ω_E² = g'/R_N,          g' = g - R_N Ω² (eq. 5.11, a_z)

    with R_M = a(1 - e²), R_N = a at the equator (e² = 2f - f²); to 1e-9 relative."""
    f = 1 / 298.257
    a = 6.378137e6
    earth = Earth(radius=a, latitude=0.0, ellipticity=f)
    ev = np.sort(build_plant(model(earth=earth)).poles().imag)
    schuler = ev[ev > 1e-4]
    e2 = 2 * f - f * f
    om = earth.rotation_rate
    g_eff = earth.gravity - a * om**2
    expected = [math.sqrt(g_eff / a), math.sqrt(g_eff / (a * (1 - e2)) + om**2)]
    np.testing.assert_allclose(schuler, expected, rtol=1e-9)
    sphere = np.sort(build_plant(model(earth=replace(earth, ellipticity=0.0))).poles().imag)
    sphere = sphere[sphere > 1e-4]
    np.testing.assert_allclose(sphere, [math.sqrt(g_eff / a), math.sqrt(g_eff / a + om**2)], rtol=1e-9)


# ---------------------------------------------------------------- constant drift vs the classical solution

def classical_drift_error(t: float, eps_g: np.ndarray, earth: Earth) -> tuple[float, float]:
    """North and east errors (rad) of a stationary local-level system from a constant
    gyro drift eps_g (rad/s, G frame: x north, y east, z down), zero initial errors.

    The classical psi-angle solution (Britting 1971, ch. 11; Titterton & Weston
    2004, sec. 12.3), Foucault coupling included:

    * attitude, exact:  psi' = -Omega x psi + eps  =>
        psi(t) = eps_par t + sin(Ωt)/Ω eps_perp - (1 - cos Ωt)/Ω (k x eps),   k = Omega/Ω
    * position, z = dL + i (dl cos L), with Ω_z = Ω sin L:
        z'' - 2 i Ω_z z' + ω_s² z = ω_s² (psi_E - i psi_N)
      z = e^{iΩ_z t} w  removes the Coriolis term exactly (Foucault pendulum):
        w'' + ω_f² w = ω_s² e^{-iΩ_z t} (psi_E - i psi_N),   ω_f² = ω_s² + Ω_z²
        w(t) = ω_s²/ω_f ∫_0^t sin(ω_f (t-τ)) e^{-iΩ_z τ} F(τ) dτ,
      F(τ) = f0 + f1 τ + f₊ e^{iΩτ} + f₋ e^{-iΩτ}; each term integrates in closed form.
    """
    lat, om, ws = earth.latitude, earth.rotation_rate, earth.schuler_rate
    oz = om * math.sin(lat)
    wf = math.sqrt(ws**2 + oz**2)
    k = np.array([math.cos(lat), 0.0, -math.sin(lat)])
    par = k * (k @ eps_g)
    perp = eps_g - par
    kx = np.cross(k, eps_g)
    # psi = par t + perp sin/Ω - kx/Ω + kx cos/Ω ; F = psi_E - i psi_N
    cplx = lambda v: v[1] - 1j * v[0]  # noqa: E731
    f0 = cplx(-kx / om)
    f1 = cplx(par)
    fcos, fsin = cplx(kx / om), cplx(perp / om)
    fp = fcos / 2 + fsin / (2j)                    # coefficient of e^{+iΩτ}
    fm = fcos / 2 - fsin / (2j)                    # coefficient of e^{-iΩτ}

    def jint(mu: float, power: int) -> complex:    # ∫_0^t τ^power e^{iμτ} dτ, μ ≠ 0
        e = cmath.exp(1j * mu * t)
        if power == 0:
            return (e - 1) / (1j * mu)
        return t * e / (1j * mu) + (e - 1) / mu**2

    def conv(nu: float, power: int) -> complex:    # ∫_0^t τ^power e^{iντ} sin(ω_f (t-τ)) dτ
        return (cmath.exp(1j * wf * t) * jint(nu - wf, power) - cmath.exp(-1j * wf * t) * jint(nu + wf, power)) / 2j

    w = ws**2 / wf * (f0 * conv(-oz, 0) + f1 * conv(-oz, 1) + fp * conv(om - oz, 0) + fm * conv(-om - oz, 0))
    z = cmath.exp(1j * oz * t) * w
    # azimuth: c = -(psi + dtheta) (docs/three-axis.md), dtheta_z = -dl sin L = -east tan L
    psi_z = par[2] * t + math.sin(om * t) / om * perp[2] - (1 - math.cos(om * t)) / om * kx[2]
    return z.real, z.imag, -psi_z + math.tan(lat) * z.imag


@pytest.mark.parametrize("lat_deg", [59.35, 0.0, 30.0])
@pytest.mark.parametrize("axis", ["x", "y", "z"])
def test_constant_drift_position_error_vs_classical(lat_deg, axis):
    """Type 2 at rest, constant drift 0.01 deg/h of one gyro: north and east errors at
    1, 4, 12, 24 h (and the azimuth) against the classical solution above. The classical equations
    omit the centripetal terms (relative size Ω²/ω_s² = 3.5e-3) and the Ω²-order
    latitude feedback, so the tolerance is 1 % of the 24-hour peak of that output
    (observed: position <= 0.7 %, azimuth <= 0.8 % of the peak; 0.35 % at the
    equator, where there is no Foucault coupling)."""
    earth = Earth(latitude=math.radians(lat_deg))
    eps = 0.01 * DEG_H
    plant = build_plant(model(earth=earth))
    grid = np.linspace(0, 24 * 3600, 97)
    vec = np.zeros(3)
    vec["xyz".index(axis)] = eps
    ref_grid = np.array([classical_drift_error(t, vec, earth) for t in grid])
    peak = np.max(np.abs(ref_grid), axis=0)
    peak = np.where(peak > 0, peak, np.max(peak))
    got = step_response(plant, f"float_torque_{axis}", eps, [h * 3600.0 for h in HOURS])
    for i, h in enumerate(HOURS):
        ref = np.array(classical_drift_error(h * 3600.0, vec, earth))
        np.testing.assert_allclose(got[i, :2], ref[:2], rtol=0, atol=1e-2 * float(np.max(peak[:2])),
                                   err_msg=f"{axis} gyro, {h} h, position")
        np.testing.assert_allclose(got[i, 2], ref[2], rtol=0, atol=1e-2 * float(peak[2]),
                                   err_msg=f"{axis} gyro, {h} h, azimuth")


@pytest.mark.parametrize("mech", MECHS)
def test_secular_longitude_error_from_the_polar_drift_component(mech):
    """External, textbook value: the one unbounded error of a stationary system is the
    longitude error from the drift component along the Earth's axis, eps_par = eps . k
    (k = (cos L, 0, -sin L) in G): it turns the computed frame about the polar axis, and a
    turn about that axis is a change of longitude, so lon = -eps_par t, east = -eps_par t cos L,
    while the north error stays
    bounded (Britting 1971, ch. 11; Titterton & Weston 2004, sec. 12.3: north and vertical
    gyro biases give a longitude error growing linearly with time). At one sidereal day
    the 24-hour terms vanish; tolerance 2 |eps|/omega_s (the Schuler remainder) + 1 %.
    Type 1: its polar gyro (z) is eps_par itself, its equatorial (Π) channels give none."""
    earth = Earth()
    lat, ws = earth.latitude, earth.schuler_rate
    day = 2 * math.pi / earth.rotation_rate
    eps = 0.01 * DEG_H
    k = np.array([math.cos(lat), 0.0, -math.sin(lat)])
    plant = build_plant(model(mech))
    for j, axis in enumerate("xyz"):
        par = k[j] * eps if mech == "type2-3axis" else (eps if axis == "z" else 0.0)
        east = step_response(plant, f"float_torque_{axis}", eps, [day])[0, 1]
        expected = -par * day * math.cos(lat)
        assert east == pytest.approx(expected, abs=2 * eps / ws + 1e-2 * abs(expected)), axis


def test_drift_error_numbers_at_stockholm():
    """The numbers the report's reader would quote: 0.01 deg/h on each gyro, L = 59.35 deg,
    at 1/4/12/24 h (rad; x R = 6.4e6 m gives metres). Regression values of the model,
    each also within 1 % of the classical solution (test above)."""
    plant = build_plant(model())
    eps = 0.01 * DEG_H
    expected = {  # (north, east) in microradians, from this model
        "x": [(6.31, -43.31), (65.03, -129.96), (236.12, -110.93), (0.63, -225.55)],
        "y": [(43.20, 6.31), (123.42, 65.04), (-1.62, 236.12), (1.67, 0.63)],
        "z": [(2.09, 0.18), (34.96, 11.09), (139.79, 189.88), (-0.08, 377.71)],
    }
    for axis, rows in expected.items():
        got = step_response(plant, f"float_torque_{axis}", eps, [h * 3600.0 for h in HOURS])
        np.testing.assert_allclose(got[:, :2] * 1e6 * (1e-8 / eps), np.array(rows), rtol=0, atol=0.02)


def test_pendulum_torque_tilt_mean_is_eq_4_25():
    """A constant torque M about x tilts the pendulum by M/(m g h) on average (eq. 4.25
    analogue): the east error then oscillates (Schuler) about -M/(m g h) · (phase mean);
    check the state c_x averaged over a whole number of Schuler periods."""
    m = model()
    plant = build_plant(m)
    torque = 1e-6
    n = plant.a.shape[0]
    ws = m.earth.schuler_rate
    period = 2 * math.pi / ws
    aug = np.zeros((n + 1, n + 1))
    aug[:n, :n] = plant.a
    aug[:n, n] = plant.b[:, plant.channel("pendulum_torque_x")]
    phi, _ = discretize(aug, np.zeros_like(aug), period / 400)
    z = np.zeros(n + 1)
    z[n] = torque
    cx = []
    for _ in range(400):
        cx.append(z[plant.states.index("c_x")])
        z = phi @ z
    expected = -torque / (m.pendulum.unbalance * m.earth.gravity)
    assert np.mean(cx) == pytest.approx(expected, rel=2e-2, abs=0)


# ---------------------------------------------------------------- tuning

def test_small_lag_converges_to_the_tuned_model():
    """A(p) = K/(1 + pT): as T -> 0 the responses tend to those of T = 0 (the fast
    pole 1/(gamma T) is handled by the exact discretisation); the difference is
    first order in T."""
    times = [3600.0, 4 * 3600.0]
    base = step_response(build_plant(model()), "float_torque_y", 1e-8, times)
    diffs = []
    for lag in (0.1, 0.05):
        got = step_response(build_plant(model(tuning=Tuning(lag=lag))), "float_torque_y", 1e-8, times)
        diffs.append(np.max(np.abs(got - base)))
    assert diffs[0] < 5e-3 * np.max(np.abs(base))
    assert diffs[1] == pytest.approx(diffs[0] / 2, rel=0.2, abs=0)


def test_mistuning_shifts_the_schuler_frequency():
    """A = K (1 - delta): the Schuler pair moves to about ω_s sqrt(1/(1 - delta))."""
    ws = Earth().schuler_rate
    base = np.sort(build_plant(model()).poles().imag)
    tuned = np.sort(build_plant(model(tuning=Tuning(mistuning=1e-2))).poles().imag)
    ratio = tuned[tuned > 1e-4] / base[base > 1e-4]
    np.testing.assert_allclose(ratio, 1 / math.sqrt(1 - 1e-2), rtol=2e-4)
    assert ws > 0


def test_type1_equals_type2_with_the_drift_resolved():
    """Both mechanisations have the same error dynamics; they differ in where the
    gyros sit. A type-1 polar-frame drift d_Π equals a type-2 drift Π d_Π."""
    times = [3600.0, 12 * 3600.0]
    p1 = build_plant(model("type1-3axis"))
    p2 = build_plant(model("type2-3axis"))
    pi = polar_axes(Earth().latitude)
    eps = 1e-8
    for k, axis in enumerate("xyz"):
        got1 = step_response(p1, f"float_torque_{axis}", eps, times)
        got2 = sum(step_response(p2, f"float_torque_{g}", eps * pi[j, k], times) for j, g in enumerate("xyz"))
        np.testing.assert_allclose(got1, got2, rtol=1e-9, atol=1e-18)


def test_superposition_and_scaling_seeded():
    """The plant is linear: the response to a seeded random combination of inputs is
    the combination of the responses (identity oracle)."""
    rng = np.random.default_rng(np.random.SeedSequence(20260613))
    plant = build_plant(model("type1-3axis", motion=Motion(speed=100.0, course=0.3)))
    times = [7200.0]
    weights = rng.normal(size=len(plant.inputs)) * np.array(
        [{"rad/s": 1e-8, "N*m": 1e-6, "rad": 1e-5}[u] for u in plant.input_units])
    n, m = plant.a.shape[0], plant.b.shape[1]
    aug = np.zeros((n + m, n + m))
    aug[:n, :n] = plant.a
    aug[:n, n:] = plant.b
    phi, _ = discretize(aug, np.zeros_like(aug), times[0])
    together = plant.c @ phi[:n, n:] @ weights + plant.d @ weights
    apart = sum(step_response(plant, ch, w, times)[0] for ch, w in zip(plant.inputs, weights))
    np.testing.assert_allclose(together, apart, rtol=1e-9, atol=1e-20)


# ---------------------------------------------------------------- sources the plant can represent

def _src(acts_on, axis, kind, tau=None):
    from errbudget.model.parameters import Source

    return Source(name="s", acts_on=acts_on, kind=kind, value=1e-8, axis=axis, correlation_time=tau)


@pytest.mark.parametrize("acts_on, axis, kind, tau, field", [
    ("float_torque", "x", "random_constant", None, "sources.s.kind"),
    ("float_torque", "y", "deterministic", None, "sources.s.kind"),
    ("float_torque", "x", "random_walk", None, "sources.s.kind"),
    ("float_torque", "x", "gauss_markov", 3600.0, "sources.s.correlation_time"),
    ("float_torque_inertial", "x", "white", None, "sources.s.kind"),
])
def test_type1_refuses_what_the_time_invariant_plant_cannot_represent(acts_on, axis, kind, tau, field):
    with pytest.raises(ModelError) as err:
        build_plant(model("type1-3axis", sources=(_src(acts_on, axis, kind, tau),)))
    assert err.value.field == field


@pytest.mark.parametrize("acts_on, axis, kind, tau", [
    ("float_torque", "x", "white", None),
    ("float_torque", "y", "gauss_markov", 600.0),
    ("float_torque", "z", "random_constant", None),
    ("float_torque_inertial", "y", "random_constant", None),
])
def test_type1_accepts_exact_sources(acts_on, axis, kind, tau):
    m = model("type1-3axis", sources=(_src(acts_on, axis, kind, tau),))
    plant = build_plant(m)
    assert m.sources[0].channel in plant.inputs
    # and the source runs: a drift moves the position error within an hour (finite, nonzero)
    rms = run_budget(m, [3600.0]).total_rms
    assert np.all(np.isfinite(rms)) and rms.max() > 0


def test_type2_has_no_inertial_channel():
    with pytest.raises(ModelError) as err:
        build_plant(model("type2-3axis", sources=(_src("float_torque_inertial", "x", "random_constant"),)))
    assert err.value.field == "sources.s.acts_on"


def test_inertial_constant_resonates_where_an_earth_fixed_one_does_not():
    """Why the type-1 channels differ: an inertially fixed constant equatorial drift seen
    from the Earth turns at Ω and drives the 24-hour mode at resonance (the error grows
    like t), an Earth-fixed constant gives a bounded 24-hour error (back near zero at 24 h)."""
    p = build_plant(model("type1-3axis"))
    eps = 0.01 * DEG_H
    t = [12 * 3600.0, 24 * 3600.0, 48 * 3600.0]
    inertial = np.linalg.norm(step_response(p, "float_torque_inertial_y", eps, t)[:, :2], axis=1)
    earth = np.linalg.norm(step_response(p, "float_torque_y", eps, t)[:, :2], axis=1)
    assert inertial[2] > 1.8 * inertial[1] > 1.8 * inertial[0]
    assert earth[1] < 0.05 * earth[0]


# ---------------------------------------------------------------- shipped models

@pytest.mark.parametrize("name", ["type1-3axis", "type2-3axis"])
def test_shipped_three_axis_models_load_and_build(name):
    import pathlib

    from errbudget.plant import mechanisation
    from errbudget.model import modelfile

    root = pathlib.Path(__file__).resolve().parents[1]
    assert (root / "models" / f"{name}.toml").read_text() == (root / "errbudget" / "models" / f"{name}.toml").read_text()
    m = modelfile.load(root / "models" / f"{name}.toml")
    assert m.mechanisation == name
    assert isinstance(m.extra["motion"], Motion)
    plant = mechanisation.build_plant(m)
    assert plant.outputs == ("north", "east", "azimuth")
    for src in m.sources:
        plant.channel(src.channel)


# ---------------------------------------------------------------- initial misalignment

def test_initial_tilt_about_north_at_the_equator_closed_form():
    """At the equator at rest, Ω lies along x, so psi_x = -c0 stays constant and the east
    channel is a pure Schuler oscillation:  east'' + ω_E² east = ω_E² c0  (ω_E² = g'/r,
    g' = g - r Ω²), east(t) = c0 (1 - cos ω_E t); north and azimuth stay 0."""
    earth = Earth(latitude=0.0)
    c0 = 1e-5
    w_e = math.sqrt((earth.gravity - earth.radius * earth.rotation_rate**2) / earth.radius)
    times = [0.0, 600.0, 2500.0, 3 * 3600.0, 24 * 3600.0]
    got = step_response(build_plant(model(earth=earth)), "initial_tilt_x", c0, times)
    np.testing.assert_allclose(got[:, 1], [c0 * (1 - math.cos(w_e * t)) for t in times], rtol=0, atol=1e-9 * c0)
    np.testing.assert_allclose(got[:, [0, 2]], 0.0, rtol=0, atol=1e-15)


@pytest.mark.parametrize("mech", MECHS)
def test_initial_tilt_channel_is_the_free_response(mech):
    """The step realisation (B = A x0, D = C x0) equals e^{At} x0 exactly (identity)."""
    plant = build_plant(model(mech, tuning=Tuning(lag=0.05)))
    earth = Earth()
    omega = earth.rotation_rate * np.array([math.cos(earth.latitude), 0.0, -math.sin(earth.latitude)])
    times = [0.0, 1800.0, 7 * 3600.0]
    for k, axis in enumerate("xyz"):
        x0 = np.zeros(plant.a.shape[0])
        x0[k] = 1e-4
        rate = np.cross(x0[:3], omega)
        for name, value in (("s_x", rate[0]), ("s_y", rate[1]), ("lag_x", rate[0]), ("lag_y", rate[1])):
            x0[plant.states.index(name)] = value
        free = np.array([plant.c @ discretize(plant.a, np.zeros_like(plant.a), t)[0] @ x0 for t in times])
        np.testing.assert_allclose(step_response(plant, f"initial_tilt_{axis}", 1e-4, times), free,
                                   rtol=1e-9, atol=1e-18)


# ---------------------------------------------------------------- properties

from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from hypothesis_profiles import examples  # noqa: E402


@settings(max_examples=examples(40))
@given(lat=st.floats(-85.0, 85.0), speed=st.floats(0.0, 300.0), west=st.booleans(),
       delta=st.floats(-0.05, 0.05), mech=st.sampled_from(MECHS))
def test_tuned_loop_is_undamped_and_keeps_its_modes(lat, speed, west, delta, mech):
    """Without the lag the loop has no damping (report §3.4 item 3: 'errors obtained will
    never fade out'): every pole on the imaginary axis, for any latitude, mistuning and
    speed along a parallel, and exactly one zero pole (the longitude integrator)."""
    motion = Motion(speed=speed, course=-math.pi / 2 if west else math.pi / 2)
    ev = build_plant(model(mech, earth=Earth(latitude=math.radians(lat)), motion=motion,
                           tuning=Tuning(mistuning=delta))).poles()
    ev = ev[np.abs(ev) < 1.0]                                  # without type 1's platform loops
    assert np.max(np.abs(ev.real)) <= 1e-9 * np.max(np.abs(ev))
    assert np.sum(np.abs(ev) < 1e-12) == 1


@settings(max_examples=examples(30))
@given(lat=st.floats(-80.0, 80.0), lag=st.floats(0.01, 5.0), speed=st.floats(0.0, 300.0))
def test_lag_damps_the_schuler_pair(lat, lag, speed):
    """A(p) = K/(1 + pT) (report 4.21 Example 2: 'damping is introduced in the system in
    this way'): the Schuler pair decays at about ω_s² T / 2, and no pole is unstable.

    The plant has the fast pole 1/(γT) ~ 1e8 rad/s beside the 1e-5 rad/s modes, where
    numpy.linalg.eigvals loses ~1e-3 of the slow eigenvalues (ε‖A‖/|λ|); the slow poles
    are taken instead as log(eig Φ)/Δt of the exact transition over Δt = 60 s, in which
    the fast modes have decayed to 0."""
    earth = Earth(latitude=math.radians(lat))
    plant = build_plant(model(earth=earth, motion=Motion(speed=speed, course=math.pi / 2),
                              tuning=Tuning(lag=lag)))
    step = 60.0
    mu = np.linalg.eigvals(discretize(plant.a, np.zeros_like(plant.a), step)[0])
    ev = np.log(mu[np.abs(mu) > 1e-6].astype(complex)) / step
    assert len(ev) == 7
    assert np.max(ev.real) <= 1e-12
    schuler = ev[np.argsort(np.abs(ev.imag))[-4:]]         # the 24-hour pair is below 4e-4 rad/s here
    assert len(schuler) == 4
    np.testing.assert_allclose(-schuler.real.mean(), earth.schuler_rate**2 * lag / 2, rtol=0.25)


def test_motion_section_through_the_model_file():
    """[motion] is read by parse_motion via modelfile.SECTION_PARSERS; its errors name the key."""
    from errbudget.model import modelfile
    from errbudget.errors import InputError

    text = ('name = "m"\nmechanisation = "type2-3axis"\n[motion]\nspeed = "100 m/s"\ncourse = "90 deg"\n'
            '[[sources]]\nname = "b"\nacts_on = "float_torque"\naxis = "x"\nkind = "random_constant"\n'
            'value = "0.01 deg/h"\n')
    m = modelfile.loads(text)
    assert m.extra["motion"] == Motion(speed=100.0, course=math.pi / 2)
    with pytest.raises(InputError) as err:
        modelfile.loads(text.replace('"100 m/s"', '"100 deg"'))
    assert "motion.speed" in str(err.value)


def test_docstring_examples_run():
    import doctest

    import errbudget.plant.threeaxis
    import threeaxis_sim

    for module in (errbudget.plant.threeaxis, threeaxis_sim):
        result = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
        assert result.failed == 0 and result.attempted > 0, module.__name__


def test_docstrings_document_exactly_the_parameters():
    """Every public function's numpydoc Parameters section lists its real parameters
    (python-control's check: a documented parameter that does not exist fails)."""
    import inspect
    import re

    import errbudget.plant.threeaxis
    import threeaxis_sim

    for module in (errbudget.plant.threeaxis, threeaxis_sim):
        for name, func in inspect.getmembers(module, inspect.isfunction):
            if name.startswith("_") or func.__module__ != module.__name__:
                continue
            doc = inspect.getdoc(func) or ""
            if "Parameters\n----------" not in doc:
                assert not inspect.signature(func).parameters, f"{module.__name__}.{name}: no Parameters section"
                continue
            section = doc.split("Parameters\n----------", 1)[1].split("\n\n")[0]
            section = re.split(r"\n[A-Z][a-z]+\n-+", section)[0]
            documented = set()
            for line in section.splitlines():
                m = re.match(r"^([A-Za-z_][\w, ]*?) :", line)
                if m:
                    documented |= {p.strip() for p in m.group(1).split(",")}
            real = set(inspect.signature(func).parameters)
            assert documented == real, f"{module.__name__}.{name}: documents {documented}, has {real}"


# ---------------------------------------------------------------- type-1 gimbal torques

@pytest.mark.parametrize("axis", ["x", "y", "z"])
def test_constant_gimbal_torque_is_a_platform_step(axis):
    """A constant torque M on a platform gimbal turns the space reference by M/(bJ β²)
    (the static gain of eq. 3.24) within ~1/β = 0.01 s; the pendulum follows the
    reference at once (its apparent inertia is synthesised from the measured angles),
    so after the transient the state is c = -(M/(bJ β²)) e_Π, e = 0, no position error.
    The gimbal channel must equal the free response from that state, to 1e-4 of the
    offset: the transient delays the step by ~2ζ/β = 0.014 s, which times the Schuler
    rate is 2e-5 (observed)."""
    m = model("type1-3axis")
    plant = build_plant(m)
    torque = 1e-6
    plat = m.platform
    offset = torque / (plat.gimbal_inertia * plat.bandwidth**2)
    x0 = np.zeros(plant.a.shape[0])
    x0[:3] = -offset * polar_axes(m.earth.latitude)[:, "xyz".index(axis)]
    times = [1800.0, 6 * 3600.0, 24 * 3600.0]
    free = np.array([plant.c @ discretize(plant.a, np.zeros_like(plant.a), t)[0] @ x0 for t in times])
    got = step_response(plant, f"gimbal_torque_{axis}", torque, times)
    np.testing.assert_allclose(got, free, rtol=0, atol=1e-4 * offset)
    assert np.max(np.abs(got)) > 0.3 * offset


def test_gimbal_torque_only_for_type1():
    with pytest.raises(ModelError) as err:
        build_plant(model("type2-3axis", sources=(_src("gimbal_torque", "x", "random_constant"),)))
    assert err.value.field == "sources.s.acts_on"


def test_model_at_follows_the_track():
    """model_at: L(t) = L0 + v cos(course) t / r on a sphere; on an ellipsoid the RK4
    track agrees with the sphere of radius R_M to first order; the pole is refused."""
    from errbudget.plant.threeaxis import model_at

    m = model(motion=Motion(speed=100.0, course=math.radians(60.0)))
    t = 7200.0
    assert model_at(m, t).earth.latitude == pytest.approx(
        m.earth.latitude + 100.0 * 0.5 * t / m.earth.radius, rel=1e-12)
    assert model_at(model(motion=Motion(speed=100.0, course=math.pi / 2)), t).earth.latitude == m.earth.latitude
    ell = model(earth=Earth(radius=6.378e6, ellipticity=1 / 298.3), motion=Motion(speed=100.0))
    r_m = geometry(ell).r_north
    assert model_at(ell, 600.0).earth.latitude == pytest.approx(ell.earth.latitude + 100.0 * 600.0 / r_m, rel=1e-6, abs=0)
    with pytest.raises(ModelError) as err:
        model_at(model(motion=Motion(speed=1000.0)), 86400.0)
    assert err.value.field == "motion"


@settings(max_examples=examples(150))
@given(name=st.sampled_from(["type1-paper", "type2-paper", "type1-3axis", "type2-3axis"]),
       acts_on=st.sampled_from(sorted({*SINGLE_AXIS_CHANNELS["type1"], *THREE_AXIS_AXES, "float_torque_inertial"})),
       axis=st.sampled_from([None, "x", "y", "z", "xy", "w"]),
       kind=st.sampled_from([*SOURCE_KINDS, "brown"]), force_axis=st.sampled_from([None, "x", "z"]))
def test_check_source_refuses_exactly_what_augment_cannot_build(name, acts_on, axis, kind, force_axis):
    """A model's check (and each sweep point's) asks check_source, not augment: whatever it lets through,
    augment builds; whatever it refuses, augment refuses with the same message."""
    from errbudget.plant.mechanisation import build_plant
    from errbudget.stochastic.sources import augment, check_source

    model = resolve(name)
    plant = build_plant(model)
    source = Source("s", acts_on, kind, 1e-6, correlation_time=600.0 if kind == "gauss_markov" else None,
                    axis=axis, force_axis=force_axis)
    try:
        check_source(plant, source)
    except ModelError as refused:
        with pytest.raises(ModelError) as also:
            augment(plant, source)
        assert also.value.message == refused.message
    else:
        system = augment(plant, source)
        assert system.f.shape[0] == system.h.shape[1] and np.all(np.isfinite(system.f))


def test_motion_given_as_a_table_in_extra_is_parsed():
    # pinned by mutation testing (docs/testing.md): a Model built in code may carry [motion] as its table
    from errbudget.model.parameters import Model
    from errbudget.plant.kinematics import motion_of

    m = Model(name="m", mechanisation="type2-3axis", extra={"motion": {"speed": "10 m/s", "course": "90 deg"}})
    got = motion_of(m)
    assert (got.speed, got.course, got.height) == pytest.approx((10.0, math.pi / 2, 0.0), rel=1e-15)


def test_motion_of_a_voyage_is_its_first_leg_height_included():
    from errbudget.model.modelfile import loads
    from errbudget.plant.kinematics import motion_of

    text = ('name = "v"\nmechanisation = "type2-3axis"\n[[legs]]\nduration = "1 h"\nspeed = "8 m/s"\n'
            'course = "30 deg"\nheight = "1200 m"\n[[legs]]\nspeed = "5 m/s"\ncourse = "0 deg"\n'
            '[[sources]]\nname = "gz"\nacts_on = "float_torque"\naxis = "z"\nkind = "random_constant"\n'
            'value = "0.01 deg/h"\n')
    got = motion_of(loads(text))
    assert (got.speed, got.course, got.height) == pytest.approx((8.0, math.radians(30.0), 1200.0), rel=1e-15)
