"""Mean and covariance propagation on an output time grid, exactly discretised.

For ``ẋ = F x + G w`` the mean and covariance at the output times satisfy

.. math::  \\bar x_{k+1} = \\Phi_k \\bar x_k, \\qquad P_{k+1} = \\Phi_k P_k \\Phi_k^T + Q_k,

with :math:`\\Phi_k, Q_k` the exact discretisation over :math:`t_{k+1} - t_k`
(:mod:`errbudget.discretize`). Because the discretisation is exact, the values
at a time do not depend on which other times were requested.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .discretize import Discretizer
from .errors import InputError, NumericalError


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
        Output covariance, rad².
    final_state_cov : numpy.ndarray, shape (n, n)
        State covariance at the last time.
    """

    times: np.ndarray
    mean: np.ndarray
    cov: np.ndarray
    final_state_cov: np.ndarray

    @property
    def rms(self) -> np.ndarray:
        """Root mean square of each output, sqrt(mean² + variance), shape (T, p), rad."""
        var = np.clip(np.einsum("tii->ti", self.cov), 0.0, None)
        return np.sqrt(self.mean**2 + var)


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


def check_psd(p: np.ndarray, *, what: str) -> None:
    """Raise :class:`NumericalError` unless ``p`` is symmetric positive semi-definite."""
    if not np.all(np.isfinite(p)):
        raise NumericalError(f"{what}: covariance is not finite")
    diag = np.diag(p).copy() if p.size else np.zeros(0)
    scale = float(np.max(np.abs(diag))) if diag.size else 0.0
    if scale == 0.0:
        return
    if np.any(diag < -1e-12 * scale):
        raise NumericalError(f"{what}: a variance is negative ({diag.min():.3g} against a scale of {scale:.3g})")
    # judge definiteness on the correlation matrix: states differ by many orders of magnitude in SI
    d = np.sqrt(np.clip(diag, 0.0, None))
    live = d > 1e-150
    dl = d[live]
    corr = p[np.ix_(live, live)] / np.outer(dl, dl)
    if np.max(np.abs(corr - corr.T), initial=0.0) > 1e-9:
        raise NumericalError(f"{what}: covariance lost symmetry")
    lowest = float(np.linalg.eigvalsh(corr).min()) if corr.size else 0.0
    if lowest < -1e-7:
        raise NumericalError(f"{what}: covariance lost positive semi-definiteness "
                             f"(correlation-matrix eigenvalue {lowest:.3g})")


def propagate(f, w, h, x0, p0, times, *, what: str = "propagation") -> Propagation:
    """Propagate mean and covariance of ``ẋ = F x + G w, y = H x`` from t = 0.

    Parameters
    ----------
    f, w : array_like, shape (n, n)
        State matrix (1/s) and noise intensity G q Gᵀ.
    h : array_like, shape (p, n)
        Output matrix.
    x0, p0 : array_like
        Mean (n,) and covariance (n, n) at t = 0.
    times : array_like
        Output times, s, strictly increasing, >= 0.
    what : str
        Label for error messages.

    Returns
    -------
    Propagation

    Raises
    ------
    NumericalError
        If the final covariance is not symmetric positive semi-definite.
    """
    t = check_times(times)
    f = np.asarray(f, dtype=float)
    h = np.asarray(h, dtype=float)
    disc = Discretizer(f, w)
    x = np.asarray(x0, dtype=float).copy()
    p = np.asarray(p0, dtype=float).copy()
    means = np.empty((t.size, h.shape[0]))
    covs = np.empty((t.size, h.shape[0], h.shape[0]))
    last = 0.0
    for k, tk in enumerate(t):
        if tk > last:
            phi, q = disc(tk - last)
            x = phi @ x                      # x_{k+1} = Phi x_k
            p = phi @ p @ phi.T + q          # P_{k+1} = Phi P Phi' + Q
            p = 0.5 * (p + p.T)
            last = tk
        means[k] = h @ x
        covs[k] = h @ p @ h.T
        if np.any(np.diag(covs[k]) < -1e-12 * max(1e-300, float(np.max(np.abs(covs[k]))))):
            raise NumericalError(f"{what}: negative output variance at t = {tk:g} s")
    check_psd(p, what=what)
    return Propagation(times=t, mean=means, cov=covs, final_state_cov=p)
