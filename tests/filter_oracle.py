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


# ----------------------------------------------------------------------------- voyages

def van_loan(f, w, dt):
    """Φ = e^{F dt} and Q_d = ∫_0^dt e^{Fs} W e^{Fᵀs} ds by Van Loan's block exponential (1978):
    expm([[-F, W], [0, Fᵀ]] dt) = [[·, Φ⁻¹ Q_d], [0, Φᵀ]]."""
    n = len(f)
    big = np.zeros((2 * n, 2 * n))
    big[:n, :n] = -f
    big[:n, n:] = w
    big[n:, n:] = f.T
    e = scipy.linalg.expm(big * dt)
    phi = e[n:, n:].T
    qd = phi @ e[:n, n:]
    return phi, 0.5 * (qd + qd.T)


def voyage_system(plant, sources, tilt_x0):
    """(F, W, H, P0, J-input columns) on the *whole* plant (no pruning) plus one shaping state per non-white
    source (deterministic → random constant of |value|), for one segment's plant.

    ``tilt_x0`` (n_plant, 3): the initial-tilt states at t = 0; an ``initial_tilt`` source's shaping state u
    realises x = x~ + x0 u, so a jump x+ = (I + J) x of the plant states moves x~ by J x~ + J x0 u: the
    returned dict maps the shaping state's index to x0 (the column J x0 of the jump)."""
    n0 = plant.a.shape[0]
    shaped = [s for s in sources if s.kind != "white"]
    n = n0 + len(shaped)
    f = np.zeros((n, n))
    f[:n0, :n0] = plant.a
    w = np.zeros((n, n))
    h = np.zeros((plant.c.shape[0], n))
    h[:, :n0] = plant.c
    p0 = np.zeros((n, n))
    tilt = {}
    k = n0
    for s in sources:
        j = plant.inputs.index(s.channel)
        b = plant.b[:, j]
        if s.kind == "white":
            w[:n0, :n0] += np.outer(b, b) * s.value**2
            continue
        f[:n0, k] = b
        h[:, k] = plant.d[:, j]
        if s.kind in ("random_constant", "deterministic"):
            p0[k, k] = s.value**2
        elif s.kind == "gauss_markov":
            f[k, k] = -1.0 / s.correlation_time
            w[k, k] = 2.0 * s.value**2 / s.correlation_time
            p0[k, k] = s.value**2
        if s.channel.startswith("initial_tilt_"):
            tilt[k] = tilt_x0[:, "xyz".index(s.channel[-1])]
        k += 1
    return f, w, h, p0, tilt


def voyage_jump(jump, n, tilt):
    """I + J of the whole state: J on the plant states, and J x0 on an initial tilt's shaping state."""
    n0 = jump.shape[0]
    out = np.eye(n)
    out[:n0, :n0] += jump
    for k, x0 in tilt.items():
        out[:n0, k] += jump @ x0
    return out


def voyage_filter(pieces, truth_sources, design_sources, tilt_x0, fix_times, rows, r_var, until):
    """The actual and believed output-error covariances of a filter on a voyage, before and after each fix.

    Per segment of ``pieces`` (each with its plant and jump), the truth and the design model as
    :func:`voyage_system`; the design's Riccati recursion in Joseph form with the gains K; the actual error
    of [x, x̂] (truth state, design estimate) in the covariance form

        P = M P Mᵀ + blockdiag(Q_t, 0)                      between events, M = blockdiag(Φ_t, Φ_d)
        P = A P Aᵀ + g r gᵀ, A = [[I, 0], [K h_t, I − K h_d]], g = [0; K]     at a scalar fix
        P = Jb P Jbᵀ, Jb = blockdiag(I + J_t, I + J_d)       at a segment's end with a change of velocity

    and the error y − ŷ = [H_t, −H_d] [x; x̂]. ``rows``: the output indices each fix measures (one scalar
    update each, noise variance ``r_var`` rad²). Returns {(time, phase): (actual (p, p), believed (p, p))}
    for phase "before"/"after" at each fix time and "" at ``until`` (unless a fix is taken then).
    """
    truth = [voyage_system(p.plant, truth_sources, tilt_x0) for p in pieces]
    design = [voyage_system(p.plant, design_sources, tilt_x0) for p in pieces]
    nt, nd = len(truth[0][0]), len(design[0][0])
    pd = design[0][3].copy()
    pa = scipy.linalg.block_diag(truth[0][3], np.zeros((nd, nd)))
    ends = [p.segment.end for p in pieces[:-1]]
    events = sorted(set(ends) | set(fix_times) | {until})
    out = {}
    seg, last = 0, 0.0
    for t in events:
        ft, wt, ht, _, tilt_t = truth[seg]
        fd, wd, hd, _, tilt_d = design[seg]
        dt = t - last
        if dt > 0:
            phit, qdt = van_loan(ft, wt, dt)
            phid, qdd = van_loan(fd, wd, dt)
            pd = phid @ pd @ phid.T + qdd                            # P- = Phi P Phi' + Qd
            m = scipy.linalg.block_diag(phit, phid)
            pa = m @ pa @ m.T + scipy.linalg.block_diag(qdt, np.zeros((nd, nd)))
            last = t
        e = np.hstack([ht, -hd])
        if t in fix_times:
            out[(t, "before")] = (e @ pa @ e.T, hd @ pd @ hd.T)
            for i in rows:
                hdi, hti = hd[i], ht[i]
                s = hdi @ pd @ hdi + r_var
                k = pd @ hdi / s                                     # K = P- h' / (h P- h' + r)
                ikh = np.eye(nd) - np.outer(k, hdi)
                pd = ikh @ pd @ ikh.T + r_var * np.outer(k, k)       # Joseph form
                a = np.eye(nt + nd)
                a[nt:, :nt] = np.outer(k, hti)
                a[nt:, nt:] -= np.outer(k, hdi)
                g = np.zeros(nt + nd)
                g[nt:] = k
                pa = a @ pa @ a.T + r_var * np.outer(g, g)
            out[(t, "after")] = (e @ pa @ e.T, hd @ pd @ hd.T)
        if t == until and t not in fix_times:
            out[(t, "")] = (e @ pa @ e.T, hd @ pd @ hd.T)
        if seg < len(ends) and t == ends[seg]:
            if pieces[seg].jump is not None:
                jt = voyage_jump(pieces[seg].jump, nt, tilt_t)
                jd = voyage_jump(pieces[seg].jump, nd, tilt_d)
                pd = jd @ pd @ jd.T
                jb = scipy.linalg.block_diag(jt, jd)
                pa = jb @ pa @ jb.T
            seg += 1
    return out


_VL_CACHE: dict = {}


def _van_loan_cached(f, w, dt):
    key = (f.tobytes(), w.tobytes(), float(dt))
    if key not in _VL_CACHE:
        _VL_CACHE[key] = van_loan(f, w, dt)
    return _VL_CACHE[key]


def voyage_filter_records(pieces, truth_sources, design_sources, tilt_x0, fix_times, rows, r_var, queries):
    """The actual output-error covariance of a filter on a voyage at each of ``queries`` (s, increasing),
    as :func:`voyage_filter`'s recursion: a list of (time, (p, p) covariance) with, at a query time that is
    a fix time or a segment end, the value before the fix's update (and the jump) and the one after both.
    The query times cut the segments' steps (each step exact: Van Loan, cached per step length)."""
    truth = [voyage_system(p.plant, truth_sources, tilt_x0) for p in pieces]
    design = [voyage_system(p.plant, design_sources, tilt_x0) for p in pieces]
    nt, nd = len(truth[0][0]), len(design[0][0])
    pd = design[0][3].copy()
    pa = scipy.linalg.block_diag(truth[0][3], np.zeros((nd, nd)))
    until = float(queries[-1])
    ends = [p.segment.end for p in pieces[:-1] if p.segment.end < until]
    fixes = {float(t) for t in fix_times if t <= until}
    asked = {float(t) for t in queries}
    out = []
    seg, last = 0, 0.0
    for t in sorted(set(ends) | fixes | asked):
        ft, wt, ht, _, tilt_t = truth[seg]
        fd, wd, hd, _, tilt_d = design[seg]
        dt = t - last
        if dt > 0:
            phit, qdt = _van_loan_cached(ft, wt, dt)
            phid, qdd = _van_loan_cached(fd, wd, dt)
            pd = phid @ pd @ phid.T + qdd                            # P- = Phi P Phi' + Qd
            m = scipy.linalg.block_diag(phit, phid)
            pa = m @ pa @ m.T + scipy.linalg.block_diag(qdt, np.zeros((nd, nd)))
            last = t
        e = np.hstack([ht, -hd])
        if t in asked:
            out.append((t, e @ pa @ e.T))
        if t in fixes:
            for i in rows:
                hdi, hti = hd[i], ht[i]
                s = hdi @ pd @ hdi + r_var
                k = pd @ hdi / s                                     # K = P- h' / (h P- h' + r)
                ikh = np.eye(nd) - np.outer(k, hdi)
                pd = ikh @ pd @ ikh.T + r_var * np.outer(k, k)       # Joseph form
                a = np.eye(nt + nd)
                a[nt:, :nt] = np.outer(k, hti)
                a[nt:, nt:] -= np.outer(k, hdi)
                g = np.zeros(nt + nd)
                g[nt:] = k
                pa = a @ pa @ a.T + r_var * np.outer(g, g)
        if seg < len(ends) and t == ends[seg]:
            if pieces[seg].jump is not None:
                jt = voyage_jump(pieces[seg].jump, nt, tilt_t)
                jd = voyage_jump(pieces[seg].jump, nd, tilt_d)
                pd = jd @ pd @ jd.T
                jb = scipy.linalg.block_diag(jt, jd)
                pa = jb @ pa @ jb.T
            seg += 1
        if t in asked and (t in fixes or t in ends) and t < until:
            ft, wt, ht, _, _ = truth[seg]
            fd, wd, hd, _, _ = design[seg]
            out.append((t, np.hstack([ht, -hd]) @ pa @ np.hstack([ht, -hd]).T))   # the right limit
    return out


def constant_input_states(plant, channel: str, value: float, t: float) -> np.ndarray:
    """x(t) of ``plant`` for a constant input ``value`` on ``channel`` from x(0) = 0: the last column of
    expm([[A, b], [0, 0]] t) (scipy's expm) times ``value``."""
    n = plant.a.shape[0]
    j = plant.inputs.index(channel)
    aug = np.zeros((n + 1, n + 1))
    aug[:n, :n] = plant.a
    aug[:n, n] = plant.b[:, j]
    return scipy.linalg.expm(aug * t)[:n, n] * value
