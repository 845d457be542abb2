"""The largest value of the filtered (fix-aided) error over a window of time, found exactly.

``gate --filter`` with ``nav_error <= 1 nmi over 0..24 h`` (and ``allocate --filter`` with a window)
asks for the largest actual error of the onboard filter over ``[T0, T1]``. That error is a sawtooth:
it drops at every fix and grows between fixes, so its maxima are just before a fix (the left limit at a
fix time, the value the gate takes at a fix time) or at an interior Schuler hump between fixes. Two steps,
as for the free-inertial budget (:mod:`errbudget.engine.peaks`):

1. the closed loop (:func:`errbudget.filtering.closedloop.walk`) on the grid of
   :func:`errbudget.engine.peaks.peak_grid` over the window together with every fix time up to ``T1``
   (each fix time's value before its update, and after it as the right limit when the fix is inside the
   window);
2. :func:`errbudget.engine.peaks.refine_peak` between the grid neighbours of each local maximum. No fix
   lies strictly between two neighbours, so there the closed loop is a time-invariant linear covariance
   propagation: from the loop's exact state after the left neighbour (its mean columns and covariance
   factor, walked once from t = 0 through the fixes before it), each evaluation is one exact
   discretisation of the closed loop, X(t) = M(t − t_lo) X(t_lo) plus the noise [L; −T L] over t − t_lo.

The value is the total's (all sources and every fix series' noise together): the RMS of one output, a
horizontal statistic of the north/east error (the deterministic sources' summed response the known
offset m, everything else the covariance C, as :func:`errbudget.engine.horizontal.horizontal_error`),
either divided by t (a rate); with ``sources``, each truth source alone too (for the allocation).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..engine.horizontal import output_radius, position_radii, statistic as horizontal_statistic
from ..engine.peaks import DEFAULT_STEP, MetricValue, WindowPeaks, near_top, output_index, peak_grid, refine_peak
from ..errors import InputError, NumericalError
from ..model.parameters import Model
from ..model.requirements import Requirement
from ..stochastic.propagation import single_thread
from .closedloop import Loop, walk
from .design import run_design
from .run import filter_setup
from .timeline import Event, build_timeline


class _Part:
    """What one propagation carries: the truth columns it starts from (``keep`` leading ones plain vectors,
    the summed known offset), the sources whose process noise it takes and the fix series whose noise."""

    def __init__(self, columns: np.ndarray, keep: int, noisy: tuple[int, ...], fix_noise: tuple[int, ...]):
        self.columns, self.keep, self.noisy, self.fix_noise = columns, keep, noisy, fix_noise


def _total_part(truth, count: int) -> _Part:
    """Everything together: the deterministic sources' means summed in one column (the offset, linear in
    them), then every source's initial covariance factor; every source's noise and every fix's."""
    det = [m for m, s in zip(truth.mean, truth.sources) if s.kind == "deterministic"]
    offset = [sum(det, np.zeros(truth.n)).reshape(-1, 1)] if det else []
    columns = np.hstack(offset + list(truth.factor) + [np.zeros((truth.n, 0))])
    noisy = tuple(j for j in range(len(truth.sources)) if np.any(truth.w[j]))
    return _Part(columns, len(offset), noisy, tuple(range(count)))


def _noise_part(truth, count: int) -> _Part:
    """Every fix series' noise together, no source: what no source magnitude changes (the floor)."""
    return _Part(np.zeros((truth.n, 0)), 0, (), tuple(range(count)))


def _source_part(truth, j: int) -> _Part:
    """Truth source ``j`` alone: its mean (if deterministic) and initial factor, its own noise, no fix noise."""
    det = truth.sources[j].kind == "deterministic"
    columns = np.hstack(([truth.mean[j].reshape(-1, 1)] if det else []) + [truth.factor[j]])
    return _Part(columns, 1 if det else 0, (j,) if np.any(truth.w[j]) else (), ())


class _Value:
    """The value of a part from its output-error columns ``E Z``: the RMS of output ``index`` (rad), or with
    ``horizontal = (statistic, [i_north, i_east], radii)`` that statistic of N(m, C), m; ``per_time``: ÷ t."""

    def __init__(self, index: int, horizontal, per_time: bool):
        self.index, self.horizontal, self.per_time = index, horizontal, per_time

    def rows(self, e: np.ndarray) -> np.ndarray:
        return e[[self.index]] if self.horizontal is None else e[self.horizontal[1]]

    def many(self, ez: list, keep: int, times: np.ndarray) -> np.ndarray:
        """The values of the records ``ez`` (each the selected rows' columns) at ``times``; a CEP with a known
        offset exact wherever :func:`refine_peak` reads it (:func:`errbudget.engine.peaks.near_top`), its upper
        bound below the candidates' band elsewhere."""
        if self.horizontal is None:
            values = np.sqrt([float(z.ravel() @ z.ravel()) for z in ez])       # mean² + variance
            return values / times if self.per_time else values
        name, _, radii = self.horizontal
        offsets = np.array([z[:, :keep].sum(axis=1) * radii for z in ez])
        covs = np.array([(z[:, keep:] @ z[:, keep:].T) * np.outer(radii, radii) for z in ez])
        covs = 0.5 * (covs + np.swapaxes(covs, 1, 2))
        if not keep:
            values = np.atleast_1d(horizontal_statistic(name, covs, None))
            return values / times if self.per_time else values
        return near_top(name, covs, offsets, times if self.per_time else None)


class _Search:
    """The closed loop of one truth/design pair over a window (see the module docstring)."""

    def __init__(self, setup, stop: float):
        self.setup = setup
        line = build_timeline([stop], setup.fixes, setup.boundaries)   # the design's gains: at the fixes only
        run = run_design(setup.stages, line, setup.fixes, setup.design_radii)
        self.updates = {e.time: u for e, u in zip(line.events, run.updates) if e.fixes}
        self.loop = Loop(setup.stages, setup.t_map, run, setup.scales)

    def initial(self, part: _Part) -> np.ndarray:
        return self.loop.initial(part.columns)

    def _walk(self, part: _Part, grid):
        line = build_timeline(grid, self.setup.fixes, self.setup.boundaries)
        updates = [self.updates.get(e.time, ()) for e in line.events]
        return walk(self.loop, line.events, updates, self.initial(part), keep=part.keep, noisy=part.noisy,
                    fix_noise=part.fix_noise)

    def records(self, part: _Part, value: _Value, grid: np.ndarray, start: float, stop: float, what: str):
        """The values of ``part`` on ``grid``, at every fix time (before its update; after it, the right
        limit, for a fix before ``stop``) and at every stage end (before its jump and after it) in
        ``[start, stop]``, in time order, and their times."""
        ez, at = [], []
        z = self.initial(part)
        for event, before, z in self._walk(part, grid):
            if not start <= event.time <= stop:
                continue
            rows = value.rows(self.loop.e(event.stage))
            if before is not None:
                ez.append(rows @ before)
                at.append(event.time)
                if event.time == stop:
                    break
            ez.append(rows @ z)
            at.append(event.time)
            jumped = self.loop.settle(event, z)
            if jumped is not z:                 # a change of velocity: the right limit on the next stage
                ez.append(value.rows(self.loop.e(event.stage + 1)) @ jumped)
                at.append(event.time)
        if not np.all(np.isfinite(z)):          # not finite once, not finite from then on
            raise NumericalError(f"{what}: the closed-loop covariance is not finite in the window")
        times = np.array(at)
        values = value.many(ez, part.keep, np.maximum(times, 1e-300))
        if not np.all(np.isfinite(values)):     # a covariance that is not finite gives a value that is not
            raise NumericalError(f"{what}: the closed-loop covariance is not finite in the window")
        return times, values

    def local_at(self, part: _Part, value: _Value, what: str):
        """``local_at(lo)`` for :func:`refine_peak`: the value of ``part`` at t >= lo before the next fix or
        stage end, from the loop's exact state after every event up to ``lo`` (its updates at ``lo``
        included, and the jump of a stage ending at ``lo``)."""

        def at(lo: float):
            k = 0
            for event, _, z in self._walk(part, [lo]):
                k = event.stage
            tol = 4.0 * np.finfo(float).eps * max(lo, 1.0)
            if any(abs(b - lo) <= tol for b in self.setup.boundaries[k:k + 1]):   # stage k ends at lo
                z = self.loop.settle(Event(time=lo, fixes=(), output=False, stage=k, boundary=True), z)
                k += 1
            state, rows = z, value.rows(self.loop.e(k))

            def f(t: float) -> float:
                dt = float(t) - lo
                x = state
                if dt > 0:
                    x = self.loop.transition(k, dt) @ state                      # X(t) = M(t - lo) X(lo)
                    if part.noisy:
                        x = np.hstack([x, self.loop.noise(k, part.noisy, dt)])   # + [L; -T L] over t - lo
                return float(value.many([rows @ x], part.keep, np.array([max(float(t), lo, 1e-300)]))[0])
            return f
        return at


@dataclass(frozen=True)
class FilterWindowPeaks(WindowPeaks):
    """:class:`~errbudget.engine.peaks.WindowPeaks` of the filtered error, with the fix noise's own.

    Attributes
    ----------
    floor : MetricValue or None
        The largest value of every fix series' noise together (no source) over the window and when it
        occurs (with ``sources``; else None).
    """

    floor: MetricValue | None = None


def filter_window_peaks(model: Model, output: str, start: float, stop: float, *, fixes=None,
                        design: Model | None = None, omit=(), statistic: str = "rms", per_time: bool = False,
                        sources: bool = False, step: float = DEFAULT_STEP) -> FilterWindowPeaks:
    """The largest actual error of the onboard filter over ``[start, stop]``, and (``sources``) of each source's.

    Parameters
    ----------
    model : Model
        The truth model.
    output : str
        An output of the model, or ``"horizontal"`` (three-axis).
    start, stop : float
        The window, s (0 <= start < stop).
    fixes : sequence of Fix, optional
        Default: the model's ``[[fixes]]`` (:func:`errbudget.filtering.run.run_filter`).
    design : Model, optional
        The onboard filter's own model; default the truth model.
    omit : sequence of str
        Sources of the design model the onboard filter does not model.
    statistic : str
        ``"rms"`` for an output; ``CEP50``, ``CEP95`` or ``2DRMS`` for ``horizontal``.
    per_time : bool
        The value divided by t (a rate); needs ``start > 0``.
    sources : bool
        Also each truth source alone (its own row of the filter's budget), in ``model.sources`` order, and
        the fix noise alone (the floor).
    step : float
        Grid step, s.

    Returns
    -------
    FilterWindowPeaks
        The total's largest value (rad for an output's RMS, m for a horizontal statistic, ÷ t with
        ``per_time``) and when it occurs; at a fix time the value is the one before the update unless
        the right limit after it is larger.

    Raises
    ------
    InputError
        For an unknown output, a bad step or window, ``per_time`` from t = 0, and as :func:`run_filter`.
    NumericalError
        For an unstable truth loop or a covariance that is not finite.
    """
    o = output_index(model, output)
    if not (math.isfinite(start) and math.isfinite(stop) and 0 <= start < stop):
        raise InputError(f"expected a window 0 <= T0 < T1, found {start!r}..{stop!r} s", field="window")
    if per_time and not start > 0:
        raise InputError(f"a value per time is undefined at t = 0: expected a window starting after 0, found "
                         f"{start!r} s", field="metric")
    setup = filter_setup(model, stop, fixes=fixes, design=design, omit=omit)
    horizontal = None
    if output == "horizontal":
        names = setup.truth.outputs
        horizontal = (statistic, [names.index("north"), names.index("east")], np.asarray(position_radii(model)))
    value = _Value(o, horizontal, per_time)
    grid = peak_grid(start, stop, step)
    parts = [("filter total", _total_part(setup.truth, len(setup.fixes)))]
    if sources:
        parts += [(f"source {s.name!r}", _source_part(setup.truth, j)) for j, s in enumerate(setup.truth.sources)]
        parts += [("fix noise", _noise_part(setup.truth, len(setup.fixes)))]
    found = []
    with single_thread(grid.size):
        search = _Search(setup, stop)
        for what, part in parts:
            times, values = search.records(part, value, grid, start, stop, what)
            found.append(refine_peak(times, values, search.local_at(part, value, what)))
    if not sources:
        return FilterWindowPeaks(found[0])
    return FilterWindowPeaks(found[0], tuple(found[1:-1]), floor=found[-1])


def filter_window_peak(model: Model, requirement: Requirement, *, fixes=None, design: Model | None = None,
                       omit=()) -> MetricValue:
    """The largest value of a window requirement on the filtered error, in ``requirement.si_unit``, and its time.

    The value at each t of ``[T0, T1]`` is the one the gate judges at an instant on the filtered error
    (k · actual RMS × the output's radius for a length, or the horizontal statistic; ÷ t for a rate),
    maximised by :func:`filter_window_peaks`.

    Raises
    ------
    InputError
        For a requirement at one time, and as :func:`filter_window_peaks`.
    """
    r = requirement
    if not r.window:
        raise InputError(f"expected a window requirement ('over T0..T1'), found {r.text!r}", field="requirements")
    found = filter_window_peaks(model, r.output, r.start, r.time, fixes=fixes, design=design, omit=omit,
                                statistic=r.statistic, per_time=r.rate).total
    scale = r.sigma * (output_radius(model, r.output) if r.limit_is_length and not r.horizontal else 1.0)
    return MetricValue(found.value * scale, found.time)
