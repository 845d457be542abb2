"""The largest value of a budget over a window of time, found exactly: ``peak nav_error over 0..2 h``,
``nav_error <= 2 nmi over 0..24 h``.

One home for the search, used by the sweep metrics (:mod:`errbudget.design.metrics`), the window
requirements of the gate (:func:`errbudget.ci.gate.window_peak`) and of the allocation
(:mod:`errbudget.design.allocate`). It works in two steps, both with the engine:

1. the budget on a grid of ``step`` seconds (5 s by default) over the window,
   plus a few geometrically spaced points just after ``t0`` (fast transients,
   such as the 1/(γT) pole of Example 2 in report 4.21, peak within
   microseconds);
2. :func:`scipy.optimize.minimize_scalar` (bounded) between the grid neighbours
   of each local grid maximum within 0.1 % of the largest, each evaluation
   propagating every source exactly from its state at the left neighbour
   (mean and covariance factor, :func:`errbudget.stochastic.propagation.propagate`), so
   that a refinement costs one short discretisation per source and no
   covariance is ever judged for definiteness.

The result is never below the grid maximum; of maxima equal to 1e-9 (every
half period of an undamped oscillation) the earliest time is reported. The
value may be the total RMS of one output (rad), a horizontal statistic of the
summed north/east matrix (m), either divided by t (a rate), and, for each source
alone, its own contribution (:func:`window_peaks` with ``sources=True``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .budget import InitialCondition, run_budget, row_systems as budget_rows
from .horizontal import horizontal_error, position_radii, source_covariances, statistic, statistic_bounds
from .voyage import VoyageSystem
from ..errors import InputError
from ..model.parameters import HORIZONTAL, has_horizontal, known_output
from ..plant.mechanisation import outputs
from ..plant.voyage import leg_ends, legs_of
from ..stochastic.propagation import Propagation

_EPS = float(np.finfo(float).eps)

#: Default grid step of peak searches, s.
DEFAULT_STEP = 5.0
#: Local grid maxima within this relative distance of the largest are refined.
CANDIDATE_BAND = 1e-3
#: At most this many (the largest) local maxima are refined.
MAX_CANDIDATES = 12
#: Refined maxima within this relative distance count as equal; the earliest is reported.
TIE = 1e-9

@dataclass(frozen=True)
class MetricValue:
    """A metric evaluated: ``value`` rad at ``time`` s (the time of the peak for a peak metric)."""

    value: float
    time: float


def output_index(model, output: str) -> int:
    """The index of ``output`` in the outputs of ``model`` (-1 for ``horizontal``, which needs north and east).

    Raises
    ------
    InputError
        For an output the model does not have.
    """
    names = outputs(model.mechanisation)
    if output == HORIZONTAL:
        if not has_horizontal(names):
            raise InputError(f"a horizontal statistic needs a three-axis model (north and east outputs); this "
                             f"model has {', '.join(names)}", field="metric")
        return -1
    if not known_output(names, output):
        raise InputError(f"unknown output {output!r}; expected one of {', '.join(names)}", field="metric")
    return names.index(output)


def peak_grid(start: float, stop: float, step: float = DEFAULT_STEP, *, knots=()) -> np.ndarray:
    """The search grid: ``start``, geometric points inside the first step, then every ``step`` s to ``stop``
    (and the ``knots`` inside the window: a voyage's leg ends, where its curves have a corner)."""
    if not step > 0:
        raise InputError(f"expected a positive step, found {step!r} s", field="step")
    uniform = np.arange(start, stop, step)
    first = min(step, stop - start)
    early = start + first * np.logspace(-9, -1, 9)
    inside = [k for k in knots if start < k < stop]
    grid = np.unique(np.concatenate([uniform, early, [stop], inside]))
    return grid


def voyage_knots(model) -> tuple[float, ...]:
    """The leg ends of ``model`` if it is a voyage (the corners of its curves, for :func:`peak_grid`), else ()."""
    return leg_ends(model) if legs_of(model) is not None else ()


def window_grid(model, start: float, stop: float, step: float = DEFAULT_STEP) -> np.ndarray:
    """The search grid :func:`window_peaks` takes its budget on: :func:`peak_grid` with ``model``'s
    :func:`voyage_knots`."""
    return peak_grid(start, stop, step, knots=voyage_knots(model))


class VoyageRow:
    """One budget row of a voyage (a :class:`~errbudget.engine.voyage.VoyageSystem`) for a search: its
    exact state at the increasing times a search asks for, carried forward from the last one (from t = 0
    again only for an earlier time), so that the states at every candidate cost about one pass over the
    voyage.

    From t = 0 the state crosses each segment before ``t`` in one step to its end; those states (after the
    end's jump) are kept, so that an earlier time starts from the last segment end before it instead of
    from t = 0: the same steps from the same states, the same numbers, without the voyage's first part
    again (a source's own peak before the total's, in an allocation)."""

    def __init__(self, system: VoyageSystem, what: str):
        self.system, self.what = system, what
        first = system.first
        self.deterministic = first.deterministic
        self._cursor = (0.0, first.x0, first.initial_factor(what=f"{what}: initial covariance"))
        self._start = self._cursor
        self._passed: list = []          # (segment end, x, s) on the way from t = 0, increasing ends
        self._on_way = True              # whether the cursor is on that way (the start or a kept end)

    def _from_start(self, t: float):
        """The state on the way from t = 0 a propagation to ``t`` passes last: the latest kept segment end
        that the state crosses in one step on its way to ``t`` (``t`` beyond it by more than the tolerance
        of :meth:`VoyageSystem.moves`), else t = 0."""
        for end, x, s in reversed(self._passed):
            if t > end + 4.0 * _EPS * max(end, 1.0):
                return end, x, s
        return self._start

    def state_at(self, t: float):
        """(mean, covariance factor) of the state at ``t`` s (after the jumps at ``t``)."""
        ahead = t >= self._cursor[0]
        t0, x, s = self._cursor if ahead else self._from_start(t)
        on_way = self._on_way if ahead else True
        if t > t0:
            passed = [] if on_way else None
            _, _, x, s = self.system.propagate_from(x, s, t0, [t], what=self.what, passed=passed)
            if passed and (not self._passed or passed[0][0] > self._passed[-1][0]):
                self._passed.extend(passed)
            on_way = False
        self._cursor = (float(t), x, s)
        self._on_way = on_way
        return x, s

    def from_time(self, t_lo: float) -> "_VoyageFrom":
        """The row as a system whose time 0 is ``t_lo`` (what :class:`_Local` propagates)."""
        return _VoyageFrom(self.system, float(t_lo), self.deterministic)


class _VoyageFrom:
    """A voyage row from ``t_lo`` on: ``propagate_from(x, s, dts)`` as :meth:`SourceSystem.propagate_from`,
    at the times ``t_lo + dts`` of the voyage (across its segments and jumps)."""

    def __init__(self, system: VoyageSystem, t_lo: float, deterministic: bool):
        self.system, self.t_lo, self.deterministic = system, t_lo, deterministic

    def propagate_from(self, x, s, dts, *, what: str) -> Propagation:
        times = self.t_lo + np.asarray(dts, dtype=float)
        mean, cov, x1, s1 = self.system.propagate_from(x, s, self.t_lo, times, what=what)
        return Propagation(times=times, mean=mean, cov=cov, final_state_cov=s1 @ s1.T, final_mean=x1,
                           final_factor=s1)


def row_systems(model, until: float, initial_condition=None) -> list:
    """:func:`errbudget.engine.budget.row_systems` for a search: a voyage's rows as :class:`VoyageRow`."""
    return [(name, VoyageRow(sys, f"source {name!r}") if isinstance(sys, VoyageSystem) else sys)
            for name, sys in budget_rows(model, until, initial_condition)]


def states_at(systems, t_lo: float) -> list:
    """Each source system's exact state at ``t_lo``: ``[(system, mean, covariance factor, label)]``.

    Parameters
    ----------
    systems : sequence of (str, SourceSystem or VoyageRow)
        Source names and their augmented systems (:func:`row_systems`); a voyage row is returned as the
        row from ``t_lo`` on (its ``propagate_from`` takes times after ``t_lo``).
    t_lo : float
        Time, s (>= 0).
    """
    out = []
    for name, sys in systems:
        what = f"source {name!r}"
        if isinstance(sys, VoyageRow):
            x, s = sys.state_at(t_lo)
            out.append((sys.from_time(t_lo), x, s, what))
            continue
        x, s = sys.x0, sys.initial_factor(what=f"{what}: initial covariance")
        if t_lo > 0:
            pr = sys.propagate_from(x, s, [t_lo], what=what)
            x, s = pr.final_mean, pr.final_factor
        out.append((sys, x, s, what))
    return out


class _Local:
    """Every source's exact state at ``t_lo`` (mean and covariance factor), to evaluate the total RMS at
    ``t_lo + dt`` cheaply (or, with ``horizontal = (statistic, [i_north, i_east], radii)``, the horizontal
    statistic of the north/east error, m: the deterministic sources a known offset, the others a covariance,
    as :func:`errbudget.engine.horizontal.horizontal_error`); with ``per_time``, that value divided by t."""

    def __init__(self, systems, t_lo: float, index: int, horizontal=None, per_time: bool = False):
        self.t_lo = t_lo
        self.index = index
        self.horizontal = horizontal
        self.per_time = per_time
        self.states = states_at(systems, t_lo)

    def __call__(self, t: float) -> float:
        value = self._value(t)
        return value / max(float(t), self.t_lo) if self.per_time else value

    def _value(self, t: float) -> float:
        dt = max(0.0, float(t) - self.t_lo)
        if self.horizontal is not None:
            name, idx, radii = self.horizontal
            moment, offset = np.zeros((2, 2)), np.zeros(2)
            for sys, x, s, what in self.states:
                pr = sys.propagate_from(x, s, [dt], what=what)
                mean = pr.mean[0, idx]
                moment += pr.cov[0][np.ix_(idx, idx)]
                if sys.deterministic:        # a known error vector: the offset of N(m, C), as horizontal_error
                    offset += mean
                else:
                    moment += np.outer(mean, mean)                  # E[y y'] = m m' + P
            moment = 0.5 * (moment + moment.T) * np.outer(radii, radii)
            return float(statistic(name, moment, offset * radii))
        total = 0.0
        for sys, x, s, what in self.states:
            pr = sys.propagate_from(x, s, [dt], what=what)
            total += float(pr.rms[0, self.index]) ** 2   # total^2 = sum of contributions^2
        return math.sqrt(total)


@dataclass(frozen=True)
class WindowPeaks:
    """The maximum over a window of the total and, separately, of each source's own contribution.

    Attributes
    ----------
    total : MetricValue
        The total's largest value and when it occurs (rad; a horizontal statistic: m; ÷ t with ``per_time``).
    sources : tuple of MetricValue
        Per source of the model, in its order, the largest value of that source alone and when it occurs
        (empty unless asked for); each at its own time.
    """

    total: MetricValue
    sources: tuple[MetricValue, ...] = ()


#: A source's north/east matrix with λ2 <= RANK_ONE λ1 is rank one (a response vector m, M = m m'), to rounding.
RANK_ONE = 1e-13


def source_statistic(name: str, cov, offset=None) -> np.ndarray:
    """The horizontal statistic ``name`` of one source's north/east error, m: ``cov`` (T, 2, 2) its mean-square
    matrices, ``offset`` (T, 2) its known error vector if it is deterministic (the statistic of that point,
    as for the total: :func:`errbudget.engine.horizontal.horizontal_error`).

    A random constant has M = m mᵀ: rank one, a line. Every statistic is rotation
    invariant and homogeneous (g(a² M) = a g(M)), so then g(M) = √λ1 · g(diag(1, 0)) exactly, λ1 = trace M
    (for CEP_p, the normal quantile Φ⁻¹((1 + p)/2) times √λ1); the numerical rule of
    :func:`errbudget.engine.horizontal.statistic` is used for the others (a white or Markov source), as for
    the total. Treating λ2 <= :data:`RANK_ONE` λ1 as 0 changes the value by about that fraction.
    """
    if offset is not None:
        return np.atleast_1d(statistic(name, np.zeros_like(cov), offset))
    cov = np.asarray(cov, dtype=float)
    a, b, d = cov[:, 0, 0], cov[:, 0, 1], cov[:, 1, 1]
    trace = a + d
    det = a * d - b * b                                   # λ1 λ2; λ1 >= trace / 2
    line = det <= RANK_ONE * (trace / 2) ** 2              # then λ2 = det / λ1 <= RANK_ONE λ1 (λ1 >= trace / 2)
    out = np.empty(cov.shape[0])
    out[line] = np.sqrt(np.maximum(trace[line], 0.0)) * float(statistic(name, np.diag([1.0, 0.0])))
    if np.any(~line):
        out[~line] = np.atleast_1d(statistic(name, cov[~line]))
    return out


def near_top(name: str, cov, mean, divisor=None) -> np.ndarray:
    """The horizontal statistic ``name`` of N(``mean``, ``cov``) on a search grid (divided by ``divisor``, the
    grid's times, for a rate), exact wherever it matters to :func:`refine_peak`, cheap elsewhere.

    A CEP of an offset Gaussian is a root search per row (seconds on a day's 5-s grid). With its cheap bounds
    lo <= CEP <= hi (:func:`errbudget.engine.horizontal.statistic_bounds`), a row whose hi is below
    (1 − :data:`CANDIDATE_BAND`) max(lo) can be neither the maximum nor a refined candidate; such a row
    (unless it neighbours a kept one, whose bracket it is) gets its hi, below the candidates' band, and every
    other row its exact value. :func:`refine_peak` then returns what it returns on the exact values: the same
    candidates, the same neighbours.
    """
    bounds = statistic_bounds(name, cov, mean)
    if bounds is None:
        values = np.atleast_1d(statistic(name, cov, mean))
        return values / divisor if divisor is not None else values
    lo, hi = bounds
    if divisor is not None:
        lo, hi = lo / divisor, hi / divisor
    keep = hi >= (1 - CANDIDATE_BAND) * float(lo.max()) * (1 - 1e-9)     # (1e-9: the bounds' rounding)
    kept = keep.copy()
    keep[1:] |= kept[:-1]
    keep[:-1] |= kept[1:]                                                # and their neighbours
    out = hi.copy()
    exact = np.atleast_1d(statistic(name, cov[keep], mean[keep]))
    out[keep] = exact / divisor[keep] if divisor is not None else exact
    return out


def window_peaks(model, output: str, start: float, stop: float, *, step: float = DEFAULT_STEP,
                 statistic: str = "rms", per_time: bool = False, sources: bool = False,
                 initial_condition=None, budget=None) -> WindowPeaks:
    """The maximum over ``[start, stop]`` of the total and (``sources``) of every source alone.

    One budget on the grid of :func:`peak_grid` gives the total and every
    source's contribution there; each maximum is then refined by
    :func:`refine_peak` (a source's own from its own exact states). Arguments as
    :func:`peak`; ``initial_condition`` (an :class:`~errbudget.engine.budget.InitialCondition`, as
    :func:`~errbudget.engine.budget.run_budget` takes it: the aligned budget) adds the joint row of the
    initial state and its correlated sources, which it takes out of the source rows, to the grid and to the
    refinement alike. ``budget``: that budget on the grid (:func:`window_grid`), if the caller has it already
    (several requirements over one window: the same numbers, computed once).

    Raises
    ------
    InputError
        For an unknown output, a bad step, or ``per_time`` with ``start <= 0``.
    ValueError
        For a ``budget`` on other times than the grid.
    """
    o = output_index(model, output)
    if per_time and not start > 0:
        raise InputError(f"a value per time is undefined at t = 0: expected a window starting after 0, found "
                         f"{start!r} s", field="metric")
    grid = window_grid(model, start, stop, step)
    ic = InitialCondition.coerce(initial_condition) if initial_condition is not None else None
    if budget is None:
        budget = run_budget(model, grid, initial_condition=ic)
    elif not np.array_equal(budget.times, grid):
        raise ValueError(f"window_peaks: expected a budget on the {grid.size} times of the window's search grid, "
                         f"found one on {np.size(budget.times)} times")
    horizontal = None
    if output == HORIZONTAL:
        mean, cov = horizontal_error(budget, model)
        values = near_top(statistic, cov, mean, grid if per_time else None)
        names = outputs(model.mechanisation)
        idx, radii = [names.index("north"), names.index("east")], np.asarray(position_radii(model))
        per_source = [source_statistic(statistic, m, None if c.response is None else c.response[:, idx] * radii)
                      for m, c in zip(source_covariances(budget, model), budget.contributions)] if sources else []
        horizontal = (statistic, idx, radii)
    else:
        values = budget.total_rms[:, o]
        per_source = [c.rms[:, o] for c in budget.contributions] if sources else []
    if per_time:
        if output != HORIZONTAL:
            values = values / grid
        per_source = [v / grid for v in per_source]
    systems: list = []

    def local_for(which):
        def local_at(lo: float) -> "_Local":
            if not systems:   # built only when a candidate needs refining, in the budget's row order
                systems.extend(row_systems(model, stop, ic))
            chosen = systems if which is None else [systems[which]]
            return _Local(chosen, lo, o, horizontal, per_time)
        return local_at

    total = refine_peak(grid, np.asarray(values, dtype=float), local_for(None))
    own = tuple(refine_peak(grid, np.asarray(v, dtype=float), local_for(i)) for i, v in enumerate(per_source))
    return WindowPeaks(total, own)


#: With ``prune``, a candidate whose bound (its grid value plus PRUNE_RISE_FACTOR times its parabola's rise
#: above it, plus PRUNE_MARGIN of the largest) is below a refined maximum is not refined.
PRUNE_RISE_FACTOR = 4.0
PRUNE_MARGIN = 1e-6


def _bounds(grid: np.ndarray, values: np.ndarray, cand: np.ndarray, top: float) -> np.ndarray:
    """Per candidate, a bound of its refined maximum: the grid value plus :data:`PRUNE_RISE_FACTOR` times the
    rise of the parabola through it and its neighbours (at an end of the grid, or where the three points are
    not concave: the largest neighbour difference), plus :data:`PRUNE_MARGIN` of ``top``.

    Between 5-s grid points of a function that varies over the Schuler period (84 min), the
    parabola's vertex is within (ω h)³ ≈ 3e-7 of the maximum's rise above the grid value; the factor and the
    margin are the safety beyond that.
    """
    out = np.empty(cand.size)
    for k, i in enumerate(cand.tolist()):
        f = float(values[i])
        rise = math.inf
        if 0 < i < grid.size - 1:
            t0, t1, t2 = float(grid[i - 1]), float(grid[i]), float(grid[i + 1])
            f0, f2 = float(values[i - 1]), float(values[i + 1])
            # divided differences: p(t) = f + d1 (t - t1) + c (t - t1)^2 through the three points
            s0, s2 = (f - f0) / (t1 - t0), (f2 - f) / (t2 - t1)
            c = (s2 - s0) / (t2 - t0)
            if c < 0:
                d1 = s0 + c * (t1 - t0)
                rise = -d1 * d1 / (4 * c)                  # vertex value - f
        else:
            j = 1 if i == 0 else grid.size - 2
            rise = abs(float(values[j]) - f)
        out[k] = f + PRUNE_RISE_FACTOR * rise + PRUNE_MARGIN * top
    return out


def refine_peak(grid: np.ndarray, values: np.ndarray, local_at, *, prune: bool = False) -> MetricValue:
    """The maximum of a function known on ``grid`` (``values``), refined between grid points, and when it occurs.

    Candidates are the grid's local maxima within :data:`CANDIDATE_BAND` of the largest (at most
    :data:`MAX_CANDIDATES`); each is refined by a bounded scalar search between its neighbours, and
    the earliest of equal maxima (within :data:`TIE`) is returned. A candidate at an end of the grid
    whose function rises steadily to that end (:func:`_rises_to_end`, five evaluations) is its own
    maximum: the search would only creep up on the bound (some forty evaluations).

    Parameters
    ----------
    grid : numpy.ndarray
        Times, s, non-decreasing (a time repeated holds two values there: the filter's before and after a fix;
        ``local_at`` of such a time starts from the later).
    values : numpy.ndarray
        The function on ``grid``.
    local_at : callable
        ``local_at(lo)`` gives the function ``f(t)`` for ``t`` from ``lo`` to two grid steps on.
    prune : bool
        Refine the candidates in the order of a bound of their maximum (:func:`_bounds`), and skip one
        whose bound is below a maximum already refined (by more than :data:`TIE`): it could be neither the
        maximum nor tie with it, so the result is the same, with fewer searches (the sweep's fast path).

    Returns
    -------
    MetricValue
    """
    top = float(values.max())
    i_top = int(np.argmax(values))
    best = MetricValue(top, float(grid[i_top]))
    if grid.size < 2 or top == 0.0:
        return best
    # candidates: local maxima of the grid within CANDIDATE_BAND of the largest, earliest first
    left = np.r_[-np.inf, values[:-1]]
    right = np.r_[values[1:], -np.inf]
    cand = np.flatnonzero((values >= left) & (values >= right) & (values >= (1 - CANDIDATE_BAND) * top))
    if cand.size > MAX_CANDIDATES:
        cand = np.sort(cand[np.argsort(values[cand])[::-1][:MAX_CANDIDATES]])
    refined = {}
    order = cand.tolist()
    if prune and cand.size > 1:
        bounds = _bounds(grid, values, cand, top)
        order = [int(cand[j]) for j in np.argsort(-bounds, kind="stable")]
        bound_of = dict(zip(cand.tolist(), bounds.tolist()))
    for i in order:
        if prune and cand.size > 1 and refined and \
                bound_of[i] < max(r.value for r in refined.values()) * (1 - TIE):
            continue
        a, b = max(i - 1, 0), min(i + 1, grid.size - 1)
        lo, hi = float(grid[a]), float(grid[b])
        if not hi > lo:   # a record repeated at one time (the filter's before and after a fix): nothing between
            refined[i] = MetricValue(float(values[i]), float(grid[i]))
            continue
        local = local_at(lo)
        if i in (0, grid.size - 1) and _rises_to_end(local, lo, hi, values[a], values[b], at_start=i == 0):
            refined[i] = MetricValue(float(values[i]), float(grid[i]))
            continue
        from scipy.optimize import minimize_scalar   # (its import is a second of CPU: only when it searches)

        res = minimize_scalar(lambda t: -local(t), bounds=(lo, hi), method="bounded",
                              options={"xatol": max(1e-12, 1e-9 * (hi - lo))})
        value, time = float(values[i]), float(grid[i])
        if res.success and -res.fun > value:
            value, time = float(-res.fun), float(res.x)
        refined[i] = MetricValue(value, time)
    refined = [refined[i] for i in sorted(refined)]     # in time order, for the earliest of equal maxima
    best_value = max(r.value for r in refined)
    if best_value < top:  # pragma: no cover - refinement never lowers a value
        return best
    for r in refined:  # the earliest of equal maxima (e.g. every half Schuler period of |sin|)
        if r.value >= best_value * (1 - TIE):
            return MetricValue(best_value, r.time)
    return best  # pragma: no cover


def _rises_to_end(local, lo: float, hi: float, f_lo: float, f_hi: float, *, at_start: bool) -> bool:
    """True if the function rises steadily to the grid's end in ``[lo, hi]``: towards ``hi`` for the last
    point, towards ``lo`` for the first (``at_start``).

    Steadily: the samples ``f_lo``, the function at the quarters of the interval and ``f_hi`` rise that
    way, and so does the function over the last thousandth of the interval before the end (its slope
    there, from two evaluations of ``local``): five evaluations.
    """
    end, inside = (lo, lo + 1e-3 * (hi - lo)) if at_start else (hi, hi - 1e-3 * (hi - lo))
    quarters = [local(lo + k * (hi - lo) / 4) for k in (1, 2, 3)]
    seq = np.array([f_lo, *quarters, f_hi])
    steady = np.all(np.diff(seq) <= 0) if at_start else np.all(np.diff(seq) >= 0)
    return bool(steady and local(inside) <= local(end))
