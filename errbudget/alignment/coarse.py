"""Nonlinear coarse alignment with gtsam: attitude from gravity and Earth-rate directions.

Over a window of length T the vehicle is at rest with its instrumented frame
in any attitude (any azimuth, 180 deg included). Two directions are measured in
instrumented axes:

* gravity, by the pendulum pick-offs (the pendulum is the only gravity sensor:
  the system has no accelerometers) — down, :math:`n_g = (0, 0, 1)` in the
  geographic frame; SD per tangent axis
  :math:`\\sigma_g^2 = \\sigma_{pick}^2/N + \\sigma_b^2` (N samples, tilt bias b);
* the Earth rate, by the three gyros averaged over T —
  :math:`n_\\omega = (\\cos L, 0, -\\sin L)`; SD per tangent axis
  :math:`\\sigma_\\omega = \\sqrt{\\sigma_\\varepsilon^2 + N_{ARW}^2/T}\\,/\\,\\Omega`.

The attitude :math:`{}^nR_b` (instrumented to geographic, a ``gtsam.Rot3``) is the
maximum-likelihood solution of two ``gtsam.AttitudeFactorRot3`` factors
(error = angle between :math:`{}^nR_b\\, b` and :math:`n`), solved by
Levenberg-Marquardt from four initial azimuths (0, 90, 180, 270 deg; the best
is kept — Gauss-Newton started exactly opposite the truth sits on a saddle);
the covariance is ``gtsam.Marginals`` (tangent space, instrumented axes),
rotated to geographic axes for the hand-over:

.. math:: {}^nR_b^{true} = {}^n\\hat R_b\\,\\mathrm{Exp}(\\delta), \\qquad
          c = -{}^n\\hat R_b\\,\\delta, \\qquad P_c = \\hat R\\,\\Sigma_\\delta \\hat R^T

(report 5.4: the small-angle matrix from instrumented to geographic axes is
:math:`I - [c\\times]`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import NumericalError
from ..plant.kinematics import polar_axes
from .kalman import kalman_alignment
from ..model.alignment import AlignmentConfig, alignment_sources, config_of

DOWN = np.array([0.0, 0.0, 1.0])

#: The factor-graph error (½ Σ of the squared normalised residuals) above which the four level starts
#: are taken to have stopped on a false minimum and the TRIAD attitude is tried as a fifth start. At the
#: maximum-likelihood attitude the error is ½ χ² with one degree of freedom (four residuals, three angles
#: fitted): 50 is ½ χ²₁ = 100, a chance of about 2e-23 for a correct fit.
RESTART_ERROR = 50.0


def earth_rate_direction(latitude: float) -> np.ndarray:
    """Unit Earth-rate vector in geographic axes (x north, y east, z down): ``(cos L, 0, -sin L)``.

    The polar axis z_Π of the plant's polar frame (:func:`errbudget.plant.kinematics.polar_axes`).
    """
    return polar_axes(latitude)[:, 2]


@dataclass(frozen=True)
class CoarseMeasurements:
    """Window averages in instrumented axes.

    Attributes
    ----------
    gravity_direction : numpy.ndarray, shape (3,)
        Unit vector of the measured down direction (pendulum).
    earth_rate : numpy.ndarray, shape (3,)
        Mean gyro output, rad/s.
    gravity_sd : float
        SD of the gravity direction per tangent axis, rad.
    earth_rate_sd : float
        SD of the Earth-rate direction per tangent axis, rad.
    """

    gravity_direction: np.ndarray
    earth_rate: np.ndarray
    gravity_sd: float
    earth_rate_sd: float


@dataclass(frozen=True)
class CoarseResult:
    """The coarse alignment.

    Attributes
    ----------
    rotation : numpy.ndarray, shape (3, 3)
        Estimated instrumented-to-geographic rotation.
    yaw_rad : float
        Its azimuth (rotation about down), rad.
    misalignment_rad : numpy.ndarray, shape (3,)
        Estimated c = -Log(R) (tilt_x, tilt_y, azimuth for small angles), rad.
    covariance : numpy.ndarray, shape (3, 3)
        Covariance of the residual misalignment after resetting the frame by
        ``rotation``, geographic axes, rad^2 (the hand-over to the fine filter).
    tangent_covariance : numpy.ndarray, shape (3, 3)
        gtsam's marginal covariance of the Rot3 (instrumented axes), rad^2.
    error : float
        Final factor-graph error (half the sum of squared whitened residuals).
    """

    rotation: np.ndarray
    yaw_rad: float
    misalignment_rad: np.ndarray
    covariance: np.ndarray
    tangent_covariance: np.ndarray
    error: float


def measurement_sds(model, cfg: AlignmentConfig | None = None) -> tuple[float, float]:
    """(gravity_sd, earth_rate_sd) of the window averages, rad (see module docstring).

    The factors take isotropic noise: the largest tilt-bias variance and the
    largest eigenvalue of the drift covariance are used (conservative when the
    axes differ).
    """
    cfg = cfg or config_of(model)
    src = alignment_sources(model)
    n = max(1, int(cfg.coarse_window / cfg.measurement_interval))
    var_b = {"x": 0.0, "y": 0.0}
    drift_cov = src.drift_psd / cfg.coarse_window          # white drift averaged over the window
    for b in src.biases:
        if b.is_drift:
            drift_cov = drift_cov + b.sd**2 * np.outer(b.vector, b.vector)
        else:
            var_b[b.channel[-1]] += b.sd**2
    dt = cfg.measurement_interval
    tilt_white = max(src.tilt_root_psd) ** 2 / dt
    g_sd = math.sqrt((cfg.pickoff_noise_sd**2 + tilt_white) / n + max(var_b.values()))
    # isotropic 2-D noise model: the largest drift variance (conservative)
    w_sd = math.sqrt(float(np.linalg.eigvalsh(drift_cov)[-1]))
    return g_sd, w_sd / model.earth.rotation_rate


def simulate_measurements(model, rotation, rng: np.random.Generator, cfg: AlignmentConfig | None = None
                          ) -> CoarseMeasurements:
    """Draw window averages for a true instrumented-to-geographic ``rotation`` (3x3).

    Each measured direction is the true one turned by a small random rotation
    whose tangent components have the SDs of :func:`measurement_sds`.
    """
    import gtsam

    cfg = cfg or config_of(model)
    g_sd, w_sd = measurement_sds(model, cfg)
    r = np.asarray(rotation, dtype=float)
    g_b = r.T @ DOWN
    w_b = r.T @ earth_rate_direction(model.earth.latitude)

    def perturb(u, sd):
        # a random rotation orthogonal to u with SD `sd` per axis
        basis = np.linalg.svd(u.reshape(1, 3))[2][1:]
        axis = basis.T @ (sd * rng.standard_normal(2))
        return gtsam.Rot3.Expmap(axis).matrix() @ u

    return CoarseMeasurements(perturb(g_b, g_sd), perturb(w_b, w_sd) * model.earth.rotation_rate, g_sd, w_sd)


def coarse_alignment(meas: CoarseMeasurements, *, latitude: float, initial=None) -> CoarseResult:
    """Maximum-likelihood attitude from the two directions (gtsam).

    Parameters
    ----------
    meas : CoarseMeasurements
    latitude : float
        L, rad.
    initial : array_like, shape (3, 3), optional
        One initial guess of the rotation; default four azimuths 0, 90, 180, 270 deg.

    Returns
    -------
    CoarseResult

    Raises
    ------
    NumericalError
        If the directions are (nearly) parallel (at a pole), gtsam fails, or every start (``initial``, or
        the four level ones and then the TRIAD attitude, :func:`triad`) ends on a fit that reverses a
        measured direction (gtsam's direction error cannot tell a direction from its reverse).
    """
    import gtsam

    n_w = earth_rate_direction(latitude)
    b_w = np.asarray(meas.earth_rate, dtype=float)
    b_g = np.asarray(meas.gravity_direction, dtype=float)
    if np.linalg.norm(np.cross(b_w / np.linalg.norm(b_w), b_g / np.linalg.norm(b_g))) < 1e-3:
        raise NumericalError("gravity and Earth rate are nearly parallel: azimuth is not observable")
    key = 0
    graph = gtsam.NonlinearFactorGraph()
    graph.add(gtsam.AttitudeFactorRot3(key, gtsam.Unit3(DOWN), gtsam.noiseModel.Isotropic.Sigma(2, meas.gravity_sd),
                                       gtsam.Unit3(b_g)))
    graph.add(gtsam.AttitudeFactorRot3(key, gtsam.Unit3(n_w), gtsam.noiseModel.Isotropic.Sigma(2, meas.earth_rate_sd),
                                       gtsam.Unit3(b_w)))
    starts = ([gtsam.Rot3(np.asarray(initial, dtype=float))] if initial is not None
              else [gtsam.Rot3.Rz(k * math.pi / 2) for k in range(4)])
    def reversed_fit(result) -> bool:
        # gtsam's direction error is a tangent projection, zero for the reversed direction too: a fit that
        # turns either measured direction away from its reference is a false minimum, never the answer
        rot = result.atRot3(key).matrix()
        return float(rot @ b_g @ DOWN) <= 0.0 or float(rot @ b_w @ n_w) <= 0.0

    best = None
    for start in starts:
        result = _optimize(graph, key, start)
        err = graph.error(result)
        if (best is None or err < best[0]) and not reversed_fit(result):
            best = (err, result)
    if initial is None and (best is None or best[0] > RESTART_ERROR):
        # every level start on a false minimum (a tilt of more than about 45 deg can do it): start from the
        # TRIAD attitude, which has both directions on their references' side
        result = _optimize(graph, key, gtsam.Rot3(triad(b_g, b_w, DOWN, n_w)))
        err = graph.error(result)
        if (best is None or err < best[0]) and not reversed_fit(result):
            best = (err, result)
    if best is None:
        raise NumericalError("coarse alignment: every start ended with a measured direction reversed")
    err, result = best
    rot = result.atRot3(key)
    try:
        sigma = gtsam.Marginals(graph, result).marginalCovariance(key)
    except RuntimeError as exc:  # pragma: no cover - singular information
        raise NumericalError(f"gtsam marginal covariance failed: {exc}") from None
    r = rot.matrix()
    cov = r @ sigma @ r.T
    return CoarseResult(r, float(rot.yaw()), -gtsam.Rot3.Logmap(rot), 0.5 * (cov + cov.T),
                        np.asarray(sigma), float(err))


def _optimize(graph, key, start):
    """Levenberg-Marquardt from ``start`` (a gtsam.Rot3) to the graph's attitude (gtsam.Values)."""
    import gtsam

    values = gtsam.Values()
    values.insert(key, start)
    params = gtsam.LevenbergMarquardtParams()
    params.setRelativeErrorTol(1e-12)
    params.setAbsoluteErrorTol(1e-15)
    params.setMaxIterations(100)
    return gtsam.LevenbergMarquardtOptimizer(graph, values, params).optimize()


def triad(b1, b2, n1, n2) -> np.ndarray:
    """The TRIAD rotation R (3, 3) with R b1 ∥ n1 exactly and R b2 in the plane of n1 and n2 (Black, 1964).

    ``b1``, ``b2`` are two non-parallel directions in the instrumented frame (any lengths), ``n1``, ``n2``
    the same directions in the geographic frame.

    >>> r = triad([0.0, 0.0, 2.0], [1.0, 0.0, 1.0], [0.0, 0.0, 1.0], [0.0, 1.0, 1.0])
    >>> np.round(r @ [1.0, 0.0, 0.0], 12).tolist()
    [0.0, 1.0, 0.0]
    """
    def frame(u, v):
        u = np.asarray(u, dtype=float) / np.linalg.norm(u)
        w = np.cross(u, np.asarray(v, dtype=float))
        w /= np.linalg.norm(w)
        return np.column_stack([u, w, np.cross(u, w)])

    return frame(n1, n2) @ frame(b1, b2).T


def tangent_basis(u: np.ndarray) -> np.ndarray:
    """Two orthonormal columns perpendicular to ``u``, shape (3, 2)."""
    return np.linalg.svd(np.asarray(u, dtype=float).reshape(1, 3))[2][1:].T


def linear_coarse(meas: CoarseMeasurements, *, latitude: float, prior_sd: float = 1e2):
    """The same alignment linearised about c = 0, with filterpy's KalmanFilter.

    Small angles: the instrumented frame sees :math:`b = (I + [c\\times]) n`, so a
    direction measurement is :math:`B^T(b - n) = -B^T [n\\times] c + v` in the
    tangent basis B of n. Two updates (gravity, Earth rate) from a diffuse prior,
    ``prior_sd`` (rad, default 100) on each angle.

    Returns
    -------
    (estimate, covariance) : numpy.ndarray (3,), numpy.ndarray (3, 3)
        c, rad, and its covariance, rad^2 (geographic axes).
    """
    from filterpy.kalman import KalmanFilter

    kf = KalmanFilter(dim_x=3, dim_z=2)
    kf.x = np.zeros((3, 1))
    kf.P = np.eye(3) * prior_sd**2
    kf.F = np.eye(3)
    for n, b, sd in ((DOWN, meas.gravity_direction, meas.gravity_sd),
                     (earth_rate_direction(latitude), meas.earth_rate, meas.earth_rate_sd)):
        b = np.asarray(b, dtype=float)          # normalised in float64 (as coarse_alignment does): float32
        b = b / np.linalg.norm(b)               # data give the float64 answer of the same values
        basis = tangent_basis(n)
        nx = np.array([[0, -n[2], n[1]], [n[2], 0, -n[0]], [-n[1], n[0], 0]])
        h = -basis.T @ nx                        # z = B'(b - n) = -B' [n x] c
        kf.update((basis.T @ (b - n)).reshape(2, 1), R=np.eye(2) * sd**2, H=h)
    return kf.x[:, 0].copy(), 0.5 * (kf.P + kf.P.T)


def coarse_then_fine(model, rotation, rng: np.random.Generator, cfg: AlignmentConfig | None = None):
    """Coarse alignment from a true attitude, then the fine filter from its covariance.

    Returns
    -------
    (CoarseResult, KalmanResult)
    """

    cfg = cfg or config_of(model)
    meas = simulate_measurements(model, rotation, rng, cfg)
    coarse = coarse_alignment(meas, latitude=model.earth.latitude)
    return coarse, kalman_alignment(model, cfg, p0_misalignment=coarse.covariance)
