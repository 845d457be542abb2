"""Nonlinear simulation of the three-axis systems, to validate :mod:`errbudget.plant.threeaxis`.

The pendulum is simulated as a rigid body over a rotating spherical Earth,
its attitude held as a :class:`gtsam.Rot3`, driven by the control computer of
Figure 5.22 (type 1) or 5.32 (type 2) with the torque law of eqs. 5.21/5.32
as corrected in ``docs/three-axis.md``:

.. math::

    M_x = -A\\,\\dot\\omega_{mx} - m h r\\,\\omega_{mx}\\omega_{my}\\tan L_c, \\qquad
    M_y = -A\\,\\dot\\omega_{my} + m h r\\,\\omega_{mx}^2 \\tan L_c,

where :math:`\\omega_m` is the geographic rate the computer works with
(type 2: the gyro outputs; type 1: the rates of the measured latitude and
longitude) and ``A = m r h - J_P`` (the Schuler-tuned limit: mistuning and
differentiator lag are not simulated; :func:`simulate` refuses models that have
them, and an elliptic Earth). The pendulum's own equation is
``J_P dW/dt = M + m h e_z x (R_BG (g - a)) + M_dist`` with ``g - a`` the exact
gravity-minus-pivot-acceleration in G (eq. 5.11, no small-angle steps).

* **type 2**: state ``(xi, W_x, W_y, L_c, Lambda_c)``; ``R_GB = Exp(xi)`` is the
  pendulum attitude relative to the true geographic frame, integrated with
  ``xi' = J_r^{-1}(xi) (W - R_BG omega)`` (``gtsam.Rot3.LogmapDerivative``);
  ``W_z = -phi_x tan L_c + d_z`` (integrating drive, 5.43); ``L_c' = -phi_y``,
  ``Lambda_c' = phi_x / cos L_c`` with ``phi = W - d`` (rate gyros).
* **type 1**: state ``(L_m, Lambda_m, L_m', Lambda_m')``; the gimbals make the
  pendulum frame ``R_IB = R_IP R_geo(L_m, Lambda_m)`` with the platform drifting
  as ``R_IP = Exp(d_P t)`` (ideal servo loops; platform axes = the polar frame
  at t = 0, see :mod:`errbudget.plant.threeaxis`).

Integration: :func:`scipy.integrate.solve_ivp` (DOP853, tight tolerances) on
the slow dynamics — nothing here is stiff in the Schuler-tuned limit.
Conventions (frames, signs, outputs) are those of :mod:`errbudget.plant.threeaxis`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from errbudget.errors import ModelError
from errbudget.model.parameters import Model
from errbudget.plant.kinematics import motion_of
from errbudget.plant.threeaxis import MECHANISATIONS, OUTPUTS


@dataclass(frozen=True)
class SimResult:
    """Errors of a nonlinear run.

    Attributes
    ----------
    times : numpy.ndarray
        Output times, s.
    errors : numpy.ndarray, shape (len(times), 3)
        ``north``, ``east``, ``azimuth`` errors, rad (computed minus true).
    outputs : tuple of str
        ``("north", "east", "azimuth")``.
    """

    times: np.ndarray
    errors: np.ndarray
    outputs: tuple[str, ...] = OUTPUTS


def _cross(a, b) -> np.ndarray:
    """a x b of two 3-vectors: the products np.cross forms (the same numbers to the bit), without its axis
    handling (50 us a call, in a right-hand side called thousands of times per simulation)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _r_geo(lat: float, lon: float) -> np.ndarray:
    """R_IG: columns north, east, down at (lat, inertial longitude), in the Earth-polar inertial frame."""
    sl, cl, so, co = math.sin(lat), math.cos(lat), math.sin(lon), math.cos(lon)
    return np.array([[-sl * co, -so, -cl * co],
                     [-sl * so, co, -cl * so],
                     [cl, 0.0, -sl]])


class _Trajectory:
    """Constant speed, course and height over the sphere (a rhumb line), Lambda(0) = 0."""

    def __init__(self, model: Model):
        motion = motion_of(model)
        self.r = model.earth.radius + motion.height
        self.big0 = model.earth.rotation_rate
        self.lat0 = model.earth.latitude
        self.v_n = motion.speed * math.cos(motion.course)
        self.v_e = motion.speed * math.sin(motion.course)
        self.lat_rate = self.v_n / self.r

    def lat(self, t):
        return self.lat0 + self.lat_rate * t

    def lon(self, t):
        """Longitude relative to the Earth, l(t) - l(0)."""
        if abs(self.v_n) < 1e-12:
            return self.v_e / (self.r * math.cos(self.lat0)) * t
        merc = lambda x: math.log(math.tan(math.pi / 4 + x / 2))  # noqa: E731
        return self.v_e / self.v_n * (merc(self.lat(t)) - merc(self.lat0))

    def state(self, t):
        """(L, Lambda, omega_G, g - a in G / (per unit g handled by caller) accel_G)."""
        lat = self.lat(t)
        sl, cl = math.sin(lat), math.cos(lat)
        lon_rate = self.v_e / (self.r * cl)
        big = self.big0 + lon_rate                            # Lambda' = Omega + l'
        lon_acc = lon_rate * math.tan(lat) * self.lat_rate    # l''
        omega = np.array([big * cl, -self.lat_rate, -big * sl])       # eq. 5.12
        r, ld = self.r, self.lat_rate
        accel = np.array([r * big**2 * sl * cl,                        # eq. 5.11, r' = 0, L'' = 0
                          r * lon_acc * cl - 2.0 * big * r * ld * sl,
                          r * ld**2 + r * big**2 * cl**2])
        return lat, self.lon(t) + self.big0 * t, omega, accel


def _check(model: Model) -> None:
    if model.mechanisation not in MECHANISATIONS:
        raise ModelError(f"expected mechanisation {' or '.join(repr(m) for m in MECHANISATIONS)}, "
                         f"found {model.mechanisation!r}", field="mechanisation")
    if model.tuning.mistuning != 0 or model.tuning.lag != 0:
        raise ModelError("the nonlinear simulation is Schuler-tuned (A = m r h - J_P): expected mistuning 0 and lag 0",
                         field="tuning")
    if model.earth.ellipticity != 0:
        raise ModelError("the nonlinear simulation uses a spherical Earth: expected ellipticity 0",
                         field="earth.ellipticity")


def simulate(model: Model, times, *, drift=(0.0, 0.0, 0.0), pendulum_torque=(0.0, 0.0),
             initial_misalignment=(0.0, 0.0, 0.0), initial_position=(0.0, 0.0),
             rtol: float = 1e-11, atol: float = 1e-15) -> SimResult:
    """Simulate the nonlinear three-axis system and return its navigation errors.

    Parameters
    ----------
    model : Model
        ``type1-3axis`` or ``type2-3axis``, spherical Earth, perfect tuning;
        ``model.extra["motion"]`` for the vehicle motion.
    times : array_like
        Increasing output times from 0, s.
    drift : sequence of 3 float
        Constant gyro drifts, rad/s. Type 2: the pendulum's x, y, z gyros.
        Type 1: the platform's gyros, whose axes are inertially fixed and equal
        the polar frame Π at t = 0 (``z`` polar); compare with the linear
        model's ``float_torque_inertial_x/y`` and ``float_torque_z``.
    pendulum_torque : sequence of 2 float
        Constant disturbing torques on the pendulum about x and y, N m.
    initial_misalignment : sequence of 3 float
        ``c(0)``, rad (report 5.41 convention), the pendulum at rest in G. For
        type 1 with no position error this is a misaligned platform.
    initial_position : sequence of 2 float
        Initial latitude and longitude errors, rad.
    rtol, atol : float
        Integrator tolerances.

    Returns
    -------
    SimResult

    Raises
    ------
    ModelError
        For a model outside the simulated class (see above), or a trajectory that
        would come within 1 deg of a pole.
    ValueError
        If ``times`` is not increasing from >= 0.

    Examples
    --------
    >>> import math
    >>> from errbudget.model.parameters import Model
    >>> res = simulate(Model(name="m", mechanisation="type2-3axis"), [0.0, 3600.0],
    ...                drift=(0.0, math.radians(0.01) / 3600, 0.0))
    >>> res.outputs, res.errors.shape
    (('north', 'east', 'azimuth'), (2, 3))
    """
    import gtsam

    _check(model)
    times = np.asarray(times, dtype=float)
    if times.ndim != 1 or times.size == 0 or times[0] < 0 or np.any(np.diff(times) <= 0):
        raise ValueError(f"simulate: expected increasing times >= 0, found {times!r}")
    traj = _Trajectory(model)
    if abs(traj.lat(float(times[-1]))) > math.radians(89.0):
        raise ModelError(f"the trajectory reaches latitude {math.degrees(traj.lat(float(times[-1]))):.1f} deg; "
                         "expected it to stay within 89 deg of the equator", field="motion")
    r = traj.r
    mh = model.pendulum.unbalance
    g = model.earth.gravity
    jp = model.pendulum.moment_of_inertia
    d = np.asarray(drift, dtype=float)
    md = np.asarray(pendulum_torque, dtype=float)
    c0 = np.asarray(initial_misalignment, dtype=float)
    type1 = model.mechanisation == "type1-3axis"

    def torque_gravity(r_gb: np.ndarray, accel: np.ndarray) -> np.ndarray:
        # m h e_z x (R_BG (g - a)),  g - a in G = (-a_x, -a_y, g - a_z)
        v_b = r_gb.T @ np.array([-accel[0], -accel[1], g - accel[2]])
        return mh * np.array([-v_b[1], v_b[0]])

    if not type1:
        def rhs(t, y):
            xi, w_h, lat_c = y[:3], y[3:5], y[5]
            _, _, omega, accel = traj.state(t)
            rgb = gtsam.Rot3.Expmap(xi).matrix()
            phi_x, phi_y = w_h[0] - d[0], w_h[1] - d[1]          # gyro outputs
            tl = math.tan(lat_c)
            w = np.array([w_h[0], w_h[1], -phi_x * tl + d[2]])   # 5.43 with the z-gyro drift
            xi_dot = gtsam.Rot3.LogmapDerivative(xi) @ (w - rgb.T @ omega)
            mg = torque_gravity(rgb, accel)
            # (J_P + A) W' = rest, J_P + A = m h r  (d constant)
            wx_dot = (-mh * r * phi_x * phi_y * tl + mg[0] + md[0]) / (mh * r)
            wy_dot = (mh * r * phi_x**2 * tl + mg[1] + md[1]) / (mh * r)
            return np.concatenate([xi_dot, [wx_dot, wy_dot, -phi_y, phi_x / math.cos(lat_c)]])

        lat0, lam0, omega0, _ = traj.state(0.0)
        rgb0 = gtsam.Rot3.Expmap(-c0)
        # W(0): the pendulum at rest relative to G with the computed rates exact, e(0) = -gamma d:
        # the pendulum rate W = omega_m + d (the drift's onset at t = 0 is an impulse of A phi' that
        # sets the pendulum turning with its gyros, up to gamma = J_P/(m r h)), as in the linear model
        gamma = jp / (mh * r)
        w0 = rgb0.matrix().T @ omega0 + (1.0 - gamma) * d
        y0 = np.concatenate([-c0, w0[:2], [lat0 + initial_position[0], lam0 + initial_position[1]]])
        sol = _integrate(rhs, y0, times, rtol, atol)
        out = np.zeros((len(times), 3))
        for i, t in enumerate(times):
            lat, lam, _, _ = traj.state(t)
            xi = sol.y[:3, i]
            out[i] = [sol.y[5, i] - lat, (sol.y[6, i] - lam) * math.cos(lat),
                      -gtsam.Rot3.Logmap(gtsam.Rot3.Expmap(xi))[2]]
        return SimResult(times=times, errors=out)

    lat0, lam0, omega0, _ = traj.state(0.0)
    r_ig0 = _r_geo(lat0, lam0)
    # an initial misalignment with no position error is a misaligned platform: R_GB(0) = Exp(-c0)
    # with B = P R_geo(L, Lambda) gives R_IP(0) = R_IG Exp(-c0) R_GI (= I when c0 = 0)
    r_ip0 = r_ig0 @ gtsam.Rot3.Expmap(-c0).matrix() @ r_ig0.T

    def platform(t: float) -> np.ndarray:
        return r_ip0 @ gtsam.Rot3.Expmap(d * t).matrix()        # R_IP = R_IP(0) Exp(d_P t)

    def attitude(t, lat_m, lam_m):
        lat, lam, omega, accel = traj.state(t)
        r_ib = platform(t) @ _r_geo(lat_m, lam_m)
        rgb = gtsam.Rot3(_r_geo(lat, lam).T @ r_ib)
        return rgb, omega, accel

    def rhs1(t, y):
        lat_m, lam_m, lat_md, lam_md = y
        rgb, _, accel = attitude(t, lat_m, lam_m)
        sl, cl, tl = math.sin(lat_m), math.cos(lat_m), math.tan(lat_m)
        om = np.array([lam_md * cl, -lat_md, -lam_md * sl])      # omega_m, eq. 5.12 of the measured angles
        d_b = _r_geo(lat_m, lam_m).T @ d                         # platform drift seen on the pendulum
        d_b_dot = -_cross(om, d_b)
        mg = torque_gravity(rgb.matrix(), accel)
        # m h r omega_m' = -J_P d_B' + computed Coriolis/centripetal + gravity + disturbance
        omx_dot = (-jp * d_b_dot[0] - mh * r * om[0] * om[1] * tl + mg[0] + md[0]) / (mh * r)
        omy_dot = (-jp * d_b_dot[1] + mh * r * om[0] ** 2 * tl + mg[1] + md[1]) / (mh * r)
        lam_mdd = (omx_dot + lam_md * lat_md * sl) / cl          # omega_mx = Lambda' cos L
        lat_mdd = -omy_dot                                       # omega_my = -L'
        return [lat_md, lam_md, lat_mdd, lam_mdd]

    lat_m0, lam_m0 = lat0 + initial_position[0], lam0 + initial_position[1]
    # the pendulum at rest in G: its x, y rates W = R_BG omega = omega + c0 x omega are the measured
    # rates (W = omega_m + d_B, d_B small at t = 0); its z rate is slaved to them by the gimbals
    rate = _cross(c0, omega0)
    y0 = [lat_m0, lam_m0, traj.lat_rate - rate[1], (omega0[0] + rate[0]) / math.cos(lat0)]
    sol = _integrate(rhs1, y0, times, rtol, atol)
    out = np.zeros((len(times), 3))
    for i, t in enumerate(times):
        lat, lam, _, _ = traj.state(t)
        rgb, _, _ = attitude(t, sol.y[0, i], sol.y[1, i])
        out[i] = [sol.y[0, i] - lat, (sol.y[1, i] - lam) * math.cos(lat), -gtsam.Rot3.Logmap(rgb)[2]]
    return SimResult(times=times, errors=out)


def _integrate(rhs, y0, times, rtol: float, atol: float):
    """DOP853 from t = 0 to ``times[-1]``, sampled at ``times`` (s); a failed solve is a ModelError."""
    from scipy.integrate import solve_ivp

    sol = solve_ivp(rhs, (0.0, float(times[-1])), y0, method="DOP853", t_eval=times, rtol=rtol, atol=atol)
    if not sol.success:  # pragma: no cover
        raise ModelError(f"nonlinear simulation failed: {sol.message}")
    return sol
