"""The report's gyrocompass loop (section 5.5): levelling by the pendulum, north by S_z.

Equations (report 5.41-5.43, 5.51-5.54, type 2, stationary or moving along the
meridian at constant height with latitude rate :math:`\\dot L`; x north, y east,
z down; :math:`\\Omega_H = \\Omega\\cos L`, :math:`\\Omega_V = \\Omega\\sin L`,
:math:`\\omega_s^2 = g/r`). The instrumented frame rotates at (5.41)

.. math::

    W_x &= \\Omega_H + c_z\\dot L - c_y\\Omega_V - \\dot c_x \\\\
    W_y &= c_z\\Omega_H - \\dot L + c_x\\Omega_V - \\dot c_y \\\\
    W_z &= -c_y\\Omega_H - c_x\\dot L - \\Omega_V - \\dot c_z

and the gyros read :math:`\\varphi = W + \\varepsilon` (drift :math:`\\varepsilon`, rad/s).
With the rate errors :math:`e_i = \\varphi_i - \\omega_{Ii}` and their filtered
values :math:`s_i = F(D) e_i`, :math:`F(D) = 1/(1 + \\tau D)`, the levelling loops
(5.42, 5.53) and the azimuth drive (5.51, 5.54) are

.. math::

    \\dot s_x &= \\omega_s^2 (c_x - b_x) - \\tan L\\,(\\Omega_H e_y - \\dot L e_x) \\\\
    \\dot s_y &= \\omega_s^2 (c_y - b_y) - 2\\Omega_V e_x \\\\
    \\dot c_z &= -\\Omega_H c_y - c_x\\dot L + e_x\\tan L - S_z e_y + S_z\\dot L + \\varepsilon_z

where :math:`b_i = M_i/(m g h)` is a pendulum torque bias as a tilt (eq. 1.18).
States ``(c_x, s_x, c_y, s_y, c_z)``; the equations are implicit in
:math:`\\dot c` and are solved for the state derivative (:func:`loop_matrices`).

``couplings="report"`` keeps only what the report's determinant keeps: c_x
decoupled, no centripetal terms and no :math:`e_x` in the azimuth drive except
the drift. Its characteristic polynomial is then the report's determinant

.. math::

    \\det\\begin{pmatrix} D^2F + g/R & -DF\\Omega_H \\\\ -S_zD + \\Omega_H & D + S_z\\Omega_H \\end{pmatrix}
    (1 + \\tau D) = D^3 + \\tau\\omega_s^2 D^2 + (\\omega_s^2 + \\Omega_H^2 + \\tau\\omega_s^2 S_z\\Omega_H) D
    + \\omega_s^2 S_z \\Omega_H

times the x loop's :math:`D^2 + \\tau\\omega_s^2 D + \\omega_s^2`. With F = 1 (tau = 0)
the cubic has no :math:`D^2` term: the loop is unstable for every S_z > 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import ModelError, NumericalError
from ..stochastic.propagation import MIN_UNIFORM_RUN, discrete_step, factor_step, propagate_uniform
from ..stochastic.psd import psd_factor
from ..stochastic.sources import gauss_markov
from ..model.alignment import CHANNELS, AlignmentConfig, alignment_sources, config_of

#: Loop state names.
LOOP_STATES = ("c_x", "s_x", "c_y", "s_y", "c_z")
#: Loop inputs: drifts (rad/s), tilt biases (rad), latitude rate (rad/s).
LOOP_INPUTS = ("drift_x", "drift_y", "drift_z", "tilt_bias_x", "tilt_bias_y", "latitude_rate")
#: Outputs (rad).
OUTPUTS = ("tilt_x", "tilt_y", "azimuth")
_OUT_IDX = (0, 2, 4)


def loop_matrices(*, latitude: float, rotation_rate: float, gravity: float, radius: float,
                  coupling: float, tau: float, couplings: str = "exact", north_velocity: float = 0.0,
                  damp_x: bool = True, drive: str = "z") -> tuple[np.ndarray, np.ndarray]:
    """State and input matrices of the gyrocompass loop.

    Parameters
    ----------
    latitude : float
        L, rad.
    rotation_rate : float
        Omega, rad/s.
    gravity, radius : float
        g, m/s^2, and r, m.
    coupling : float
        S_z, dimensionless.
    tau : float
        Damping time constant of F(D) = 1/(1 + tau D), s (0: F = 1).
    couplings : {"exact", "report"}
        Every first-order term, or only those of the report's determinant.
    north_velocity : float
        Constant northward velocity v, m/s (L' = v / r); enters products c L'.
    damp_x : bool
        Put F(D) in the x loop as well (the report damps only the y loop; its
        example has c_x = 0). Without it the x loop is an undamped Schuler loop.
    drive : {"z", "polar"}
        ``"z"``: type 2, the z-axis integrating drive is commanded with
        :math:`-\\varphi_x \\tan L + S_z \\varphi_y` (5.51). ``"polar"``: the type-1
        analogue, the polar-axis drive turns at :math:`\\Omega - \\operatorname{sgn}(L) S_p \\varphi_y`
        (``coupling`` is S_p; the sign makes S_p > 0 north-seeking in either
        hemisphere). Its down component gives
        :math:`\\dot c_z = -\\Omega_H c_y - c_x \\dot L - S_p |\\sin L|\\,(e_y - \\dot L) + \\varepsilon_z`:
        the type-2 loop with :math:`S_z = S_p |\\sin L|` and no x-gyro term. (With the
        report's northern sign south of the equator, S_z = S_p sin L < 0 and the loop
        is unstable for every S_p > 0.)

    Returns
    -------
    a : numpy.ndarray, shape (5, 5)
        1/s, states :data:`LOOP_STATES`.
    b : numpy.ndarray, shape (5, 6)
        Inputs :data:`LOOP_INPUTS`.
    """
    if drive not in ("z", "polar"):
        raise ModelError(f"expected drive 'z' or 'polar', found {drive!r}", field="drive")
    if couplings not in ("exact", "report"):
        raise ModelError(f"expected couplings 'exact' or 'report', found {couplings!r}", field="alignment.couplings")
    X = 1.0 if couplings == "exact" else 0.0
    wh, wv = rotation_rate * math.cos(latitude), rotation_rate * math.sin(latitude)
    ws2 = gravity / radius
    tl = math.tan(latitude)
    ld = north_velocity / radius
    tx = tau if damp_x else 0.0
    n, m = 5, 6
    cx, sx, cy, sy, cz = range(5)
    ex_, ey_, ez_, bx_, by_, ld_ = range(6)

    def lin():
        return [np.zeros(n), np.zeros(n), np.zeros(m)]  # coefficients of xdot, x, u

    # e_x = c_z L' - c_y Omega_V - cdot_x + eps_x      (rate error of the x gyro, 5.41)
    ex = lin(); ex[0][cx] = -1; ex[1][cz] = X * ld; ex[1][cy] = -X * wv; ex[2][ex_] = 1
    # e_y = c_z Omega_H + c_x Omega_V - cdot_y + eps_y
    ey = lin(); ey[0][cy] = -1; ey[1][cz] = wh; ey[1][cx] = X * wv; ey[2][ey_] = 1
    M = np.zeros((n, n)); P = np.zeros((n, n)); Q = np.zeros((n, m))

    def add(row, expr, k):
        M[row] += k * expr[0]; P[row] += k * expr[1]; Q[row] += k * expr[2]

    # row 0:  tau sdot_x + s_x - e_x = 0                 (s_x = F(D) e_x)
    M[0, sx] = tx; P[0, sx] = 1; add(0, ex, -1)
    # row 1:  sdot_x - ws2 c_x + X tanL (Omega_H e_y - L' e_x) + ws2 b_x = 0     (5.42, first row)
    M[1, sx] = 1; P[1, cx] = -ws2; Q[1, bx_] = ws2; add(1, ey, X * tl * wh); add(1, ex, -X * tl * ld)
    # row 2:  tau sdot_y + s_y - e_y = 0
    M[2, sy] = tau; P[2, sy] = 1; add(2, ey, -1)
    # row 3:  sdot_y - ws2 c_y + X 2 Omega_V e_x + ws2 b_y = 0                  (5.42 second row, 5.53)
    M[3, sy] = 1; P[3, cy] = -ws2; Q[3, by_] = ws2; add(3, ex, 2 * X * wv)
    # row 4:  cdot_z + Omega_H c_y + X c_x L' - tanL e_x + S_z e_y - S_z L' - eps_z = 0   (5.51, 5.54)
    if drive == "z":
        M[4, cz] = 1; P[4, cy] = wh; P[4, cx] = X * ld; add(4, ex, -X * tl); Q[4, ex_] += -(1 - X) * tl
        add(4, ey, coupling); Q[4, ld_] = -coupling; Q[4, ez_] = -1
    else:
        # type 1: cdot_z + Omega_H c_y + X c_x L' + S_p |sinL| (e_y - L') - eps_z = 0   (polar-axis drive)
        sp = polar_coupling(coupling, latitude)
        M[4, cz] = 1; P[4, cy] = wh; P[4, cx] = X * ld
        add(4, ey, sp); Q[4, ld_] = -sp; Q[4, ez_] = -1
    a = -np.linalg.solve(M, P)
    b = -np.linalg.solve(M, Q)
    return a, b


def report_polynomial(*, latitude: float, rotation_rate: float, gravity: float, radius: float,
                      coupling: float, tau: float) -> np.ndarray:
    """The report's determinant (section 5.5) times (1 + tau D), highest power first, 1/s^k.

    .. math:: D^3 + \\tau\\omega_s^2 D^2 + (\\omega_s^2 + \\Omega_H^2 + \\tau\\omega_s^2 S_z\\Omega_H) D
              + \\omega_s^2 S_z\\Omega_H
    """
    wh = rotation_rate * math.cos(latitude)
    ws2 = gravity / radius
    return np.array([1.0, tau * ws2, ws2 + wh**2 + tau * ws2 * coupling * wh, ws2 * coupling * wh])


def drive_of(model) -> str:
    """``"polar"`` for type-1 mechanisations (polar-axis drive), ``"z"`` for type 2."""
    return "polar" if str(model.mechanisation).startswith("type1") else "z"


def polar_coupling(s_p: float, latitude: float) -> float:
    """The z coupling S_p |sin L| of type 1's polar-axis drive, dimensionless (latitude in rad): the
    report's S_p sin L north of the equator, and north-seeking south of it too (docs/alignment.md)."""
    return s_p * abs(math.sin(latitude))


def effective_coupling(model, cfg: AlignmentConfig) -> float:
    """S_z of the report's determinant: S_z itself (type 2) or S_p |sin L| (type 1, north-seeking in
    either hemisphere: :func:`loop_matrices`)."""
    if drive_of(model) == "polar":
        return polar_coupling(cfg.gyrocompass_coupling, model.earth.latitude)
    return cfg.gyrocompass_coupling


def _model_args(model, cfg: AlignmentConfig) -> dict:
    e = model.earth
    return dict(latitude=e.latitude, rotation_rate=e.rotation_rate, gravity=e.gravity, radius=e.radius,
                coupling=cfg.gyrocompass_coupling, tau=cfg.damping_time_constant)


@dataclass(frozen=True)
class SourceResponse:
    """Steady-state misalignment caused by one bias at its SD.

    Attributes
    ----------
    name, channel : str
        Source name and alignment channel (``drift_y`` …).
    steady_rad : tuple of float
        (tilt_x, tilt_y, azimuth) at rest, rad, for the bias at +1 SD.
    sd_at_duration_rad : tuple of float
        SD of (tilt_x, tilt_y, azimuth) at the end of the alignment from this
        source alone (no initial misalignment), rad.
    """

    name: str
    channel: str
    steady_rad: tuple[float, float, float]
    sd_at_duration_rad: tuple[float, float, float] = (math.nan, math.nan, math.nan)


@dataclass(frozen=True)
class ClassicalResult:
    """The classical gyrocompass loop of one model.

    Attributes
    ----------
    couplings : str
        ``"exact"`` or ``"report"``.
    drive : str
        ``"z"`` (type 2, eq. 5.51) or ``"polar"`` (type-1 analogue).
    effective_coupling : float
        S_z of the report's determinant (S_p |sin L| for the polar drive), dimensionless.
    polynomial : numpy.ndarray
        Characteristic polynomial of the loop (degree 5), highest power first.
    report_polynomial : numpy.ndarray
        The report's determinant cubic (y-z loop), highest power first.
    poles : numpy.ndarray
        Complex poles, 1/s, sorted by real part.
    report_poles : numpy.ndarray
        Roots of ``report_polynomial``, 1/s.
    stable : bool
        Every pole strictly in the left half-plane.
    stability : str
        One-line verdict (stable / marginal / unstable, and why).
    time_constants : numpy.ndarray
        1/|Re p| of each pole, s (inf for a pole on the imaginary axis).
    responses : tuple of SourceResponse
        Steady-state effect of each bias at rest (empty when not stable).
    steady_sd_rad : tuple of float
        Bias-limited steady-state SD of (tilt_x, tilt_y, azimuth), rad (nan if unstable).
    azimuth_per_north_velocity : float
        Steady azimuth error per m/s of constant northward velocity, rad/(m/s)
        (about 1/(r Omega cos L), the gyrocompass speed error).
    times_s : numpy.ndarray
        Times of ``std_rad``, s.
    std_rad : numpy.ndarray, shape (len(times_s), 3)
        SD of (tilt_x, tilt_y, azimuth) against time, from the initial SDs and all sources.
    settling_time_s : float
        First time the azimuth SD is within 10 % of ``steady_sd_rad[2]`` for good (nan if never).
    long_times_s, long_std_rad : numpy.ndarray
        The SD history on the longer grid used for the settling time (10 slowest
        time constants; empty when the loop is not stable).
    """

    couplings: str
    drive: str
    effective_coupling: float
    polynomial: np.ndarray
    report_polynomial: np.ndarray
    poles: np.ndarray
    report_poles: np.ndarray
    stable: bool
    stability: str
    time_constants: np.ndarray
    responses: tuple[SourceResponse, ...]
    steady_sd_rad: tuple[float, float, float]
    azimuth_per_north_velocity: float
    times_s: np.ndarray
    std_rad: np.ndarray
    settling_time_s: float
    long_times_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    long_std_rad: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))


def _sorted(ev: np.ndarray) -> np.ndarray:
    return ev[np.lexsort((ev.imag, ev.real))]


def stability_verdict(poles: np.ndarray) -> tuple[bool, str]:
    """``(stable, text)`` for a set of poles (1/s)."""
    scale = max(float(np.max(np.abs(poles))), 1e-30)
    worst = poles[np.argmax(poles.real)]
    if worst.real < -1e-9 * scale:
        return True, f"stable: slowest pole {worst.real:+.4g}{worst.imag:+.4g}j 1/s (time constant {-1/worst.real:.4g} s)"
    if worst.real <= 1e-9 * scale:
        return False, f"marginal: pole {worst.real:+.3g}{worst.imag:+.3g}j 1/s on the imaginary axis"
    return False, (f"unstable: pole {worst.real:+.4g}{worst.imag:+.4g}j 1/s in the right half-plane "
                   f"(growth time {1/worst.real:.4g} s)")


def _input_column(b: np.ndarray, bias) -> np.ndarray:
    """The column of ``b`` (inputs :data:`LOOP_INPUTS`) through which ``bias`` acts."""
    if bias.is_drift:
        return b[:, :3] @ np.asarray(bias.vector)
    return b[:, CHANNELS.index(bias.channel)]


def augmented_system(model, cfg: AlignmentConfig | None = None, *, couplings: str | None = None,
                     only: str | None = None):
    """Loop plus bias states: ``(a, w, p0, bias_names, sources)`` of the classical alignment.

    The initial loop state has the initial misalignment SDs of ``cfg`` and the
    filtered rate errors ``s`` that a loop at rest with that misalignment shows
    (``s = e`` with ``cdot = 0``). With ``only`` (a bias name, ``"initial"``,
    ``"drift noise"`` or ``"tilt noise"``) every other contribution is zeroed,
    for the response to one source.
    """
    cfg = cfg or config_of(model)
    couplings = couplings or cfg.couplings
    src = alignment_sources(model)
    a, b = loop_matrices(**_model_args(model, cfg), couplings=couplings, drive=drive_of(model))
    nb = len(src.biases)
    n = 5 + nb
    A = np.zeros((n, n)); W = np.zeros((n, n))
    A[:5, :5] = a
    for k, bias in enumerate(src.biases):
        A[:5, 5 + k] = _input_column(b, bias)
        if math.isfinite(bias.correlation_time):
            A[5 + k, 5 + k], W[5 + k, 5 + k] = gauss_markov(bias.sd, bias.correlation_time)
        W[5 + k, 5 + k] += bias.walk_root_psd**2
    if only is None or only == "drift noise":
        W[:5, :5] += b[:, :3] @ src.drift_psd @ b[:, :3].T
    if only is None or only == "tilt noise":
        for k, psd in enumerate(src.tilt_root_psd):
            W[:5, :5] += psd**2 * np.outer(b[:, 3 + k], b[:, 3 + k])
    if only is not None:
        for k, bias in enumerate(src.biases):
            if bias.name != only:
                W[5 + k, 5 + k] = 0.0
    # initial state: (c, biases) -> (c_x, s_x, c_y, s_y, c_z, biases)
    e = model.earth
    wh, wv = e.rotation_rate * math.cos(e.latitude), e.rotation_rate * math.sin(e.latitude)
    X = 1.0 if couplings == "exact" else 0.0
    J = np.zeros((n, 3 + nb))
    J[0, 0] = J[2, 1] = J[4, 2] = 1.0
    J[1, 1] = -X * wv                    # s_x = e_x = -c_y Omega_V + eps_x
    J[3, 2] = wh; J[3, 0] = X * wv       # s_y = e_y = c_z Omega_H + c_x Omega_V + eps_y
    for k, bias in enumerate(src.biases):
        J[5 + k, 3 + k] = 1.0
        if bias.is_drift:
            J[1, 3 + k] = bias.vector[0]
            J[3, 3 + k] = bias.vector[1]
    init = 1.0 if only in (None, "initial") else 0.0
    p0c = np.diag([init * cfg.initial_tilt_sd**2, init * cfg.initial_tilt_sd**2, init * cfg.initial_azimuth_sd**2]
                  + [bb.sd**2 if only in (None, bb.name) else 0.0 for bb in src.biases])
    return A, W, J @ p0c @ J.T, tuple(bb.name for bb in src.biases), src


def propagate_sd(a, w, p0, times, out_idx=_OUT_IDX) -> np.ndarray:
    """SD of the states ``out_idx`` at ``times`` (uniform or not), by exact discretisation.

    The covariance is carried as a factor, P = S Sᵀ (:func:`errbudget.stochastic.propagation.factor_step`),
    so an SD is a root of a sum of squares and cannot go negative by rounding. Steps are rounded to 1 ns;
    a uniform grid (equal steps after that rounding, at least
    :data:`~errbudget.stochastic.propagation.MIN_UNIFORM_RUN` times) is propagated as the engine
    propagates one, as sums of squared responses without a QR per step
    (:func:`errbudget.stochastic.propagation.propagate_uniform`). An unstable loop is propagated too
    (its SD is reported, not refused), up to an overflow.
    """

    what = "classical loop covariance"
    s = psd_factor(p0, what=f"{what}: initial covariance")   # an unstable loop is reported, not refused
    times = np.asarray(times, dtype=float)
    sel = list(out_idx)
    dts = np.round(np.diff(times, prepend=0.0), 9)
    if times.size >= MIN_UNIFORM_RUN and dts[1] > 0 and np.all(dts[1:] == dts[1]) and dts[0] in (0.0, dts[1]):
        z = np.hstack([np.zeros((a.shape[0], 1)), s])          # [mean 0, S0]
        pr = propagate_uniform(a, w, np.eye(a.shape[0])[sel], z, times, dts, what)
        return np.sqrt(np.einsum("tii->ti", pr.cov))
    t_prev = 0.0
    out = np.empty((len(times), len(out_idx)))
    for i, t in enumerate(times):
        dt = round(float(t) - t_prev, 9)
        if dt > 0:
            step = discrete_step(a, w, dt, what=what)
            s = factor_step(step.phi, s, step.qd_factor)     # S S' = Phi P Phi' + Qd
        t_prev = float(t)
        if not np.all(np.isfinite(s)):
            raise NumericalError(f"{what} overflowed at t = {t:g} s; expected a stable loop")
        out[i] = np.sqrt(np.sum(s[sel] ** 2, axis=1))       # sd_i = ||row i of S||
    return out


def classical_loop(model, cfg: AlignmentConfig | None = None, *, times=None, couplings: str | None = None,
                   horizon: float | None = None) -> ClassicalResult:
    """Poles, steady-state errors and SD history of the report's gyrocompass loop.

    Parameters
    ----------
    model : errbudget.model.parameters.Model
        Earth, pendulum and sources; the ``[alignment]`` section (or defaults).
    cfg : AlignmentConfig, optional
        Overrides ``model.extra["alignment"]``.
    times : array_like, optional
        Times of the SD history, s; default ``cfg.duration`` split in ``measurement_interval`` steps
        (at most 1000 points).
    couplings : {"exact", "report"}, optional
        Overrides ``cfg.couplings``.
    horizon : float, optional
        How far to look for the settling time, s; default 10 slowest time constants (at least duration).

    Returns
    -------
    ClassicalResult
    """
    cfg = cfg or config_of(model)
    couplings = couplings or cfg.couplings
    args = _model_args(model, cfg)
    a, b = loop_matrices(**args, couplings=couplings, drive=drive_of(model))
    poles = _sorted(np.linalg.eigvals(a))
    rep = report_polynomial(**{**args, "coupling": effective_coupling(model, cfg)})
    rep_poles = _sorted(np.roots(rep))
    stable, verdict = stability_verdict(poles)
    with np.errstate(divide="ignore"):
        tcs = 1.0 / np.abs(poles.real)
    A, W, P0, names, src = augmented_system(model, cfg, couplings=couplings)
    if times is None:
        steps = min(cfg.steps, 1000)
        times = np.linspace(0.0, cfg.duration, steps + 1)
    times = np.asarray(times, dtype=float)
    std = propagate_sd(A, W, P0, times)
    responses: list[SourceResponse] = []
    steady = (math.nan,) * 3
    az_per_v = math.nan
    settle = math.nan
    grid, long_std = np.zeros(0), np.zeros((0, 3))
    if stable:
        gain = -np.linalg.solve(a, b)[list(_OUT_IDX)]       # x_ss = -A^-1 B u
        var = np.zeros(3)
        end = [0.0, cfg.duration]
        for bias in src.biases:
            col = _input_column(gain, bias) * bias.sd
            Ak, Wk, P0k, _, _ = augmented_system(model, cfg, couplings=couplings, only=bias.name)
            at_end = propagate_sd(Ak, Wk, P0k, end)[-1]
            responses.append(SourceResponse(bias.name, bias.channel, tuple(float(v) for v in col),
                                            tuple(float(v) for v in at_end)))
            var += col**2
        for label, present in (("drift noise", np.any(src.drift_psd)), ("tilt noise", any(src.tilt_root_psd))):
            if present:    # white noise: no steady state of its own in the bias-limited sense
                Ak, Wk, P0k, _, _ = augmented_system(model, cfg, couplings=couplings, only=label)
                at_end = propagate_sd(Ak, Wk, P0k, end)[-1]
                responses.append(SourceResponse(f"white {label}", label.replace(" ", "_"), (0.0, 0.0, 0.0),
                                                tuple(float(v) for v in at_end)))
        steady = tuple(float(v) for v in np.sqrt(var))
        v_probe = 1.0
        av, bv = loop_matrices(**args, couplings=couplings, north_velocity=v_probe, drive=drive_of(model))
        u = np.zeros(6); u[5] = v_probe / model.earth.radius
        az_per_v = float(-np.linalg.solve(av, bv @ u)[4] / v_probe)
        slow = float(np.max(tcs[np.isfinite(tcs)])) if np.any(np.isfinite(tcs)) else cfg.duration
        hor = horizon or max(cfg.duration, 10.0 * slow)
        grid = np.linspace(0.0, hor, 2001)
        long_std = propagate_sd(A, W, P0, grid)
        sd_long = long_std[:, 2]
        target = 1.1 * steady[2]
        outside = np.nonzero(sd_long > target)[0]
        if outside.size == 0:
            settle = 0.0
        elif outside[-1] < len(grid) - 1:
            settle = float(grid[outside[-1] + 1])
    return ClassicalResult(couplings=couplings, drive=drive_of(model),
                           effective_coupling=effective_coupling(model, cfg), polynomial=np.real(np.poly(a)), report_polynomial=rep,
                           poles=poles, report_poles=rep_poles, stable=stable, stability=verdict,
                           time_constants=tcs, responses=tuple(responses), steady_sd_rad=steady,
                           azimuth_per_north_velocity=az_per_v, times_s=times, std_rad=std,
                           settling_time_s=settle, long_times_s=grid, long_std_rad=long_std)
