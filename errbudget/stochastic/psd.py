"""Positive semi-definite up to rounding: the one definiteness policy of the engine.

A covariance is judged on its own scale, never on a correlation matrix (whose
diagonal can be rounding noise near every Schuler-period multiple). The
tolerance is τ(M) = c·n·ε·‖M‖₂ with c = :data:`PSD_ROUNDING_FACTOR`; its
derivation is in :mod:`errbudget.stochastic.propagation` and ``docs/physics.md``.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError, NumericalError

#: c in the rounding tolerance tau(M) = c n eps ||M||_2 of :func:`psd_factor`.
PSD_ROUNDING_FACTOR = 1024.0

_EPS = float(np.finfo(float).eps)


def psd_tolerance(m) -> float:
    """The rounding tolerance τ(M) = c·n·ε·‖M‖₂ of a symmetric matrix (same unit as ``m``).

    ``c`` is :data:`PSD_ROUNDING_FACTOR`; the derivation is in the module docstring.
    """
    m = np.asarray(m, dtype=float)
    if m.size == 0:
        return 0.0
    return PSD_ROUNDING_FACTOR * m.shape[0] * _EPS * float(np.linalg.norm(m, 2))


def psd_factor(m, *, what: str = "covariance") -> np.ndarray:
    """A factor L (n, r) with L Lᵀ = M, for M symmetric positive semi-definite up to rounding.

    M is scaled to unit diagonal, ``C = D⁻¹ M D⁻¹`` (for accuracy: the states of
    one error model differ by twenty orders of magnitude), eigen-factorised, and
    ``L = D V √Λ`` over the eigenvalues above ``n·ε·λ_max(C)`` (smaller ones are
    rounding and dropped, so ``r`` is the numerical rank). Definiteness is judged
    on M's own scale: the dropped negative part N must have ‖N‖₂ <= τ(M)
    (:func:`psd_tolerance`); so must the asymmetry, and the rows of states with
    zero or negative variance. When the scaling itself is ill-posed (variances
    below M's rounding level, whose correlations are noise and can exceed 1),
    the eigen-decomposition of M itself judges and factors.

    Parameters
    ----------
    m : array_like, shape (n, n)
        Symmetric positive semi-definite up to rounding, any unit u.
    what : str
        Label for error messages.

    Returns
    -------
    numpy.ndarray, shape (n, r)
        Unit √u; ``r`` is 0 for a zero matrix.

    Raises
    ------
    NumericalError
        If ``m`` is not finite, not symmetric, or indefinite beyond τ(M).

    Examples
    --------
    >>> l = psd_factor([[4.0, 2.0], [2.0, 1.0]])   # rank one
    >>> l.shape, bool(np.allclose(l @ l.T, [[4, 2], [2, 1]]))
    ((2, 1), True)
    >>> psd_factor([[1.0, 0.0], [0.0, -1e-30]]).shape   # a rounding-sized negative is zero
    (2, 1)
    """
    q = np.asarray(m, dtype=float)
    if q.ndim != 2 or q.shape[0] != q.shape[1]:
        raise InputError(f"{what}: expected a square matrix but found shape {q.shape}")
    n = q.shape[0]
    if not np.all(np.isfinite(q)):
        raise NumericalError(f"{what}: not finite (an overflow or an unstable loop)")
    if n == 0 or not np.any(q):
        return np.zeros((n, 0))
    tau = psd_tolerance(q)
    asym = float(np.max(np.abs(q - q.T)))
    if asym > tau:
        raise NumericalError(f"{what}: not symmetric (largest |M - Mᵀ| {asym:.3g} against a rounding "
                             f"tolerance of {tau:.3g})")
    q = 0.5 * (q + q.T)
    diag = np.diag(q).copy()
    live = diag > 0
    dead = ~live
    if np.any(dead):
        # a state with zero (or rounding-negative) variance must have a rounding-sized row
        # (or a variance that rounding made negative: then M's own eigen-decomposition decides)
        worst = float(np.max(np.abs(q[dead])))
        if worst > tau:
            return _unscaled_factor(q, tau, what)
    nz = np.flatnonzero(live)
    out = np.zeros((n, 0))
    if nz.size == 0:
        return out
    d = np.sqrt(diag[nz])
    c = q[np.ix_(nz, nz)] / np.outer(d, d)       # unit diagonal, for accuracy only
    c = 0.5 * (c + c.T)
    lam, vec = np.linalg.eigh(c)
    dv = d[:, None] * vec                        # columns D v_i; M = sum (D v_i) lam_i (D v_i)'
    neg = lam < 0
    if np.any(neg):
        # ||N||_2 of the dropped negative part, N = sum_{lam<0} (D v) lam (D v)'
        part = (dv[:, neg] * lam[neg]) @ dv[:, neg].T
        defect = float(np.linalg.norm(part, 2))
        if defect > tau:
            # The unit-diagonal scaling is itself ill-posed when some variances lie below M's own rounding
            # level (Q_d over a nanosecond step: the slow states' entries are rounding noise, and their
            # "correlations" exceed 1). M's own eigen-decomposition then decides, and gives the factor.
            return _unscaled_factor(q, tau, what)
    keep = lam > nz.size * _EPS * float(lam[-1])
    factor = np.zeros((n, int(keep.sum())))
    factor[nz] = dv[:, keep] * np.sqrt(lam[keep])
    return factor


def psd_factors(stack, *, what: str = "covariance") -> list[np.ndarray]:
    """:func:`psd_factor` of each matrix of a stack (B, n, n), with one batched eigen-decomposition for the
    matrices of the common case (finite, symmetric to the tolerance, every variance positive, no negative
    eigenvalue beyond it: the same steps as :func:`psd_factor`, the same factor); any other matrix is
    handed to :func:`psd_factor` itself, which judges it and raises as it does.

    Raises
    ------
    NumericalError
        As :func:`psd_factor`, for the first matrix it refuses.
    """
    q = np.asarray(stack, dtype=float)
    count, n = q.shape[0], q.shape[1]
    out: list = [None] * count
    if count == 0 or n == 0:
        return [np.zeros((n, 0)) for _ in range(count)]
    finite = np.all(np.isfinite(q), axis=(1, 2))
    safe = np.where(finite[:, None, None], q, 0.0)
    tau = PSD_ROUNDING_FACTOR * n * _EPS * np.linalg.norm(safe, 2, axis=(1, 2))
    sym = 0.5 * (safe + safe.transpose(0, 2, 1))
    diag = np.diagonal(sym, axis1=1, axis2=2)
    easy = finite & np.any(safe != 0, axis=(1, 2)) & (np.max(np.abs(safe - safe.transpose(0, 2, 1)), axis=(1, 2))
                                                     <= tau) & np.all(diag > 0, axis=1)
    idx = np.flatnonzero(easy)
    if idx.size:
        d = np.sqrt(diag[idx])
        c = sym[idx] / (d[:, :, None] * d[:, None, :])          # unit diagonal, for accuracy only
        c = 0.5 * (c + c.transpose(0, 2, 1))
        lam, vec = np.linalg.eigh(c)
        dv = d[:, :, None] * vec                                # columns D v_i
        for k, i in enumerate(idx.tolist()):
            neg = lam[k] < 0
            if np.any(neg):
                part = (dv[k][:, neg] * lam[k][neg]) @ dv[k][:, neg].T
                if float(np.linalg.norm(part, 2)) > tau[i]:
                    continue                                    # psd_factor decides below
            keep = lam[k] > n * _EPS * float(lam[k][-1])
            out[i] = dv[k][:, keep] * np.sqrt(lam[k][keep])
    for i in range(count):
        if out[i] is None:
            out[i] = psd_factor(q[i], what=what)
    return out


def _unscaled_factor(q: np.ndarray, tau: float, what: str) -> np.ndarray:
    """:func:`psd_factor` on M's own scale: ``V √Λ`` over the eigenvalues above ``n·ε·λ_max``."""
    lam, vec = np.linalg.eigh(q)
    defect = float(-lam[0]) if lam[0] < 0 else 0.0      # ||N||_2 of the negative part
    if defect > tau:
        raise NumericalError(f"{what}: not positive semi-definite (negative part of norm {defect:.3g} "
                             f"against a rounding tolerance of {tau:.3g} = {PSD_ROUNDING_FACTOR:g}·n·eps·||M||)")
    keep = lam > q.shape[0] * _EPS * float(lam[-1])
    return vec[:, keep] * np.sqrt(lam[keep])


def check_psd(p: np.ndarray, *, what: str) -> None:
    """Raise :class:`NumericalError` unless ``p`` is symmetric PSD up to rounding (:func:`psd_factor`)."""
    psd_factor(p, what=what)


# ----------------------------------------------------------------------------- discretisation cache
