"""An independent time-varying reference for voyages: the phi-angle NED error model along a track.

Written from the textbook equations (Titterton & Weston, *Strapdown Inertial Navigation
Technology*, 2nd ed., sec. 12.3; Groves, 2nd ed., sec. 14.2.4) and nothing of errbudget's
code: horizontal channels only (no vertical channel: dv_D = dh = 0), radii constant
(dR/dL neglected), navigation frame n = NED at the *true, moving* latitude L(t), computed
attitude ``C~ = (I - [phi x]) C``, gyro error ``d_ib`` (the gyro reads ``w_ib + d_ib``),
velocity v = (v_N, v_E, 0) constant on each leg (a rhumb line)::

    phi'  = -w_in x phi + dw_in - d_ib
            w_ie  = Omega (cos L, 0, -sin L),   w_en = (v_E/R_N, -v_N/R_M, -v_E tan L/R_N)
            dw_ie = Omega (-sin L, 0, -cos L) dL
            dw_en = (dv_E/R_N, -dv_N/R_M, -dv_E tan L/R_N - v_E dL/(R_N cos^2 L))
    dv'   = f x phi - (2 w_ie + w_en) x dv - (2 dw_ie + dw_en) x v - d a_c
            f = (2 w_ie + w_en) x v + a_c - g_down    (specific force, constant NED velocity)
    dL'   = dv_N/R_M,   dlon' = dv_E/(R_N cos L) + v_E sin L dL/(R_N cos^2 L)
    L'    = v_N/(R_M(L) + h)                        (the track, integrated with the errors)

* WGS84: R_M, R_N of the ellipsoid at L(t), g = Somigliana's gamma(L) (which contains the
  centripetal of the Earth's rotation: a_c = 0 here).
* Sphere of radius r (the report's): R_M = R_N = r + h, g the gravitation (central), the
  centripetal a_c = Omega^2 r cos L (sin L, 0, cos L) computed by the navigator at its
  latitude, so ``d a_c = Omega^2 r (cos 2L, 0, -sin 2L) dL``.

At a change of velocity between legs the specific force has an impulse ΔV, and
``dv' = f x phi`` integrates over it to the jump ``dv+ = dv + ΔV x phi``.

Gyro drifts (errbudget's d = -d_ib): constant in NED (type 2's gyros on the pendulum,
x north, y east, z down); along the Earth's axis (cos L, 0, -sin L) (type 1's polar gyro);
or fixed in inertial space, ``d' = -w_in x d`` from ``d(0) = x_Pi(L0) = (-sin L0, 0, -cos L0)``
(type 1's equatorial gyro x). An initial misalignment c0 (errbudget's c = -phi) of a pendulum
at rest in G: phi(0) = -c0 and the computed rates' error ``dw_in(0) = c0 x w_in``, i.e.
dv_E(0) = R_N (c0 x w_in)_N, dv_N(0) = -R_M (c0 x w_in)_E. Outputs: north = dL,
east = dlon cos L(t), azimuth = -phi_D.

"Radii constant" is kept in every derivative: the velocity errors are carried as transport-rate
errors ``dv_N/R_M``, ``dv_E/R_N`` whose derivative is ``dv'/R`` (``S F S^-1``, S = diag(1/R)).
(Carried as velocities with R(L(t)) in the coefficients, the reference would keep a term
``-dv R'/R^2`` that is one of the dR/dL terms both models neglect: 1.3e-5 of the peak at 8 m/s due
north on WGS84, nothing on a sphere.)

The system is integrated with scipy's DOP853 at rtol 1e-12, leg by leg; a covariance
(white gyro noise) with the Lyapunov equation P' = F P + P F' + Q along the same track.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

A_WGS = 6378137.0
F_WGS = 1.0 / 298.257223563
E2_WGS = F_WGS * (2.0 - F_WGS)
B_WGS = A_WGS * (1.0 - F_WGS)
OMEGA = 7.292115e-5
GAMMA_E, GAMMA_P = 9.7803253359, 9.8321849378      # TR8350.2 normal gravity, equator and poles


def _skew(v):
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _cross(a, b):
    """a x b of two 3-vectors: the products np.cross forms (the same numbers to the bit), without its axis
    handling, which cost 50 us a call -- a third of the reference's time in its right-hand side."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


class Earth:
    """``"wgs84"`` or a sphere of ``radius`` and gravitation ``gravity``."""

    def __init__(self, model="sphere", radius=6.4e6, gravity=9.8, height=0.0):
        self.model, self.radius, self.gravity, self.height = model, radius, gravity, height

    def radii(self, lat):
        if self.model == "sphere":
            return self.radius + self.height, self.radius + self.height
        den = 1.0 - E2_WGS * math.sin(lat) ** 2
        return A_WGS * (1.0 - E2_WGS) / den**1.5 + self.height, A_WGS / math.sqrt(den) + self.height

    def g(self, lat):
        if self.model == "sphere":
            return self.gravity
        s2 = math.sin(lat) ** 2
        k = B_WGS * GAMMA_P / (A_WGS * GAMMA_E) - 1.0
        gamma = GAMMA_E * (1.0 + k * s2) / math.sqrt(1.0 - E2_WGS * s2)
        h = self.height                              # TR8350.2 eq. 4-3 (h = 0 in the tests)
        m = OMEGA**2 * A_WGS**2 * B_WGS / 3.986004418e14
        return gamma * (1.0 - 2.0 * (1.0 + F_WGS + m - 2.0 * F_WGS * s2) * h / A_WGS + 3.0 * h * h / A_WGS**2)


# state: phi (0:3), dv_N, dv_E (3:5), dL (5), dlon (6), inertial drift vector d_I (7:10)
N = 10


def system_matrix(earth: Earth, lat: float, vel) -> np.ndarray:
    """F(t) of the error state at latitude ``lat`` and NED velocity ``vel`` = (v_N, v_E) (drift terms apart).

    The blocks of the module docstring's equations, entry by entry (v_D = 0 and w_ie,E = 0: the products
    with those zeros left out; numpy's overhead on 3-vectors, not the arithmetic, was the cost of the
    right-hand side)."""
    v_n, v_e = vel
    rm, rn = earth.radii(lat)
    sl, cl, tl = math.sin(lat), math.cos(lat), math.tan(lat)
    wie_n, wie_d = OMEGA * cl, -OMEGA * sl                         # w_ie = Omega (cos L, 0, -sin L)
    wen_n, wen_e, wen_d = v_e / rn, -v_n / rm, -v_e * tl / rn      # w_en
    win_n, win_e, win_d = wie_n + wen_n, wen_e, wie_d + wen_d      # w_in = w_ie + w_en
    a_n, a_e, a_d = 2.0 * wie_n + wen_n, wen_e, 2.0 * wie_d + wen_d   # 2 w_ie + w_en
    # f = (2 w_ie + w_en) x v - g_down   (v = (v_N, v_E, 0))
    f_n, f_e, f_d = -(a_d * v_e), a_d * v_n, a_n * v_e - a_e * v_n - earth.g(lat)
    dac_n = 0.0
    if earth.model == "sphere":                                    # + a_c = Omega^2 r cos L (sin L, 0, cos L)
        k = OMEGA**2 * earth.radius
        f_n, f_d = f_n + k * cl * sl, f_d + k * cl * cl
        dac_n = k * math.cos(2 * lat)                              # d a_c = Omega^2 r (cos 2L, 0, -sin 2L) dL
    # d w_in over the state: columns dv_N/R_M (3), dv_E/R_N (4), dL (5)
    dwin_n4, dwin_e3, dwin_d4 = 1.0 / rn, -1.0 / rm, -tl / rn
    dwin_n5, dwin_d5 = -OMEGA * sl, -OMEGA * cl + -v_e / (rn * cl**2)
    dw2_d4, dw2_d5 = dwin_d4, dwin_d5 + -OMEGA * cl                # 2 dw_ie + dw_en (its D row)
    f = np.zeros((N, N))
    for off in (0, 7):                                             # -w_in x phi; the drift's d' = -w_in x d
        f[off, off + 1], f[off, off + 2] = win_d, -win_e
        f[off + 1, off], f[off + 1, off + 2] = -win_d, win_n
        f[off + 2, off], f[off + 2, off + 1] = win_e, -win_n
    f[0, 4], f[0, 5], f[1, 3], f[2, 4], f[2, 5] = dwin_n4, dwin_n5, dwin_e3, dwin_d4, dwin_d5   # + dw_in
    f[3, 1], f[3, 2], f[4, 0], f[4, 2] = -f_d, f_e, f_d, -f_n   # f x phi (rows N, E)
    f[3, 4], f[4, 3] = a_d, -a_d                                   # -(2 w_ie + w_en) x dv
    # -(2 dw_ie + dw_en) x v = v x (...): its N, E rows are v_E (.)_D and -v_N (.)_D
    f[3, 4] += v_e * dw2_d4
    f[3, 5] += v_e * dw2_d5
    f[4, 4] += -v_n * dw2_d4
    f[4, 5] += -v_n * dw2_d5
    f[3, 5] -= dac_n                                               # - d a_c (sphere; its E component is 0)
    f[5, 3] = 1.0 / rm
    f[6, 4] = 1.0 / (rn * cl)
    f[6, 5] = v_e * sl / (rn * cl**2)
    f[0, 7], f[1, 8], f[2, 9] = -1.0, -1.0, -1.0                   # the inertially fixed drift is a d_ib
    return f


def drift_column(kind: str, lat: float) -> np.ndarray:
    """d (errbudget's sign, per unit) in NED for an Earth-fixed drift: ``x``/``y``/``z`` or ``polar``."""
    if kind == "polar":
        return np.array([math.cos(lat), 0.0, -math.sin(lat)])
    return np.eye(3)["xyz".index(kind)]


def initial_state(earth: Earth, lat0: float, vel0, *, tilt=(0.0, 0.0, 0.0), inertial_x: float = 0.0):
    """x(0) for an initial misalignment c0 = ``tilt`` and an inertially fixed equatorial drift ``inertial_x``."""
    x = np.zeros(N)
    c0 = np.asarray(tilt, dtype=float)
    rm, rn = earth.radii(lat0)
    v_n, v_e = vel0
    w_in = OMEGA * np.array([math.cos(lat0), 0.0, -math.sin(lat0)]) + \
        np.array([v_e / rn, -v_n / rm, -v_e * math.tan(lat0) / rn])
    x[0:3] = -c0
    e = _cross(c0, w_in)
    x[4], x[3] = e[0], -e[1]                         # dv_E/R_N, dv_N/R_M (the scaled states)
    # d_ib = -d, d(0) = inertial_x x_Pi(L0); the F block applies -d_I as -d_ib... : phi' -= d_I, so d_I = d_ib
    x[7:10] = -inertial_x * np.array([-math.sin(lat0), 0.0, -math.cos(lat0)])
    return x


def outputs(x: np.ndarray, lat: float) -> np.ndarray:
    """north, east, azimuth (rad) of a state."""
    return np.array([x[5], x[6] * math.cos(lat), -x[2]])


def _scale(earth, lat, size=N):
    """S = diag(1, 1, 1, 1/R_M, 1/R_N, 1, ...): the velocity errors as transport-rate errors dv/R."""
    rm, rn = earth.radii(lat)
    s = np.ones(size)
    s[3], s[4] = 1.0 / rm, 1.0 / rn
    return s


def _rhs(earth, vel, drifts, height):
    def rhs(t, y):
        lat = y[0]
        rm, _ = earth.radii(lat)
        x = y[1:1 + N]
        s = _scale(earth, lat)
        dx = s * (system_matrix(earth, lat, vel) @ (x / s))   # y' = S F S^-1 y  (dS/dt neglected: dR/dL)
        for kind, value in drifts:                   # Earth-fixed drifts: d_ib = -d
            dx[0:3] += value * drift_column(kind, lat)
        return np.concatenate([[vel[0] / rm], dx])
    return rhs


def simulate(earth: Earth, lat0: float, legs, times, *, drifts=(), tilt=(0.0, 0.0, 0.0), inertial_x=0.0,
             jumps=True):
    """Outputs (T, 3) at ``times`` along ``legs`` = [(duration s, v_N, v_E), ...] for deterministic inputs.

    ``drifts``: [(kind, value rad/s)] of Earth-fixed drifts (:func:`drift_column`); ``tilt``: c0;
    ``inertial_x``: the inertially fixed equatorial drift; ``jumps``: apply ``dv += ΔV x phi``.
    """
    times = np.asarray(times, dtype=float)
    y = np.concatenate([[lat0], initial_state(earth, lat0, legs[0][1:], tilt=tilt, inertial_x=inertial_x)])
    out = np.empty((times.size, 3))
    t0 = 0.0
    for i, (duration, v_n, v_e) in enumerate(legs):
        t1 = t0 + duration
        inside = (times > t0 + 1e-9) if i else (times >= 0.0)
        pts = np.unique(np.concatenate([times[inside & (times <= t1 + 1e-9)], [t1]]))
        sol = solve_ivp(_rhs(earth, (v_n, v_e), drifts, earth.height), (t0, t1), y, method="DOP853",
                        t_eval=pts, rtol=1e-11, atol=1e-22)
        assert sol.success
        for k, t in enumerate(pts):
            j = np.flatnonzero(np.abs(times - t) < 1e-9)
            if j.size:
                out[j[0]] = outputs(sol.y[1:1 + N, k], sol.y[0, k])
        y = sol.y[:, -1].copy()
        if jumps and i + 1 < len(legs):
            dv = np.array([legs[i + 1][1] - v_n, legs[i + 1][2] - v_e, 0.0])
            phi = y[1:4]
            y[4:6] += _cross(dv, phi)[0:2] * _scale(earth, y[0])[3:5]     # dv+ = dv + ΔV x phi
        t0 = t1
    return out


def covariance(earth: Earth, lat0: float, legs, times, *, kind: str, root_psd: float, jumps=True):
    """Output variances (T, 3) of white gyro noise (root PSD rad/s/sqrt(Hz)) on an Earth-fixed axis ``kind``."""
    times = np.asarray(times, dtype=float)
    n = 7                                            # phi, dv, dL, dlon (no drift states)

    def rhs_for(vel):
        def rhs(t, y):
            lat = y[0]
            rm, _ = earth.radii(lat)
            sc = _scale(earth, lat, n)
            f = sc[:, None] * system_matrix(earth, lat, vel)[:n, :n] / sc[None, :]
            p = y[1:].reshape(n, n)
            g = np.zeros(n)
            g[0:3] = drift_column(kind, lat)
            dp = f @ p + p @ f.T + root_psd**2 * np.outer(g, g)     # P' = F P + P F' + G q G'
            return np.concatenate([[vel[0] / rm], dp.ravel()])
        return rhs

    y = np.concatenate([[lat0], np.zeros(n * n)])
    out = np.empty((times.size, 3))
    t0 = 0.0
    for i, (duration, v_n, v_e) in enumerate(legs):
        t1 = t0 + duration
        pts = np.unique(np.concatenate([times[(times > t0 - 1e-9) & (times <= t1 + 1e-9)], [t1]]))
        sol = solve_ivp(rhs_for((v_n, v_e)), (t0, t1), y, method="DOP853", t_eval=pts, rtol=1e-11, atol=1e-30)
        assert sol.success
        for k, t in enumerate(pts):
            j = np.flatnonzero(np.abs(times - t) < 1e-9)
            if j.size:
                lat = sol.y[0, k]
                p = sol.y[1:, k].reshape(n, n)
                cl = math.cos(lat)
                out[j[0]] = [p[5, 5], p[6, 6] * cl * cl, p[2, 2]]
        y = sol.y[:, -1].copy()
        if jumps and i + 1 < len(legs):
            dv = np.array([legs[i + 1][1] - v_n, legs[i + 1][2] - v_e, 0.0])
            jmap = np.eye(n)
            jmap[3:5, 0:3] = _skew(dv)[0:2] * _scale(earth, y[0], n)[3:5, None]   # dv += ΔV x phi
            p = y[1:].reshape(n, n)
            y[1:] = (jmap @ p @ jmap.T).ravel()
        t0 = t1
    return out
