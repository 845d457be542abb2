"""A horizontal CEP over a floor: the allocation's magnitudes as roots, where the floor is no root-sum-square.

The filtered error (:class:`errbudget.design.filtered_allocation.FilterPrediction`) carries a floor that
no source magnitude changes: the fix noise, a zero-mean north/east covariance F. With the onboard
filter's design fixed each truth source's row is linear in its magnitude v_i, so the horizontal error is

.. math::  e \\sim N\\big(\\textstyle\\sum_i v_i \\hat m_i,\\; \\sum_i v_i^2 \\hat C_i + F\\big),

:math:`\\hat m_i` the known offset per unit magnitude (a deterministic source) and :math:`\\hat C_i` the
covariance per unit variance. A 2DRMS adds F in quadrature (2DRMS² = 4 (trace C + |m|²)), so the
allocation's root-sum-square with the floor is exact there. A CEP_p is not: CEP_p(a² C + F) is not
:math:`\\sqrt{a^2\\,\\mathrm{CEP}_p(C)^2 + \\mathrm{CEP}_p(F)^2}`. It is increasing in any common scale
k of the sources, though: with :math:`e(k) = k(m + Y) + E`, Y ~ N(0, C), E ~ N(0, F) independent,
Anderson's theorem (E symmetric and unimodal, the disk convex and symmetric) makes
P(|k(m + y) + E| <= r) non-increasing in k for every y, hence P(r) too, and the CEP non-decreasing.
So each magnitude is the root of one increasing function (:func:`solve_scale`):

* **alone** — a_i with :math:`\\mathrm{CEP}_p(N(a_i \\hat m_i, a_i^2 \\hat C_i + F)) = L`, every other
  source at zero;
* **allocated** — the shares' magnitudes v_i (:func:`errbudget.design.shares.allocated`) times the
  common factor k with :math:`\\mathrm{CEP}_p(N(k \\sum v_i \\hat m_i, k^2 \\sum v_i^2 \\hat C_i + F)) = L`.

At one time the function is 2×2 arithmetic on the prediction's matrices at that time
(:class:`FlooredRows`). Over a window (``over T0..T1``) it is the prediction's own window peak of the
scaled model, T(x) = max_t g_t(x), a maximum of increasing functions, so increasing too; its root is
the smallest of the roots of the g_t. :func:`solve_window` finds it by cuts: the root x' of g_t at the
time t of the current peak is a scale with T(x') >= g_t(x') = L (the worst time found so far), and the
peak at x' either is on the limit (done: the whole window holds, with equality at its largest value) or
names a worse time. Without a floor both reduce to the homogeneous inversion (CEP(k² C) = k CEP(C)).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dataclasses import replace

from ..engine.horizontal import CEP_PROBABILITY, statistic
from ..errors import NumericalError
from ..model.parameters import Model
from ..model.requirements import Requirement
from .shares import with_values

#: Relative tolerance of the root searches on a magnitude.
SCALE_RTOL = 1e-13
#: Doublings tried for the upper end of a bracket before giving up.
MAX_DOUBLINGS = 200
#: A window's peak this close to the limit (relative) ends :func:`solve_window`.
WINDOW_RTOL = 1e-12
#: Cuts of :func:`solve_window` before it brackets the window's peak with brentq instead.
MAX_CUTS = 8


def floored(req: Requirement, floor: float) -> bool:
    """Whether ``req`` is a horizontal CEP over a floor > 0, whose magnitudes need :func:`solve_scale`."""
    return req.horizontal and req.statistic in CEP_PROBABILITY and floor > 0


@dataclass(frozen=True)
class FlooredRows:
    """Each source's north/east offset and covariance per unit magnitude at one time, and the floor's.

    Attributes
    ----------
    statistic : str
        ``CEP50`` or ``CEP95``.
    offsets : dict of str to numpy.ndarray
        Name -> known offset per SI unit of magnitude, m (zero for a random source), shape (2,).
    matrices : dict of str to numpy.ndarray
        Name -> covariance about it per SI unit of magnitude squared, m², shape (2, 2).
    floor : numpy.ndarray
        The floor's covariance (zero-mean), m², shape (2, 2).
    radius : float
        The Earth radius that turns metres into the allocation's angles, m.
    """

    statistic: str
    offsets: dict
    matrices: dict
    floor: np.ndarray
    radius: float

    def value(self, values: dict) -> float:
        """The statistic of the sources at the magnitudes ``values`` (name -> |v|, SI; a source not named at
        zero) over the floor, rad."""
        mean = sum((v * self.offsets[n] for n, v in values.items()), np.zeros(2))
        cov = sum((v * v * self.matrices[n] for n, v in values.items()), np.array(self.floor, dtype=float))
        return float(statistic(self.statistic, cov, mean if np.any(mean) else None)) / self.radius


def floored_rows(req: Requirement, radius: float, magnitudes: dict, matrices: dict, offsets: dict,
                 floor_matrix) -> FlooredRows:
    """:class:`FlooredRows` from a prediction's ``matrices`` and ``offsets`` (m², m; name -> the source's at the
    magnitude ``magnitudes[name]`` it was run with, SI) and its ``floor_matrix`` (m²)."""
    return FlooredRows(
        statistic=req.statistic,
        offsets={n: (np.zeros(2) if offsets.get(n) is None else np.asarray(offsets[n], dtype=float) / magnitudes[n])
                 for n in magnitudes},
        matrices={n: _semidefinite(np.asarray(matrices[n], dtype=float) / magnitudes[n] ** 2) for n in magnitudes},
        floor=np.asarray(floor_matrix, dtype=float), radius=radius)


def _semidefinite(m: np.ndarray) -> np.ndarray:
    """The symmetric part of ``m`` with negative eigenvalues (rounding: a deterministic row's mean square less
    its mean's square) set to zero, so that any scale of it plus a floor is a covariance."""
    w, v = np.linalg.eigh(0.5 * (m + m.T))
    return (v * np.maximum(w, 0.0)) @ v.T


def solve_scale(level, limit: float, floor: float, start: float, *, ceiling: float | None = None,
                what: str = "", seen: dict | None = None) -> float:
    """The scale x > 0 with ``level(x) == limit``, ``level`` non-decreasing with ``level(0) = floor < limit``.

    ``level`` is evaluated at ``start`` and at the homogeneous step x · limit / level(x) from it (the root
    itself without a floor; for a zero-mean error on the same side of the root as ``start``), then at
    ``ceiling`` (a scale expected to reach the limit) while none does, then at doublings; the closest
    values on either side bracket the root for :func:`scipy.optimize.brentq`, solved to a relative
    :data:`SCALE_RTOL`. Only monotonicity is relied on; every value is evaluated once.

    Parameters
    ----------
    level : callable
        ``level(x)``, the value at the scale x, rad; non-decreasing in x >= 0.
    limit : float
        The limit, rad.
    floor : float
        ``level(0)``, rad (< ``limit``).
    start : float
        The first scale tried (> 0).
    ceiling : float, optional
        A scale expected to reach the limit (tried only while no scale has).
    what : str
        What is solved, for the error message.
    seen : dict, optional
        Scale -> ``level - limit`` already known; filled in.

    Returns
    -------
    float
        The scale.

    Raises
    ------
    NumericalError
        If no scale up to 2^:data:`MAX_DOUBLINGS` times ``start`` reaches the limit, or the search fails.
    """
    from scipy.optimize import brentq

    seen = {} if seen is None else seen
    seen.setdefault(0.0, floor - limit)

    def f(x: float) -> float:
        if x not in seen:
            seen[x] = level(x) - limit
        return seen[x]

    y = f(start)
    if y == 0.0:
        return start
    f(start * limit / (y + limit))                  # the homogeneous step: the root's side of it is start's
    if ceiling is not None and math.isfinite(ceiling) and ceiling > 0 and not any(v > 0 for v in seen.values()):
        f(ceiling)
    x = max(seen)
    for _ in range(MAX_DOUBLINGS):
        if any(v > 0 for v in seen.values()):
            break
        x *= 2.0
        f(x)
    else:
        raise NumericalError(f"{what}: no magnitude up to {x:.6g} reaches the limit {limit:.9g} rad")
    hi = min(x for x, v in seen.items() if v > 0)
    lo = max(x for x, v in seen.items() if v <= 0 and x < hi)
    if seen[lo] == 0.0:
        return lo
    try:
        return float(brentq(f, lo, hi, xtol=SCALE_RTOL * hi * 1e-3, rtol=SCALE_RTOL, maxiter=200))
    except (RuntimeError, ValueError) as exc:
        raise NumericalError(f"{what}: the root search for the magnitude failed ({exc})") from None


def solve_window(peak, cut_at, limit: float, floor: float, start: float, *, ceiling: float | None = None,
                 hint: float | None = None, what: str = "") -> float:
    """The scale x with ``peak(x)[0] == limit`` for a window's peak T(x) = max_t g_t(x) (module docstring).

    ``peak(x)`` is (T(x), the time of the window's largest value), rad and s; ``cut_at(t)`` is g_t, the
    value at time t as a function of the scale (cheap: :class:`FlooredRows`). From ``start``, each step
    solves the cut at the peak's time (:func:`solve_scale`), an upper bound of the root (the first, with
    ``hint``, the cut at that time: where the peak is expected, saving one search), until the peak is
    within :data:`WINDOW_RTOL` of the limit; after :data:`MAX_CUTS` steps the values seen bracket the root
    for :func:`solve_scale` on ``peak`` itself.

    Parameters
    ----------
    peak : callable
        ``peak(x)`` -> (T(x) rad, its time s).
    cut_at : callable
        ``cut_at(t)`` -> g_t, non-decreasing in x, rad.
    limit : float
        The limit, rad.
    floor : float
        T(0), rad (< ``limit``).
    start : float
        The first scale tried (> 0).
    ceiling : float, optional
        As :func:`solve_scale`, for each cut.
    what : str
        What is solved, for the error message.
    hint : float, optional
        The time of the first cut, s.

    Returns
    -------
    float
        The scale.

    Raises
    ------
    NumericalError
        As :func:`solve_scale`.
    """
    seen = {0.0: floor - limit}
    x = start
    if hint is not None:
        cut = cut_at(hint)
        x = solve_scale(cut, limit, cut(0.0), x, ceiling=ceiling, what=what)
    for _ in range(MAX_CUTS):
        value, t = peak(x)
        seen[x] = value - limit
        if abs(value - limit) <= WINDOW_RTOL * limit:
            return x
        cut = cut_at(t)
        x = solve_scale(cut, limit, cut(0.0), x, ceiling=ceiling, what=what)
        if x in seen:           # the cut gives a scale already tried: no worse time to be found by cuts
            break
    return solve_scale(lambda v: peak(v)[0], limit, floor, x, ceiling=ceiling, what=what, seen=seen)


class FlooredTarget:
    """A horizontal CEP over a floor as a function of source magnitudes, and the scales that put it on a limit.

    ``level(values)`` is k times the total with the sources at the magnitudes ``values`` (name -> |v|, SI)
    and every other one at zero, rad: at one time from the prediction's matrices at the requirement time
    (one prediction of the model, one more with its zero-valued sources at one display unit), over a
    window the prediction's own window peak of that model, whose cuts are the matrices at the peak's time.

    Parameters
    ----------
    model : Model
    req : Requirement
        A horizontal CEP (:func:`floored`).
    predict : callable
        ``predict(model, requirement) -> Prediction`` with ``floor_matrix`` at one time (the filtered error,
        :class:`errbudget.design.filtered_allocation.FilterPrediction`); a ``peak(model, requirement)``
        method, if it has one, gives a window's (value, time) (else ``predict(...)``'s total and time).
    """

    def __init__(self, model: Model, req: Requirement, predict):
        self.model, self.req, self.predict = model, req, predict
        self.magnitudes = {s.name: abs(s.value) if s.value != 0 else s.unit_scale for s in model.sources}
        self._rows: dict[float, FlooredRows | None] = {}
        self._peaks: dict[tuple, tuple[float, float]] = {}

    def rows(self, time: float) -> FlooredRows | None:
        """The sources' and the floor's matrices at ``time`` (None if the prediction has none)."""
        if time not in self._rows:
            req = replace(self.req, start=None, time=time)
            probe = with_values(self.model, self.magnitudes)
            pr = self.predict(probe, req)
            if pr.floor_matrix is None or pr.matrices is None:
                self._rows[time] = None
            else:
                names = [s.name for s in self.model.sources]
                offsets = dict(zip(names, pr.offsets)) if pr.offsets is not None else {}
                self._rows[time] = floored_rows(req, self.model.earth.radius, self.magnitudes,
                                                dict(zip(names, pr.matrices)), offsets, pr.floor_matrix)
        return self._rows[time]

    def peak(self, values: dict) -> tuple[float, float]:
        """The window's (or the requirement time's) value with ``values`` and when it occurs, rad and s (each
        model run once: a root search's last value is its verification)."""
        full = {n: float(values.get(n, 0.0)) for n in self.magnitudes}
        key = tuple(full.values())
        if key not in self._peaks:
            model = with_values(self.model, full)
            own = getattr(self.predict, "peak", None)
            if own is not None:
                self._peaks[key] = own(model, self.req)
            else:
                pr = self.predict(model, self.req)
                self._peaks[key] = (pr.total, self.req.time if pr.time is None else pr.time)
        return self._peaks[key]

    def cut(self, time: float, direction: dict):
        """g_t(x): the value at ``time`` of the sources at x times ``direction``, rad (a rate's times T1 / t, as
        the window's values); None without matrices."""
        rows = self.rows(time)
        if rows is None:
            return None
        scale = self.req.time / time if self.req.rate else 1.0
        return lambda x: scale * rows.value({n: x * v for n, v in direction.items()})

    def solve(self, direction: dict, limit: float, floor: float, start: float, *, ceiling: float | None = None,
              hint: float | None = None, what: str = "") -> float:
        """The scale x at which the sources at x times ``direction`` (others at zero) put the value on ``limit``
        (``hint``: a window's time where the peak is expected, see :func:`solve_window`)."""
        def peak(x: float) -> tuple[float, float]:
            return self.peak({n: x * v for n, v in direction.items()})

        if not self.req.window:
            cut = self.cut(self.req.time, direction)
            level = cut if cut is not None else (lambda x: peak(x)[0])
            return solve_scale(level, limit, floor, start, ceiling=ceiling, what=what)
        if self.cut(self.req.time, direction) is None:
            return solve_scale(lambda x: peak(x)[0], limit, floor, start, ceiling=ceiling, what=what)
        return solve_window(peak, lambda t: self.cut(t, direction), limit, floor, start, ceiling=ceiling, hint=hint,
                            what=what)
