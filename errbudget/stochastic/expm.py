"""Matrix exponential in numpy: scaling and squaring with Padé approximants.

The algorithm of Higham (2005), "The scaling and squaring method for the
matrix exponential revisited", SIAM J. Matrix Anal. Appl. 26(4), 1179-1193
(Algorithm 2.3): the smallest Padé degree m in {3, 5, 7, 9, 13} whose bound
theta_m covers the matrix is used directly; above theta_13 the matrix is
scaled by 2^-s to within theta_13, the [13/13] approximant is formed and
squared s times; with the choice of m and s of Al-Mohy and Higham (2009), "A
new scaling and squaring algorithm for the matrix exponential", SIAM J.
Matrix Anal. Appl. 31(3), 970-989, which avoids over-scaling. Backward error is at the unit roundoff in exact
arithmetic. A matrix that needs squaring is balanced first (:func:`errbudget.plant.lti.matrix_balance`,
exact powers of 2) when that lowers its norm. It replaces :func:`scipy.linalg.expm` on the budget path, so that
``errbudget budget`` need not import scipy (0.4 s of start-up).

>>> import numpy as np
>>> bool(np.allclose(expm(np.array([[0.0, 1.0], [-1.0, 0.0]])),
...                  [[np.cos(1), np.sin(1)], [-np.sin(1), np.cos(1)]], rtol=1e-15, atol=1e-15))
True
"""

from __future__ import annotations

import math

import numpy as np

from ..plant.lti import matrix_balance

_UNIT_ROUNDOFF = 2.0 ** -53

#: theta_m of Higham (2005), Table 2.3: largest ||A||_1 for which the [m/m] approximant is accurate.
_THETA = {3: 1.495585217958292e-2, 5: 2.539398330063230e-1, 7: 9.504178996162932e-1,
          9: 2.097847961257068e0, 13: 5.371920351148152e0}

#: Coefficients b_0..b_m of the [m/m] Padé approximant of e^x (numerator; the denominator alternates signs).
_B = {
    3: (120.0, 60.0, 12.0, 1.0),
    5: (30240.0, 15120.0, 3360.0, 420.0, 30.0, 1.0),
    7: (17297280.0, 8648640.0, 1995840.0, 277200.0, 25200.0, 1512.0, 56.0, 1.0),
    9: (17643225600.0, 8821612800.0, 2075673600.0, 302702400.0, 30270240.0, 2162160.0, 110880.0,
        3960.0, 90.0, 1.0),
    13: (64764752532480000.0, 32382376266240000.0, 7771770303897600.0, 1187353796428800.0,
         129060195264000.0, 10559470521600.0, 670442572800.0, 33522128640.0, 1323241920.0,
         40840800.0, 960960.0, 16380.0, 182.0, 1.0),
}


def _pade_uv(a: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray]:
    """Odd part U and even part V of the [m/m] numerator p_m(A) = V + U (q_m(A) = V - U)."""
    b = _B[m]
    ident = np.eye(a.shape[0])
    a2 = a @ a
    if m == 13:
        a4 = a2 @ a2
        a6 = a4 @ a2
        u = a @ (a6 @ (b[13] * a6 + b[11] * a4 + b[9] * a2) + b[7] * a6 + b[5] * a4 + b[3] * a2 + b[1] * ident)
        v = a6 @ (b[12] * a6 + b[10] * a4 + b[8] * a2) + b[6] * a6 + b[4] * a4 + b[2] * a2 + b[0] * ident
        return u, v
    powers = [ident, a2]
    for _ in range(2, (m + 1) // 2):
        powers.append(powers[-1] @ a2)
    u = a @ sum(b[2 * k + 1] * powers[k] for k in range(len(powers)))
    v = sum(b[2 * k] * powers[k] for k in range(len(powers)))
    return u, v


def _rational(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """r_m = (V - U)^-1 (V + U), formed as I + 2 (V - U)^-1 U: small entries keep their relative accuracy."""
    r = np.linalg.solve((v - u).T, u.T).T   # U and V - U commute: LU of (V - U)^T pivots on columns
    r *= 2.0
    r[np.diag_indices_from(r)] += 1.0
    return r


def _abs_power_norm(absa: np.ndarray, k: int) -> float:
    """||abs(A)^k||_1 by k row-vector products (1^T abs(A)^k, its largest entry)."""
    w = np.ones(absa.shape[0])
    for _ in range(k):
        w = w @ absa
    return float(np.max(w))


def _ell(absa: np.ndarray, norm1: float, m: int) -> int:
    """Al-Mohy and Higham's (2009) extra squarings l_m: 0 unless |c_{2m+1}| ||abs(A)^{2m+1}||_1 / ||A||_1
    exceeds the unit roundoff, where rounding in the Padé evaluation would dominate."""
    c = math.factorial(m) ** 2 / (math.factorial(2 * m) * math.factorial(2 * m + 1))
    alpha = c * _abs_power_norm(absa, 2 * m + 1) / norm1
    if not alpha > 0.0:
        return 0
    return max(0, math.ceil(math.log2(alpha / _UNIT_ROUNDOFF) / (2 * m)))


def _norm1(x: np.ndarray) -> float:
    return float(np.max(np.sum(np.abs(x), axis=0)))


def expm(a) -> np.ndarray:
    """e^A of a real square matrix (Padé scaling and squaring, Higham 2005 / Al-Mohy and Higham 2009).

    Parameters
    ----------
    a : array_like, shape (n, n)
        Real square matrix.

    Returns
    -------
    numpy.ndarray, shape (n, n)
        The matrix exponential, agreeing with :func:`scipy.linalg.expm` to a
        few units of roundoff relative to its norm (for well-conditioned e^A).

    Raises
    ------
    ValueError
        If ``a`` is not square, or not finite.

    Notes
    -----
    The degree m and the number of squarings s are chosen, as in Al-Mohy and
    Higham (2009, Algorithm 5.1; the choice :func:`scipy.linalg.expm` makes),
    from d_k = ||A^k||_1^(1/k) instead of ||A||_1 (the bounds theta_m of
    Higham 2005 hold for these too), so that a non-normal matrix, whose
    powers shrink much faster than its norm, is not over-scaled (squaring
    an over-scaled result loses accuracy), and with the extra squarings l_m
    where the Padé evaluation itself would round badly.
    """
    a = np.asarray(a, dtype=float)
    if a.ndim != 2 or a.shape[0] != a.shape[1]:
        raise ValueError(f"expm: expected a square matrix, got shape {a.shape}")
    n = a.shape[0]
    if n == 0:
        return np.zeros((0, 0))
    if not np.all(np.isfinite(a)):
        raise ValueError("expm: the matrix has non-finite entries")
    if not np.any(a - np.diag(np.diagonal(a))):
        return np.diag(np.exp(np.diagonal(a)))
    absa = np.abs(a)
    norm1 = float(np.max(np.sum(absa, axis=0)))
    a2 = a @ a
    a4 = a2 @ a2
    a6 = a4 @ a2
    d6 = _norm1(a6) ** (1 / 6)
    eta1 = max(_norm1(a4) ** 0.25, d6)
    for m in (3, 5):
        if eta1 <= _THETA[m] and _ell(absa, norm1, m) == 0:
            return _rational(*_pade_uv(a, m))
    d8 = _norm1(a4 @ a4) ** 0.125
    eta3 = max(d6, d8)
    for m in (7, 9):
        if eta3 <= _THETA[m] and _ell(absa, norm1, m) == 0:
            return _rational(*_pade_uv(a, m))
    # Above theta_9 the matrix is scaled and squared, where rows and columns of very different size cost
    # digits (1e-10 off e^A where scipy's is 5e-13 off, for entries from 1e-3 to 1e5): balanced first
    # (Parlett-Reinsch, powers of 2, so exact) when that lowers the norm. The budget's short steps
    # (||A h||_1 <= 1/2, discretize.py) are exponentiated above and never come here.
    b, scale = matrix_balance(a)
    if _norm1(b) < norm1:
        return _squared(b) * (scale[:, None] / scale[None, :])   # e^A = D e^B D^-1, B = D^-1 A D
    return _squared(a)


def _squared(a: np.ndarray) -> np.ndarray:
    """e^A by the [13/13] Padé approximant of A / 2^s, squared s times (s of Al-Mohy and Higham 2009)."""
    absa = np.abs(a)
    norm1 = float(np.max(np.sum(absa, axis=0)))
    a4 = np.linalg.matrix_power(a, 4)
    a6 = a4 @ (a @ a)
    d8 = _norm1(a4 @ a4) ** 0.125
    eta5 = min(max(_norm1(a6) ** (1 / 6), d8), max(d8, _norm1(a4 @ a6) ** 0.1))
    s = max(0, math.ceil(math.log2(eta5 / _THETA[13]))) if eta5 > 0 else 0
    s += _ell(absa * 2.0 ** -s, norm1 * 2.0 ** -s, 13)
    r = _rational(*_pade_uv(a * 2.0 ** -s, 13))
    for _ in range(s):
        r = r @ r
    return r


def expm_many(a) -> np.ndarray:
    """e^A of each matrix of a stack, shape (B, m, m), for the short steps of a discretisation.

    One [m/m] Padé approximant for the whole stack, with m the smallest degree in {3, 5, 7, 9} whose
    θ_m (Higham 2005, Table 2.3) covers the largest ‖A‖₁ of the stack (a higher degree than a matrix
    needs is as accurate: its backward error bound holds for any ‖A‖₁ <= θ_m), evaluated with
    one batched product per term and one batched solve, so a stack costs about the Python of one
    matrix. A matrix above θ₉ is handed to :func:`expm` alone (scaling and squaring; the short steps
    of :func:`errbudget.stochastic.discretize.discretize_many` have ‖A h‖₁ <= 1/2 and rarely need it).

    Parameters
    ----------
    a : array_like, shape (B, m, m)

    Returns
    -------
    numpy.ndarray, shape (B, m, m)
        Equal to :func:`expm` of each matrix to a few units of roundoff.

    Raises
    ------
    ValueError
        If ``a`` is not a stack of square matrices, or not finite.
    """
    a = np.asarray(a, dtype=float)
    if a.ndim != 3 or a.shape[1] != a.shape[2]:
        raise ValueError(f"expm_many: expected a stack of square matrices (B, m, m), got shape {a.shape}")
    count, n = a.shape[0], a.shape[1]
    out = np.empty_like(a)
    if count == 0 or n == 0:
        return out
    if not np.all(np.isfinite(a)):
        raise ValueError("expm_many: the matrices have non-finite entries")
    norm1 = np.abs(a).sum(axis=1).max(axis=1)
    large = norm1 > _THETA[9]
    for i in np.flatnonzero(large):
        out[i] = expm(a[i])
    idx = np.flatnonzero(~large)
    if not idx.size:
        return out
    top = float(norm1[idx].max())
    m = next(d for d in (3, 5, 7, 9) if top <= _THETA[d])
    b = _B[m]
    x = a[idx]
    x2 = x @ x
    ident = np.eye(n)
    powers = [np.broadcast_to(ident, x.shape), x2]
    for _ in range(2, (m + 1) // 2):
        powers.append(powers[-1] @ x2)
    u = x @ sum(b[2 * k + 1] * powers[k] for k in range(len(powers)))
    v = sum(b[2 * k] * powers[k] for k in range(len(powers)))
    # r_m = I + 2 (V - U)^-1 U, as _rational (the transposed solve, LU pivoting on columns)
    r = np.linalg.solve((v - u).transpose(0, 2, 1), u.transpose(0, 2, 1)).transpose(0, 2, 1)
    out[idx] = 2.0 * r + ident
    return out
