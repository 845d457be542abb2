"""Exact discretisation of a linear system driven by white noise.

For :math:`\\dot x = A x + G w`, with :math:`w` white of power spectral density
matrix :math:`Q` (so :math:`W = G Q G^T`), the exact transition over a step
:math:`\\Delta t` is

.. math::

    \\Phi = e^{A \\Delta t}, \\qquad
    Q_d = \\int_0^{\\Delta t} e^{A s}\\, W\\, e^{A^T s}\\, ds .

Why not one matrix exponential
------------------------------
The error models here are stiff: platform and gyro loop poles near 100 rad/s
(and up to 1e8 rad/s for the differentiator-lag pole :math:`1/(\\gamma T)` of a
pendulum that keeps its own inertia :math:`J_P`) sit beside the Schuler pole
(1/800 rad/s) and the Earth rate (7.3e-5 rad/s). Van Loan's block exponential
contains :math:`e^{-A\\Delta t}`, which grows like :math:`e^{|\\lambda|\\Delta t}` and
destroys every digit; squaring :math:`\\Phi` from a tiny step loses the slow modes,
because :math:`e^{Ah} = I + O(10^{-12})` keeps only four digits of the increment.

What this module does
---------------------
1. Split :math:`\\Delta t = 2^k h` with :math:`\\|A\\|_1 h \\le 1/2`.
2. On the short step compute the *increment* :math:`E_h = e^{Ah} - I = A\\,\\int_0^h e^{As}ds`
   (from the exponential of :math:`[[A, I], [0, 0]]h`, no cancellation) and
   :math:`Q_h` by Van Loan's method (accurate because :math:`\\|A h\\|` is small).
3. Double *k* times:  :math:`Q_{2h} = Q_h + \\Phi_h Q_h \\Phi_h^T`,
   :math:`E_{2h} = E_h (2I + E_h)` — both exact identities.
4. Return :math:`\\Phi = I + E`, and :math:`Q_d` symmetrised.

The transition keeps relative precision in the slow modes, whatever the ratio of
fast to slow poles. The noise does so too, except where white noise enters a slow
state directly and a fast loop cancels it (a white gyro drift beside the
differentiator-lag pole 1/(γT) of a three-axis model: the position error is the
difference of the drift and the fast loop's tracking of it). There the doubling
rounds at about 1e-16 of the fast state's variance, i.e. 3e-5 of a slow output's
variance over 1 h at T = 1 ms (1.3e11 rad/s), 4e-8 at 10 ms, 3e-9 at 100 ms
(``tests/test_lag_stiffness.py``, against a 50-digit eigen-decomposition). The loss
is in the representation, not the doubling: the short step's Q and E rounded to
double already carry it (doubling them in 80-bit arithmetic changes nothing), since
in the states (s, lag, lat) the slow part is a difference of entries 1e16 apart. The
remedy is coordinates that separate the lag's fast mode, built analytically by the
plant (σ = s - lag, μ = (J_P s + A lag)/(J_P + A), position states less their fast
part); a transform of the assembled matrix computes the small coefficients as
differences and gains only a factor 5-10. The
budget and the filter discretise each source's noise at unit magnitude and add
the sources' noise columns (:func:`errbudget.stochastic.propagation.discrete_step`),
so rows stay exactly homogeneous and additive whatever this rounding.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import NumericalError
from .expm import expm, expm_many

#: Largest ||A h||_1 of the short step.
SHORT_STEP_NORM = 0.5


def _short_step(a: np.ndarray, w: np.ndarray | None, h: float) -> tuple[np.ndarray, np.ndarray | None]:
    """E = e^{Ah} - I and Q over a short step h; Q is None for a noise-free system (``w`` None)."""
    n = a.shape[0]
    # [[A, I], [0, 0]] h  ->  [[e^{Ah}, S], [0, I]],  S = int_0^h e^{As} ds,  E = A S
    aug = np.zeros((2 * n, 2 * n))
    aug[:n, :n] = a * h
    aug[:n, n:] = np.eye(n) * h
    s = expm(aug)[:n, n:]
    e = a @ s
    if w is None:
        return e, None
    # Van Loan: expm([[-A, W], [0, A^T]] h) = [[., F12], [0, F22]],  Q = F22^T F12
    vl = np.zeros((2 * n, 2 * n))
    vl[:n, :n] = -a * h
    vl[:n, n:] = w * h
    vl[n:, n:] = a.T * h
    f = expm(vl)
    q = f[n:, n:].T @ f[:n, n:]
    return e, 0.5 * (q + q.T)


def discretize(a, w, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact transition matrix and process-noise covariance over one step.

    Parameters
    ----------
    a : array_like, shape (n, n)
        Continuous-time state matrix, 1/s.
    w : array_like, shape (n, n)
        Noise intensity :math:`W = G Q G^T` (state units squared per second),
        symmetric positive semi-definite; zeros for a noise-free system.
    dt : float
        Step, s (>= 0).

    Returns
    -------
    phi : numpy.ndarray, shape (n, n)
        :math:`e^{A\\,dt}`.
    qd : numpy.ndarray, shape (n, n)
        :math:`\\int_0^{dt} e^{As} W e^{A^Ts} ds`, symmetric.

    Raises
    ------
    NumericalError
        If the result is not finite.

    Examples
    --------
    A double integrator driven by white acceleration of PSD q has
    :math:`Q_d = q [[dt^3/3, dt^2/2], [dt^2/2, dt]]`:

    >>> import numpy as np
    >>> phi, qd = discretize([[0, 1], [0, 0]], [[0, 0], [0, 2.0]], 3.0)
    >>> np.allclose(qd, 2.0 * np.array([[9.0, 4.5], [4.5, 3.0]]))
    True
    """
    a = np.asarray(a, dtype=float)
    w = np.asarray(w, dtype=float)
    n = a.shape[0]
    if dt < 0:
        raise ValueError(f"discretize: expected dt >= 0, found {dt}")
    if dt == 0 or n == 0:
        return np.eye(n), np.zeros((n, n))
    norm = float(np.abs(a).sum(axis=0).max()) if n else 0.0
    k = max(0, math.ceil(math.log2(norm * dt / SHORT_STEP_NORM))) if norm > 0 else 0
    h = dt / 2.0**k
    noisy = bool(np.any(w))          # a noise-free system (a response) has Q = 0: no Van Loan, no Q doubling
    e, q = _short_step(a, w if noisy else None, h)
    eye = np.eye(n)
    for _ in range(k):
        if noisy:
            phi = eye + e
            q = q + phi @ q @ phi.T      # Q_2h = Q_h + Phi_h Q_h Phi_h^T
            q = 0.5 * (q + q.T)
        e = e @ (2.0 * eye + e)          # E_2h = e^{2Ah} - I = E_h (2I + E_h)
    phi = eye + e
    if not noisy:
        q = np.zeros((n, n))
    if not (np.all(np.isfinite(phi)) and np.all(np.isfinite(q))):
        raise NumericalError(f"discretisation over {dt} s overflowed (largest |A| column sum {norm:.3g} 1/s)")
    return phi, q


def discretize_many(a, w, dt) -> tuple[np.ndarray, np.ndarray]:
    """:func:`discretize` of a stack of systems, each over its own step, in one batched pass.

    The same algorithm item by item (the short step ``h = dt / 2^k`` with
    ``||A||_1 h <= 1/2``, its increment and Van Loan noise by :func:`~errbudget.stochastic.expm.expm_many`,
    then ``k`` doublings), with the products of every item done together, so that a
    stack of small systems (the sources of one plant at one step, or one system at
    several steps) costs about the Python of one. Systems of different sizes are
    stacked padded with zero rows and columns (a decoupled state with no noise:
    its block of Φ is the identity and of Q_d zero, the rest unchanged).

    Parameters
    ----------
    a : array_like, shape (B, n, n)
        State matrices, 1/s.
    w : array_like, shape (B, n, n)
        Noise intensities (zeros for a noise-free system: no Van Loan, Q_d = 0).
    dt : array_like, shape (B,)
        Steps, s (>= 0).

    Returns
    -------
    phi, qd : numpy.ndarray, shape (B, n, n)
        Equal to :func:`discretize` of each item to rounding.

    Raises
    ------
    NumericalError
        If a result is not finite.
    """
    a = np.asarray(a, dtype=float)
    w = np.asarray(w, dtype=float)
    dt = np.asarray(dt, dtype=float).reshape(-1)
    count, n = a.shape[0], a.shape[1]
    if np.any(dt < 0):
        raise ValueError(f"discretize_many: expected dt >= 0, found {dt.min()}")
    eye = np.eye(n)
    phi = np.broadcast_to(eye, a.shape).copy()
    q = np.zeros_like(a)
    if count == 0 or n == 0:
        return phi, q
    norm = np.abs(a).sum(axis=1).max(axis=1)
    moving = (dt > 0) & (norm >= 0)
    with np.errstate(divide="ignore"):
        k = np.where((norm > 0) & (dt > 0), np.ceil(np.log2(np.where(norm * dt > 0, norm * dt, 1.0)
                                                             / SHORT_STEP_NORM)), 0.0)
    k = np.maximum(k, 0).astype(int)
    h = dt / 2.0 ** k
    noisy = np.any(w != 0, axis=(1, 2)) & moving
    # [[A, I], [0, 0]] h  ->  [[e^{Ah}, S], [0, I]],  E = A S
    aug = np.zeros((count, 2 * n, 2 * n))
    aug[:, :n, :n] = a * h[:, None, None]
    aug[:, :n, n:] = eye * h[:, None, None]
    idx = np.flatnonzero(moving)
    e = np.zeros_like(a)
    e[idx] = a[idx] @ expm_many(aug[idx])[:, :n, n:]
    nz = np.flatnonzero(noisy)
    if nz.size:
        # Van Loan: expm([[-A, W], [0, A^T]] h) = [[., F12], [0, F22]],  Q = F22^T F12
        vl = np.zeros((nz.size, 2 * n, 2 * n))
        hn = h[nz][:, None, None]
        vl[:, :n, :n] = -a[nz] * hn
        vl[:, :n, n:] = w[nz] * hn
        vl[:, n:, n:] = np.swapaxes(a[nz], 1, 2) * hn
        f = expm_many(vl)
        qn = np.swapaxes(f[:, n:, n:], 1, 2) @ f[:, :n, n:]
        q[nz] = 0.5 * (qn + np.swapaxes(qn, 1, 2))
    # doublings, the items with the most first: at pass j the items still doubling are a prefix (views)
    order = np.argsort(-k, kind="stable")
    ks, noisy_s = k[order], noisy[order]
    e, q = e[order], q[order]
    for it in range(int(ks[0]) if ks.size else 0):
        live = int(np.count_nonzero(ks > it))
        el, ql = e[:live], q[:live]
        if noisy_s[:live].any():
            ph = eye + el
            qq = ql + ph @ ql @ ph.transpose(0, 2, 1)            # Q_2h = Q_h + Phi_h Q_h Phi_h^T
            ql[...] = 0.5 * (qq + qq.transpose(0, 2, 1))
        el[...] = el @ (2.0 * eye + el)                           # E_2h = E_h (2I + E_h)
    back = np.empty_like(order)
    back[order] = np.arange(order.size)
    e, q = e[back], q[back]
    phi = eye + e
    if not (np.all(np.isfinite(phi)) and np.all(np.isfinite(q))):
        raise NumericalError(f"discretisation over {float(dt.max())} s overflowed (largest |A| column sum "
                             f"{float(norm.max()):.3g} 1/s)")
    return phi, q


class Discretizer:
    """Caches :func:`discretize` results of one system by step length.

    Output grids are mostly uniform, so a 24-hour budget at 1-minute outputs
    discretises once and propagates 1440 times.
    """

    def __init__(self, a, w):
        self.a = np.asarray(a, dtype=float)
        self.w = np.asarray(w, dtype=float)
        self._cache: dict[float, tuple[np.ndarray, np.ndarray]] = {}

    def __call__(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        key = float(dt)
        hit = self._cache.get(key)
        if hit is None:
            hit = self._cache[key] = discretize(self.a, self.w, key)
        return hit
