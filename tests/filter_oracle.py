"""An independent covariance-analysis oracle for the filter tests (not errbudget's code).

The state is the *whole* plant (no reachability pruning) plus one shaping state per non-white
source, built here from the kind table of the model-file docs; the discretisation is
scipy's ``expm`` for Φ and adaptive quadrature of ∫ e^{Fs} W e^{Fᵀs} ds for Q_d; the Riccati
recursion uses the short form P⁺ = (I - K H) P⁻ and the measurement in metres (z = r ε + v).
"""

from __future__ import annotations

import numpy as np
import scipy.integrate
import scipy.linalg

#: The filter tests' single-axis type-1 sources: a random-constant and a white gyro drift, a Gauss-Markov
#: resolver error; and their fix.
SOURCES = [
    {"name": "gyro unbalance", "acts_on": "float_torque", "kind": "random_constant", "value": "0.01 deg/h"},
    {"name": "gyro random drift", "acts_on": "float_torque", "kind": "white", "value": "0.001 deg/sqrt(h)"},
    {"name": "resolver error", "acts_on": "resolver", "kind": "gauss_markov", "value": "5 arcsec",
     "correlation_time": "10 min"},
]
FIX = "nav_error 100 m every 30 min"


def _driven(a, columns):
    """Plant states some input column drives, directly or through a chain of non-zero entries of ``a``."""
    hit = np.any(np.abs(columns) > 0, axis=1)
    while True:
        more = hit | np.any(np.abs(a[:, hit]) > 0, axis=1)
        if np.array_equal(more, hit):
            return np.flatnonzero(hit)
        hit = more


def oracle_system(plant, sources):
    """(F, W, H, P0) of ``plant`` driven by ``sources`` (deterministic → random constant of |value|).

    Plant states no source drives are left out (their covariance is zero).
    """
    keep = _driven(plant.a, plant.b[:, [plant.inputs.index(s.channel) for s in sources]])
    a, bm, c = plant.a[np.ix_(keep, keep)], plant.b[keep], plant.c[:, keep]
    n0 = keep.size
    shaped = [s for s in sources if s.kind != "white"]
    n = n0 + len(shaped)
    f = np.zeros((n, n))
    f[:n0, :n0] = a
    w = np.zeros((n, n))
    h = np.zeros((plant.c.shape[0], n))
    h[:, :n0] = c
    p0 = np.zeros((n, n))
    k = n0
    for s in sources:
        j = plant.inputs.index(s.channel)
        b = bm[:, j]
        if s.kind == "white":                    # u = w: process noise b q b'
            w[:n0, :n0] += np.outer(b, b) * s.value**2
            continue
        f[:n0, k] = b                            # u drives the channel ...
        h[:, k] = plant.d[:, j]                  # ... and the output directly
        if s.kind in ("random_constant", "deterministic"):
            p0[k, k] = s.value**2                # u' = 0, u(0) ~ N(0, sigma^2)
        elif s.kind == "gauss_markov":           # u' = -u/tau + w, q = 2 sigma^2 / tau
            f[k, k] = -1.0 / s.correlation_time
            w[k, k] = 2.0 * s.value**2 / s.correlation_time
            p0[k, k] = s.value**2
        elif s.kind == "random_walk":
            w[k, k] = s.value**2
        k += 1
    return f, w, h, p0


_CACHE: dict = {}


def discretise(f, w, dt):
    """Φ = expm(F dt), Q_d = ∫_0^dt e^{Fs} W e^{Fᵀs} ds by adaptive quadrature (cached)."""
    key = (f.tobytes(), w.tobytes(), f.shape, float(dt))
    if key not in _CACHE:
        _CACHE[key] = _discretise(f, w, dt)
    return _CACHE[key]


def _discretise(f, w, dt):
    phi = scipy.linalg.expm(f * dt)
    if not np.any(w):
        return phi, np.zeros_like(f)

    def integrand(s):
        e = scipy.linalg.expm(f * s)
        return e @ w @ e.T

    points = [p for p in (1e-3, 1e-2, 1e-1, 1.0, 10.0, 100.0, 1000.0) if p < dt]
    qd, _ = scipy.integrate.quad_vec(integrand, 0.0, dt, epsrel=1e-10, epsabs=0.0, points=points, limit=20000)
    return phi, 0.5 * (qd + qd.T)


def riccati(f, w, h_meas, r_var, p0, dt, count):
    """Optimal covariance just before and after each of ``count`` fixes every ``dt`` s.

    Returns P⁻ and P⁺ lists and the gains K (state unit per measurement unit).
    """
    phi, qd = discretise(f, w, dt)
    p = p0.copy()
    before, after, gains = [], [], []
    for _ in range(count):
        p = phi @ p @ phi.T + qd                                   # P- = Phi P+ Phi' + Qd
        before.append(p.copy())
        s = h_meas @ p @ h_meas.T + r_var                           # S = H P- H' + R
        k = p @ h_meas.T @ np.linalg.inv(s)                         # K = P- H' S^-1
        p = (np.eye(len(p)) - k @ h_meas) @ p                       # P+ = (I - K H) P-
        p = 0.5 * (p + p.T)
        after.append(p.copy())
        gains.append(k)
    return before, after, gains


def augmented(truth, design, h_t_meas, h_d_meas, r_var, dt, count):
    """Actual error covariance of [x, x_hat] with the design's gains: before/after each fix.

    ``truth`` and ``design`` are (F, W, H, P0) tuples; H rows are the outputs, rad.
    Returns (before, after, believed_before, believed_after) lists of output covariances.
    """
    ft, wt, ht, p0t = truth
    fd, wd, hd, p0d = design
    pb, pa, gains = riccati(fd, wd, h_d_meas, r_var, p0d, dt, count)
    phit, qdt = discretise(ft, wt, dt)
    phid, _ = discretise(fd, wd, dt)
    nt, nd = len(ft), len(fd)
    m = scipy.linalg.block_diag(phit, phid)
    q = scipy.linalg.block_diag(qdt, np.zeros((nd, nd)))
    p = scipy.linalg.block_diag(p0t, np.zeros((nd, nd)))           # x_hat(0) = 0
    e = np.hstack([ht, -hd])                                       # y - y_hat
    before, after = [], []
    for k in gains:
        p = m @ p @ m.T + q
        before.append(e @ p @ e.T)
        a = np.eye(nt + nd)
        a[nt:, :nt] = k @ h_t_meas                                 # x_hat+ = x_hat + K (H_t x + v - H_d x_hat)
        a[nt:, nt:] -= k @ h_d_meas
        g = np.zeros((nt + nd, k.shape[1]))
        g[nt:] = k
        p = a @ p @ a.T + g @ r_var @ g.T
        p = 0.5 * (p + p.T)
        after.append(e @ p @ e.T)
    believed_b = [hd @ x @ hd.T for x in pb]
    believed_a = [hd @ x @ hd.T for x in pa]
    return before, after, believed_b, believed_a, gains
