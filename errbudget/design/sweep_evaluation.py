"""Evaluating a chunk of sweep grid points cheaply: one propagation per plant, magnitudes by scaling.

A grid point is a *plant point* (the values of the swept keys that change the
error model: ``tuning.*``, ``pendulum.*``, ``sources.<name>.correlation_time`` …)
and the *magnitudes* of the sources (``sources.<name>.value``, swept or not).
Every source's contribution is linear in its magnitude — a deterministic
source's response and a random constant's response to σ are proportional to
it, and a noise-driven source's RMS to its root-PSD (the process noise is
``value²``) — so with :math:`u_s(t)` the contribution of source *s* at unit
magnitude,

.. math::  \\text{total}(t) = \\sqrt{\\textstyle\\sum_s \\left(|v_s|\\, u_s(t)\\right)^2}.

So :class:`PlantResponse` propagates each plant point once, at unit magnitudes,
on every time any metric needs (an ``@`` time, a peak search grid), and every
grid point that shares the plant point is a weighted root-sum-square of those
rows. A peak is then refined per point exactly as
:func:`errbudget.design.metrics.peak` does, with the unit-magnitude states at
the bracket's left end propagated once per plant and each refinement step
costing one short propagation per source.

Plant responses are kept in a small per-process cache (:data:`CACHE_PLANTS`),
so chunks that a worker evaluates one after the other reuse them. Every value
is a function of the plant point and the magnitudes only (sums over sources in
a fixed order, no reductions whose rounding depends on array lengths), so it
does not depend on chunking, caching or on which process computes it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..engine.budget import run_budget
from ..model.keys import with_values
from ..model.parameters import Model
from ..engine.peaks import row_systems, voyage_knots
from ..plant.voyage import legs_of
from ..plant.mechanisation import build_plant
from ..errors import NumericalError
from ..memo import Memo
from ..stochastic.gridded import GridPass, StatesAt
from ..stochastic.sources import augment
from .metrics import Metric, MetricValue, output_index, evaluate, peak_grid, refine_peak, states_at

#: Plant responses kept per process.
CACHE_PLANTS = 64


def is_magnitude_of(source, model: Model) -> bool:
    """Whether ``source``'s value only scales its own row of ``model``'s budget.

    The one exception: in a model with a g-sensitive drift, a velocity step's
    magnitude is also the acceleration that drift multiplies, so it changes
    another row too (it is part of the plant).
    """
    return not (source.acts_on == "velocity_step" and any(s.acts_on == "gyro_g_drift" for s in model.sources))


def is_magnitude(vary, model: Model) -> bool:
    """True for a ``sources.<name>.value`` key that only scales its own row (not a new plant;
    :func:`is_magnitude_of`)."""
    if not (vary.key.section == "sources" and vary.key.field == "value"):
        return False
    source = next((s for s in model.sources if s.name == vary.key.name), None)
    return source is None or is_magnitude_of(source, model)


@dataclass(frozen=True)
class SweepJob:
    """What every chunk of one sweep shares (sent to each worker once).

    Attributes
    ----------
    model : Model
    varies : tuple of Vary
    metrics : tuple of Metric
    step : float
        Peak search grid step, s.
    token : str
        Identifies the job in the per-process cache.
    """

    model: Model
    varies: tuple
    metrics: tuple[Metric, ...]
    step: float
    token: str

    @property
    def shape(self) -> tuple[int, ...]:
        """Values per swept key, in ``varies`` order."""
        return tuple(len(v.values) for v in self.varies)

    @property
    def size(self) -> int:
        """Number of grid points."""
        return math.prod(self.shape)

    def point(self, index: int) -> tuple[float, ...]:
        """The SI values of grid point ``index`` (row order: last key fastest)."""
        out = []
        for v, n in zip(reversed(self.varies), reversed(self.shape)):
            index, k = divmod(index, n)
            out.append(v.values[k])
        return tuple(reversed(out))


def scales(metric) -> bool:
    """Whether a metric is a root-sum-square of per-source RMS values, so a scaling of unit responses.

    A horizontal statistic (CEP of the summed 2x2 covariance) and a filtered
    metric (the closed loop with the onboard filter's gains) are not: they are
    evaluated on each grid point's own model (:func:`errbudget.design.metrics.evaluate`).
    """
    return not getattr(metric, "filtered", False) and metric.output != "horizontal"


def evaluate_chunk(job: SweepJob, bounds: tuple[int, int]) -> tuple[tuple[MetricValue, ...], ...]:
    """The metric values of grid points ``bounds[0] … bounds[1] - 1`` of ``job``."""

    plant_at = [i for i, v in enumerate(job.varies) if not is_magnitude(v, job.model)]
    scaled = [k for k, m in enumerate(job.metrics) if scales(m)]
    out = []
    for index in range(*bounds):
        point = job.point(index)
        values: list = [None] * len(job.metrics)
        if scaled:
            response = plant_response(job, tuple(point[i] for i in plant_at))
            magnitudes = dict(response.magnitudes)
            for v, x in zip(job.varies, point):
                if is_magnitude(v, job.model):
                    magnitudes[v.key.name] = x
            weights = [abs(magnitudes[name]) / unit for name, unit in zip(response.names, response.unit_values)]
            for j, k in enumerate(scaled):
                values[k] = response.value(j, weights)
        if len(scaled) < len(job.metrics):
            model = with_values(job.model, [(v.key, x) for v, x in zip(job.varies, point)], check=False)
            for k, m in enumerate(job.metrics):
                if values[k] is None:
                    values[k] = evaluate(model, m, step=job.step)
        out.append(tuple(values))
    return tuple(out)


RESPONSES = Memo(max_items=CACHE_PLANTS)


def plant_response(job: SweepJob, plant_values: tuple[float, ...]) -> "PlantResponse":
    """The unit-magnitude response of one plant point (cached per process)."""
    key = (job.token, plant_values)
    hit = RESPONSES.get(key)
    if hit is not None:
        return hit
    plant_varies = [v for v in job.varies if not is_magnitude(v, job.model)]
    model = with_values(job.model, [(v.key, x) for v, x in zip(plant_varies, plant_values)], check=False)
    return RESPONSES.put(key, response_of(model, [m for m in job.metrics if scales(m)], job.step))


def response_of(model: Model, metrics, step: float) -> "PlantResponse":
    """The unit-magnitude response of ``model`` for ``metrics``: :class:`FastPlantResponse` where it applies
    (not a voyage), else, or if it meets a numerical failure (which the reference then reports in its own
    words), the reference :class:`PlantResponse`."""
    if legs_of(model) is None and model.sources:
        try:
            return FastPlantResponse(model, metrics, step)
        except NumericalError:
            pass
    return PlantResponse(model, metrics, step)


class PlantResponse:
    """Every source's contribution at unit magnitude, on the times the metrics need, for one plant point.

    The reference evaluation (one :func:`~errbudget.engine.budget.run_budget` on the grid, one exact
    propagation per source and refinement step): :class:`FastPlantResponse` gives the same values to
    rounding in a tenth of the time, and is checked against it (``tests/test_sweep_fast.py``,
    ``benchmarks/bench_sweep.py``).

    Parameters
    ----------
    model : Model
        The model at the plant point (its sources' values are the defaults of unswept magnitudes).
    metrics : sequence of Metric
    step : float
        Peak search grid step, s.
    """

    #: Whether the peak refinement skips candidates that cannot be the maximum (:func:`refine_peak`'s prune).
    _prune = False

    def _unit_setup(self, model: Model, metrics) -> None:
        """The sources at unit magnitude (``unit_model``, ``unit_values``), the metrics and their outputs.

        A value the plant itself depends on (the velocity step a g-sensitive drift multiplies) keeps its
        value, and a row's weight is its magnitude over this one.
        """
        self.names = tuple(s.name for s in model.sources)
        self.magnitudes = tuple((s.name, s.value) for s in model.sources)
        coupled = {s.name for s in model.sources if not is_magnitude_of(s, model)}
        self.unit_values = tuple((abs(s.value) or 1.0) if s.name in coupled else 1.0 for s in model.sources)
        self.unit_model = model.with_sources(s if s.name in coupled else replace(s, value=1.0)
                                             for s in model.sources)
        self.metrics = tuple(metrics)
        self._outputs = [output_index(model, m.output) for m in self.metrics]

    def __init__(self, model: Model, metrics, step: float):
        self._unit_setup(model, metrics)
        grids = [peak_grid(m.start, m.stop, step, knots=voyage_knots(model)) if m.kind == "peak" else np.array([m.start])
                 for m in self.metrics]
        times = np.unique(np.concatenate(grids))
        budget = run_budget(self.unit_model, times)
        self._rows = []   # per metric: (G, S) unit contributions on its grid
        for grid, o in zip(grids, self._outputs):
            at = np.searchsorted(times, grid)
            self._rows.append(np.stack([c.rms[at, o] for c in budget.contributions], axis=1)
                              if budget.contributions else np.zeros((grid.size, 0)))
        self._grids = grids
        self._systems = None
        self._locals: dict[tuple[int, float], "_UnitLocal"] = {}

    def value(self, k: int, weights) -> MetricValue:
        """Metric ``k`` at source magnitudes ``weights`` (absolute values, in source order)."""
        m, grid, rows = self.metrics[k], self._grids[k], self._rows[k]
        values = _rss(rows, weights)
        if m.kind != "peak":
            return MetricValue(float(values[0]), m.start)
        return self._peak(k, grid, values, weights)

    def _peak(self, k, grid, values, weights) -> MetricValue:
        """As :func:`errbudget.design.metrics.peak`, on unit responses scaled by ``weights``."""
        if not self.names:
            return MetricValue(float(values.max()), float(grid[int(np.argmax(values))]))

        def local_at(lo: float):
            local = self._local(k, lo)
            return lambda t: local(t, weights)

        return refine_peak(grid, values, local_at, prune=self._prune)

    def _local(self, k: int, lo: float) -> "_UnitLocal":
        if self._systems is None:

            self._systems = row_systems(self.unit_model, max(float(g[-1]) for g in self._grids))
        key = (self._outputs[k], lo)
        hit = self._locals.get(key)
        if hit is None:
            hit = self._locals[key] = _UnitLocal(self._systems, lo, self._outputs[k])
        return hit


def _rss(rows: np.ndarray, weights) -> np.ndarray:
    """sqrt(sum_s (w_s rows[:, s])^2), summed over s in order (elementwise: no length-dependent rounding)."""
    total = np.zeros(rows.shape[0])
    for s, w in enumerate(weights):
        term = w * rows[:, s]
        total += term * term
    return np.sqrt(total)


class _UnitLocal:
    """Every source's exact unit-magnitude state at ``t_lo``; per-source contributions at ``t_lo + dt``
    (memoised), combined with the magnitudes of a grid point."""

    def __init__(self, systems, t_lo: float, index: int):
        self.t_lo = t_lo
        self.index = index
        self.states = states_at(systems, t_lo)
        self._memo: dict[float, np.ndarray] = {}

    def rows(self, t: float) -> np.ndarray:
        """Unit contributions of every source at ``t``, shape (1, S)."""
        dt = max(0.0, float(t) - self.t_lo)
        hit = self._memo.get(dt)
        if hit is None:
            hit = np.empty((1, len(self.states)))
            for j, (sys, x, s, what) in enumerate(self.states):
                pr = sys.propagate_from(x, s, [dt], what=what)
                hit[0, j] = float(pr.rms[0, self.index])
            if len(self._memo) < 4096:
                self._memo[dt] = hit
        return hit

    def __call__(self, t: float, weights) -> float:
        return float(_rss(self.rows(t), weights)[0])


class FastPlantResponse(PlantResponse):
    """:class:`PlantResponse` evaluated with :mod:`errbudget.stochastic.gridded`: the dense grid by runs of
    equal steps (a few batched products per run instead of one per time), every distinct step of every
    source discretised in one batched pass, and each refinement step one batched discretisation for all
    sources. Same values to rounding (1e-9 relative at the peak is what the tests demand; 1e-12 is typical).
    """

    _prune = True

    def __init__(self, model: Model, metrics, step: float):
        self._unit_setup(model, metrics)
        self._voyage = False
        grids = [peak_grid(m.start, m.stop, step) if m.kind == "peak" else np.array([m.start])
                 for m in self.metrics]
        plant = build_plant(self.unit_model)
        self._systems = [(s.name, augment(plant, s)) for s in self.unit_model.sources]
        wanted = sorted(set(self._outputs))
        # each metric from its own grid, so that its value does not depend on which other metrics are asked
        # (to the last digit): a peak's grid pass of its own (shared by the peaks of one window), and every
        # @ time propagated from 0 in one step, all in one batched discretisation
        self._passes: dict[tuple, GridPass] = {}
        self._pass_of = []
        at_times = sorted({float(m.start) for m in self.metrics if m.kind != "peak"})
        at_rms = StatesAt(self._systems, 0.0, outputs=wanted).rms(np.array(at_times)) if at_times else None
        self._rows = []
        for m, grid, o in zip(self.metrics, grids, self._outputs):
            if m.kind != "peak":
                self._rows.append(at_rms[at_times.index(float(m.start)), wanted.index(o), :][None, :])
                self._pass_of.append(None)
                continue
            key = (float(grid[0]), float(grid[-1]), grid.size)
            if key not in self._passes:
                self._passes[key] = GridPass(self._systems, grid, outputs=wanted)   # rms (G, outputs, S)
            self._rows.append(self._passes[key].rms[:, wanted.index(o), :])
            self._pass_of.append(self._passes[key])
        self._grids = grids
        self._locals = {}

    def _local(self, k: int, lo: float) -> "_FastLocal":
        key = (self._outputs[k], lo)
        hit = self._locals.get(key)
        if hit is None:
            grid_pass, grid = self._pass_of[k], self._grids[k]
            at = int(np.searchsorted(grid, lo))
            start = grid_pass.states(at) if at < grid.size and grid[at] == lo else None
            hit = self._locals[key] = _FastLocal(self._systems, lo, self._outputs[k], start)
            grid = self._grids[k]
            if grid.size >= 2 and lo in (float(grid[0]), float(grid[-2])):
                # a candidate at an end of the grid: the five times refine_peak's end test evaluates
                # (errbudget.engine.peaks._rises_to_end), in one batched step
                at_start = lo == float(grid[0])
                hi = float(grid[1]) if at_start else float(grid[-1])
                ends = [lo, lo + 1e-3 * (hi - lo)] if at_start else [hi - 1e-3 * (hi - lo), hi]
                hit.prefetch([lo + q * (hi - lo) / 4 for q in (1, 2, 3)] + ends)
        return hit


class _FastLocal(_UnitLocal):
    """:class:`_UnitLocal` with every source's state at ``t_lo`` and its step to ``t`` batched
    (:class:`errbudget.stochastic.gridded.StatesAt`)."""

    def __init__(self, systems, t_lo: float, index: int, start=None):
        self.t_lo = t_lo
        self.index = 0
        self._states = StatesAt(systems, t_lo, outputs=[index], start=start)
        self._memo = {}

    def prefetch(self, times) -> None:
        """Evaluate at several times in one batched step (memoised for :meth:`rows`)."""
        dts = [max(0.0, float(t) - self.t_lo) for t in times]
        for dt, row in zip(dts, self._states.rms(np.array(dts))):
            self._memo[dt] = row[self.index][None, :]

    def rows(self, t: float) -> np.ndarray:
        dt = max(0.0, float(t) - self.t_lo)
        hit = self._memo.get(dt)
        if hit is None:
            hit = self._states.rms(dt)[self.index][None, :]
            if len(self._memo) < 4096:
                self._memo[dt] = hit
        return hit
