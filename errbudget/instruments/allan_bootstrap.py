"""The parametric bootstrap behind the SDs of the IEEE Std 952 fit, and the Allan-deviation intervals.

:func:`simulate_rates` draws gyro records with given noise terms,
:func:`overlapping_avar` takes their overlapping Allan variances (many records at
once), :func:`bootstrap_fits` refits them (:func:`errbudget.instruments.allan.fit_noise_terms`
uses it when the record behind a curve is known: for the SDs, the RMS of the refits
of its fitted noise about its fit, and for the null distribution of the bias
instability), :func:`adev_interval` gives the χ² interval of an Allan deviation (the
plot's error bars). SI throughout: rad/s, s.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import InputError

#: Bootstrap records behind each SD (their spread estimates an SD to about 1/√(2·64) ≈ 9 %), at most …
BOOTSTRAP_REPLICAS = 64
#: … and at least this many (±18 %), so that replicas × samples stays near :data:`BOOTSTRAP_SAMPLES`.
MIN_BOOTSTRAP_REPLICAS = 16
#: Samples simulated in all by a bootstrap (about 3 s here): a record of up to 2^17 samples gets 64 replicas,
#: one of 2^20 (29 h at 10 Hz) 16.
BOOTSTRAP_SAMPLES = 1 << 23


def default_replicas(samples: int) -> int:
    """Bootstrap replicas for a record of ``samples``: :data:`BOOTSTRAP_SAMPLES` / samples, within
    :data:`MIN_BOOTSTRAP_REPLICAS` … :data:`BOOTSTRAP_REPLICAS`.

    Examples
    --------
    >>> default_replicas(4096), default_replicas(2**20), default_replicas(10**8)
    (64, 16, 16)
    """
    return int(min(BOOTSTRAP_REPLICAS, max(MIN_BOOTSTRAP_REPLICAS, BOOTSTRAP_SAMPLES // max(int(samples), 1))))
#: Seed of the bootstrap's default generator.
BOOTSTRAP_SEED = 952
#: Samples simulated at once (memory: 8 bytes each, a few times over).
_BOOTSTRAP_BLOCK = 1 << 22


#: Confidence of the Allan-deviation intervals: one sigma of a normal distribution, erf(1/√2).
ONE_SIGMA_CONFIDENCE = math.erf(1.0 / math.sqrt(2.0))


def adev_interval(adev, n_clusters, *, confidence: float = ONE_SIGMA_CONFIDENCE) -> tuple[np.ndarray, np.ndarray]:
    """The χ² confidence interval of each Allan deviation (NIST SP 1065 eq. 45, :func:`allantools.confidence_interval`).

    σ̂² edf/χ²(edf) is the interval of σ² at the given confidence, with the
    equivalent degrees of freedom edf = M − 1 of the M non-overlapping clusters:
    the count the fit's weights use, conservative for the overlapping estimate
    (which averages more differences, correlated).

    Parameters
    ----------
    adev : array_like
        Allan deviations, rad/s.
    n_clusters : array_like of int
        Non-overlapping clusters M behind each (≥ 2).
    confidence : float
        Two-sided confidence, default one sigma (0.6827).

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        Lower and upper ends, rad/s.
    """
    import allantools  # lazy: heavy import, needed only here

    a = np.asarray(adev, dtype=float)
    edf = np.maximum(np.asarray(n_clusters, dtype=float) - 1.0, 1.0)
    ends = [allantools.confidence_interval(float(x), float(e), ci=confidence) for x, e in zip(a, edf)]
    return np.array([lo for lo, _ in ends]), np.array([hi for _, hi in ends])


def simulate_rates(rng: np.random.Generator, count: int, samples: int, sample_rate: float, *,
                   angle_random_walk: float, bias_instability: float = 0.0, rate_random_walk: float = 0.0,
                   rate_ramp: float = 0.0) -> np.ndarray:
    """``count`` gyro rate records of ``samples`` samples at ``sample_rate`` Hz with the IEEE Std 952 terms.

    * white rate noise: per-sample SD N √f_s (Allan variance N²/τ);
    * flicker rate noise of two-sided PSD B²/(2π f) (one-sided S(f) = B²/(π f)), shaped
      in the frequency domain (E|X_k|² = n f_s S(f_k)/2 on the record's DFT grid, no DC
      term; its flat Allan variance is (2 ln 2/π) B², a little less at τ near the
      record length);
    * rate random walk: Ω_k = Σ_{j≤k} K √Δt w_j (Allan variance K²τ/3);
    * rate ramp: R t (Allan variance R²τ²/2).

    Returns
    -------
    numpy.ndarray, shape (count, samples)
        Rates, rad/s.
    """
    n, fs = int(samples), float(sample_rate)
    out = angle_random_walk * math.sqrt(fs) * rng.standard_normal((count, n))
    if rate_random_walk > 0:
        out += np.cumsum(rate_random_walk * math.sqrt(1.0 / fs) * rng.standard_normal((count, n)), axis=1)
    if bias_instability > 0:
        f = np.arange(n // 2 + 1) * fs / n
        psd = np.zeros_like(f)
        psd[1:] = bias_instability**2 / (math.pi * f[1:])     # one-sided
        amp = np.sqrt(n * fs * psd / 2.0)            # E|X_k|² = n f_s S(f_k)/2 (numpy's irfft scaling)
        spec = amp * (rng.standard_normal((count, f.size)) + 1j * rng.standard_normal((count, f.size))) / math.sqrt(2)
        if n % 2 == 0:
            spec[:, -1] = amp[-1] * rng.standard_normal(count)
        out += np.fft.irfft(spec, n, axis=1)
    if rate_ramp:
        out += rate_ramp * np.arange(n) / fs
    return out


def overlapping_avar(rates: np.ndarray, sample_rate: float, m: np.ndarray) -> np.ndarray:
    """Overlapping Allan variance of each row of ``rates`` at averaging factors ``m`` (NIST SP 1065 eq. 11).

    With the angle x_k = Δt Σ_{j<k} Ω_j: σ²(mΔt) = Σ_k (x_{k+2m} − 2x_{k+m} + x_k)² / (2 (mΔt)² (n − 2m + 1)).

    Returns
    -------
    numpy.ndarray, shape (rows, len(m))
        (rad/s)².
    """
    dt = 1.0 / float(sample_rate)
    rates = np.atleast_2d(rates)
    x = np.concatenate([np.zeros((rates.shape[0], 1)), np.cumsum(rates, axis=1) * dt], axis=1)
    n = rates.shape[1]
    out = np.empty((rates.shape[0], len(m)))
    for i, mi in enumerate(np.asarray(m, dtype=np.int64)):
        d = x[:, 2 * mi:] + x[:, :-2 * mi]
        d -= 2.0 * x[:, mi:-mi]
        out[:, i] = np.einsum("ij,ij->i", d, d) / (2.0 * (mi * dt) ** 2 * (n - 2 * mi + 1))
    return out


def bootstrap_fits(tau, truth: dict, refit, *, samples: int, sample_rate: float, replicas: int | None = None,
                   rng: np.random.Generator | None = None) -> np.ndarray:
    """Fitted coefficients of records of known noise: the parametric bootstrap's replicas.

    ``replicas`` records of the noise ``truth`` (the keywords of
    :func:`simulate_rates`), of the record's length and rate, give overlapping
    Allan variances at the same τ (:func:`overlapping_avar`); ``refit(avar)``
    fits them as the record was fitted (same weights, same terms). The replicas
    carry the correlation of overlapping estimates at neighbouring τ and the
    skewness of the few-cluster points, which a linearised covariance of
    independent points misses.

    Parameters
    ----------
    tau : array_like
        Averaging times, s: whole numbers of samples, m/f_s with 1 <= m <= (n - 1)/2.
    truth : dict
        The noise, as keywords of :func:`simulate_rates`.
    refit : callable
        ``refit(avar) -> coefficients``: Allan-variance curves at ``tau``, shape (r, len(tau)), to their
        fitted coefficients, shape (r, p).
    samples : int
        The record's sample count n.
    sample_rate : float
        Its sample rate, Hz.
    replicas : int, optional
        Default :func:`default_replicas` of ``samples``.
    rng : numpy.random.Generator, optional
        Default one seeded with :data:`BOOTSTRAP_SEED`.

    Returns
    -------
    numpy.ndarray, shape (replicas, p)
        The replicas' coefficients.

    Raises
    ------
    InputError
        For a sample count below 5 or a τ that is not a whole number of samples.
    """
    n, fs = int(samples), float(sample_rate)
    if n < 5 or not (math.isfinite(fs) and fs > 0):
        raise InputError(f"expected at least 5 samples and a positive sample rate, found {samples!r} at "
                         f"{sample_rate!r} Hz", field="samples")
    replicas = default_replicas(samples) if replicas is None else replicas
    if replicas < 2:
        raise InputError(f"expected at least 2 bootstrap replicas, found {replicas!r}", field="replicas")
    t = np.asarray(tau, dtype=float)
    m = np.rint(t * fs).astype(np.int64)
    if np.any(m < 1) or np.any(2 * m > n - 1) or np.any(np.abs(m - t * fs) > 1e-6 * np.maximum(m, 1)):
        raise InputError(f"expected τ = m/f_s with 1 <= m <= (n-1)/2 for {n} samples at {fs:g} Hz", field="tau")
    rng = rng if rng is not None else default_rng()
    block = max(1, _BOOTSTRAP_BLOCK // n)
    fits = []
    for start in range(0, replicas, block):
        count = min(block, replicas - start)
        fits.append(refit(np.maximum(overlapping_avar(simulate_rates(rng, count, n, fs, **truth), fs, m), 1e-300)))
    return np.concatenate(fits)


def default_rng() -> np.random.Generator:
    """The bootstrap's default generator, seeded with :data:`BOOTSTRAP_SEED` (the same curve, the same SDs)."""
    return np.random.default_rng(np.random.SeedSequence(BOOTSTRAP_SEED))
