"""Mean and covariance propagation on an output time grid, exactly discretised.

For ``ẋ = F x + G w`` the mean and covariance at the output times satisfy

.. math::  \\bar x_{k+1} = \\Phi_k \\bar x_k, \\qquad P_{k+1} = \\Phi_k P_k \\Phi_k^T + Q_k,

with :math:`\\Phi_k, Q_k` the exact discretisation over :math:`t_{k+1} - t_k`
(:mod:`errbudget.stochastic.discretize`). Because the discretisation is exact, the values
at a time do not depend on which other times were requested.

Responses, not covariances
--------------------------
The covariance is never formed. It is carried as a factor :math:`P = S S^T`
(:math:`S` of shape (n, r)), propagated together with the mean as the columns
of one matrix :math:`Z = [\\bar x, S]`, one product per step:

.. math::  Z_{k+1} = \\Phi_k Z_k, \\qquad
           S_{k+1} = \\operatorname{qr\\text{-}compress}[\\Phi_k S_k,\\ L_k],
           \\quad L_k L_k^T = Q_k .

* A deterministic source is a mean (``x0``), a random constant a response
  column :math:`\\sigma e_u` (its covariance is rank one); with no process noise
  (:math:`L_k` has no columns) the update is just :math:`Z_{k+1} = \\Phi_k Z_k`
  and an output's variance is :math:`\\|h S\\|^2` — a sum of squares, never
  negative, with no definiteness question at all.
* With process noise the columns of :math:`[\\Phi S, L]` are compressed back to
  at most ``n`` by a Householder QR of the transpose
  (:math:`[\\Phi S, L]^T = Q R \\Rightarrow P = R^T R`). Householder QR is
  backward stable column by column, i.e. state by state, so states twenty
  orders of magnitude apart keep their relative precision, and
  :math:`P = S S^T` stays positive semi-definite by construction.

On a uniform grid (one Φ, L for every step) the compression is not needed at
all: the factor of :math:`P_k` is :math:`[\\Phi^k S_0, \\Phi^{k-1}L, \\dots, L]`, so
the output covariance is a running sum of squared responses,
:math:`H P_k H^T = (H\\Phi^k S_0)(\\cdot)^T + \\sum_{i<k} (H\\Phi^i L)(\\cdot)^T`, with
the responses :math:`\\Phi^i [\\bar x_0, S_0, L]` advancing by one product per
step (``propagate_uniform``). Noise-free sources of one plant are columns of
one response matrix (:func:`propagate_responses`,
:func:`errbudget.engine.budget.response_rows`). BLAS is limited to one thread
once around a whole budget (:class:`single_thread`).

"PSD up to rounding" and its tolerance
--------------------------------------
Factors :math:`L` of :math:`P_0` and :math:`Q_k` come from :func:`psd_factor`,
the one place the package judges definiteness. A symmetric matrix :math:`M`
computed in floating point is :math:`M + E` with
:math:`\\|E\\|_2 \\le c_k\\, n\\, \\varepsilon \\|M\\|_2` (ε = 2.2e-16): each of the
``k`` doublings of :func:`~errbudget.stochastic.discretize.discretize` adds a product and
a sum of size :math:`\\|M\\|` (about :math:`n\\varepsilon\\|M\\|` each), and
``k`` is at most about 50 (a 1e8 rad/s pole over 30 days); the symmetric
eigen-solver adds its own :math:`O(n\\varepsilon\\|M\\|)`. So, with a safety
factor of 16 over 64 doublings,

.. math::  \\tau(M) = 1024\\, n\\, \\varepsilon\\, \\|M\\|_2
           \\quad (\\approx 2.3 \\times 10^{-13}\\, n \\|M\\|_2)

(:data:`PSD_ROUNDING_FACTOR`). The matrix is eigen-factorised after a
diagonal (Jacobi) scaling for accuracy, but judged on its own scale: the
negative part that the factorisation drops, :math:`N = \\sum_{\\lambda_i<0}
(D v_i) \\lambda_i (D v_i)^T`, must satisfy :math:`\\|N\\|_2 \\le \\tau(M)`, else
:class:`~errbudget.errors.NumericalError` (exit 3). A rounding-sized negative
is zero; a real one is an error. (Judging on the correlation matrix instead
fails near every Schuler-period multiple, where a constant error passes
through zero and its diagonal is rounding noise.)

The memo of discrete steps
--------------------------
:func:`discrete_step` keeps every discretisation it computed, keyed on the
bytes of ``F`` and of ``W`` (with ``F``'s shape) and on the step ``dt``: an
equal key is an equal computation, so a hit returns exactly (bit for bit) what
the computation would. One command asks for the same steps many times: a voyage
of a few hundred segments of frozen coefficients has about four distinct steps
per segment and source (a whole segment, the grid step, the odd steps at its
two ends), and the gate's budget, its angle-state check and each window's
search and refinement propagate the same segments again. The memo (:data:`STEPS`, an
:class:`errbudget.memo.Memo`) is least
recently used and bounded in bytes (:data:`CACHE_BYTES`, the key's and the
arrays' bytes counted), not in entries, so that a long voyage's working set
fits while the memory stays bounded whatever the sizes; beyond the bound the
oldest entries go and a step is computed again.

Exit 3 is kept for the genuinely ill-posed: non-finite numbers, overflow, a
covariance that is indefinite beyond :math:`\\tau`, and a loop with a pole in
the right half-plane driven by a random source (its variance grows without
bound).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError, NumericalError
from ..memo import Memo
from ..plant.lti import unstable_pole
from .discretize import Discretizer, discretize
from .psd import PSD_ROUNDING_FACTOR, check_psd, psd_factor, psd_tolerance  # noqa: F401  (re-exported)
from .blas_threads import single_thread  # noqa: F401  (re-exported)

#: Cached stability verdicts (systems) kept at most (:func:`check_stable_for_noise`).
CACHE_SIZE = 4096
#: Most bytes (keys and arrays) the memo of discrete steps holds (:data:`STEPS`, :func:`discrete_step`).
CACHE_BYTES = 64 * 2**20

_EPS = float(np.finfo(float).eps)


@dataclass(frozen=True)
class Propagation:
    """Output statistics of one linear system on a time grid.

    Attributes
    ----------
    times : numpy.ndarray, shape (T,)
        s.
    mean : numpy.ndarray, shape (T, p)
        Output mean, rad.
    cov : numpy.ndarray, shape (T, p, p)
        Output covariance, rad², positive semi-definite by construction.
    final_state_cov : numpy.ndarray, shape (n, n)
        State covariance at the last time (``final_factor @ final_factor.T``).
    final_mean : numpy.ndarray, shape (n,)
        State mean at the last time.
    final_factor : numpy.ndarray, shape (n, r)
        Factor S of the state covariance at the last time, P = S Sᵀ.
    """

    times: np.ndarray
    mean: np.ndarray
    cov: np.ndarray
    final_state_cov: np.ndarray
    final_mean: np.ndarray | None = None
    final_factor: np.ndarray | None = None

    @property
    def var(self) -> np.ndarray:
        """Output variances, shape (T, p), rad² (>= 0)."""
        return np.clip(np.einsum("tii->ti", self.cov), 0.0, None)

    @property
    def rms(self) -> np.ndarray:
        """Root mean square of each output, sqrt(mean² + variance), shape (T, p), rad."""
        return np.sqrt(self.mean**2 + self.var)


def check_times(times) -> np.ndarray:
    """Validate an output grid: finite, >= 0, strictly increasing (s)."""
    t = np.asarray(times, dtype=float).reshape(-1)
    if t.size == 0:
        raise InputError("expected at least one output time", field="times")
    if not np.all(np.isfinite(t)) or np.any(t < 0):
        raise InputError(f"expected finite times >= 0 s, found {t.tolist()}", field="times")
    if np.any(np.diff(t) <= 0):
        raise InputError(f"expected strictly increasing times, found {t.tolist()}", field="times")
    return t


# ----------------------------------------------------------------------------- PSD up to rounding


@dataclass(frozen=True)
class DiscreteStep:
    """The exact discretisation of one system over one step, with a factor of its noise.

    Attributes
    ----------
    phi : numpy.ndarray, shape (n, n)
        Transition matrix e^{F dt}.
    qd : numpy.ndarray, shape (n, n)
        Process-noise covariance (state unit²).
    qd_factor : numpy.ndarray, shape (n, r)
        L with L Lᵀ = qd (:func:`psd_factor`); r = 0 for a noise-free system.
    """

    phi: np.ndarray
    qd: np.ndarray
    qd_factor: np.ndarray


#: The memo of discrete steps (:func:`discrete_step`): keys of F's and W's bytes and the step.
STEPS = Memo(max_bytes=CACHE_BYTES)
#: The systems found stable for a random source (:func:`check_stable_for_noise`).
STABLE = Memo(max_items=CACHE_SIZE)


def discrete_step(f, w, dt: float, *, what: str = "propagation", noise_scale: float = 1.0) -> DiscreteStep:
    """:func:`errbudget.stochastic.discretize.discretize` of ``(f, w)`` over ``dt`` s, cached by (system, dt).

    Identical systems (the same source in every point of a sweep, every output
    step of a uniform grid, a voyage's segments in every budget of a command) are
    discretised and factorised once; the memo keeps the most recent up to
    :data:`CACHE_BYTES` (module docstring).

    ``noise_scale`` c: the noise intensity is c² w, with ``w`` the intensity of a unit
    source; the step of ``w`` is computed (and cached) and its noise scaled, Q = c² Q(w),
    L = c L(w). So a source's rows are exactly homogeneous in its magnitude (what
    an allocation relies on), whatever the discretisation's rounding in a stiff loop.
    """
    if noise_scale != 1.0:
        base = discrete_step(f, w, dt, what=what)
        return DiscreteStep(phi=base.phi, qd=base.qd * noise_scale**2, qd_factor=base.qd_factor * noise_scale)
    f = np.ascontiguousarray(f, dtype=float)
    w = np.ascontiguousarray(w, dtype=float)
    key = (f.shape, f.tobytes(), w.tobytes(), float(dt))
    hit = STEPS.get(key)
    if hit is not None:
        return hit
    hit = uncached_step(f, w, dt, what=what)
    STEPS.put(key, hit, nbytes=len(key[1]) + len(key[2]) + hit.phi.nbytes + hit.qd.nbytes + hit.qd_factor.nbytes)
    return hit


def uncached_step(f, w, dt: float, *, what: str = "propagation") -> DiscreteStep:
    """What :func:`discrete_step` computes on a miss (``noise_scale`` 1), never stored: the discretisation
    and the factor of its noise."""
    f = np.asarray(f, dtype=float)
    w = np.asarray(w, dtype=float)
    phi, qd = discretize(f, w, float(dt))
    lq = psd_factor(qd, what=f"{what}: process noise over {float(dt):g} s") if np.any(w) else \
        np.zeros((f.shape[0], 0))
    return DiscreteStep(phi=phi, qd=qd, qd_factor=lq)


def compress_factor(s: np.ndarray, *, keep: int = 0) -> np.ndarray:
    """A covariance factor's columns after the first ``keep`` compressed to at most n by Householder QR.

    ``S = s[:, keep:]`` with P = S Sᵀ: Sᵀ = Q R ⇒ P = Rᵀ R, so Rᵀ (n columns) is the new factor (the
    row signs of R, i.e. the column signs of S, are arbitrary and do not matter, as only S Sᵀ is ever
    used). A factor of n columns or fewer is returned as it is; the first ``keep`` columns (a mean,
    responses) are never touched.
    """
    n = s.shape[0]
    if s.shape[1] - keep <= n:
        return s
    r = np.linalg.qr(s[:, keep:].T, mode="r").T
    if not keep:
        return r
    out = np.empty((n, keep + r.shape[1]))
    out[:, :keep] = s[:, :keep]
    out[:, keep:] = r
    return out


def factor_step(phi: np.ndarray, s: np.ndarray, lq: np.ndarray, *, keep: int = 0, defer: bool = False) -> np.ndarray:
    """One square-root covariance step: S⁺ with S⁺S⁺ᵀ = Φ S Sᵀ Φᵀ + L Lᵀ, at most n (+ keep) columns.

    S⁺ = [Φ S, L], compressed by :func:`compress_factor`. The first ``keep`` columns of ``s``
    (e.g. the mean) are propagated as plain vectors, Φ s_j, and not compressed. With ``defer``
    the columns are only appended, and the caller compresses when the factor has grown (one QR
    every few steps instead of one per step).
    """
    ps = phi @ s
    if not lq.shape[1]:
        return ps
    stacked = np.hstack([ps, lq])                # [Phi S, L]
    return stacked if defer else compress_factor(stacked, keep=keep)


def check_stable_for_noise(f, *, what: str, allowance: float = 0.0) -> None:
    """Raise :class:`NumericalError` if ``f`` has a right-half-plane pole (for a system with a random source).

    ``allowance`` (1/s): a growth rate the model has as an artefact (a plant's
    :attr:`~errbudget.plant.lti.LinearPlant.growth_allowance`), not refused."""
    f = np.ascontiguousarray(f, dtype=float)
    if f.size == 0:
        return
    key = (f.shape, f.tobytes(), allowance)
    if STABLE.get(key):
        return
    worst = unstable_pole(f, allowance=allowance)
    if worst is not None:
        raise NumericalError(f"{what}: the loop is unstable (pole at {worst.real:+.6g}{worst.imag:+.6g}j rad/s) "
                             "and driven by a random source, whose variance then grows without bound; make the "
                             "loop stable (check [tuning] mistuning, [pendulum], [gyro], [platform]) or remove "
                             "the source")
    STABLE.put(key, True)


def propagate(f, w, h, x0, p0, times, *, what: str = "propagation", p0_factor=None,
              growth_allowance: float = 0.0, noise_scale: float = 1.0) -> Propagation:
    """Propagate mean and covariance of ``ẋ = F x + G w, y = H x`` from t = 0.

    The covariance is carried as a factor (see the module docstring), so a
    reported variance is a sum of squares and never negative.

    Parameters
    ----------
    f, w : array_like, shape (n, n)
        State matrix (1/s) and noise intensity G q Gᵀ.
    h : array_like, shape (p, n)
        Output matrix.
    x0 : array_like, shape (n,)
        Mean at t = 0.
    p0 : array_like, shape (n, n) or None
        Covariance at t = 0 (ignored when ``p0_factor`` is given).
    times : array_like
        Output times, s, strictly increasing, >= 0.
    what : str
        Label for error messages.
    p0_factor : array_like, shape (n, r), optional
        A factor S0 of the initial covariance, P0 = S0 S0ᵀ (e.g. σ e_u for a
        random constant); default :func:`psd_factor` of ``p0``.
    growth_allowance : float
        A growth rate of ``f``, 1/s, that is an artefact of the model and not refused
        (:func:`check_stable_for_noise`).
    noise_scale : float
        c: the process noise is c² ``w`` (``w`` that of a unit source, :func:`discrete_step`).

    Returns
    -------
    Propagation

    Raises
    ------
    NumericalError
        If ``p0`` is indefinite beyond rounding, the propagation overflows, or
        an unstable system carries a random part.
    """
    t = check_times(times)
    f = np.asarray(f, dtype=float)
    w = np.asarray(w, dtype=float)
    h = np.asarray(h, dtype=float)
    n = f.shape[0]
    x = np.asarray(x0, dtype=float).reshape(n)
    if p0_factor is not None:
        s = np.asarray(p0_factor, dtype=float).reshape(n, -1)
        if not np.all(np.isfinite(s)):
            raise NumericalError(f"{what}: initial covariance factor is not finite")
    else:
        s = psd_factor(np.zeros((n, n)) if p0 is None else p0, what=f"{what}: initial covariance")
    noisy = bool(np.any(w)) and noise_scale != 0.0
    if not noisy:
        w = np.zeros_like(w)
    if noisy or s.shape[1]:
        check_stable_for_noise(f, what=what, allowance=growth_allowance)
    z = np.hstack([x.reshape(n, 1), s])          # Z = [mean, S]: one product per step
    p = h.shape[0]
    dts = np.diff(t, prepend=0.0)
    means = np.empty((t.size, p))
    covs = np.empty((t.size, p, p))
    steps: dict[float, DiscreteStep] = {}
    runs = _uniform_runs(dts, n) if noisy else {}
    k = 0
    with single_thread(t.size):
        while k < t.size:
            dt = float(dts[k])
            if k in runs:                            # a long run of equal steps: sums of squared responses
                m = runs[k]
                pr = propagate_uniform(f, w, h, z, t[k:k + m], dts[k:k + m], what, noise_scale=noise_scale)
                means[k:k + m] = pr.mean
                covs[k:k + m] = pr.cov
                z = np.hstack([pr.final_mean.reshape(n, 1), pr.final_factor])
                k += m
                continue
            if dt > 0:
                step = steps.get(dt)
                if step is None:
                    step = steps[dt] = discrete_step(f, w, dt, what=what, noise_scale=noise_scale)
                if noisy:
                    z = factor_step(step.phi, z, step.qd_factor, keep=1)
                else:
                    z = step.phi @ z                 # x_{k+1} = Phi x_k,  S_{k+1} = Phi S_k
            hz = h @ z
            means[k] = hz[:, 0]
            hs = hz[:, 1:]
            covs[k] = hs @ hs.T                      # H P H' = (H S)(H S)'
            k += 1
    _check_finite(means, covs, z, t, what)
    s = z[:, 1:]
    return Propagation(times=t, mean=means, cov=covs, final_state_cov=s @ s.T, final_mean=z[:, 0].copy(),
                       final_factor=s.copy())


#: Shortest run of equal steps propagated as sums of squared responses (below it, step by step).
MIN_UNIFORM_RUN = 32
#: Most numbers (8 bytes each) one run holds at once: longer runs are cut into pieces of this size.
MAX_RUN_NUMBERS = 4_000_000


def _uniform_runs(dts: np.ndarray, n: int) -> dict[int, int]:
    """Where the grid has long runs of equal positive steps: ``{first index: length}``.

    Any grid qualifies piecewise (a uniform grid after a few awkward first points,
    an ``--every`` grid with its end point), so that only the irregular points
    pay a QR step each. A run holds at most :data:`MAX_RUN_NUMBERS` numbers.
    """
    runs: dict[int, int] = {}
    if dts.size < MIN_UNIFORM_RUN:
        return runs
    cut = np.flatnonzero(dts[1:] != dts[:-1]) + 1
    starts = np.concatenate([[0], cut])
    ends = np.concatenate([cut, [dts.size]])
    piece = max(MIN_UNIFORM_RUN, MAX_RUN_NUMBERS // (n * (3 * n + 1)))
    for a, b in zip(starts.tolist(), ends.tolist()):
        if b - a >= MIN_UNIFORM_RUN and dts[a] > 0:
            for c in range(a, b, piece):
                if min(b, c + piece) - c >= MIN_UNIFORM_RUN:
                    runs[c] = min(b, c + piece) - c
    return runs


def propagate_uniform(f, w, h, z, t, dts, what: str, *, noise_scale: float = 1.0) -> Propagation:
    """:func:`propagate` on a uniform grid: the output covariance as a sum of squared responses, no QR per step.

    With one step Φ, L (L Lᵀ = Q) for every interval, the factor of P_k is
    ``[Φ^k S0, Φ^{k-1} L, …, Φ L, L]``, so the output covariance is

    .. math::  H P_k H^T = (H Φ^k S_0)(H Φ^k S_0)^T + \\sum_{i<k} (H Φ^i L)(H Φ^i L)^T ,

    the responses ``H Φ^i [x0, S0, L]`` advancing by one product per step. Each
    term is a square, so the sum is positive semi-definite by construction; the
    final state factor is the QR compression of all the columns at once.

    Parameters
    ----------
    f, w, h : numpy.ndarray
        As :func:`propagate` (1/s, intensity, output rows); the stability of ``f`` is not checked here.
    z : numpy.ndarray, shape (n, 1 + r0)
        ``[x0, S0]``: the mean and a factor of the covariance at ``t[0]``.
    t : numpy.ndarray
        Output times, s.
    dts : numpy.ndarray
        Step before each time, s: one positive value, or 0 for a first time that is the start.
    what : str
        Label for error messages.
    noise_scale : float
        As :func:`propagate`.

    Returns
    -------
    Propagation
    """
    step = discrete_step(f, w, float(dts[dts > 0][0]), what=what, noise_scale=noise_scale)
    phi, lq = step.phi, step.qd_factor
    n, c = z.shape[0], z.shape[1]
    live = dts > 0
    r = lq.shape[1]
    states = np.zeros((t.size, n, c + r))
    y = None
    with single_thread(t.size):
        for k, moving in enumerate(live.tolist()):
            if not moving:                       # t = 0: [x0, S0], no noise yet
                states[k, :, :c] = z
                continue
            # after m steps: [Phi^m x0, Phi^m S0, Phi^{m-1} L] (the noise enters at the end of step 1)
            y = np.hstack([phi @ z, lq]) if y is None else phi @ y
            states[k] = y
    hy = np.matmul(h, states)                    # (T, p, columns)
    means = hy[:, :, 0]
    hs = hy[:, :, 1:c]
    covs = np.einsum("tpr,tqr->tpq", hs, hs)     # (H Phi^k S0)(H Phi^k S0)'
    # after m steps, sum_{i<m} (H Phi^i L)(H Phi^i L)': a running sum of the L columns' squares
    hl = hy[:, :, c:]
    terms = np.einsum("tpr,tqr->tpq", hl, hl)
    covs = covs + np.cumsum(terms, axis=0)
    zf = states[-1][:, :c]
    if not (np.all(np.isfinite(means)) and np.all(np.isfinite(covs)) and np.all(np.isfinite(states[-1]))):
        _check_finite(means, covs, np.full((n, 1), np.nan), t, what)
    # final factor: [Phi^K S0, Phi^{K-1} L, ..., L] compressed by one QR
    allcols = np.hstack([zf[:, 1:], states[live][:, :, c:].transpose(1, 0, 2).reshape(n, -1)])
    sf = compress_factor(allcols)
    return Propagation(times=t, mean=means.copy(), cov=covs, final_state_cov=sf @ sf.T, final_mean=zf[:, 0].copy(),
                       final_factor=sf)


def _check_finite(means, covs, z, t, what: str) -> None:
    """Non-finite numbers stay non-finite, so one check after the loop finds the first bad time."""
    if np.all(np.isfinite(z)) and np.all(np.isfinite(means)) and np.all(np.isfinite(covs)):
        return
    bad = ~(np.isfinite(means).all(axis=1) & np.isfinite(covs).reshape(len(t), -1).all(axis=1))
    when = float(t[np.argmax(bad)]) if bad.any() else float(t[-1])
    raise NumericalError(f"{what}: propagation overflowed at t = {when:g} s; expected a stable loop "
                         "(check [tuning], [pendulum], [gyro], [platform])")


def propagate_responses(f, h, x0, times, *, what: str = "response") -> np.ndarray:
    """Responses ``y = H x(t)`` of the noise-free ``ẋ = F x`` from several initial states at once.

    Parameters
    ----------
    f : array_like, shape (n, n)
        State matrix, 1/s.
    h : array_like, shape (p, n)
        Output matrix.
    x0 : array_like, shape (n,) or (n, m)
        Initial state(s), the columns propagated together (one product per step).
    times : array_like
        Output times, s, strictly increasing, >= 0.
    what : str
        Label for error messages.

    Returns
    -------
    numpy.ndarray, shape (T, p) or (T, p, m)
        Signed responses.

    Raises
    ------
    NumericalError
        If the propagation overflows.
    """
    t = check_times(times)
    f = np.asarray(f, dtype=float)
    h = np.asarray(h, dtype=float)
    n = f.shape[0]
    x = np.asarray(x0, dtype=float)
    single = x.ndim == 1
    z = x.reshape(n, -1)
    zero = np.zeros((n, n))
    dts = np.diff(t, prepend=0.0)
    phis = {dt: discrete_step(f, zero, dt, what=what).phi for dt in sorted(set(dts[dts > 0].tolist()))}
    states = np.empty((t.size, n, z.shape[1]))
    with single_thread(t.size):
        for k, dt in enumerate(dts.tolist()):
            if dt > 0:
                z = phis[dt] @ z                  # x_{k+1} = Phi x_k
            states[k] = z
    out = np.matmul(h, states)                    # y_k = H x_k, all times in one product
    if not np.all(np.isfinite(out)):
        raise NumericalError(f"{what}: propagation overflowed; expected a stable loop")
    return out[:, :, 0] if single else out


__all__ = ["Propagation", "DiscreteStep", "Discretizer", "check_times", "check_psd", "psd_factor", "psd_tolerance",
           "discrete_step", "uncached_step", "STEPS", "compress_factor", "factor_step", "propagate", "propagate_responses", "single_thread", "PSD_ROUNDING_FACTOR"]
