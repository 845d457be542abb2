"""Horizontal statistics of a 2-D Gaussian error, zero-mean or with a known offset: CEP, 2DRMS, the ellipse.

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
√κ/8 (κ = λ2/λ1) are one interval, where the integrand is smooth (:func:`errbudget.engine.circle_probability.levels`).

Applied to a budget (:func:`horizontal_covariance`): the 2×2 covariance of the
north/east position error in m² is the sum over the independent sources of each
source's north/east mean-square matrix (cross terms included,
:attr:`errbudget.engine.budget.BudgetResult.total_mean_square`), scaled by the
radii of :func:`position_radii`.

Known offsets (:func:`horizontal_error`): a deterministic source's response is a
known error vector, not a random one, so the horizontal error of a budget is
e ~ N(m, C) with m the sum of the deterministic sources' north/east responses and C
the sum of every source's covariance (a deterministic row's own mean-square less
its mean's square). For m ≠ 0 the probability inside a circle is, in the principal
axes of C (σ1 ≥ σ2, offset (m1, m2)) and with x = r sin θ on the major axis,

    P(r) = ∫_{−π/2}^{π/2} φ((r sin θ − m1)/σ1)/σ1 · [Φ((r cos θ − |m2|)/σ2) − Φ((−r cos θ − |m2|)/σ2)] r cos θ dθ,

the minor-axis strip at x integrated in closed form (Φ, the normal distribution
function; an indicator of |m2| ≤ r cos θ for σ2 = 0). It is integrated by 10-point
Gauss–Legendre on intervals graded geometrically towards the integrand's
features (the ends of the ±10 σ1 range, the centre θ = asin(m1/r) and the strip
edges θ = ±acos(|m2|/r)), :mod:`errbudget.engine.circle_probability`; the radius is the root
of P(r) = p by the Illinois method. Limits it reproduces: m = 0, the zero-mean
integral above; C = 0, the CEP is |m|; a circular C, the Rice distribution.
2DRMS with an offset is 2 √(trace C + |m|²).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .circle_probability import circle_radius, p_normalised, probability_in_circle, zero_mean_radius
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


def north_east(budget) -> list[int]:
    """The output columns ``[north, east]`` of ``budget``; :class:`InputError` if it has not both."""
    if "north" not in budget.outputs or "east" not in budget.outputs:
        raise InputError(f"expected a budget with north and east outputs, found {', '.join(budget.outputs)}",
                         field="output")
    return [budget.output_index("north"), budget.output_index("east")]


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
    idx = north_east(budget)
    m = budget.total_mean_square[:, idx][:, :, idx]
    r = np.asarray(position_radii(model))
    return m * np.outer(r, r)


def source_covariances(budget, model) -> np.ndarray:
    """Each row's north/east mean-square matrix in m², shape (rows, T, 2, 2) (their sum: :func:`horizontal_covariance`)."""
    idx = north_east(budget)
    r = np.asarray(position_radii(model))
    rows = [c.mean_square[:, idx][:, :, idx] * np.outer(r, r) for c in budget.contributions]
    return np.asarray(rows).reshape(len(rows), budget.times.size, 2, 2)


def statistic(name: str, cov2, mean=None) -> float | np.ndarray:
    """The horizontal statistic ``name`` (``"CEP50"``, ``"CEP95"``, ``"2DRMS"``) of ``cov2``, m (or rad).

    ``mean`` (shape (2,) or (T, 2), the known offset, same unit as the error) makes the error
    N(mean, cov2); None is zero-mean.

    Raises
    ------
    InputError
        For an unknown statistic, a bad covariance or a bad mean.
    """
    funcs = {"CEP50": cep50, "CEP95": cep95, "2DRMS": drms2}
    if name not in funcs:
        raise InputError(f"expected one of {', '.join(STATISTICS)}, found {name!r}", field="statistic")
    return funcs[name](cov2, mean)


def horizontal_error(budget, model) -> tuple[np.ndarray, np.ndarray]:
    """The known offset and the covariance of a budget's north/east position error, m and m².

    The deterministic rows (those with a signed ``response``) are known error vectors: their
    responses add into the offset m. Every row's covariance (mean square less its mean's square:
    zero for a deterministic input, all of it for a random source) adds into C.

    Returns
    -------
    mean : numpy.ndarray, shape (T, 2)
        Σ over deterministic rows of diag(r) y_NE, m.
    cov : numpy.ndarray, shape (T, 2, 2)
        Σ over rows of diag(r) (M_NE − y_NE y_NEᵀ) diag(r), m² (symmetric, rounding-sized negatives kept).

    Raises
    ------
    InputError
        If the budget has no north and east outputs.
    """
    idx = north_east(budget)
    r = np.asarray(position_radii(model))
    mean = np.zeros((budget.times.size, 2))
    cov = np.zeros((budget.times.size, 2, 2))
    for c in budget.contributions:
        if c.mean_square is None:
            raise ValueError(f"budget row {c.name!r} carries no output mean-square matrix")
        ms = c.mean_square[:, idx][:, :, idx]
        if c.response is not None:
            y = c.response[:, idx]
            mean += y
            ms = ms - y[:, :, None] * y[:, None, :]     # the covariance about the known response
        cov += ms
    cov = 0.5 * (cov + np.swapaxes(cov, 1, 2))
    return mean * r, cov * np.outer(r, r)


#: The probability of each CEP statistic.
CEP_PROBABILITY = {"CEP50": 0.5, "CEP95": 0.95}


def statistic_bounds(name: str, cov2, mean) -> tuple[np.ndarray, np.ndarray] | None:
    """Cheap bounds lo <= CEP_p <= hi per row of N(mean, cov2), m (or rad), where the CEP itself is costly (an
    offset Gaussian: :func:`.circle_probability.circle_radius`); None where it is not (2DRMS, no offset).

    * hi = |m| + √λ1 √(−2 ln(1 − p)), the bracket :func:`.circle_probability.circle_radius` starts from
      (Anderson's inequality, its docstring).
    * lo = max(√λ1 Φ⁻¹((1 + p)/2), |m| + σ_m Φ⁻¹(p)): the disk lies inside the strip |u₁ᵀe| <= r along the
      major axis, whose probability is at most that of the centred N(0, λ1), 2Φ(r/√λ1) − 1; and inside the
      half-plane m̂ᵀe <= r, of probability Φ((r − |m|)/σ_m), σ_m² = m̂ᵀ C m̂. P(r) >= p needs both >= p.
    """
    if name not in CEP_PROBABILITY:
        return None
    lam1, _, _, m, offsets = _decompose(cov2, mean)
    if offsets is None:
        return None
    p = CEP_PROBABILITY[name]
    from scipy.special import erfinv    # Φ⁻¹(q) = √2 erfinv(2q − 1)

    c = np.asarray(cov2, dtype=float).reshape(-1, 2, 2)
    norm = np.hypot(m[:, 0], m[:, 1])
    hi = norm + np.sqrt(lam1) * math.sqrt(-2.0 * math.log1p(-p))
    with np.errstate(divide="ignore", invalid="ignore"):
        unit = np.where(norm[:, None] > 0, m / norm[:, None], 0.0)     # m̂ (|m|² may underflow; m/|m| does not)
    var_m = np.einsum("ti,tij,tj->t", unit, c, unit)
    lo = np.maximum(np.sqrt(lam1) * math.sqrt(2.0) * float(erfinv(p)),
                    norm + np.sqrt(np.maximum(var_m, 0.0)) * math.sqrt(2.0) * float(erfinv(2.0 * p - 1.0)))
    return np.maximum(lo, 0.0), hi


def horizontal_values(model, budget, name: str) -> np.ndarray:
    """The horizontal statistic ``name`` (CEP50, CEP95, 2DRMS) of ``budget``'s north/east error at each of
    its times, m: the deterministic rows a known offset, the others a covariance (:func:`horizontal_error`)."""
    mean, cov = horizontal_error(budget, model)
    return np.atleast_1d(statistic(name, cov, mean))


@dataclass(frozen=True)
class HorizontalStatistics:
    """The horizontal error per time: offset, 1-σ error ellipse of the random part, CEP50/CEP95, 2DRMS.

    Attributes
    ----------
    times : numpy.ndarray, shape (T,)
        s.
    mean_north, mean_east : numpy.ndarray, shape (T,)
        The known offset (sum of the deterministic sources' responses), m.
    semi_major, semi_minor : numpy.ndarray, shape (T,)
        1-σ semi-axes of the covariance's ellipse, √λ1 ≥ √λ2, m.
    orientation : numpy.ndarray, shape (T,)
        Direction of the major axis, rad from north towards east, in [0, π).
    cep50, cep95, drms2 : numpy.ndarray, shape (T,)
        Of the offset Gaussian, m.
    phases : tuple of str
        Per time ``""``, ``"before"`` or ``"after"`` a fix (filter results), else empty strings.
    """

    times: np.ndarray
    mean_north: np.ndarray
    mean_east: np.ndarray
    semi_major: np.ndarray
    semi_minor: np.ndarray
    orientation: np.ndarray
    cep50: np.ndarray
    cep95: np.ndarray
    drms2: np.ndarray
    phases: tuple[str, ...] = ()


def error_ellipse(cov2) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(semi_major, semi_minor, orientation) of (T, 2, 2) north/east covariances: √λ1, √λ2 (m) and the major
    axis' direction from north towards east, rad in [0, π) (0 for a circle).

    Raises
    ------
    InputError
        For a bad covariance (see :func:`probability_within`).
    """
    lam1, lam2, _ = _eigenvalues(cov2)
    return _ellipse(lam1, lam2, cov2)


def _ellipse(lam1, lam2, cov2):
    """:func:`error_ellipse` from the eigenvalues of ``cov2``."""
    c = np.asarray(cov2, dtype=float).reshape(-1, 2, 2)
    # tan 2θ = 2 C_NE / (C_NN − C_EE): the eigenvector of λ1 is (cos θ, sin θ) in (north, east)
    theta = np.mod(0.5 * np.arctan2(2.0 * c[:, 0, 1], c[:, 0, 0] - c[:, 1, 1]), math.pi)
    return np.sqrt(lam1), np.sqrt(lam2), theta


def horizontal_statistics(result, model) -> HorizontalStatistics:
    """:class:`HorizontalStatistics` of a budget (or of a filter result with per-row ``mean_square``).

    Raises
    ------
    InputError
        If the result has no north and east outputs.
    """
    mean, cov = horizontal_error(result, model)
    parts = _decompose(cov, mean)                   # the eigenvalues once, for the ellipse and every statistic
    major, minor, theta = _ellipse(parts[0], parts[1], cov)
    phases = tuple(getattr(result, "phases", ("",) * result.times.size))
    return HorizontalStatistics(times=np.asarray(result.times, dtype=float), mean_north=mean[:, 0],
                                mean_east=mean[:, 1], semi_major=major, semi_minor=minor, orientation=theta,
                                cep50=np.atleast_1d(_cep(parts, 0.5)), cep95=np.atleast_1d(_cep(parts, 0.95)),
                                drms2=np.atleast_1d(_drms2(parts)), phases=phases)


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
        raise InputError(f"expected a symmetric covariance, found off-diagonal terms {float(c[i, 0, 1])!r} and "
                         f"{float(c[i, 1, 0])!r}" + (f" at index {i}" if not single else ""), field="cov2")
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
        raise InputError(f"expected a positive semi-definite covariance, found eigenvalues {float(lam1[i])!r} and "
                         f"{float(lam2[i])!r}" + (f" at index {i}" if not single else ""), field="cov2")
    lam1 = np.maximum(lam1, 0.0)
    lam2 = np.clip(lam2, 0.0, lam1)
    return lam1, lam2, single


def _check_p(p) -> float:
    if isinstance(p, bool) or not isinstance(p, (int, float, np.floating)) or not 0.0 < float(p) < 1.0:
        raise InputError(f"expected a probability strictly between 0 and 1, found {p!r}", field="p")
    return float(p)


def _mean(mean, n: int) -> np.ndarray | None:
    """The offsets as an (n, 2) array, or None when there is none (None, or exactly zero everywhere)."""
    if mean is None:
        return None
    try:
        m = np.asarray(mean, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"expected a (2,) or (T, 2) array of numbers, found {mean!r}", field="mean") from None
    if m.shape not in ((2,), (n, 2)) and not (n == 1 and m.shape == (1, 2)):
        raise InputError(f"expected a mean of shape (2,) or ({n}, 2), found {m.shape}", field="mean")
    if not np.all(np.isfinite(m)):
        raise InputError("expected a finite mean, found NaN or inf", field="mean")
    m = np.broadcast_to(m.reshape(-1, 2), (n, 2))
    return None if not np.any(m) else m


def _decompose(cov2, mean, eigen=None):
    """The one eigendecomposition behind every statistic: (λ1, λ2, whether it was one covariance, the offsets
    as an (n, 2) array or None, and the offsets along the principal axes (m1, |m2|) or None); ``eigen``:
    :func:`_eigenvalues` of ``cov2`` when the caller has it."""
    lam1, lam2, single = _eigenvalues(cov2) if eigen is None else eigen
    m = _mean(mean, lam1.size)
    if m is None:
        return lam1, lam2, single, None, None
    c = np.asarray(cov2, dtype=float).reshape(-1, 2, 2)
    theta = 0.5 * np.arctan2(c[:, 0, 1] + c[:, 1, 0], c[:, 0, 0] - c[:, 1, 1])   # the major axis
    u, v = np.cos(theta), np.sin(theta)
    m1 = m[:, 0] * u + m[:, 1] * v                  # m · (cos θ, sin θ)
    m2 = -m[:, 0] * v + m[:, 1] * u                 # m · (−sin θ, cos θ)
    return lam1, lam2, single, m, (m1, np.abs(m2))


def probability_within(cov2, radius, mean=None) -> float | np.ndarray:
    """P(|e| ≤ radius) for e ~ N(mean, cov2), exactly (see the module docstring).

    Parameters
    ----------
    cov2 : array_like, shape (2, 2) or (T, 2, 2)
        Symmetric positive semi-definite covariance(s), m² (or rad²).
    radius : float or array_like, shape (T,)
        Circle radius, m (or rad), ≥ 0.
    mean : array_like, shape (2,) or (T, 2), optional
        The known offset of the error, m (or rad); None (or zero) is the zero-mean error.

    Returns
    -------
    float or numpy.ndarray, shape (T,)
        The probability, dimensionless.

    Raises
    ------
    InputError
        For a covariance of the wrong shape, not finite, not symmetric or not
        positive semi-definite (beyond rounding), a negative radius, or a bad mean.
    """
    lam1, lam2, single = _eigenvalues(cov2)
    r = np.broadcast_to(np.asarray(radius, dtype=float), lam1.shape)
    if not np.all(np.isfinite(r)) or np.any(r < 0):
        raise InputError(f"expected finite radii >= 0, found {radius!r}", field="radius")
    _, _, _, _, offsets = _decompose(cov2, mean, (lam1, lam2, single))
    if offsets is not None:
        out = probability_in_circle(lam1, lam2, *offsets, r)
        return float(out[0]) if single else out
    out = np.empty(lam1.shape)
    for i, (l1, l2, ri) in enumerate(zip(lam1, lam2, r)):
        # no covariance: e ≡ 0 lies in every circle, r = 0 included (|e| <= r, as with an offset)
        out[i] = 1.0 if l1 == 0 else p_normalised(ri * ri / l1, l2 / l1)
    return float(out[0]) if single else out


def cep(cov2, p: float = 0.5, mean=None) -> float | np.ndarray:
    """Radius of the circle that holds a 2-D Gaussian error with probability p.

    Exact (not the 0.59 (σ1 + σ2) approximation): the root of P(r) = p, with P(r)
    the integral in the module docstring, to a relative 1e-12 (:func:`.circle_probability.zero_mean_radius`;
    with an offset :func:`.circle_probability.circle_radius`, to a relative 1e-13 of its bracket).
    Closed forms it reproduces: for λ1 = λ2 = σ², r = σ √(−2 ln(1 − p)) (1.1774 σ
    for p = 0.5); for rank one (λ2 = 0, perfectly correlated north and east),
    r = √λ1 √(χ²₁⁻¹(p)) = 0.67449 √(σ_N² + σ_E²) for p = 0.5; for a zero covariance, r = |mean|;
    for λ1 = λ2 = σ² and an offset, the Rice distribution's quantile (|e|/σ ~ Rice(|m|/σ)).

    Parameters
    ----------
    cov2 : array_like, shape (2, 2) or (T, 2, 2)
        Symmetric positive semi-definite covariance(s) of the horizontal error,
        m² (or rad²); a leading time axis gives one radius per time.
    p : float
        Probability, 0 < p < 1.
    mean : array_like, shape (2,) or (T, 2), optional
        The known offset of the error, m (or rad); None (or zero) is the zero-mean error.

    Returns
    -------
    float or numpy.ndarray, shape (T,)
        The radius, m (or rad).

    Raises
    ------
    InputError
        For a bad covariance or mean (see :func:`probability_within`) or p outside (0, 1).

    Examples
    --------
    >>> round(cep([[4.0, 0.0], [0.0, 4.0]]), 6)   # 2 √(2 ln 2)
    2.35482
    >>> round(cep([[1.0, 1.0], [1.0, 1.0]]), 6)   # 0.67449 √2
    0.953873
    >>> round(cep([[0.0, 0.0], [0.0, 0.0]], mean=[3.0, 4.0]), 6)   # a known offset: |m|
    5.0
    """
    return _cep(_decompose(cov2, mean), _check_p(p))


def _cep(parts, p: float) -> float | np.ndarray:
    """:func:`cep` from the :func:`_decompose` of the covariance and the offset."""
    lam1, lam2, single, _, offsets = parts
    if offsets is not None:
        out = circle_radius(lam1, lam2, *offsets, p)
        return float(out[0]) if single else out
    from scipy.special import erfinv

    s_lo = math.sqrt(2.0) * float(erfinv(p))        # rank one: P = erf(s/√2), s = r/√λ1
    s_hi = math.sqrt(-2.0 * math.log1p(-p))         # circular: P = 1 − exp(−s²/2)
    out = np.zeros(lam1.shape)
    some = lam1 > 0                                 # zero covariance: the error is 0
    out[some] = zero_mean_radius(lam2[some] / lam1[some], p, s_lo, s_hi) * np.sqrt(lam1[some])
    return float(out[0]) if single else out


def cep50(cov2, mean=None) -> float | np.ndarray:
    """CEP for p = 0.5 (the circular error probable), m (or rad); see :func:`cep`."""
    return cep(cov2, 0.5, mean)


def cep95(cov2, mean=None) -> float | np.ndarray:
    """Radius holding 95 % of the error, m (or rad); see :func:`cep`."""
    return cep(cov2, 0.95, mean)


def drms2(cov2, mean=None) -> float | np.ndarray:
    """Twice the distance RMS, 2 √(trace C + |m|²) = 2 √(E|e|²), m (or rad).

    Parameters
    ----------
    cov2 : array_like, shape (2, 2) or (T, 2, 2)
        Symmetric positive semi-definite covariance(s), m² (or rad²).
    mean : array_like, shape (2,) or (T, 2), optional
        The known offset of the error, m (or rad); None is zero-mean.

    Returns
    -------
    float or numpy.ndarray, shape (T,)
        2DRMS; for a zero-mean error its probability depends on the ellipse (0.954 to 0.982).

    Raises
    ------
    InputError
        For a bad covariance or mean (see :func:`probability_within`).
    """
    return _drms2(_decompose(cov2, mean))


def _drms2(parts) -> float | np.ndarray:
    """:func:`drms2` from the :func:`_decompose` of the covariance and the offset."""
    lam1, lam2, single, m, _ = parts
    offset2 = 0.0 if m is None else np.sum(m * m, axis=1)
    out = 2.0 * np.sqrt(lam1 + lam2 + offset2)            # trace = λ1 + λ2
    return float(out[0]) if single else out
