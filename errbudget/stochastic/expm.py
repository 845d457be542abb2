"""Matrix exponential in numpy: scaling and squaring with Padé approximants.

The algorithm of Higham (2005), "The scaling and squaring method for the
matrix exponential revisited", SIAM J. Matrix Anal. Appl. 26(4), 1179-1193
(Algorithm 2.3): the smallest Padé degree m in {3, 5, 7, 9, 13} whose bound
theta_m covers ||A||_1 is used directly; above theta_13 the matrix is scaled
by 2^-s so that ||A 2^-s||_1 <= theta_13, the [13/13] approximant is formed
and squared s times. Backward error is at the unit roundoff in exact
arithmetic. It replaces :func:`scipy.linalg.expm` on the budget path, so that
``errbudget budget`` need not import scipy (0.4 s of start-up).

>>> import numpy as np
>>> bool(np.allclose(expm(np.array([[0.0, 1.0], [-1.0, 0.0]])),
...                  [[np.cos(1), np.sin(1)], [-np.sin(1), np.cos(1)]], rtol=1e-15, atol=1e-15))
True
"""

from __future__ import annotations

import math

import numpy as np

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
    r = np.linalg.solve(v - u, u)
    r *= 2.0
    r[np.diag_indices_from(r)] += 1.0
    return r


def expm(a) -> np.ndarray:
    """e^A of a real square matrix (Higham 2005 scaling and squaring).

    Parameters
    ----------
    a : array_like, shape (n, n)
        Real square matrix.

    Returns
    -------
    numpy.ndarray, shape (n, n)
        The matrix exponential, agreeing with :func:`scipy.linalg.expm` to a
        few units of roundoff relative to its norm.

    Raises
    ------
    ValueError
        If ``a`` is not square, or not finite.
    """
    a = np.asarray(a, dtype=float)
    if a.ndim != 2 or a.shape[0] != a.shape[1]:
        raise ValueError(f"expm: expected a square matrix, got shape {a.shape}")
    n = a.shape[0]
    if n == 0:
        return np.zeros((0, 0))
    if not np.all(np.isfinite(a)):
        raise ValueError("expm: the matrix has non-finite entries")
    if n == 1:
        return np.exp(a)
    norm = float(np.max(np.sum(np.abs(a), axis=0)))
    for m in (3, 5, 7, 9):
        if norm <= _THETA[m]:
            return _rational(*_pade_uv(a, m))
    s = max(0, math.ceil(math.log2(norm / _THETA[13]))) if norm > 0 else 0
    u, v = _pade_uv(a * 2.0 ** -s, 13)
    r = _rational(u, v)
    for _ in range(s):
        r = r @ r
    return r
