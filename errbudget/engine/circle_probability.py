"""The quadratures behind :mod:`errbudget.engine.horizontal`: the probability of a 2-D Gaussian inside a
circle about the origin, zero-mean (:func:`p_normalised`, :func:`zero_mean_radius`; the integral is in that
module's docstring) and with a known offset (:func:`probability_in_circle`, :func:`circle_radius`), and the
radius for a probability.

With an offset:
For e ~ N((m1, m2), diag(λ1, λ2)) in the principal axes of its covariance (λ1 ≥ λ2 ≥ 0, m2 ≥ 0 by the
symmetry y → −y) and with x = r sin θ on the major axis,

    P(r) = ∫_{−π/2}^{π/2} φ((r sin θ − m1)/σ1)/σ1 · [Φ((r cos θ − m2)/σ2) − Φ((−r cos θ − m2)/σ2)] r cos θ dθ:

the density of the major-axis coordinate times the probability of the minor-axis one in the circle's chord
at x (Φ the normal distribution function; for σ2 = 0 the indicator of m2 ≤ r cos θ). The substitution
x = r sin θ removes the square-root end points of the chord. It is integrated by 10-point Gauss–Legendre on
the intervals between the integrand's features, each graded geometrically towards both of its ends: the
ends of the range where the density is above 1e-23 (±10 σ1 about m1, within the circle), its centre
θ = asin(m1/r), and the chord's edges θ = ±acos(m2/r) where the minor-axis probability steps for a thin
ellipse. :func:`circle_radius` solves P(r) = p by the Illinois method. The rotation to principal axes and
the input checks are :mod:`errbudget.engine.horizontal`'s.
"""

from __future__ import annotations

import math

import numpy as np


def _graded_rule(count: int = 60, order: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """Gauss–Legendre nodes and weights on [0, π/2], graded geometrically towards 0."""
    x, w = np.polynomial.legendre.leggauss(order)
    edges = 0.5 * math.pi * 2.0 ** -np.arange(count + 1.0)
    edges = np.append(edges, 0.0)[::-1]           # 0, 2^-60 π/2, …, π/4, π/2
    lo, hi = edges[:-1, None], edges[1:, None]
    nodes = 0.5 * (hi + lo) + 0.5 * (hi - lo) * x
    weights = 0.5 * (hi - lo) * w
    return nodes.ravel(), weights.ravel()


#: Levels of the full graded rule (:func:`_graded_rule`).
_LEVELS = 60


def levels(kappa) -> np.ndarray:
    """The levels k0 of :func:`_rule` for κ = λ2/λ1 (array or number): 2^-k0 π/2 ≤ √κ/8, at most 60.

    The integrand is analytic but where ρ(ψ) = 0, at ψ ≈ ±i√κ (κ + (1 − κ) sin²ψ = 0), and bounded
    by 2 in between: on an interval of length √κ/8 at the origin, 10-point Gauss–Legendre is exact to
    about 8^-20 of the interval's share (its Bernstein ellipse of parameter 8 stays within 0.4 √κ),
    so the levels below it (for a round error ellipse, 50 nodes instead of the full rule's 610) add nothing.
    A thin ellipse (κ → 0) keeps them all.
    """
    kappa = np.asarray(kappa, dtype=float)
    with np.errstate(divide="ignore"):
        k0 = np.ceil(np.log2(4.0 * math.pi / np.sqrt(np.maximum(kappa, 0.0))))
    return np.clip(np.nan_to_num(k0, posinf=_LEVELS), 0, _LEVELS).astype(int)


def _rule(k0: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(sin²ψ, cos²ψ, weights) of the graded rule with its levels k < k0 and one 10-point interval
    for all of [0, 2^-k0 π/2] (:func:`levels`); ``k0 = 60`` is the full rule."""
    rule = _RULES.get(int(k0))
    if rule is None:
        psi, w = _graded_rule(count=int(k0))
        # ψ = π/2 − φ: cos²φ = sin²ψ, to full relative precision near φ = π/2; P = (2/π) ∫₀^{π/2} … dψ
        rule = _RULES[int(k0)] = (np.sin(psi) ** 2, np.cos(psi) ** 2, w * (2.0 / math.pi))
    return rule


_RULES: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}


def _within(x: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """P on the quadrature nodes: (2/π) ∫ (1 − exp(−x)) dψ as ``weights`` sums it, x = s²/(2ρ) at each node
    (the last axis)."""
    return -np.expm1(-x) @ weights


def p_normalised(s2: float, kappa: float) -> float:
    """P(|e| ≤ r) for λ1 = 1, λ2 = κ and s2 = r²/λ1 (graded Gauss–Legendre, see the module docstring)."""
    # P = (2/π) ∫₀^{π/2} (1 − exp(−s² / (2 (sin²ψ + κ cos²ψ)))) dψ
    sin2, cos2, weights = _rule(levels(kappa))
    with np.errstate(divide="ignore"):
        x = s2 / (2.0 * (sin2 + kappa * cos2))
    return float(_within(x, weights))


#: Covariances solved together by :func:`zero_mean_radius` (a block of (rows, nodes) temporaries, a few MB).
_CEP_BLOCK = 2048


def zero_mean_radius(kappa: np.ndarray, p: float, s_lo: float, s_hi: float) -> np.ndarray:
    """The s = r/√λ1 with P(s², κ) = p for each κ = λ2/λ1 of ``kappa``, bracketed by [s_lo, s_hi].

    All at once, a block of covariances with the same rule (:func:`levels`) at a time: Newton's method
    kept inside the bracket (bisection where a step would leave it), to a step of 1e-14 + 1e-13 s (a
    scalar brentq had 1e-12 here, one covariance at a time: 12 s on the 21 600 times of a 30-hour peak's
    grid, 1.6 s now). P increases with s, and dP/ds = (2/π) ∫ exp(−s²/(2ρ)) s/ρ dψ on the same nodes. An end
    of the bracket that already holds p (rank one, circular) is the answer.
    """
    out = np.empty(kappa.shape)
    per_row = levels(kappa)
    for k0 in np.unique(per_row):
        sin2, cos2, weights = _rule(k0)
        rows = np.flatnonzero(per_row == k0)
        for start in range(0, rows.size, _CEP_BLOCK):
            block = rows[start:start + _CEP_BLOCK]
            rho = sin2 + kappa[block, None] * cos2                   # (rows, nodes), > 0 at every node
            with np.errstate(over="ignore"):
                f_lo = _within((s_lo * s_lo) / (2.0 * rho), weights) - p
                f_hi = _within((s_hi * s_hi) / (2.0 * rho), weights) - p
            s = np.where(f_lo >= 0, s_lo, np.where(f_hi <= 0, s_hi, 0.5 * (s_lo + s_hi)))
            lo, hi = np.full(s.shape, s_lo), np.full(s.shape, s_hi)
            todo = np.flatnonzero((f_lo < 0) & (f_hi > 0))
            for _ in range(200):
                if not todo.size:
                    break
                si, r = s[todo], rho[todo]
                with np.errstate(over="ignore"):
                    x = (si * si)[:, None] / (2.0 * r)
                f = _within(x, weights) - p
                df = (np.exp(-x) * (si[:, None] / r)) @ weights
                lo[todo] = np.where(f < 0, si, lo[todo])
                hi[todo] = np.where(f > 0, si, hi[todo])
                with np.errstate(divide="ignore", invalid="ignore"):
                    new = si - f / df
                inside = (new > lo[todo]) & (new < hi[todo])
                new = np.where(f == 0, si, np.where(inside, new, 0.5 * (lo[todo] + hi[todo])))
                s[todo] = new
                todo = todo[np.abs(new - si) > 1e-14 + 1e-13 * np.abs(si)]
            out[block] = s
    return out


#: The offset rule's range on the major axis, ±Z σ1 around its offset (the tail beyond is below 1e-23).
_Z = 10.0
#: Geometric levels of the offset rule towards each end of each interval (down to 2^-21 of it; against 40
#: levels the probability agrees to 1e-15 on 300 random ellipses, axis ratios to 1e-6, offsets to 30 σ).
_OFFSET_LEVELS = 20


def _two_sided_rule(count: int = _OFFSET_LEVELS, order: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """Gauss–Legendre nodes and weights on [0, 1], graded geometrically towards both ends."""
    x, w = np.polynomial.legendre.leggauss(order)
    edges = 0.5 * 2.0 ** -np.arange(count + 1.0)                    # 1/2, 1/4, …, 2^-(count+1)
    edges = np.append(edges, 0.0)[::-1]
    lo, hi = edges[:-1, None], edges[1:, None]
    nodes = (0.5 * (hi + lo) + 0.5 * (hi - lo) * x).ravel()
    weights = (0.5 * (hi - lo) * w).ravel()
    return np.concatenate([nodes, 1.0 - nodes[::-1]]), np.concatenate([weights, weights[::-1]])


_OFFSET_RULE = _two_sided_rule()
#: Covariances integrated together by :func:`probability_in_circle` (a block of (rows, nodes) temporaries).
_OFFSET_BLOCK = 256


def probability_in_circle(lam1, lam2, m1, m2, r) -> np.ndarray:
    """P(|e| ≤ r) for e ~ N((m1, m2), diag(λ1, λ2)), λ1 ≥ λ2 ≥ 0, m2 ≥ 0, all arrays (N,) (the module docstring).

    λ1 = 0 (no covariance) is the indicator of |m| ≤ r (the point mass at m, r = |m| = 0 included); for λ1 > 0,
    r = 0 is 0.
    """
    from scipy.special import ndtr

    lam1, lam2, m1, m2, r = (np.asarray(a, dtype=float) for a in (lam1, lam2, m1, m2, r))
    out = np.where((lam1 == 0) & (np.hypot(m1, m2) <= r), 1.0, 0.0)     # λ1 > 0: integrated below, or r = 0
    todo = np.flatnonzero((lam1 > 0) & (r > 0))
    u, w = _OFFSET_RULE
    for start in range(0, todo.size, _OFFSET_BLOCK):
        i = todo[start:start + _OFFSET_BLOCK]
        s1, s2, a, b, ri = np.sqrt(lam1[i]), np.sqrt(lam2[i]), m1[i], m2[i], r[i]
        lo = np.arcsin(np.clip((a - _Z * s1) / ri, -1.0, 1.0))
        hi = np.arcsin(np.clip((a + _Z * s1) / ri, -1.0, 1.0))
        edge = np.arccos(np.clip(b / ri, 0.0, 1.0))            # the strip's edge: r cos θ = |m2|
        centre = np.arcsin(np.clip(a / ri, -1.0, 1.0))
        points = np.sort(np.stack([lo, -edge, centre, edge, hi], axis=1), axis=1)
        points = np.clip(points, lo[:, None], hi[:, None])
        total = np.zeros(i.size)
        for k in range(4):
            left, right = points[:, k, None], points[:, k + 1, None]
            theta = left + (right - left) * u                    # (rows, nodes)
            h = ri[:, None] * np.cos(theta)                      # half-width of the disk's strip at x
            x = ri[:, None] * np.sin(theta)
            z1 = (x - a[:, None]) / s1[:, None]
            dens = np.exp(-0.5 * z1 * z1) / (math.sqrt(2.0 * math.pi) * s1[:, None])
            with np.errstate(divide="ignore", invalid="ignore"):    # σ2 = 0: ±inf, the indicator
                strip = ndtr((h - b[:, None]) / s2[:, None]) - ndtr(-(h + b[:, None]) / s2[:, None])
            strip[np.isnan(strip)] = 1.0                              # σ2 = 0 at h = |m2| exactly
            # dx = r cos θ dθ = h dθ; summed row by row (numpy's pairwise sum of each row: a row's value does
            # not depend on which rows share its block, as a BLAS product's may)
            total += np.sum(dens * strip * h * w, axis=1) * (right[:, 0] - left[:, 0])
        out[i] = np.clip(total, 0.0, 1.0)
    return out


def circle_radius(lam1, lam2, m1, m2, p: float) -> np.ndarray:
    """The r with P(r) = p (:func:`probability_in_circle`) for each row: Illinois on [0, |m| + √λ1 √(−2 ln(1 − p))].

    The upper end holds at least p: a covariance C ≤ λ1 I puts at least as much mass in the circle of radius
    s about the mean as N(0, λ1 I) does, 1 − exp(−s²/(2 λ1)) (Anderson's inequality), and that circle lies
    inside the one of radius |m| + s about the origin.
    """
    n = lam1.size
    lo, hi = np.zeros(n), np.hypot(m1, m2) + np.sqrt(lam1) * math.sqrt(-2.0 * math.log1p(-p))
    out = hi.copy()
    some = lam1 > 0
    f_lo = np.full(n, -p)
    f_hi = np.zeros(n)
    if np.any(some):
        f_hi[some] = probability_in_circle(lam1[some], lam2[some], m1[some], m2[some], hi[some]) - p
    todo = np.flatnonzero(some & (f_hi > 0))
    side = np.zeros(n, dtype=int)
    for _ in range(200):
        if not todo.size:
            break
        a, b, fa, fb = lo[todo], hi[todo], f_lo[todo], f_hi[todo]
        x = np.clip(b - fb * (b - a) / (fb - fa), a, b)          # regula falsi
        width = b - a
        x = np.where((x <= a) | (x >= b), 0.5 * (a + b), x)
        fx = probability_in_circle(lam1[todo], lam2[todo], m1[todo], m2[todo], x) - p
        up = fx > 0                                              # root in [a, x]
        hi[todo] = np.where(up, x, b)
        lo[todo] = np.where(up, a, x)
        # Illinois: halve the stale end's value when the same end is kept twice
        f_hi[todo] = np.where(up, fx, np.where(side[todo] == -1, 0.5 * fb, fb))
        f_lo[todo] = np.where(up, np.where(side[todo] == 1, 0.5 * fa, fa), fx)
        side[todo] = np.where(up, 1, -1)
        out[todo] = x
        done = (np.abs(fx) <= 1e-15) | (hi[todo] - lo[todo] <= 1e-13 * hi[todo]) | (width <= 1e-13 * b)
        todo = todo[~done]
    return out
