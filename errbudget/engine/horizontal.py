"""Horizontal statistics of a zero-mean 2-D Gaussian error: CEP and 2DRMS.

For a horizontal error e ~ N(0, C) with a 2×2 covariance C (north/east, m², or two
tilt angles, rad²), with eigenvalues λ1 ≥ λ2 ≥ 0, the probability of falling
inside a circle of radius r is exactly

    P(r) = (1/π) ∫₀^π (1 − exp(−r² / (2 ρ(φ)))) dφ,   ρ(φ) = λ1 cos²φ + λ2 sin²φ.

Derivation: in principal axes and polar coordinates (ρ_e, θ) the density is
exp(−ρ_e² g(θ)/2) ρ_e / (2π √(λ1 λ2)) with g = cos²θ/λ1 + sin²θ/λ2; the radial
integral to r gives (1 − exp(−r² g/2))/g, and the substitution
tan θ = √(λ2/λ1) tan φ turns dθ/(g √(λ1λ2)) into dφ and g into 1/ρ(φ). The form
has no 1/λ2, so it holds unchanged for a rank-one covariance (λ2 = 0, perfectly
correlated north and east), where it reduces to P(r) = erf(r/√(2 λ1)).

The integrand is symmetric about φ = π/2, where it has its one feature: with
ψ = π/2 − φ it is 1 − exp(−r²/(2(λ1 sin²ψ + λ2 cos²ψ))), which changes on the
scale ψ ~ √((r² + λ2)/λ1), arbitrarily small for a thin ellipse or a small p. It
is therefore integrated by 10-point Gauss–Legendre on the geometrically graded
intervals [2^{−k−1}, 2^{−k}]·π/2, k = 0 … 59, plus [0, 2^{−60}·π/2] (relative
error below 1e-14 for every shape and p ≥ 1e-10). The radius for a probability p is then found by
Newton's method kept inside the bracket of the rank-one radius √λ1·√(χ²₁⁻¹(p)) and the
circular one √(−2 λ1 ln(1 − p)), for all the times of a budget at once; the graded levels below
√κ/8 (κ = λ2/λ1) are one interval, where the integrand is smooth (:func:`_levels`).

Applied to a budget (:func:`horizontal_covariance`): the 2×2 covariance of the
north/east position error in m² is the sum over the independent sources of each
source's north/east mean-square matrix (cross terms included,
:attr:`errbudget.engine.budget.BudgetResult.total_mean_square`), scaled by the
radii of :func:`position_radii`.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import InputError
from ..plant.kinematics import position_radii as radii_of

#: Horizontal statistics by their requirement spelling (:mod:`errbudget.model.requirements`).
STATISTICS = ("CEP50", "CEP95", "2DRMS")


def position_radii(model) -> tuple[float, float]:
    """The radii that turn the north and east angular errors into metres, (r_north, r_east), m.

    The one place that choice is made: a north error ε_N is ε_N·r_north and an
    east error ε_E·r_east. For the report's spherical Earth both are the radius
    (``model.earth.radius``); an ellipsoidal Earth gives the meridian radius R_M
    (north) and the prime-vertical radius R_N (east).

    Parameters
    ----------
    model : errbudget.model.parameters.Model

    Returns
    -------
    tuple of float
        (r_north, r_east), m.
    """

    radii = radii_of(model)
    r = float(model.earth.radius)
    return float(radii.get("north", r)), float(radii.get("east", r))


def output_radius(model, output: str) -> float:
    """The radius of one position output, m: r_north for ``north``, r_east for ``east``, else the Earth radius."""
    r_north, r_east = position_radii(model)
    return {"north": r_north, "east": r_east}.get(output, float(model.earth.radius))


def horizontal_covariance(budget, model) -> np.ndarray:
    """The north/east position-error covariance of a budget, shape (T, 2, 2), m².

    ``C = diag(r) M_NE diag(r)`` with ``M_NE`` the north/east block of the sum
    over sources of their output mean-square matrices, rad², and r the radii of
    :func:`position_radii`.

    Raises
    ------
    InputError
        If the budget has no north and east outputs.
    """
    if "north" not in budget.outputs or "east" not in budget.outputs:
        raise InputError(f"expected a budget with north and east outputs, found {', '.join(budget.outputs)}",
                         field="output")
    idx = [budget.output_index("north"), budget.output_index("east")]
    m = budget.total_mean_square[:, idx][:, :, idx]
    r = np.asarray(position_radii(model))
    return m * np.outer(r, r)


def source_covariances(budget, model) -> np.ndarray:
    """Each row's north/east mean-square matrix in m², shape (rows, T, 2, 2) (their sum: :func:`horizontal_covariance`)."""
    if "north" not in budget.outputs or "east" not in budget.outputs:
        raise InputError(f"expected a budget with north and east outputs, found {', '.join(budget.outputs)}",
                         field="output")
    idx = [budget.output_index("north"), budget.output_index("east")]
    r = np.asarray(position_radii(model))
    rows = [c.mean_square[:, idx][:, :, idx] * np.outer(r, r) for c in budget.contributions]
    return np.asarray(rows).reshape(len(rows), budget.times.size, 2, 2)


def statistic(name: str, cov2) -> float | np.ndarray:
    """The horizontal statistic ``name`` (``"CEP50"``, ``"CEP95"``, ``"2DRMS"``) of ``cov2``, m (or rad).

    Raises
    ------
    InputError
        For an unknown statistic or a bad covariance.
    """
    funcs = {"CEP50": cep50, "CEP95": cep95, "2DRMS": drms2}
    if name not in funcs:
        raise InputError(f"expected one of {', '.join(STATISTICS)}, found {name!r}", field="statistic")
    return funcs[name](cov2)


def horizontal_values(model, budget, name: str) -> np.ndarray:
    """The horizontal statistic ``name`` (CEP50, CEP95, 2DRMS) of ``budget``'s total north/east
    covariance (:func:`horizontal_covariance`) at each of its times, m."""
    return np.atleast_1d(statistic(name, horizontal_covariance(budget, model)))


def _graded_rule(levels: int = 60, order: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """Gauss–Legendre nodes and weights on [0, π/2], graded geometrically towards 0."""
    x, w = np.polynomial.legendre.leggauss(order)
    edges = 0.5 * math.pi * 2.0 ** -np.arange(levels + 1.0)
    edges = np.append(edges, 0.0)[::-1]           # 0, 2^-60 π/2, …, π/4, π/2
    lo, hi = edges[:-1, None], edges[1:, None]
    nodes = 0.5 * (hi + lo) + 0.5 * (hi - lo) * x
    weights = 0.5 * (hi - lo) * w
    return nodes.ravel(), weights.ravel()


#: Levels of the full graded rule (:func:`_graded_rule`).
_LEVELS = 60


def _levels(kappa) -> np.ndarray:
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
    for all of [0, 2^-k0 π/2] (:func:`_levels`); ``k0 = 60`` is the full rule."""
    rule = _RULES.get(int(k0))
    if rule is None:
        psi, w = _graded_rule(levels=int(k0))
        # ψ = π/2 − φ: cos²φ = sin²ψ, to full relative precision near φ = π/2; P = (2/π) ∫₀^{π/2} … dψ
        rule = _RULES[int(k0)] = (np.sin(psi) ** 2, np.cos(psi) ** 2, w * (2.0 / math.pi))
    return rule


_RULES: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}


def _eigenvalues(cov2) -> tuple[np.ndarray, np.ndarray, bool]:
    """λ1 ≥ λ2 ≥ 0 of one (2, 2) or of (T, 2, 2) covariances, and whether it was one."""
    try:
        c = np.asarray(cov2, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"expected a (2, 2) or (T, 2, 2) array of numbers, found {cov2!r}", field="cov2") from None
    single = c.ndim == 2
    if c.shape[-2:] != (2, 2) or c.ndim not in (2, 3):
        raise InputError(f"expected shape (2, 2) or (T, 2, 2), found {c.shape}", field="cov2")
    c = c.reshape(-1, 2, 2)
    if not np.all(np.isfinite(c)):
        raise InputError("expected finite variances, found NaN or inf", field="cov2")
    a, d = c[:, 0, 0], c[:, 1, 1]
    scale = np.maximum(np.abs(a), np.abs(d))
    tol = 64 * np.finfo(float).eps * scale      # rounding-sized, judged on the matrix's own scale
    asym = np.abs(c[:, 0, 1] - c[:, 1, 0])
    if np.any(asym > tol):
        i = int(np.argmax(asym - tol))
        raise InputError(f"expected a symmetric covariance, found off-diagonal terms {c[i, 0, 1]!r} and "
                         f"{c[i, 1, 0]!r}" + (f" at index {i}" if not single else ""), field="cov2")
    b = 0.5 * (c[:, 0, 1] + c[:, 1, 0])
    mean = 0.5 * (a + d)
    rad = np.hypot(0.5 * (a - d), b)
    lam1 = mean + rad                           # λ = (a + d)/2 ± √(((a − d)/2)² + b²)
    det = a * d - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        lam2 = np.where(lam1 > 0, det / lam1, mean - rad)   # λ2 = det/λ1: no cancellation
    bad = (lam2 < -tol) | (lam1 < -tol)
    if np.any(bad):
        i = int(np.argmax(bad))
        raise InputError(f"expected a positive semi-definite covariance, found eigenvalues {lam1[i]!r} and "
                         f"{lam2[i]!r}" + (f" at index {i}" if not single else ""), field="cov2")
    lam1 = np.maximum(lam1, 0.0)
    lam2 = np.clip(lam2, 0.0, lam1)
    return lam1, lam2, single


def _within(x: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """P on the quadrature nodes: (2/π) ∫ (1 − exp(−x)) dψ as ``weights`` sums it, x = s²/(2ρ) at each node
    (the last axis)."""
    return -np.expm1(-x) @ weights


def _p_normalised(s2: float, kappa: float) -> float:
    """P(|e| ≤ r) for λ1 = 1, λ2 = κ and s2 = r²/λ1 (graded Gauss–Legendre, see the module docstring)."""
    # P = (2/π) ∫₀^{π/2} (1 − exp(−s² / (2 (sin²ψ + κ cos²ψ)))) dψ
    sin2, cos2, weights = _rule(_levels(kappa))
    with np.errstate(divide="ignore"):
        x = s2 / (2.0 * (sin2 + kappa * cos2))
    return float(_within(x, weights))


#: Covariances solved together by :func:`_cep_normalised` (a block of (rows, nodes) temporaries, a few MB).
_CEP_BLOCK = 2048


def _cep_normalised(kappa: np.ndarray, p: float, s_lo: float, s_hi: float) -> np.ndarray:
    """The s = r/√λ1 with P(s², κ) = p for each κ = λ2/λ1 of ``kappa``, bracketed by [s_lo, s_hi].

    All at once, a block of covariances with the same rule (:func:`_levels`) at a time: Newton's method
    kept inside the bracket (bisection where a step would leave it), to a step of 1e-14 + 1e-13 s (a
    scalar brentq had 1e-12 here, one covariance at a time: 12 s on the 21 600 times of a 30-hour peak's
    grid, 1.6 s now). P increases with s, and dP/ds = (2/π) ∫ exp(−s²/(2ρ)) s/ρ dψ on the same nodes. An end
    of the bracket that already holds p (rank one, circular) is the answer.
    """
    out = np.empty(kappa.shape)
    levels = _levels(kappa)
    for k0 in np.unique(levels):
        sin2, cos2, weights = _rule(k0)
        rows = np.flatnonzero(levels == k0)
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


def _check_p(p) -> float:
    if isinstance(p, bool) or not isinstance(p, (int, float, np.floating)) or not 0.0 < float(p) < 1.0:
        raise InputError(f"expected a probability strictly between 0 and 1, found {p!r}", field="p")
    return float(p)


def probability_within(cov2, radius) -> float | np.ndarray:
    """P(|e| ≤ radius) for e ~ N(0, cov2), exactly (see the module docstring).

    Parameters
    ----------
    cov2 : array_like, shape (2, 2) or (T, 2, 2)
        Symmetric positive semi-definite covariance(s), m² (or rad²).
    radius : float or array_like, shape (T,)
        Circle radius, m (or rad), ≥ 0.

    Returns
    -------
    float or numpy.ndarray, shape (T,)
        The probability, dimensionless.

    Raises
    ------
    InputError
        For a covariance of the wrong shape, not finite, not symmetric or not
        positive semi-definite (beyond rounding), or a negative radius.
    """
    lam1, lam2, single = _eigenvalues(cov2)
    r = np.broadcast_to(np.asarray(radius, dtype=float), lam1.shape)
    if not np.all(np.isfinite(r)) or np.any(r < 0):
        raise InputError(f"expected finite radii >= 0, found {radius!r}", field="radius")
    out = np.empty(lam1.shape)
    for i, (l1, l2, ri) in enumerate(zip(lam1, lam2, r)):
        out[i] = (1.0 if ri > 0 else 0.0) if l1 == 0 else _p_normalised(ri * ri / l1, l2 / l1)
    return float(out[0]) if single else out


def cep(cov2, p: float = 0.5) -> float | np.ndarray:
    """Radius of the circle that holds a zero-mean 2-D Gaussian error with probability p.

    Exact (not the 0.59 (σ1 + σ2) approximation): the root of P(r) = p, with P(r)
    the integral in the module docstring, to a relative 1e-12 (:func:`_cep_normalised`).
    Closed forms it reproduces: for λ1 = λ2 = σ², r = σ √(−2 ln(1 − p)) (1.1774 σ
    for p = 0.5); for rank one (λ2 = 0, perfectly correlated north and east),
    r = √λ1 √(χ²₁⁻¹(p)) = 0.67449 √(σ_N² + σ_E²) for p = 0.5; for a zero covariance, r = 0.

    Parameters
    ----------
    cov2 : array_like, shape (2, 2) or (T, 2, 2)
        Symmetric positive semi-definite covariance(s) of the horizontal error,
        m² (or rad²); a leading time axis gives one radius per time.
    p : float
        Probability, 0 < p < 1.

    Returns
    -------
    float or numpy.ndarray, shape (T,)
        The radius, m (or rad).

    Raises
    ------
    InputError
        For a bad covariance (see :func:`probability_within`) or p outside (0, 1).

    Examples
    --------
    >>> round(cep([[4.0, 0.0], [0.0, 4.0]]), 6)   # 2 √(2 ln 2)
    2.35482
    >>> round(cep([[1.0, 1.0], [1.0, 1.0]]), 6)   # 0.67449 √2
    0.953873
    """
    p = _check_p(p)
    lam1, lam2, single = _eigenvalues(cov2)
    from scipy.special import erfinv

    s_lo = math.sqrt(2.0) * float(erfinv(p))        # rank one: P = erf(s/√2), s = r/√λ1
    s_hi = math.sqrt(-2.0 * math.log1p(-p))         # circular: P = 1 − exp(−s²/2)
    out = np.zeros(lam1.shape)
    some = lam1 > 0                                 # zero covariance: the error is 0
    out[some] = _cep_normalised(lam2[some] / lam1[some], p, s_lo, s_hi) * np.sqrt(lam1[some])
    return float(out[0]) if single else out


def cep50(cov2) -> float | np.ndarray:
    """CEP for p = 0.5 (the circular error probable), m (or rad); see :func:`cep`."""
    return cep(cov2, 0.5)


def cep95(cov2) -> float | np.ndarray:
    """Radius holding 95 % of the error, m (or rad); see :func:`cep`."""
    return cep(cov2, 0.95)


def drms2(cov2) -> float | np.ndarray:
    """Twice the distance RMS, 2 √(trace C) = 2 √(σ_N² + σ_E²), m (or rad).

    Parameters
    ----------
    cov2 : array_like, shape (2, 2) or (T, 2, 2)
        Symmetric positive semi-definite covariance(s), m² (or rad²).

    Returns
    -------
    float or numpy.ndarray, shape (T,)
        2DRMS; its probability depends on the ellipse (0.954 to 0.982).

    Raises
    ------
    InputError
        For a bad covariance (see :func:`probability_within`).
    """
    lam1, lam2, single = _eigenvalues(cov2)
    out = 2.0 * np.sqrt(lam1 + lam2)            # trace = λ1 + λ2
    return float(out[0]) if single else out
