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

A direction with SD 0 is known exactly (a model with no gyro drift source has
:math:`\\sigma_\\omega = 0`: the Earth-rate direction is the gyros' exact one). That is
not ill-posed, but gtsam cannot whiten a zero sigma, so no factor graph is solved:
the maximum-likelihood attitude maps the exact direction onto its reference and
turns about it to bring the other as close as it can, which is :func:`triad` with
the exact direction as the primary; its ``error`` is the other factor's alone. The
covariance is then the inverse of the two factors' information in closed form,
:func:`direction_covariance`, valid with either SD 0 (with the Earth rate exact only a
turn about it is left, SD :math:`\\sigma_g/|u\\times v|`). The same closed form
replaces ``gtsam.Marginals`` when gtsam's Cholesky gives up on information that is
well defined but ill-conditioned (the two SDs some :math:`10^{3.5}`-:math:`10^4` apart
or more, depending on the attitude); the fit is then also restarted from the TRIAD
attitude with the more precise direction as the primary. With both SDs > 0 and gtsam
succeeding nothing of this is used.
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

#: Both directions exact (SD 0): the largest angle, rad, by which the TRIAD attitude may leave the second
#: direction off its reference (the two measured directions' angle against the references'); beyond it
#: no attitude fits both and :func:`coarse_alignment` raises.
EXACT_ANGLE_TOLERANCE = 1e-9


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
        Marginal covariance of the Rot3 (instrumented axes), rad^2: gtsam's, or
        :func:`direction_covariance` when a direction is exact or gtsam's is ill-conditioned.
    error : float
        Final factor-graph error (half the sum of squared whitened residuals); with an exact
        direction, that of the other direction's factor alone.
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
    """Maximum-likelihood attitude from the two directions (gtsam), and its covariance.

    With both SDs > 0 the attitude is gtsam's Levenberg-Marquardt fit of the two direction factors and the
    covariance gtsam's ``Marginals``. A direction with SD 0 is known exactly: the maximum-likelihood attitude
    maps it onto its reference and turns about it to bring the other direction as close as possible to its
    reference, which is :func:`triad` with the exact direction as the primary (no factor graph is solved),
    and the covariance is :func:`direction_covariance`. That closed form is also the covariance when both
    SDs are > 0 but the information is too ill-conditioned for gtsam's ``Marginals`` (the SDs some 10^3.5
    to 10^4 apart or more, depending on the attitude); the fit is then also restarted from the TRIAD
    attitude with the more precise direction as the primary.

    Parameters
    ----------
    meas : CoarseMeasurements
        The two measured directions (instrumented axes, any lengths) and their SDs per tangent axis, rad
        (each >= 0).
    latitude : float
        L, rad.
    initial : array_like, shape (3, 3), optional
        One initial guess of the rotation; default four azimuths 0, 90, 180, 270 deg. Not used when a
        direction is exact.

    Returns
    -------
    CoarseResult
        Its ``error`` is the factor-graph error at the attitude, dimensionless; when a direction is exact,
        the error of the other direction's factor alone (the exact one's residual is 0 and its whitened
        residual 0/0), and 0 when both are exact.

    Raises
    ------
    NumericalError
        If a direction or an SD is not finite, a direction has length 0, the directions are (nearly)
        parallel (at a pole), both directions are exact and their angle differs from their references'
        (no attitude fits them), or every start (``initial``, or the four level ones and then the TRIAD
        attitude, :func:`triad`; the TRIAD attitude alone when a direction is exact) ends on a fit that
        reverses a measured direction (gtsam's direction error cannot tell a direction from its reverse).
    """
    import gtsam

    n_w = earth_rate_direction(latitude)
    b_w = np.asarray(meas.earth_rate, dtype=float)
    b_g = np.asarray(meas.gravity_direction, dtype=float)
    if not (np.all(np.isfinite(b_w)) and np.all(np.isfinite(b_g))
            and math.isfinite(meas.gravity_sd) and math.isfinite(meas.earth_rate_sd)):
        raise NumericalError("coarse alignment: a measured direction or SD is not finite")
    if np.linalg.norm(b_w) == 0.0 or np.linalg.norm(b_g) == 0.0:
        raise NumericalError("coarse alignment: a measured direction has length 0")
    if np.linalg.norm(np.cross(b_w / np.linalg.norm(b_w), b_g / np.linalg.norm(b_g))) < 1e-3:
        raise NumericalError("gravity and Earth rate are nearly parallel: azimuth is not observable")
    if meas.gravity_sd == 0.0 or meas.earth_rate_sd == 0.0:
        return _exact_direction_fit(meas, b_g, b_w, n_w)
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
        sigma = np.asarray(gtsam.Marginals(graph, result).marginalCovariance(key))
    except RuntimeError:
        # gtsam's linear solves give up on information that is well defined but ill-conditioned (SDs some
        # 1e3.5 to 1e4 apart or more, depending on the attitude), and Levenberg-Marquardt may then have stopped
        # short (at its start): the TRIAD attitude with the more precise direction as the primary (the fit's
        # limit as the SD ratio goes to 0) is one more start, and the covariance is the closed form
        if initial is None:
            start = (triad(b_g, b_w, DOWN, n_w) if meas.gravity_sd <= meas.earth_rate_sd
                     else triad(b_w, b_g, n_w, DOWN))
            retry = _optimize(graph, key, gtsam.Rot3(start))
            if graph.error(retry) < err and not reversed_fit(retry):
                err, rot = graph.error(retry), retry.atRot3(key)
        sigma = direction_covariance(b_g, b_w, meas.gravity_sd, meas.earth_rate_sd)
    return _result(rot, rot.matrix(), sigma, float(err))


def _exact_direction_fit(meas: CoarseMeasurements, b_g, b_w, n_w) -> CoarseResult:
    """:func:`coarse_alignment` when a direction's SD is 0: TRIAD with that direction as the primary."""
    import gtsam

    if meas.gravity_sd == 0.0:        # gravity the primary (also when both are exact)
        r = triad(b_g, b_w, DOWN, n_w)
        n_o, b_o, sd_o = n_w, b_w, meas.earth_rate_sd
    else:
        r = triad(b_w, b_g, n_w, DOWN)
        n_o, b_o, sd_o = DOWN, b_g, meas.gravity_sd
    cos_o = float(r @ b_o @ n_o) / float(np.linalg.norm(b_o))
    if cos_o <= 0.0:
        raise NumericalError("coarse alignment: the exact direction's fit reverses the other measured direction")
    if sd_o == 0.0:
        # TRIAD puts the second direction in the plane of the references, on its side: off the reference by
        # the difference of the angle between the measured directions and the angle between the references
        if math.acos(min(1.0, cos_o)) > EXACT_ANGLE_TOLERANCE:
            raise NumericalError("coarse alignment: both directions are exact but their angle differs from "
                                 "their references'")
        err = 0.0
    else:
        factor = gtsam.AttitudeFactorRot3(0, gtsam.Unit3(n_o), gtsam.noiseModel.Isotropic.Sigma(2, sd_o),
                                          gtsam.Unit3(b_o))
        values = gtsam.Values()
        values.insert(0, gtsam.Rot3(r))
        err = float(factor.error(values))
    return _result(gtsam.Rot3(r), r, direction_covariance(b_g, b_w, meas.gravity_sd, meas.earth_rate_sd), err)


def _result(rot, r: np.ndarray, sigma: np.ndarray, err: float) -> CoarseResult:
    """The CoarseResult of attitude ``rot`` (a gtsam.Rot3; ``r`` its matrix, or the matrix it was made from)
    and tangent covariance ``sigma`` (3, 3, instrumented axes)."""
    import gtsam

    cov = r @ sigma @ r.T
    return CoarseResult(r, float(rot.yaw()), -gtsam.Rot3.Logmap(rot), 0.5 * (cov + cov.T), sigma, err)


def direction_covariance(u, v, s1: float, s2: float) -> np.ndarray:
    """Covariance (3, 3) of the attitude fitted to two measured directions, rad^2, Rot3 tangent (body) axes.

    The information of two direction factors with SDs ``s1``, ``s2`` (rad per tangent axis) about the
    measured directions ``u``, ``v`` (body axes, any lengths, not parallel) is
    :math:`F = (I - \\hat u\\hat u^T)/s_1^2 + (I - \\hat v\\hat v^T)/s_2^2` (the residual of
    :math:`R\\,\\mathrm{Exp}(\\delta)\\,b` against its reference is :math:`-R[b\\times]\\delta` projected on
    the reference's tangent plane, and :math:`[b\\times]^T(I - bb^T)[b\\times] = I - bb^T`). Its inverse,
    in the frame :math:`e_1 = \\hat u`, :math:`e_2 = (\\hat v - c\\hat u)/s`, :math:`e_3 = \\hat u\\times\\hat v/s`
    (:math:`c = \\hat u\\cdot\\hat v`, :math:`s = |\\hat u\\times\\hat v|`), is

    .. math:: P = \\frac{s_2^2 + c^2 s_1^2}{s^2} e_1e_1^T + \\frac{s_1^2 c}{s}(e_1e_2^T + e_2e_1^T)
              + s_1^2 e_2e_2^T + \\frac{s_1^2 s_2^2}{s_1^2 + s_2^2} e_3e_3^T,

    which holds with ``s1`` or ``s2`` equal to 0 too (an exact direction: the last term 0, and all of P
    when both are 0). At a noise-free fit it is gtsam's marginal covariance.

    Parameters
    ----------
    u, v : array_like, shape (3,)
        The measured gravity and Earth-rate directions, instrumented axes (any lengths, not parallel).
    s1, s2 : float
        Their SDs per tangent axis, rad (>= 0).

    Returns
    -------
    numpy.ndarray, shape (3, 3)
        P, rad^2, in the tangent of ``R_true = R_hat Exp(delta)`` (instrumented axes).

    >>> p = direction_covariance([0.0, 0.0, 1.0], [1.0, 0.0, 0.0], 0.0, 2.0)
    >>> np.round(p, 12).tolist()   # u exact: only a turn about u, SD s2/s
    [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 4.0]]
    """
    u = np.asarray(u, dtype=float)
    v = np.asarray(v, dtype=float)
    u = u / np.linalg.norm(u)
    v = v / np.linalg.norm(v)
    c = float(u @ v)
    w = np.cross(u, v)
    s = float(np.linalg.norm(w))
    e1, e2, e3 = u, (v - c * u) / s, w / s
    v1, v2 = float(s1) ** 2, float(s2) ** 2
    t3 = v1 * v2 / (v1 + v2) if v1 + v2 > 0.0 else 0.0
    return ((v2 + c * c * v1) / s**2 * np.outer(e1, e1) + v1 * c / s * (np.outer(e1, e2) + np.outer(e2, e1))
            + v1 * np.outer(e2, e2) + t3 * np.outer(e3, e3))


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
