"""The linear three-axis model against the nonlinear simulation (threeaxis_sim)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from errbudget.stochastic.discretize import discretize
from errbudget.errors import ModelError
from errbudget.model.parameters import Earth, Model, Tuning
from errbudget.plant.threeaxis import Motion, build_plant, model_at
from threeaxis_sim import _Trajectory, simulate

DEG_H = math.radians(1.0) / 3600.0
#: a small drift (1e-4 deg/h): errors ~1e-5 rad, so second-order terms are ~1e-5 relative
EPS = 1e-4 * DEG_H
TORQUE = 1e-6           # N m (0.1 dyn cm... 10 dyn cm): tilt M/(m g h) = 5e-7 rad


def model(mech, motion=Motion(), **kw):
    return Model(name="t", mechanisation=mech, extra={"motion": motion}, **kw)


def drift_channels(mech):
    """Linear-model channels of the simulated gyros (type 1: inertially fixed platform gyros)."""
    if mech == "type1-3axis":
        return ("float_torque_inertial_x", "float_torque_inertial_y", "float_torque_z")
    return ("float_torque_x", "float_torque_y", "float_torque_z")


def linear(plant, inputs: dict, times, x0=None) -> np.ndarray:
    """Outputs of the LTI plant for constant inputs from t = 0 (exact, augmented [x; u])."""
    n, m = plant.a.shape[0], plant.b.shape[1]
    aug = np.zeros((n + m, n + m))
    aug[:n, :n] = plant.a
    aug[:n, n:] = plant.b
    z = np.zeros(n + m)
    if x0 is not None:
        z[:n] = x0
    for name, value in inputs.items():
        z[n + plant.channel(name)] = value
    step = times[1] - times[0]
    phi, _ = discretize(aug, np.zeros_like(aug), step)
    out = []
    for _ in times:
        out.append(plant.c @ z[:n] + plant.d @ z[n:])      # y = C x + D u
        z = phi @ z
    return np.array(out)


def linear_frozen_along_track(mdl, inputs: dict, times, dt=60.0) -> np.ndarray:
    """The same linear model with its coefficients re-frozen at the current latitude every
    dt (piecewise-constant coefficients), for runs that change latitude."""
    plant = build_plant(mdl)
    n, m = plant.a.shape[0], plant.b.shape[1]
    u = np.zeros(m)
    for name, value in inputs.items():
        u[plant.channel(name)] = value
    x, t, out = np.zeros(n), 0.0, []
    at = lambda tt: build_plant(model_at(mdl, tt))  # noqa: E731
    for target in times:
        while t < target - 1e-9:
            p = at(t + dt / 2)
            aug = np.zeros((n + m, n + m))
            aug[:n, :n] = p.a
            aug[:n, n:] = p.b
            phi, _ = discretize(aug, np.zeros_like(aug), dt)
            x = (phi @ np.concatenate([x, u]))[:n]
            t += dt
        p = at(t)
        out.append(p.c @ x + p.d @ u)
    return np.array(out)


def rel_max(a, b) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


# ---------------------------------------------------------------- the simulation's own kinematics

def test_eq_5_11_accelerations_against_finite_differences():
    """The pivot accelerations of eq. 5.11 used by the simulation equal the second
    derivative of the inertial position r (cos L cos Λ, cos L sin Λ, sin L), resolved in
    G (central differences, h = 2 s; tolerance 1e-7 m/s^2 against ~0.03 m/s^2 terms)."""
    mdl = model("type2-3axis", Motion(speed=300.0, course=math.radians(35.0)))
    traj = _Trajectory(mdl)

    def pos(t):
        lat, lam, _, _ = traj.state(t)
        return traj.r * np.array([math.cos(lat) * math.cos(lam), math.cos(lat) * math.sin(lam), math.sin(lat)])

    from threeaxis_sim import _r_geo

    for t in (0.0, 1800.0, 5000.0):
        h = 2.0
        acc_i = (pos(t + h) - 2 * pos(t) + pos(t - h)) / h**2
        lat, lam, _, accel = traj.state(t)
        np.testing.assert_allclose(_r_geo(lat, lam).T @ acc_i, accel, rtol=0, atol=1e-7)


# ---------------------------------------------------------------- linear vs nonlinear

@pytest.mark.parametrize("mech", ["type1-3axis", "type2-3axis"])
@pytest.mark.parametrize("axis", [0, 1, 2])
def test_constant_drift_at_rest_matches_nonlinear(mech, axis):
    """At rest, one gyro drifting 1e-4 deg/h for 24 h: linear and nonlinear north, east
    and azimuth agree to 1e-4 of the peak (observed <= 4e-5; the rest is second order
    in the errors and integrator tolerance)."""
    mdl = model(mech)
    times = np.arange(0.0, 24 * 3600.0 + 1, 1800.0)
    d = np.zeros(3)
    d[axis] = EPS
    sim = simulate(mdl, times, drift=d).errors
    lin = linear(build_plant(mdl), {drift_channels(mech)[axis]: EPS}, times)
    assert rel_max(sim, lin) < 1e-4


@pytest.mark.parametrize("mech", ["type1-3axis", "type2-3axis"])
def test_pendulum_torque_matches_nonlinear(mech):
    """Constant torques on the pendulum about x and y (1e-6 N m each), 12 h: 1e-4 of peak
    (observed <= 7.5e-6)."""
    mdl = model(mech)
    times = np.arange(0.0, 12 * 3600.0 + 1, 900.0)
    sim = simulate(mdl, times, pendulum_torque=(TORQUE, -TORQUE)).errors
    lin = linear(build_plant(mdl), {"pendulum_torque_x": TORQUE, "pendulum_torque_y": -TORQUE}, times)
    assert rel_max(sim, lin) < 1e-4


@pytest.mark.parametrize("mech", ["type1-3axis", "type2-3axis"])
def test_moving_east_along_a_parallel_matches_nonlinear(mech):
    """200 m/s due east stays on its parallel, so the frozen coefficients are exact:
    all three drifts together, 12 h, 1e-4 of peak (observed <= 1.5e-5)."""
    mdl = model(mech, Motion(speed=200.0, course=math.pi / 2))
    times = np.arange(0.0, 12 * 3600.0 + 1, 1800.0)
    d = np.array([EPS, -0.5 * EPS, 0.7 * EPS])
    sim = simulate(mdl, times, drift=d).errors
    lin = linear(build_plant(mdl), dict(zip(drift_channels(mech), d)), times)
    assert rel_max(sim, lin) < 1e-4


@pytest.mark.parametrize("mech", ["type1-3axis", "type2-3axis"])
def test_moving_north_matches_nonlinear_with_coefficients_along_track(mech):
    """100 m/s on course 30 deg for 2 h (latitude changes by 5.6 deg): the linear model
    re-frozen at the current latitude every minute agrees with the nonlinear run to
    5e-5 of peak (observed <= 4.3e-6); frozen at the start it is off by 7-11 % (the
    documented limit of the time-invariant model), which this test also shows."""
    mdl = model(mech, Motion(speed=100.0, course=math.radians(30.0)))
    times = np.arange(0.0, 2 * 3600.0 + 1, 1200.0)
    d = np.array([EPS, EPS, EPS])
    sim = simulate(mdl, times, drift=d).errors
    inputs = dict(zip(drift_channels(mech), d))
    assert rel_max(sim, linear_frozen_along_track(mdl, inputs, times)) < 5e-5
    assert rel_max(sim, linear(build_plant(mdl), inputs, times)) > 1e-2


@pytest.mark.parametrize("mech", ["type1-3axis", "type2-3axis"])
def test_initial_misalignment_matches_nonlinear(mech):
    """Released with c(0) = (0.2, -0.1, 3) arcsec at rest: the free Schuler, Foucault
    and 24-hour motion. Linear initial state: c = c0 and the pendulum at rest in G, so
    its rate error is s = W - omega = c0 x omega (eq. 5.41 with c' = 0). 1e-4 of peak
    (observed 1.2e-5 for both types; 1.2e-4 at ten times c0: second order)."""
    mdl = model(mech)
    plant = build_plant(mdl)
    c0 = np.radians(np.array([0.2, -0.1, 3.0]) / 3600.0)
    omega = np.array([math.cos(mdl.earth.latitude), 0.0, -math.sin(mdl.earth.latitude)]) * mdl.earth.rotation_rate
    x0 = np.zeros(plant.a.shape[0])
    x0[:3] = c0
    x0[3:5] = np.cross(c0, omega)[:2]
    times = np.arange(0.0, 24 * 3600.0 + 1, 1800.0)
    sim = simulate(mdl, times, initial_misalignment=c0).errors
    assert rel_max(sim, linear(plant, {}, times, x0=x0)) < 1e-4
    # the same through the initial_tilt_x/y/z step channels
    channels = {f"initial_tilt_{axis}": value for axis, value in zip("xyz", c0)}
    assert rel_max(sim, linear(plant, channels, times)) < 1e-4


def test_discrepancy_is_second_order_in_the_error():
    """Doubling the drift doubles the linear error and multiplies the linear-vs-nonlinear
    gap by ~4 when the gap is dominated by the nonlinearity (drift 0.05 deg/h, 24 h)."""
    mdl = model("type2-3axis")
    plant = build_plant(mdl)
    times = np.arange(0.0, 24 * 3600.0 + 1, 3600.0)
    gaps = []
    for scale in (1.0, 2.0):
        eps = 0.05 * DEG_H * scale
        sim = simulate(mdl, times, drift=(eps, 0.0, 0.0)).errors
        gaps.append(np.max(np.abs(sim - linear(plant, {"float_torque_x": eps}, times))))
    assert gaps[1] / gaps[0] == pytest.approx(4.0, rel=0.1, abs=0)


def test_simulation_refuses_what_it_does_not_model():
    with pytest.raises(ModelError) as err:
        simulate(model("type2-3axis", tuning=Tuning(mistuning=1e-3)), [0.0, 1.0])
    assert err.value.field == "tuning"
    with pytest.raises(ModelError) as err:
        simulate(model("type2-3axis", earth=Earth(ellipticity=1 / 298.0)), [0.0, 1.0])
    assert err.value.field == "earth.ellipticity"
    with pytest.raises(ModelError) as err:
        simulate(model("type2-3axis", Motion(speed=1000.0)), [0.0, 86400.0])
    assert err.value.field == "motion"
    with pytest.raises(ValueError):
        simulate(model("type2-3axis"), [10.0, 5.0])
