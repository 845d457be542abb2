"""What a long command costs, estimated before it starts, and the limits above which it is refused.

``montecarlo --runs 1000000000`` or a sweep of ``peak nav_error over 0..1000 h`` would
otherwise run silently for hours. The work is counted in *state-steps*: one state of
one source's error model advanced over one output time, in one run.

* Monte Carlo: ``runs × output times × states`` (states summed over the sources,
  shaping states included). About 5–7.5 × 10⁷ state-steps per second on one core on
  day-long grids (2–5 × 10⁷ on grids of a few times, where fixed costs weigh more), so
  :data:`MAX_MONTECARLO_WORK` is about ten minutes.
* Sweep: ``plant points × metric times × states``, where an ``@`` metric is one
  time and a ``peak`` metric its search grid (every 5 s over its window,
  :func:`errbudget.design.metrics.peak_grid`). A general time is a covariance
  propagation, about 2 × 10⁴ state-times a second on one core; a search grid is
  uniform and propagates as sums of squared responses, fifty times faster (about
  10⁶), so each of its times counts :data:`PEAK_GRID_WEIGHT` = 1/50 of a time. A metric
  that is no scaling (horizontal, ``filtered …``) is counted at every grid point; a filtered
  one in filter times (:func:`filtered_times`), each :data:`FILTER_WEIGHT` = 1/15 of a time.
  :data:`MAX_SWEEP_WORK` is then about ten minutes whatever the metrics. A plant
  point is a grid point up to source magnitudes: points that differ only in
  ``sources.<name>.value`` are scalings of one propagation and add only their
  peak refinements (:data:`PEAK_REFINE_TIMES` per state and peak metric).
  One peak's search grid is held in memory: above :data:`MAX_PEAK_GRID` times ×
  states (about 1 GB in one process, ``0..1000 h`` of a 55-state model) it is
  refused on its own, whatever the time.

Where a job runs is decided on a closer estimate of its one-core seconds,
:func:`sweep_seconds` and :func:`montecarlo_seconds`, measured term by term
(:mod:`errbudget.engine.execution`: an embedded local Dask cluster only above
about 10 s, since starting one costs about 3 s).

Above its limit a command exits 2 with a message naming the option, the estimate
and the limit; ``--max-work`` raises the limit for one run.
"""

from __future__ import annotations

import math

from ..errors import InputError
from ..model.fixes import model_fixes
from ..model.keys import parse_vary, with_values
from ..plant.mechanisation import build_plant
from ..stochastic.sources import augment
from .metrics import DEFAULT_STEP, filtered_grid, parse_metric, peak_grid
from .sweep_evaluation import is_magnitude, scales

#: Largest Monte Carlo work (runs × times × states) run without ``--max-work``: about ten minutes
#: (at :data:`MONTECARLO_RATE`).
MAX_MONTECARLO_WORK = 3e10
#: Largest sweep work (grid points × metric time points × states) run without ``--max-work``: about ten minutes.
MAX_SWEEP_WORK = 1e7
#: One-core sweep rate, state-times per second.
SWEEP_RATE = 2e4
#: One-core seconds of building and discretising one plant point beside its propagation (measured: 20-50 ms).
PLANT_SECONDS = 0.02
#: One-core seconds of combining the unit responses at one grid point (measured: 0.1-0.15 ms).
POINT_SECONDS = 1e-4
#: One-core Monte Carlo rate, state-steps per second (measured on the 2-core development machine, busy:
#: 10 000 runs every minute to 24 h, 7.4-7.5e7 for type1-paper and type1-3axis; 2.2-5.2e7 for 5 000 to
#: 50 000 runs at 2 to 144 times).
MONTECARLO_RATE = 5e7
#: State-times (per state) charged to the limit for refining one peak at one scaled grid point.
PEAK_REFINE_TIMES = 100
#: One-core rate on a peak metric's uniform search grid, state-times per second (measured 1.3-1.9e6 on the
#: four shipped kinds of model for windows of 24-1000 h; 0.2-1e6 for 1-4 h, where the refinement dominates).
PEAK_GRID_RATE = 1e6
#: What one time of a peak's search grid counts in the sweep work, in general metric times.
PEAK_GRID_WEIGHT = SWEEP_RATE / PEAK_GRID_RATE
#: Largest search grid of one peak metric, times × states, run without ``--max-work`` (which raises it in
#: proportion): its responses are held in memory, measured 9-28 bytes a state-time (1 GB at most).
MAX_PEAK_GRID = 5e7
#: One-core seconds of finding and refining one peak at one plant point beside its grid (measured 0.1-0.25 s
#: on the 2-core development machine, busy, over the shipped kinds of model and windows of 20 min to 24 h:
#: the estimates of such sweeps are then 1.2-2 times their measured one-core time).
PEAK_SECONDS = 0.15
#: One-core rate of a fix-aided filter run (``filtered …`` metrics), state-times per second, a fix counting
#: :data:`FIX_TIME_WEIGHT` times (measured 2.9e5 on a 61-state type2-3axis model with fixes every 1 min to
#: 1 h, windows of 1-24 h: the estimates are then 0.7-1.1 times the measured time, above a fixed 5 ms).
FILTER_RATE = 3e5
#: Filter times one fix costs (its measurement update and the records before and after it).
FIX_TIME_WEIGHT = 3
#: What one filter time counts in the sweep work, in general metric times.
FILTER_WEIGHT = SWEEP_RATE / FILTER_RATE
#: One-core seconds of one filtered metric at one grid point beside its times (the design run's set-up).
FILTER_SECONDS = 0.005
#: One-core seconds of refining one peak at one scaled grid point (measured about 2 ms: the sources' states
#: at the window are shared by every scaling).
SCALED_PEAK_SECONDS = 0.005
#: The time estimate of the sweep's fast path (:class:`errbudget.design.sweep_evaluation.FastPlantResponse`), which
#: :func:`sweep_seconds` uses (the work limits above stay as they were): one-core seconds of building and
#: discretising a plant point, of finding and refining one peak beside its grid, and the rate on a peak's
#: search grid, state-times per second. Measured on the 2-core development machine, busy, one plant point of
#: the four shipped kinds of model: 6-10 ms for a 1-h peak, 9-18 ms for 24 h, 63-124 ms for 240 h
#: (4-11 × 10⁷ state-times a second on the grid); the estimates are 1-2.5 times that.
FAST_PLANT_SECONDS = 0.005
FAST_PEAK_SECONDS = 0.01
FAST_PEAK_GRID_RATE = 4e7


def state_count(model, *, initial_condition=None) -> int:
    """States of all sources' error models (plant plus shaping states, summed over the sources)."""

    plant = build_plant(model)
    joined = set(getattr(initial_condition, "correlated", ()) or ())
    n = sum(augment(plant, s).f.shape[0] for s in model.sources if s.name not in joined)
    if initial_condition is not None:
        n += plant.a.shape[0] + len(joined)
    return n


def montecarlo_work(model, times, runs: int, *, initial_condition=None) -> tuple[float, str]:
    """The Monte Carlo work in state-steps and how it was counted."""
    states = state_count(model, initial_condition=initial_condition)
    n_times = len(times)
    return float(runs) * n_times * states, f"{runs} runs x {n_times} times x {states} states"


def filtered_times(model, metric) -> float:
    """What one ``filtered …`` metric costs in filter times: the times its filter is run on
    (:func:`errbudget.design.metrics.filtered_grid`) plus :data:`FIX_TIME_WEIGHT` for each fix up
    to its end (a fix is a measurement update and two records)."""

    fixes = model_fixes(model)
    if not fixes:
        return 1.0      # refused when evaluated (a filtered metric needs [[fixes]])
    grid = len(filtered_grid(metric, fixes, step=DEFAULT_STEP))
    return grid + FIX_TIME_WEIGHT * sum(f.count(metric.stop) for f in fixes)


def _filtered_mean(model, varies, metric) -> float:
    """:func:`filtered_times` of ``metric``: the mean over the values of the swept fix intervals, if any."""

    counts = [filtered_times(with_values(model, [(v.key, x)], check=False), metric)
              for v in varies if v.key.section == "fixes" and v.key.field == "interval" for x in v.values]
    return sum(counts) / len(counts) if counts else filtered_times(model, metric)


def sweep_work(model, varies, metrics) -> tuple[float, str, str]:
    """The sweep work in state-times, how it was counted, and the option that dominates it.

    Each *plant point* (the values of the swept keys other than source magnitudes) is
    propagated once on every metric time, a peak's search-grid time counting
    :data:`PEAK_GRID_WEIGHT`; grid points that differ from it only in source magnitudes are
    scalings (:mod:`errbudget.design.sweep_evaluation`) and cost a peak refinement each, counted as
    :data:`PEAK_REFINE_TIMES` state-times per state and peak metric. A metric that is no scaling
    (horizontal, filtered) is evaluated at every grid point; a filtered one's times
    (:func:`filtered_times`) count :data:`FILTER_WEIGHT` each.
    """

    varies = tuple(parse_vary(model, v) if isinstance(v, str) else v for v in varies)
    metrics = tuple(parse_metric(m) if isinstance(m, str) else m for m in metrics)
    points = math.prod(len(v.values) for v in varies)
    plants = math.prod(len(v.values) for v in varies if not is_magnitude(v, model))
    states = state_count(model)

    def counted(group) -> tuple[float, str]:
        at = sum(m.kind != "peak" and not m.filtered for m in group)
        grid = sum(len(peak_grid(m.start, m.stop)) for m in group if m.kind == "peak" and not m.filtered)
        filt = sum(_filtered_mean(model, varies, m) for m in group if m.filtered)
        terms = [f"{at}"] + ([f"{grid} peak-grid times / {1 / PEAK_GRID_WEIGHT:g}"] if grid else []) + (
            [f"{filt:.6g} filter times / {1 / FILTER_WEIGHT:g}"] if filt else [])
        text = f"{at} metric times" if len(terms) == 1 else f"({' + '.join(terms)}) metric times"
        return at + PEAK_GRID_WEIGHT * grid + FILTER_WEIGHT * filt, text

    groups = [(plants, "plant points", [m for m in metrics if scales(m)]),
              (points, "grid points", [m for m in metrics if not scales(m)])]
    if plants == points:
        groups = [(points, "grid points", list(metrics))]
    work, parts, times = 0.0, [], 0.0
    for n, name, group in groups:
        if group:
            t, text = counted(group)
            times += t
            work += float(n) * t * states
            of = f" (of {points} grid points)" if name == "plant points" else ""
            parts.append(f"{n} {name}{of} x {text} x {states} states")
    how = " + ".join(parts)
    option = "--metric" if times > points else "--vary"
    peaks = sum(m.kind == "peak" and scales(m) for m in metrics)
    if peaks and points > plants:
        work += float(points - plants) * peaks * PEAK_REFINE_TIMES * states
        how += f" + {points - plants} scaled points x {peaks} peaks x {PEAK_REFINE_TIMES} refinement times x {states} states"
    return work, how, option


def check_sweep(model, varies, metrics, *, max_work: float | None = None) -> None:
    """Refuse a sweep above its limits: :func:`sweep_work` above ``max_work`` (default
    :data:`MAX_SWEEP_WORK`, about ten minutes), or a peak metric whose search grid, times × states, is
    above :data:`MAX_PEAK_GRID` (memory; ``max_work`` raises it in proportion).

    Raises
    ------
    InputError
        Exit status 2, naming the option that dominates, the estimate and the limit.
    """

    limit = max_work or MAX_SWEEP_WORK
    work, how, option = sweep_work(model, varies, metrics)
    check_work(work, how, limit=limit, option=option, unit="state-times", doc="docs/component-accuracy.md")
    for m in (parse_metric(x) if isinstance(x, str) else x for x in metrics):
        if m.kind == "peak":
            check_peak_grid(model, m.start, m.stop, text=m.text, field="--metric",
                            limit=MAX_PEAK_GRID * limit / MAX_SWEEP_WORK, remedy=" or raise the limit with --max-work")


def check_peak_grid(model, start: float, stop: float, *, text: str, field: str, limit: float = MAX_PEAK_GRID,
                    remedy: str = "") -> None:
    """Refuse a window whose peak search grid (:func:`errbudget.engine.peaks.peak_grid`), times × states, is
    above ``limit`` (default :data:`MAX_PEAK_GRID`, about 1 GB of memory): a sweep's peak metric or a window
    requirement (``over 0..2000 h``), before any work.

    Raises
    ------
    InputError
        Naming ``text`` and ``field``, the grid's size and the limit.
    """
    states = state_count(model)
    if (n := len(peak_grid(start, stop))) * states > limit:
        raise InputError(f"the search grid of {text!r} is {n} times x {states} states = {n * states:.3g} "
                         f"state-times, above the limit of {limit:.3g} (about 1 GB of memory, see "
                         f"docs/component-accuracy.md); shorten its window{remedy}", field=field)


def sweep_seconds(job) -> float:
    """Estimated one-core seconds of a prepared sweep (:func:`errbudget.design.sweep.prepare`).

    With P plant points, N grid points and S states: each plant point costs
    :data:`FAST_PLANT_SECONDS`, its ``@`` times at :data:`SWEEP_RATE` and its peak search grids at
    :data:`FAST_PEAK_GRID_RATE` (state-times), and :data:`FAST_PEAK_SECONDS` per peak metric; each scaled
    point :data:`SCALED_PEAK_SECONDS` per peak metric; each grid point :data:`POINT_SECONDS`. A
    metric that is no scaling (horizontal, filtered) costs as much at every grid point, a filtered
    one its :func:`filtered_times` at :data:`FILTER_RATE` and :data:`FILTER_SECONDS`.
    """

    plants = math.prod(len(v.values) for v in job.varies if not is_magnitude(v, job.model))
    states = state_count(job.model)

    def seconds(m) -> float:
        if m.filtered:
            return FILTER_SECONDS + _filtered_mean(job.model, job.varies, m) * states / FILTER_RATE
        if m.kind == "peak":
            return len(peak_grid(m.start, m.stop, job.step)) * states / FAST_PEAK_GRID_RATE + FAST_PEAK_SECONDS
        return states / SWEEP_RATE

    scaling = [m for m in job.metrics if scales(m)]
    own = [m for m in job.metrics if not scales(m)]
    peaks = sum(m.kind == "peak" for m in scaling)
    per_plant = FAST_PLANT_SECONDS + sum(seconds(m) for m in scaling) if scaling else 0.0
    per_point = POINT_SECONDS + (PLANT_SECONDS + sum(seconds(m) for m in own) if own else 0.0)
    return plants * per_plant + (job.size - plants) * peaks * SCALED_PEAK_SECONDS + job.size * per_point


def montecarlo_seconds(work: float) -> float:
    """Estimated one-core seconds of ``work`` Monte Carlo state-steps."""
    return float(work) / MONTECARLO_RATE


def check_work(work: float, how: str, *, limit: float, option: str, unit: str, doc: str) -> None:
    """Refuse ``work`` above ``limit`` with a message that names ``option`` and the limit.

    Raises
    ------
    InputError
        Exit status 2.
    """
    if not math.isfinite(work) or work > limit:
        raise InputError(f"{how} = {work:.3g} {unit}, above the limit of {limit:.3g} (about ten minutes on one "
                         f"core, see {doc}); reduce {option} or raise the limit with --max-work", field=option)
