"""Scalar figures of merit of a budget: ``nav_error @ 1 h`` and ``peak nav_error over 0..2 h``.

A metric reduces a model to one number, the total RMS (root-sum-square over
the sources, as in :attr:`errbudget.analysis.budget.BudgetResult.total_rms`) of one
output, rad, either at one time or at its maximum over a window. Sweeps and the
report's tables are built from them.

For a three-axis model, ``horizontal CEP50 @ 1 h``, ``horizontal CEP95 @ 4 h``,
``horizontal 2DRMS @ 4 h`` and ``peak horizontal CEP50 over 0..8 h`` are the
statistic of the joint north/east position error, m, exact from the 2×2
covariance summed over the sources (:mod:`errbudget.analysis.horizontal`), the
same value as the requirement ``horizontal CEP50 <= … @ …``
(:mod:`errbudget.model.requirements`). :attr:`Metric.unit` says which.

Peaks
-----
The maximum over ``[t0, t1]`` is found in two steps, both with the engine:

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
half period of an undamped oscillation) the earliest time is reported.
"""

from __future__ import annotations

import math
import re
from collections import Counter
from dataclasses import dataclass, replace

import numpy as np

from .. import units
from ..errors import InputError

#: Default grid step of peak searches, s.
DEFAULT_STEP = 5.0
#: Local grid maxima within this relative distance of the largest are refined.
CANDIDATE_BAND = 1e-3
#: At most this many (the largest) local maxima are refined.
MAX_CANDIDATES = 12
#: Refined maxima within this relative distance count as equal; the earliest is reported.
TIE = 1e-9

_PEAK = re.compile(r"^\s*(?:peak\s+)?(?P<output>[A-Za-z_]\w*)(?:\s+(?P<statistic>[A-Za-z0-9_]+))?\s+over\s+"
                   r"(?P<a>.+?)\s*\.\.\s*(?P<b>.+?)\s*$", re.I)
_AT = re.compile(r"^\s*(?P<output>[A-Za-z_]\w*)(?:\s+(?P<statistic>[A-Za-z0-9_]+))?\s*@\s*(?P<t>.+?)\s*$")


@dataclass(frozen=True)
class Metric:
    """A figure of merit.

    Attributes
    ----------
    output : str
        Output name (``nav_error``; ``north``, ``east``, ``azimuth`` for three-axis models).
    kind : str
        ``"at"`` (value at ``start``) or ``"peak"`` (maximum over ``[start, stop]``).
    start, stop : float
        Times, s (equal for ``"at"``).
    text : str
        The metric as written.
    statistic : str
        ``"rms"``, or ``"CEP50"``, ``"CEP95"``, ``"2DRMS"`` for ``horizontal``.
    filtered : bool
        ``"filtered …"``: the actual error of the filter with the model's ``[[fixes]]``
        (:func:`errbudget.filtering.metrics.evaluate_filtered`) instead of the free-inertial budget.
    label : str
        The column name, when the default one would be shared with another metric (:func:`distinct_names`).
    """

    output: str
    kind: str
    start: float
    stop: float
    text: str = ""
    statistic: str = "rms"
    filtered: bool = False
    label: str = ""

    @property
    def unit(self) -> str:
        """The SI unit of the value: ``m`` for a horizontal statistic, else ``rad``."""
        return "m" if self.output == "horizontal" else "rad"

    @property
    def name(self) -> str:
        """A snake_case column name: ``peak_nav_error``, ``nav_error_at_1_h``, ``horizontal_cep50_at_1_h``."""
        from ..render.budget import time_label

        if self.label:
            return self.label
        prefix = "filtered_" if self.filtered else ""
        head = self.output if self.statistic == "rms" else f"{self.output}_{self.statistic.lower()}"
        if self.kind == "peak":
            return f"{prefix}peak_{head}"
        label = time_label(self.start).replace(" ", "_")
        return f"{prefix}{head}_at_{label}".replace(".", "p")


def distinct_names(metrics) -> tuple:
    """The metrics, each with a column name of its own: peak metrics of one output over different windows
    are named with their window (``peak_north_over_0_s_to_26_h``, ``peak_north_over_0_s_to_17_min``).

    Raises
    ------
    InputError
        If two metrics still share a name: the same metric twice (``north @ 1 h``, ``north @ 60 min``).

    Examples
    --------
    >>> [m.name for m in distinct_names([parse_metric("peak north over 0..26 h"),
    ...                                  parse_metric("peak north over 0..17 min"), parse_metric("north @ 1 h")])]
    ['peak_north_over_0_s_to_26_h', 'peak_north_over_0_s_to_17_min', 'north_at_1_h']
    """
    from ..render.budget import time_label

    def window(t: float) -> str:
        return time_label(t).replace(" ", "_").replace(".", "p")

    counts = Counter(m.name for m in metrics)
    out = tuple(replace(m, label=f"{m.name}_over_{window(m.start)}_to_{window(m.stop)}")
                if m.kind == "peak" and counts[m.name] > 1 else m for m in metrics)
    seen: dict[str, str] = {}
    for m in out:
        if m.name in seen:
            raise InputError(f"expected each metric once, found {seen[m.name]!r} and {m.text!r} (both "
                             f"{m.name!r})", field="metric")
        seen[m.name] = m.text
    return out


@dataclass(frozen=True)
class MetricValue:
    """A metric evaluated: ``value`` rad at ``time`` s (the time of the peak for a peak metric)."""

    value: float
    time: float


def parse_metric(text: str, *, field: str = "metric") -> Metric:
    """Parse ``"OUTPUT @ TIME"`` or ``"peak OUTPUT over T0..T1"`` (``peak`` may be left out:
    ``"OUTPUT over T0..T1"``, as a window requirement is written).

    The window is read by :func:`errbudget.model.requirements.parse_window`, the requirements' own:
    a bare number as ``T0`` takes the unit of ``T1`` (``0..2 h``).

    ``OUTPUT`` may be ``horizontal`` followed by ``CEP50``, ``CEP95`` or ``2DRMS``.

    Raises
    ------
    InputError
        If the text has neither form, a time is not a time, or a statistic does not fit its output.

    Examples
    --------
    >>> parse_metric("peak nav_error over 0..2 h").stop
    7200.0
    >>> parse_metric("nav_error @ 1 h").name
    'nav_error_at_1_h'
    >>> m = parse_metric("horizontal CEP50 @ 1 h")
    >>> m.name, m.unit
    ('horizontal_cep50_at_1_h', 'm')
    >>> parse_metric("filtered peak nav_error over 0..24 h").name
    'filtered_peak_nav_error'
    """
    head = (text or "").lstrip()
    if head[:9].lower() == "filtered ":
        return replace(parse_metric(head[9:], field=field), filtered=True, text=" ".join(text.split()))
    m = _PEAK.match(text or "")
    if m:
        from ..model.requirements import parse_window

        # [0, MAX_TIME] per end (a window of 1e12 s is refused before any grid), T0 < T1
        t0, t1 = parse_window(f"{m['a']}..{m['b']}", field=field)
        return Metric(m["output"], "peak", t0, t1, " ".join(text.split()),
                      _statistic(m["output"], m["statistic"], text, field))
    m = _AT.match(text or "")
    if m:
        t = units.parse_time(m["t"], field=field)
        if t < 0:
            raise InputError(f"expected a time >= 0, found {text!r}", field=field)
        return Metric(m["output"], "at", t, t, " ".join(text.split()), _statistic(m["output"], m["statistic"], text,
                                                                                  field))
    raise InputError(f"expected 'OUTPUT @ TIME' or 'peak OUTPUT over T0..T1' (e.g. 'peak nav_error over 0..2 h'), "
                     f"found {text!r}", field=field)


def _statistic(output: str, statistic, text: str, field: str) -> str:
    """The canonical statistic of a metric (the requirements' rules, :mod:`errbudget.model.requirements`)."""
    from ..model.requirements import _statistic as requirement_statistic

    try:
        return requirement_statistic(output, statistic, f" in {text!r}", field)
    except InputError as exc:
        raise InputError(exc.message.replace("'OUTPUT <= VALUE @ TIME'", "'OUTPUT @ TIME'"), field=field) from None


def _output_index(model, output: str) -> int:
    from ..plant.mechanisation import outputs

    names = outputs(model.mechanisation)
    if output == "horizontal":
        if "north" not in names or "east" not in names:
            raise InputError(f"a horizontal statistic needs a three-axis model (north and east outputs); this "
                             f"model has {', '.join(names)}", field="metric")
        return -1
    if output not in names:
        raise InputError(f"unknown output {output!r}; expected one of {', '.join(names)}", field="metric")
    return names.index(output)


def peak_grid(start: float, stop: float, step: float = DEFAULT_STEP) -> np.ndarray:
    """The search grid: ``start``, geometric points inside the first step, then every ``step`` s to ``stop``."""
    if not step > 0:
        raise InputError(f"expected a positive step, found {step!r} s", field="step")
    uniform = np.arange(start, stop, step)
    first = min(step, stop - start)
    early = start + first * np.logspace(-9, -1, 9)
    grid = np.unique(np.concatenate([uniform, early, [stop]]))
    return grid


def states_at(systems, t_lo: float) -> list:
    """Each source system's exact state at ``t_lo``: ``[(system, mean, covariance factor, label)]``.

    Parameters
    ----------
    systems : sequence of (str, SourceSystem)
        Source names and their augmented systems.
    t_lo : float
        Time, s (>= 0).
    """
    out = []
    for name, sys in systems:
        what = f"source {name!r}"
        x, s = sys.x0, sys.initial_factor(what=f"{what}: initial covariance")
        if t_lo > 0:
            pr = sys.propagate_from(x, s, [t_lo], what=what)
            x, s = pr.final_mean, pr.final_factor
        out.append((sys, x, s, what))
    return out


class _Local:
    """Every source's exact state at ``t_lo`` (mean and covariance factor), to evaluate the total RMS at
    ``t_lo + dt`` cheaply (or, with ``horizontal = (statistic, [i_north, i_east], radii)``, the horizontal
    statistic of the summed north/east mean-square matrix, m); with ``per_time``, that value divided by t."""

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
            from .horizontal import statistic

            name, idx, radii = self.horizontal
            moment = np.zeros((2, 2))
            for sys, x, s, what in self.states:
                pr = sys.propagate_from(x, s, [dt], what=what)
                mean = pr.mean[0, idx]
                moment += np.outer(mean, mean) + pr.cov[0][np.ix_(idx, idx)]    # E[y y'] = m m' + P
            moment = 0.5 * (moment + moment.T) * np.outer(radii, radii)
            return float(statistic(name, moment))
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


def peak(model, output: str, start: float, stop: float, *, step: float = DEFAULT_STEP,
         statistic: str = "rms", per_time: bool = False) -> MetricValue:
    """Maximum over ``[start, stop]`` of the total RMS of ``output``, rad, and when it occurs, s.

    With ``output="horizontal"`` and ``statistic`` ``"CEP50"``, ``"CEP95"`` or
    ``"2DRMS"``: the maximum of that horizontal statistic, m.

    Parameters
    ----------
    model : Model
        Any model :func:`errbudget.analysis.budget.run_budget` accepts.
    output : str
        Output name.
    start, stop : float
        Window, s.
    step : float
        Grid step of the first pass, s.
    statistic : str
        ``"rms"``; or ``"CEP50"``, ``"CEP95"``, ``"2DRMS"`` with ``output="horizontal"``.
    per_time : bool
        The maximum of the value at t divided by t (a rate: rad/s or m/s); needs ``start > 0``.

    Returns
    -------
    MetricValue
        rad (a horizontal statistic: m; per s with ``per_time``) and s.
    """
    return window_peaks(model, output, start, stop, step=step, statistic=statistic, per_time=per_time).total


#: A source's north/east matrix with λ2 <= RANK_ONE λ1 is rank one (a response vector m, M = m m'), to rounding.
RANK_ONE = 1e-13


def _source_statistic(name: str, cov) -> np.ndarray:
    """The horizontal statistic ``name`` of one source's north/east matrices ``cov`` (T, 2, 2), m.

    A random constant or deterministic source has M = m mᵀ: rank one, a line. Every statistic is rotation
    invariant and homogeneous (g(a² M) = a g(M)), so then g(M) = √λ1 · g(diag(1, 0)) exactly, λ1 = trace M
    (for CEP_p, the normal quantile Φ⁻¹((1 + p)/2) times √λ1); the numerical rule of
    :func:`errbudget.analysis.horizontal.statistic` is used for the others (a white or Markov source), as for
    the total. Treating λ2 <= :data:`RANK_ONE` λ1 as 0 changes the value by about that fraction.
    """
    from .horizontal import statistic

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


def window_peaks(model, output: str, start: float, stop: float, *, step: float = DEFAULT_STEP,
                 statistic: str = "rms", per_time: bool = False, sources: bool = False) -> WindowPeaks:
    """The maximum over ``[start, stop]`` of the total and (``sources``) of every source alone.

    One budget on the grid of :func:`peak_grid` gives the total and every
    source's contribution there; each maximum is then refined by
    :func:`refine_peak` (a source's own from its own exact states). Arguments as
    :func:`peak`.

    Raises
    ------
    InputError
        For an unknown output, a bad step, or ``per_time`` with ``start <= 0``.
    """
    from .budget import run_budget

    o = _output_index(model, output)
    if per_time and not start > 0:
        raise InputError(f"a value per time is undefined at t = 0: expected a window starting after 0, found "
                         f"{start!r} s", field="metric")
    grid = peak_grid(start, stop, step)
    budget = run_budget(model, grid)
    horizontal = None
    if output == "horizontal":
        from ..plant.mechanisation import outputs
        from .horizontal import horizontal_values, position_radii, source_covariances

        values = horizontal_values(model, budget, statistic)
        per_source = [_source_statistic(statistic, m) for m in source_covariances(budget, model)] if sources else []
        names = outputs(model.mechanisation)
        horizontal = (statistic, [names.index("north"), names.index("east")], np.asarray(position_radii(model)))
    else:
        values = budget.total_rms[:, o]
        per_source = [c.rms[:, o] for c in budget.contributions] if sources else []
    if per_time:
        values = values / grid
        per_source = [v / grid for v in per_source]
    from ..plant.mechanisation import build_plant
    from ..stochastic.sources import augment

    systems: list = []

    def local_for(which):
        def local_at(lo: float) -> "_Local":
            if not systems:   # built only when a candidate needs refining
                plant = build_plant(model)
                systems.extend((source.name, augment(plant, source)) for source in model.sources)
            chosen = systems if which is None else [systems[which]]
            return _Local(chosen, lo, o, horizontal, per_time)
        return local_at

    total = refine_peak(grid, np.asarray(values, dtype=float), local_for(None))
    own = tuple(refine_peak(grid, np.asarray(v, dtype=float), local_for(i)) for i, v in enumerate(per_source))
    return WindowPeaks(total, own)


def refine_peak(grid: np.ndarray, values: np.ndarray, local_at) -> MetricValue:
    """The maximum of a function known on ``grid`` (``values``), refined between grid points, and when it occurs.

    Candidates are the grid's local maxima within :data:`CANDIDATE_BAND` of the largest (at most
    :data:`MAX_CANDIDATES`); each is refined by a bounded scalar search between its neighbours, and
    the earliest of equal maxima (within :data:`TIE`) is returned. A candidate at an end of the grid
    whose function rises steadily to that end (:func:`_rises_to_end`, five evaluations) is its own
    maximum: the search would only creep up on the bound (some forty evaluations).

    Parameters
    ----------
    grid : numpy.ndarray
        Times, s, increasing.
    values : numpy.ndarray
        The function on ``grid``.
    local_at : callable
        ``local_at(lo)`` gives the function ``f(t)`` for ``t`` from ``lo`` to two grid steps on.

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
    refined = []
    for i in cand:
        a, b = max(i - 1, 0), min(i + 1, grid.size - 1)
        lo, hi = float(grid[a]), float(grid[b])
        local = local_at(lo)
        if i in (0, grid.size - 1) and _rises_to_end(local, lo, hi, values[a], values[b], at_start=i == 0):
            refined.append(MetricValue(float(values[i]), float(grid[i])))
            continue
        from scipy.optimize import minimize_scalar   # (its import is a second of CPU: only when it searches)

        res = minimize_scalar(lambda t: -local(t), bounds=(lo, hi), method="bounded",
                              options={"xatol": max(1e-12, 1e-9 * (hi - lo))})
        value, time = float(values[i]), float(grid[i])
        if res.success and -res.fun > value:
            value, time = float(-res.fun), float(res.x)
        refined.append(MetricValue(value, time))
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


def evaluate(model, metric: Metric, *, step: float = DEFAULT_STEP) -> MetricValue:
    """The value of ``metric`` for ``model`` (total RMS, rad; a horizontal statistic, m)."""
    from .budget import run_budget

    o = _output_index(model, metric.output)
    if metric.filtered:
        from ..filtering.metrics import evaluate_filtered

        return evaluate_filtered(model, metric, step=step)
    if metric.kind == "peak":
        return peak(model, metric.output, metric.start, metric.stop, step=step, statistic=metric.statistic)
    if metric.output == "horizontal":
        from .horizontal import horizontal_values

        budget = run_budget(model, [metric.start])
        return MetricValue(float(horizontal_values(model, budget, metric.statistic)[0]), metric.start)
    value = run_budget(model, [metric.start]).total_rms[0, o]
    return MetricValue(float(value), metric.start)


def window_mean(model, output: str, start: float, stop: float, *, points: int = 4001) -> float:
    """Time average of the total RMS of ``output`` over ``[start, stop]``, rad (Simpson's rule on the engine grid)."""
    from scipy.integrate import simpson

    from .budget import run_budget

    if output == "horizontal":
        raise InputError("expected a single output for a window mean, found 'horizontal'", field="metric")
    o = _output_index(model, output)
    t = np.linspace(start, stop, points)
    y = run_budget(model, t).total_rms[:, o]
    return float(simpson(y, x=t) / (stop - start))
