"""Allan deviation of gyro rate data and the IEEE Std 952 noise-term fit.

The chain is: raw rate samples → :func:`allan_deviation` (overlapping Allan
deviation, computed by ``allantools``) → :func:`fit_noise_terms` (weighted,
non-negative least squares on the Allan variance) → ``sources_from_terms``
(model-file ``[[sources]]`` entries, :mod:`errbudget.instruments.datasheet`) →
:func:`errbudget.render.allan.render_toml` (their TOML text).

Everything is SI: rates in rad/s, times in s, angle random walk in rad/√s, rate
random walk in rad/s/√s, rate ramp in rad/s². Display units (deg/√h, deg/h,
deg/h/√h) appear only in the strings written for the model file.

The Allan-variance model (IEEE Std 952-1997, Annex C) is

    σ²(τ) = N²/τ + (2 ln 2/π) B² + K² τ/3 [+ R² τ²/2]

with N the angle random walk (white rate noise of two-sided PSD N²), B the bias
instability (flicker rate noise of two-sided PSD B²/(2π f)), K the rate random walk
(rate noise of two-sided PSD K²/(2π f)²) and R the rate ramp.

References
----------
.. [1] IEEE Std 952-1997, *IEEE Standard Specification Format Guide and Test
   Procedure for Single-Axis Interferometric Fiber Optic Gyros*, Annex C.
.. [2] N. El-Sheimy, H. Hou and X. Niu, "Analysis and Modeling of Inertial Sensors
   Using Allan Variance", *IEEE Trans. Instrum. Meas.* 57(1), 140–149, 2008.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, replace

import numpy as np

from ..errors import InputError
from .allan_bootstrap import bootstrap_fits, default_rng

#: √(2 ln 2 / π): the flat Allan deviation of flicker rate noise is this times B.
FLICKER_ADEV_FACTOR = math.sqrt(2.0 * math.log(2.0) / math.pi)   # 0.66428...

#: τ/τ_c at which the Allan deviation of a first-order Gauss–Markov process peaks
#: (maximiser of f(x) = (2x − 3 + 4e^{−x} − e^{−2x})/x², found numerically).
GM_PEAK_TAU_RATIO = 1.8926178185152893

#: Peak Allan deviation of a first-order Gauss–Markov process divided by its σ:
#: √f(x*) at x* = :data:`GM_PEAK_TAU_RATIO`.
GM_PEAK_ADEV_RATIO = 0.6173642831444415

#: σ_GM / B for a Gauss–Markov process whose Allan-deviation peak equals the flat
#: Allan deviation FLICKER_ADEV_FACTOR·B of a bias instability B (≈ 1.0760).
GM_SIGMA_PER_B = FLICKER_ADEV_FACTOR / GM_PEAK_ADEV_RATIO

#: A bias instability found in a record is kept when its coefficient is this many times the RMS of the
#: coefficients that records of the same noise without it give (the null distribution, by the bootstrap).
#: Over 600 records of white noise and random walk alone (2048 samples; benchmarks/allan_zscore_study.py),
#: 3 kept a false one in 2.7 % of them (K then about half its value, several of its SDs low), 5 in 0.7 %.
#: The price: a weak flicker is missed more often (2^14 samples at 10 Hz, N = 1e-4 rad/√s, flicker of
#: Kasdin scale 2e-5 rad/s: found in 7 of 20 records at 3, none at 5; at 4e-5, 20 and 18 of 20).
BIAS_DETECTION_RMS = 5.0

_TAU_KEYWORDS = ("octave", "decade", "all")

@dataclass(frozen=True)
class AllanDeviation:
    """An overlapping Allan deviation curve.

    Attributes
    ----------
    tau : numpy.ndarray, shape (k,)
        Averaging times τ = m/f_s, s, increasing.
    adev : numpy.ndarray, shape (k,)
        Overlapping Allan deviation σ(τ), rad/s.
    m : numpy.ndarray of int, shape (k,)
        Averaging factors (samples per cluster).
    n_clusters : numpy.ndarray of int, shape (k,)
        Non-overlapping clusters M = ⌊n/m⌋ in the record of n samples: the count
        whose 1/√(2(M−1)) is the usual (conservative) relative uncertainty.
    n_differences : numpy.ndarray of int, shape (k,)
        Overlapping cluster-pair differences averaged, n − 2m + 1.
    sample_rate : float
        Sample rate f_s, Hz.
    """

    tau: np.ndarray
    adev: np.ndarray
    m: np.ndarray
    n_clusters: np.ndarray
    n_differences: np.ndarray
    sample_rate: float


@dataclass(frozen=True)
class NoiseTerms:
    """IEEE Std 952 noise terms fitted to an Allan-variance curve.

    Attributes
    ----------
    angle_random_walk, angle_random_walk_sd : float
        N and its standard deviation, rad/√s (root PSD of the white rate noise).
    bias_instability, bias_instability_sd : float
        B and its standard deviation, rad/s.
    rate_random_walk, rate_random_walk_sd : float
        K and its standard deviation, rad/s/√s.
    rate_ramp, rate_ramp_sd : float or None
        R and its standard deviation, rad/s²; None when the term was not fitted.
    tau_flat : float
        τ at the minimum of the fitted Allan deviation within the fitted τ range, s.
    adev_flat : float
        The fitted Allan deviation at ``tau_flat``, rad/s.
    tau_range : tuple of float
        Smallest and largest τ of the fit, s.
    """

    angle_random_walk: float
    angle_random_walk_sd: float
    bias_instability: float
    bias_instability_sd: float
    rate_random_walk: float
    rate_random_walk_sd: float
    rate_ramp: float | None
    rate_ramp_sd: float | None
    tau_flat: float
    adev_flat: float
    tau_range: tuple[float, float]

    def allan_variance(self, tau) -> np.ndarray:
        """The fitted Allan variance σ²(τ), (rad/s)², at ``tau`` (s)."""
        tau = np.asarray(tau, dtype=float)
        # σ² = N²/τ + (2 ln2/π) B² + K² τ/3 + R² τ²/2
        var = (self.angle_random_walk**2 / tau + FLICKER_ADEV_FACTOR**2 * self.bias_instability**2
               + self.rate_random_walk**2 * tau / 3.0)
        if self.rate_ramp is not None:
            var = var + self.rate_ramp**2 * tau**2 / 2.0
        return var


def gauss_markov_allan_variance(tau, sigma: float, correlation_time: float) -> np.ndarray:
    """Allan variance of a first-order Gauss–Markov rate process.

    For u̇ = −u/τ_c + w with stationary variance σ² (autocorrelation σ² e^{−|t|/τ_c}),

        σ_AV²(τ) = (σ² τ_c²/τ²) (2τ/τ_c − 3 + 4 e^{−τ/τ_c} − e^{−2τ/τ_c}).

    It rises like 2σ²τ/(3τ_c) for τ ≪ τ_c, falls like 2σ²τ_c/τ for τ ≫ τ_c and
    peaks at τ = 1.89262 τ_c with σ_AV = 0.617364 σ (:data:`GM_PEAK_TAU_RATIO`,
    :data:`GM_PEAK_ADEV_RATIO`).

    Parameters
    ----------
    tau : array_like
        Averaging times, s (positive).
    sigma : float
        Stationary standard deviation σ, rad/s.
    correlation_time : float
        τ_c, s.

    Returns
    -------
    numpy.ndarray
        σ_AV²(τ), (rad/s)².
    """
    tau = np.asarray(tau, dtype=float)
    x = tau / correlation_time
    # for small x the bracket cancels to 2x³/3 − x⁴/2 + x⁵/5: use the series there
    bracket = np.where(x > 1e-3, 2.0 * x - 3.0 + 4.0 * np.exp(-x) - np.exp(-2.0 * x),
                       2.0 * x**3 / 3.0 - x**4 / 2.0 + x**5 / 5.0)
    return sigma**2 * bracket / x**2


def _averaging_factors(n: int, taus, sample_rate: float) -> np.ndarray:
    m_max = (n - 1) // 2           # at least two cluster pairs: n − 2m + 1 ≥ 2
    if taus is None or (isinstance(taus, str) and taus == "octave"):
        m = 2 ** np.arange(math.floor(math.log2(m_max)) + 1)
    elif isinstance(taus, str) and taus == "decade":
        m = np.array([d * 10**k for k in range(int(math.log10(m_max)) + 1) for d in (1, 2, 4)])
    elif isinstance(taus, str) and taus == "all":
        m = np.arange(1, m_max + 1)
    elif isinstance(taus, str):
        raise InputError(f"expected one of {', '.join(_TAU_KEYWORDS)} or an array of times, found {taus!r}",
                         field="taus")
    else:
        t = np.asarray(taus, dtype=float)
        if t.ndim != 1 or t.size == 0 or not np.all(np.isfinite(t)) or np.any(t <= 0):
            raise InputError(f"expected a 1-D array of positive finite times in s, found {taus!r}", field="taus")
        m = np.rint(t * sample_rate)
    m = np.unique(m[(m >= 1) & (m <= m_max)]).astype(np.int64)
    if m.size == 0:
        raise InputError(f"no averaging time is representable: expected tau between {1 / sample_rate:g} s and "
                         f"{m_max / sample_rate:g} s for {n} samples at {sample_rate:g} Hz", field="taus")
    return m


def allan_deviation(rate, sample_rate: float, *, taus=None) -> AllanDeviation:
    """Overlapping Allan deviation of gyro rate samples.

    Computed by :func:`allantools.oadev` (NIST SP 1065 eq. 11) on the rate samples
    as frequency data: with the angle x_k = Δt Σ_{j<k} Ω_j,

        σ²(mΔt) = Σ_k (x_{k+2m} − 2x_{k+m} + x_k)² / (2 (mΔt)² (n − 2m + 1)).

    Parameters
    ----------
    rate : array_like, shape (n,)
        Rate samples Ω_k, rad/s, equally spaced, n ≥ 5.
    sample_rate : float
        f_s = 1/Δt, Hz.
    taus : {"octave", "decade", "all"} or array_like, optional
        Averaging times: ``"octave"`` (the default) for m = 1, 2, 4, …,
        ``"decade"`` for m = 1, 2, 4, 10, 20, 40, …, ``"all"`` for every m, or
        times in s (rounded to whole samples, duplicates merged). Only m with at
        least two overlapping cluster pairs (m ≤ (n − 1)/2) are kept.

    Returns
    -------
    AllanDeviation
        τ (s), σ(τ) (rad/s), m, the non-overlapping cluster count M = ⌊n/m⌋ and
        the overlapping difference count per τ.

    Raises
    ------
    InputError
        If ``rate`` is not a finite 1-D array of at least 5 samples,
        ``sample_rate`` is not positive and finite, or no requested τ is valid.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(1)
    >>> a = allan_deviation(1e-5 * rng.standard_normal(4096), 100.0)
    >>> a.tau[:3]
    array([0.01, 0.02, 0.04])
    """
    y = np.asarray(rate, dtype=float)
    if y.ndim != 1 or y.size < 5:
        raise InputError(f"expected a 1-D array of at least 5 samples, found shape {y.shape}", field="rate")
    if not np.all(np.isfinite(y)):
        raise InputError(f"expected finite samples, found {int(np.sum(~np.isfinite(y)))} non-finite", field="rate")
    if isinstance(sample_rate, bool) or not isinstance(sample_rate, (int, float, np.number)) \
            or not math.isfinite(sample_rate) or not sample_rate > 0:
        raise InputError(f"expected a positive finite rate in Hz, found {sample_rate!r}", field="sample_rate")
    fs = float(sample_rate)
    n = y.size
    m = _averaging_factors(n, taus, fs)
    import allantools  # lazy: heavy import, needed only here

    # rate samples are allantools' "frequency" data; it integrates them to phase (angle, rad)
    tau, adev, _, ns = allantools.oadev(y, rate=fs, data_type="freq", taus=m / fs)
    m_used = np.rint(np.asarray(tau) * fs).astype(np.int64)
    return AllanDeviation(tau=np.asarray(tau, dtype=float), adev=np.asarray(adev, dtype=float), m=m_used,
                          n_clusters=n // m_used, n_differences=np.asarray(ns).astype(np.int64), sample_rate=fs)


def _vector(value, field: str) -> np.ndarray:
    try:
        v = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"expected a 1-D array of numbers, found {value!r}", field=field) from None
    if v.ndim != 1:
        raise InputError(f"expected a 1-D array, found shape {v.shape}", field=field)
    if not np.all(np.isfinite(v)):
        raise InputError("expected finite values, found NaN or inf", field=field)
    return v


def _check_curve(tau, adev, n_clusters):
    t = _vector(tau, "tau")
    a = _vector(adev, "adev")
    if t.size < 3:
        raise InputError(f"expected at least 3 points, found {t.size}", field="tau")
    if a.size != t.size:
        raise InputError(f"expected the length of tau ({t.size}), found {a.size}", field="adev")
    if np.any(t <= 0):
        raise InputError(f"expected positive times in s, found {t[t <= 0][0]!r}", field="tau")
    if np.any(np.diff(t) <= 0):
        raise InputError("expected strictly increasing times", field="tau")
    if np.any(a <= 0):
        raise InputError(f"expected positive deviations, found {a[a <= 0][0]!r}", field="adev")
    if n_clusters is None:
        return t, a, None
    m = _vector(n_clusters, "n_clusters")
    if m.size != t.size:
        raise InputError(f"expected the length of tau ({t.size}), found {m.size}", field="n_clusters")
    if np.any(m < 2) or np.any(m != np.round(m)):
        raise InputError("expected whole cluster counts >= 2 (one cluster gives no Allan variance)",
                         field="n_clusters")
    return t, a, m


def nnls_rows(a, b) -> np.ndarray:
    """Non-negative least squares for each row: min ‖A_r x − b_r‖ subject to x ≥ 0.

    Exact for the few terms of the fit (p ≤ 4): the solution is the least-squares
    solution on its set of positive terms, and of the subsets whose least-squares
    solution is non-negative it has the smallest residual (every such solution is a
    feasible point), so every subset of the p columns is tried, for all rows at once
    (one batched QR per subset). Agrees with :func:`scipy.optimize.nnls` to rounding.

    Parameters
    ----------
    a : array_like, shape (r, k, p)
        The systems' matrices, full column rank.
    b : array_like, shape (r, k)
        Their right-hand sides.

    Returns
    -------
    numpy.ndarray, shape (r, p)
        The solutions, each ≥ 0.

    Examples
    --------
    >>> nnls_rows(np.eye(2)[None], np.array([[1.0, -1.0]]))
    array([[1., 0.]])
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    rows, _, p = a.shape
    best = np.zeros((rows, p))
    best_residual = np.einsum("ij,ij->i", b, b)          # x = 0
    for size in range(1, p + 1):
        for cols in itertools.combinations(range(p), size):
            sub = a[:, :, cols]
            q, r = np.linalg.qr(sub)                      # A_S = Q R
            x = np.linalg.solve(r, np.einsum("rks,rk->rs", q, b)[..., None])[..., 0]   # R x = Qᵀ b
            residual = b - np.einsum("rks,rs->rk", sub, x)
            residual = np.einsum("ij,ij->i", residual, residual)
            take = np.nonzero(np.all(x >= 0.0, axis=1) & (residual < best_residual))[0]
            best[take] = 0.0
            best[np.ix_(take, cols)] = x[take]
            best_residual[take] = residual[take]
    return best


def _wnnls(design, var, rel_sd, absolute, *, covariance: bool = True):
    """Weighted NNLS in the variance coefficients, reweighted with the fitted curve.

    ``var`` of shape (k,) gives the coefficients and their covariance (the
    unconstrained linearised one, (Aᵀ W A)⁻¹, scaled by the reduced χ² when the
    weights are only relative); of shape (r, k), or with ``covariance=False``, only
    the coefficients (one row per curve: the bootstrap's refits, all at once).
    """
    rows = np.atleast_2d(np.asarray(var, dtype=float))
    scale = rows.copy()                # first pass: the SD of σ̂² is rel_sd · σ̂² (observed)
    for _ in range(3):
        sd = rel_sd * scale
        aw = design[None, :, :] / sd[:, :, None]       # row i divided by SD(σ̂²_i)
        norms = np.linalg.norm(aw, axis=1)             # (r, p): columns scaled to unit length
        coef = nnls_rows(aw / norms[:, None, :], rows / sd) / norms
        # a term below 1e-10 of the data at every τ is rounding, not a finding
        coef[np.max(design[None, :, :] * coef[:, None, :] / rows[:, :, None], axis=1) < 1e-10] = 0.0
        # later passes: the SD from the fitted curve, which does not favour low points
        scale = np.maximum(coef @ design.T, 1e-300)
    if not covariance or np.ndim(var) == 2:
        return coef if np.ndim(var) == 2 else coef[0]
    coef, var, sd = coef[0], rows[0], rel_sd * scale[0]
    aw = design / sd[:, None]
    norms = np.linalg.norm(aw, axis=0)
    cov = np.linalg.pinv((aw / norms).T @ (aw / norms)) / np.outer(norms, norms)   # (Aᵀ W A)⁻¹
    if not absolute:
        dof = design.shape[0] - design.shape[1]
        chi2 = float(np.sum(((var - design @ coef) / sd) ** 2))
        cov = cov * (chi2 / dof) if dof > 0 else np.full_like(cov, np.nan)
    return coef, cov


def _root(c: float, c_sd: float, factor: float) -> tuple[float, float]:
    """x = √(factor·c) and its SD by the delta method (√(factor·SD) when x = 0)."""
    x = math.sqrt(factor * c)
    if x > 0:
        return x, factor * c_sd / (2.0 * x)
    return 0.0, math.sqrt(factor * c_sd) if math.isfinite(c_sd) else math.nan


def fit_noise_terms(tau, adev, *, n_clusters=None, rate_ramp: bool | None = None,
                    bias_instability: bool | None = None, samples: int | None = None,
                    sample_rate: float | None = None, replicas: int | None = None,
                    rng: np.random.Generator | None = None) -> NoiseTerms:
    """Fit the IEEE Std 952 noise terms to an Allan-deviation curve.

    The Allan variance is linear in the coefficients c = (N², (2 ln2/π) B², K²/3,
    R²/2) on the columns (1/τ, 1, τ, τ²); they are found by
    :func:`nnls_rows` (non-negative least squares) on the weighted system. The
    relative uncertainty of an Allan deviation from M clusters is
    ≈ 1/√(2(M − 1)) (IEEE Std 952 Annex C; El-Sheimy et al. 2008), so that of the
    Allan variance is ≈ √(2/(M − 1)); each point is weighted by the inverse of that
    variance SD, taken first from the data and then (two passes) from the fitted
    curve, which removes the bias towards low points.

    Parameters
    ----------
    tau : array_like, shape (k,)
        Averaging times, s: positive, finite, strictly increasing, k ≥ 3.
    adev : array_like, shape (k,)
        Allan deviation, rad/s: positive, finite.
    n_clusters : array_like of int, shape (k,), optional
        Non-overlapping cluster count M per τ (≥ 2), e.g.
        :attr:`AllanDeviation.n_clusters`. Without it every point has the same
        relative weight and the SDs are scaled by the fit's reduced χ².
    rate_ramp : bool, optional
        Fit the rate ramp R (True), never (False), or — the default — only when it
        is significant: R²/2 above three times its SD and at least half of the
        fitted variance at the largest τ (a rate random walk seen through the few
        clusters at the longest τ mimics a weaker ramp too often).
    bias_instability : bool, optional
        Fit the bias instability B (True), never (False), or — the default — only
        when detected: a B fitted where there is none is never negative, and N and
        K come out low to make room for it. Detected means its coefficient
        (2 ln2/π) B² above three times its (linearised) SD and, with the record
        (``samples``), above :data:`BIAS_DETECTION_RMS` times the RMS of the B
        coefficients of bootstrap records of the fit without B (its null
        distribution). An undetected B is 0, its SD the flicker level whose
        coefficient is one SD of the three-term fit's.
    samples : int, optional
        The record behind the curve: its sample count n (with ``sample_rate``).
    sample_rate : float, optional
        Its sample rate f_s, Hz. With both, the SDs are those of a parametric bootstrap (:func:`bootstrap_fits`):
        ``replicas`` records of n samples of the fitted noise are drawn, their
        overlapping Allan variances computed at the same τ and fitted the same way.
        That accounts for the correlation of the overlapping estimates at
        neighbouring τ, which the linearised covariance ignores (its SDs are too
        small: over many records of known noise the normalised errors of N and K
        spread 1.3–1.5 instead of 1).
    replicas : int, optional
        Bootstrap records (default :func:`~errbudget.instruments.allan_bootstrap.default_replicas`: 64 for a
        record of up to 2^17 samples, down to 16 for long ones).
    rng : numpy.random.Generator, optional
        For the bootstrap; default one seeded with :data:`BOOTSTRAP_SEED`, so that
        the same curve gives the same SDs.

    Returns
    -------
    NoiseTerms
        N (rad/√s), B (rad/s), K (rad/s/√s), R (rad/s² or None), each with its
        SD, and the τ of the curve's flat minimum. The SD is the bootstrap's when
        the record is given, else the linearised fit covariance's (delta method on
        the square roots; for a term fitted to zero, the value whose square is one
        SD of its coefficient), which treats the points as independent.

    Raises
    ------
    InputError
        If ``tau``, ``adev`` or ``n_clusters`` violate the conditions above.

    References
    ----------
    IEEE Std 952-1997, Annex C; N. El-Sheimy, H. Hou, X. Niu, IEEE Trans. Instrum.
    Meas. 57(1), 2008, 140–149.

    Examples
    --------
    >>> import numpy as np
    >>> tau = np.logspace(-2, 4, 25)
    >>> var = 1e-8 / tau + (2 * np.log(2) / np.pi) * 1e-10 + 1e-12 * tau / 3
    >>> t = fit_noise_terms(tau, np.sqrt(var))
    >>> round(t.angle_random_walk / 1e-4, 6), round(t.rate_random_walk / 1e-6, 6)
    (1.0, 1.0)
    """
    t, a, m = _check_curve(tau, adev, n_clusters)
    if (samples is None) != (sample_rate is None):
        raise InputError("expected both samples and sample_rate (the record behind the curve), or neither",
                         field="samples")
    var = a**2
    rel_sd = np.sqrt(2.0 / (m - 1.0)) if m is not None else np.ones_like(t)
    absolute = m is not None
    full = np.column_stack([1.0 / t, np.ones_like(t), t, t**2])

    def fit(use):
        """The coefficients of the terms ``use`` (indices into N², B², K², R² columns), 0 for the others."""
        c, v = _wnnls(full[:, list(use)], var, rel_sd, absolute)
        coef, cov = np.zeros(4), np.zeros((4, 4))
        coef[list(use)], cov[np.ix_(use, use)] = c, v
        return coef, cov

    with_ramp = False
    if rate_ramp is not False:
        if t.size < 4:
            if rate_ramp:
                raise InputError(f"expected at least 4 points to fit a rate ramp, found {t.size}", field="tau")
        else:
            coef4, cov4 = fit((0, 1, 2, 3))
            share = coef4[3] * t[-1] ** 2 / max(float(full[-1] @ coef4), 1e-300)
            # the longest-τ points rest on very few clusters (χ² with 1–2 degrees of freedom, heavy upper
            # tail), so a rate random walk easily mimics a ramp there: demand 3 SD and a dominant share
            significant = coef4[3] > 3.0 * math.sqrt(max(cov4[3, 3], 0.0)) and share >= 0.5
            with_ramp = bool(rate_ramp or (rate_ramp is None and significant))
    use = (0, 1, 2, 3) if with_ramp else (0, 1, 2)
    coef, cov = fit(use)

    rng = rng if rng is not None else default_rng()     # one stream for the bootstraps of this fit

    def replica_fits(truth, use):
        """Coefficients fitted (terms ``use``) to bootstrap records of the noise of coefficients ``truth``."""
        noise = dict(angle_random_walk=math.sqrt(max(truth[0], 0.0)),
                     bias_instability=math.sqrt(max(truth[1], 0.0)) / FLICKER_ADEV_FACTOR,
                     rate_random_walk=math.sqrt(3.0 * max(truth[2], 0.0)),
                     rate_ramp=math.sqrt(2.0 * max(truth[3], 0.0)))
        design = full[:, list(use)]

        def refit(avar):
            c = np.zeros((avar.shape[0], 4))
            c[:, list(use)] = _wnnls(design, avar, rel_sd, absolute, covariance=False)
            return c

        return bootstrap_fits(t, noise, refit, samples=samples, sample_rate=sample_rate, replicas=replicas, rng=rng)

    def spread(coef, use):
        """The SDs: the bootstrap's with the record (RMS of the refits about ``coef``), else the linearised
        covariance's."""
        if samples is None:
            return np.sqrt(np.maximum(np.diag(fit(use)[1]), 0.0))
        return np.sqrt(np.mean((replica_fits(coef, use) - coef) ** 2, axis=0))

    b_sd_linear = math.sqrt(max(cov[1, 1], 0.0))
    # a flicker term fitted where there is none is never negative (NNLS), so N and K pay for it: they come
    # out low by about half their SD over many records, and now and then a random walk with a long flat
    # stretch is taken for flicker and K comes out at half its value. Keep B only when it is there. Without
    # the record: 3 linearised SD. With it, against the null distribution itself: records of the fit
    # without B (N, K, R as fitted), fitted with B, give the B coefficient that no flicker gives; B is kept
    # when the record's is BIAS_DETECTION_RMS times their RMS (the linearised 3 SD first, as a cheap screen:
    # the null RMS is close to the linearised SD)
    with_b = bias_instability is True or (bias_instability is None and coef[1] > 3.0 * b_sd_linear)
    if with_b and bias_instability is None and samples is not None:
        b_null = replica_fits(fit(tuple(i for i in use if i != 1))[0], use)[:, 1]
        with_b = coef[1] > BIAS_DETECTION_RMS * math.sqrt(float(np.mean(b_null**2)))
    sds = spread(coef, use) if with_b else None
    if not with_b:
        use = tuple(i for i in use if i != 1)
        coef, cov = fit(use)
        sds = spread(coef, use)
        sds[1] = b_sd_linear   # B not detected: its SD is the flicker level the curve cannot tell from none
    n_arw, n_sd = _root(coef[0], sds[0], 1.0)
    b, b_sd = _root(coef[1], sds[1], 1.0 / FLICKER_ADEV_FACTOR**2)
    k, k_sd = _root(coef[2], sds[2], 3.0)
    r, r_sd = _root(coef[3], sds[3], 2.0) if with_ramp else (None, None)
    tau_flat = _flat_minimum(coef, t[0], t[-1])
    terms = NoiseTerms(angle_random_walk=n_arw, angle_random_walk_sd=n_sd, bias_instability=b,
                       bias_instability_sd=b_sd, rate_random_walk=k, rate_random_walk_sd=k_sd, rate_ramp=r,
                       rate_ramp_sd=r_sd, tau_flat=tau_flat, adev_flat=math.nan,
                       tau_range=(float(t[0]), float(t[-1])))
    return replace(terms, adev_flat=float(np.sqrt(terms.allan_variance(tau_flat))))


def _flat_minimum(coef: np.ndarray, lo: float, hi: float) -> float:
    """τ in [lo, hi] minimising c0/τ + c1 + c2 τ + c3 τ²."""
    c0, c2 = coef[0], coef[2]
    c3 = coef[3] if coef.size > 3 else 0.0

    def slope(x):               # dσ²/dτ = −c0/τ² + c2 + 2 c3 τ, increasing in τ
        return -c0 / x**2 + c2 + 2.0 * c3 * x

    if slope(lo) >= 0:
        return float(lo)
    if slope(hi) <= 0:
        return float(hi)
    if c3 == 0:
        return float(math.sqrt(c0 / c2))     # τ = √3 N/K
    from scipy.optimize import brentq

    return float(brentq(slope, lo, hi, xtol=1e-12 * lo, rtol=1e-12))
