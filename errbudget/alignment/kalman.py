"""Kalman fine alignment with :class:`filterpy.kalman.KalmanFilter`.

Mode and signals
----------------
During fine alignment the instrumented frame is held by its gyros, torqued
with the Earth rate of the known latitude (the vehicle is at rest, so the true
rate of the geographic frame is :math:`\\omega = (\\Omega\\cos L, 0, -\\Omega\\sin L)`);
the gyrocompass coupling is off and the pendulum is used as what the report's
conclusions call it, an accelerometer: its pick-off (the torque needed to hold
it, divided by m g h) reads the tilt of the instrumented frame from the vertical.
With :math:`W = \\omega - \\varepsilon` in eq. 5.41 the misalignment obeys

.. math::

    \\dot c_x = -\\Omega_V c_y + \\varepsilon_x, \\qquad
    \\dot c_y = \\Omega_V c_x + \\Omega_H c_z + \\varepsilon_y, \\qquad
    \\dot c_z = -\\Omega_H c_y + \\varepsilon_z

and the measurement every ``measurement_interval`` is

.. math:: z = (c_x - b_x,\\; c_y - b_y) + v, \\qquad b_i = M_i/(m g h)

(the holding torque over m g h: zero when the frame sits at the pendulum's own
equilibrium c = b; pick-off white noise v; white pendulum torque adds PSD/Δt). States: the three
misalignments plus one state per bias source (drifts, tilt biases). Stationary,
:math:`b` cannot be told from :math:`c_{x,y}` and :math:`\\varepsilon_y` not from
:math:`\\Omega_H c_z`: the filter converges to the classical limits
:math:`\\sigma_{b}` (tilt) and :math:`\\sigma_{\\varepsilon_y}/(\\Omega\\cos L)` (azimuth).

Discretisation is exact (:func:`errbudget.stochastic.discretize.discretize`); updates are
filterpy's Joseph form.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..stochastic.discretize import discretize
from ..stochastic.psd import psd_factor
from ..stochastic.sources import gauss_markov
from ..model.alignment import AlignmentConfig, alignment_sources, config_of

MISALIGNMENTS = ("tilt_x", "tilt_y", "azimuth")


@dataclass(frozen=True)
class AlignmentFilterModel:
    """Discrete model of the fine alignment.

    Attributes
    ----------
    states : tuple of str
        ``tilt_x, tilt_y, azimuth`` then the bias names.
    a, w : numpy.ndarray
        Continuous state matrix (1/s) and noise intensity (state unit^2/s).
    phi, qd : numpy.ndarray
        Transition and process noise over one measurement interval.
    h : numpy.ndarray, shape (2, n)
        Measurement matrix (pendulum tilt x, y).
    r : numpy.ndarray, shape (2, 2)
        Measurement noise covariance, rad^2.
    p0 : numpy.ndarray
        Initial covariance.
    dt : float
        Measurement interval, s.
    """

    states: tuple[str, ...]
    a: np.ndarray
    w: np.ndarray
    phi: np.ndarray
    qd: np.ndarray
    h: np.ndarray
    r: np.ndarray
    p0: np.ndarray
    dt: float


def earth_rate_matrix(latitude: float, rotation_rate: float) -> np.ndarray:
    """:math:`\\dot c = A c` of a frame held at the known Earth rate (report 5.41), 1/s."""
    wh, wv = rotation_rate * math.cos(latitude), rotation_rate * math.sin(latitude)
    return np.array([[0.0, -wv, 0.0], [wv, 0.0, wh], [0.0, -wh, 0.0]])


def filter_model(model, cfg: AlignmentConfig | None = None, *, p0_misalignment=None) -> AlignmentFilterModel:
    """Build the fine-alignment model of ``model``.

    Parameters
    ----------
    model : errbudget.model.parameters.Model
    cfg : AlignmentConfig, optional
        Overrides ``model.extra["alignment"]``.
    p0_misalignment : array_like, shape (3, 3), optional
        Initial covariance of (tilt_x, tilt_y, azimuth), rad^2 (e.g. from the
        coarse alignment); default diagonal from the initial SDs.
    """

    cfg = cfg or config_of(model)
    src = alignment_sources(model)
    nb = len(src.biases)
    n = 3 + nb
    a = np.zeros((n, n)); w = np.zeros((n, n)); h = np.zeros((2, n))
    a[:3, :3] = earth_rate_matrix(model.earth.latitude, model.earth.rotation_rate)
    h[0, 0] = h[1, 1] = 1.0
    w[:3, :3] = src.drift_psd
    for k, bias in enumerate(src.biases):
        i = 3 + k
        if bias.is_drift:
            a[:3, i] = bias.vector            # cdot = c x omega + eps (geographic axes)
        else:
            # the pick-off reads the holding torque / (m g h) = c - M/(m g h): zero at the
            # pendulum's own equilibrium c = b (eq. 1.18), where the classical loop settles
            h["xyz".index(bias.channel[-1]), i] = -1.0
        if math.isfinite(bias.correlation_time):
            a[i, i], w[i, i] = gauss_markov(bias.sd, bias.correlation_time)
        w[i, i] += bias.walk_root_psd**2
    dt = cfg.measurement_interval
    r = np.diag([cfg.pickoff_noise_sd**2 + src.tilt_root_psd[k] ** 2 / dt for k in range(2)])
    p0 = np.zeros((n, n))
    if p0_misalignment is None:
        p0[:3, :3] = np.diag([cfg.initial_tilt_sd**2, cfg.initial_tilt_sd**2, cfg.initial_azimuth_sd**2])
    else:
        p0[:3, :3] = np.asarray(p0_misalignment, dtype=float)
    for k, bias in enumerate(src.biases):
        p0[3 + k, 3 + k] = bias.sd**2
    phi, qd = discretize(a, w, dt)
    return AlignmentFilterModel(MISALIGNMENTS + tuple(b.name for b in src.biases), a, w, phi, qd, h, r, p0, dt)


def make_filter(fm: AlignmentFilterModel):
    """A :class:`filterpy.kalman.KalmanFilter` set up with ``fm`` (state estimate 0)."""
    from filterpy.kalman import KalmanFilter

    n = len(fm.states)
    kf = KalmanFilter(dim_x=n, dim_z=2)
    kf.F = fm.phi.copy()
    kf.Q = fm.qd.copy()
    kf.H = fm.h.copy()
    kf.R = fm.r.copy()
    kf.P = fm.p0.copy()
    kf.x = np.zeros((n, 1))
    return kf


def _check_psd(p: np.ndarray, t: float) -> None:
    """PSD up to rounding, judged on the matrix's own scale (:func:`errbudget.stochastic.psd.psd_factor`)."""

    psd_factor(p, what=f"alignment covariance at t = {t:g} s")


def covariance_history(fm: AlignmentFilterModel, steps: int) -> np.ndarray:
    """Posterior covariances after each of ``steps`` predict-update cycles (Riccati; no data).

    Returns
    -------
    numpy.ndarray, shape (steps + 1, n, n)
        Index 0 is ``p0``; index k the covariance after the k-th measurement, at ``k * dt``.
    """
    kf = make_filter(fm)
    out = np.empty((steps + 1,) + fm.p0.shape)
    out[0] = kf.P
    z = np.zeros((2, 1))
    for k in range(1, steps + 1):
        kf.predict()                       # P = F P F' + Q
        kf.update(z)                       # K = P H' S^-1;  P = (I-KH) P (I-KH)' + K R K'  (Joseph)
        kf.P = 0.5 * (kf.P + kf.P.T)
        out[k] = kf.P
    _check_psd(out[-1], steps * fm.dt)
    return out


@dataclass(frozen=True)
class SimulatedRun:
    """One simulated fine alignment on noisy data.

    Attributes
    ----------
    times_s : numpy.ndarray
        Epochs, s (0, dt, 2 dt …).
    truth, estimate : numpy.ndarray, shape (len(times_s), n)
        True and estimated states (rad, rad/s).
    covariance : numpy.ndarray, shape (len(times_s), n, n)
    innovations : numpy.ndarray, shape (len(times_s) - 1, 2)
        Pendulum tilt innovations, rad.
    innovation_covariances : numpy.ndarray, shape (len(times_s) - 1, 2, 2)
    states : tuple of str
    """

    times_s: np.ndarray
    truth: np.ndarray
    estimate: np.ndarray
    covariance: np.ndarray
    innovations: np.ndarray
    innovation_covariances: np.ndarray
    states: tuple[str, ...]

    def nees(self) -> np.ndarray:
        """Normalised estimation error squared at every epoch (dof = number of states)."""
        e = self.truth - self.estimate
        return np.einsum("ki,kij,kj->k", e, np.linalg.inv(self.covariance), e)

    def nis(self) -> np.ndarray:
        """Normalised innovation squared at every update (dof = 2)."""
        y = self.innovations
        return np.einsum("ki,kij,kj->k", y, np.linalg.inv(self.innovation_covariances), y)


def simulate(fm: AlignmentFilterModel, steps: int, rng: np.random.Generator, *, x0=None) -> SimulatedRun:
    """Simulate the truth and the pendulum samples, and run the filter on them.

    Parameters
    ----------
    fm : AlignmentFilterModel
    steps : int
        Number of measurements.
    rng : numpy.random.Generator
        Source of every random number (seeded by the caller).
    x0 : array_like, optional
        True initial state; default drawn from ``N(0, p0)``.
    """
    n = len(fm.states)
    # the one PSD factor (numerical rank r: r normals a draw)
    sq_p0, sq_q, sq_r = (psd_factor(m, what=f"alignment {name}") for name, m in
                         (("initial covariance", fm.p0), ("process noise", fm.qd), ("pick-off noise", fm.r)))
    x = sq_p0 @ rng.standard_normal(sq_p0.shape[1]) if x0 is None else np.asarray(x0, dtype=float).copy()
    kf = make_filter(fm)
    truth = np.empty((steps + 1, n)); est = np.empty((steps + 1, n)); cov = np.empty((steps + 1, n, n))
    innov = np.empty((steps, 2)); s_cov = np.empty((steps, 2, 2))
    truth[0], est[0], cov[0] = x, kf.x[:, 0], kf.P
    for k in range(1, steps + 1):
        x = fm.phi @ x + sq_q @ rng.standard_normal(sq_q.shape[1])   # x_k = Phi x_k-1 + w
        z = fm.h @ x + sq_r @ rng.standard_normal(sq_r.shape[1])    # z = H x + v
        kf.predict()
        kf.update(z.reshape(2, 1))
        kf.P = 0.5 * (kf.P + kf.P.T)
        truth[k], est[k], cov[k] = x, kf.x[:, 0], kf.P
        innov[k - 1], s_cov[k - 1] = kf.y[:, 0], kf.S
    return SimulatedRun(np.arange(steps + 1) * fm.dt, truth, est, cov, innov, s_cov, fm.states)


@dataclass(frozen=True)
class KalmanResult:
    """The fine alignment's accuracy against time.

    Attributes
    ----------
    times_s : numpy.ndarray
        s.
    std_rad : numpy.ndarray, shape (len(times_s), 3)
        SD of (tilt_x, tilt_y, azimuth), rad.
    final_covariance : numpy.ndarray, shape (3, 3)
        Covariance of the misalignments at the end, rad^2, with its correlations.
    states : tuple of str
    limit_sd_rad : tuple of float
        Classical bias limits (tilt_x, tilt_y, azimuth), rad: sigma(b_x), sigma(b_y) and
        sqrt(sigma(eps_y)^2/(Omega cos L)^2 + sigma(b_x)^2 tan^2 L) (the y-gyro drift and
        the x-tilt seen through the Earth rate).
    """

    times_s: np.ndarray
    std_rad: np.ndarray
    final_covariance: np.ndarray
    states: tuple[str, ...]
    limit_sd_rad: tuple[float, float, float]


def bias_limits(model, fm: AlignmentFilterModel) -> tuple[float, float, float]:
    """Stationary limits of alignment accuracy, rad (see :class:`KalmanResult`)."""
    e = model.earth
    wh = e.rotation_rate * math.cos(e.latitude)
    var = {"tilt_bias_x": 0.0, "tilt_bias_y": 0.0, "drift_y": 0.0}
    p0 = np.diag(fm.p0)
    src = alignment_sources(model)
    for k, bias in enumerate(src.biases):
        if bias.is_drift:
            var["drift_y"] += p0[3 + k] * bias.vector[1] ** 2     # the east component
        else:
            var[bias.channel] += p0[3 + k]
    az = math.sqrt(var["drift_y"] / wh**2 + var["tilt_bias_x"] * math.tan(e.latitude) ** 2)
    return (math.sqrt(var["tilt_bias_x"]), math.sqrt(var["tilt_bias_y"]), az)


def kalman_alignment(model, cfg: AlignmentConfig | None = None, *, p0_misalignment=None) -> KalmanResult:
    """Covariance history of the Kalman fine alignment of ``model`` (no data needed).

    Examples
    --------
    >>> from errbudget.model.parameters import Model
    >>> r = kalman_alignment(Model(name="m", mechanisation="type2"))
    >>> r.std_rad.shape[1]
    3
    """
    cfg = cfg or config_of(model)
    fm = filter_model(model, cfg, p0_misalignment=p0_misalignment)
    hist = covariance_history(fm, cfg.steps)
    std = np.sqrt(np.clip(np.diagonal(hist[:, :3, :3], axis1=1, axis2=2), 0.0, None))
    final = hist[-1][:3, :3].copy()
    return KalmanResult(np.arange(cfg.steps + 1) * fm.dt, std, final, fm.states, bias_limits(model, fm))
