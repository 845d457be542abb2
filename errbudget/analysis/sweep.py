"""Parameter sweeps: a metric on the grid of parameter values (the report's tables are such sweeps).

``--vary tuning.mistuning=1e-2,1e-3 --vary "sources.velocity step.value=20 m/s,400 m/s"
--metric "peak nav_error over 0..2 h"`` evaluates the metric (:mod:`errbudget.analysis.metrics`)
at every point of the Cartesian product of the values. Points are independent;
many of them are evaluated in parallel on the local cores
(:class:`concurrent.futures.ProcessPoolExecutor`), few of them serially, with
identical results either way (every point is the same deterministic
computation; the order of the rows is the order of the grid, last key fastest).
"""

from __future__ import annotations

import itertools
import os
from dataclasses import dataclass

from ..errors import InputError
from ..plant.mechanisation import POSITION_OUTPUTS
from .metrics import Metric, MetricValue, evaluate, parse_metric
from ..model.keys import ParamKey, display, parse_value, resolve_key, with_values
from ..model.parameters import Model

#: Fewest points worth starting worker processes for (each costs one to two seconds to start): a peak
#: search costs about a second per point, a value at one time some 50 ms.
PARALLEL_MIN_POINTS = {"peak": 6, "at": 48}


@dataclass(frozen=True)
class Vary:
    """One swept parameter: its key and its values (SI)."""

    key: ParamKey
    values: tuple[float, ...]

    @property
    def column(self) -> str:
        """Column header, ``snake_case [unit]``."""
        return f"{self.key.snake} [{self.key.unit or '1'}]"


@dataclass(frozen=True)
class SweepResult:
    """A sweep: one row per grid point.

    Attributes
    ----------
    model : str
    varies : tuple of Vary
    metrics : tuple of Metric
    points : tuple of tuple of float
        The SI values of each grid point, in ``varies`` order.
    values : tuple of tuple of MetricValue
        Per point, one value per metric.
    radius : float
        Earth radius, m.
    """

    model: str
    varies: tuple[Vary, ...]
    metrics: tuple[Metric, ...]
    points: tuple[tuple[float, ...], ...]
    values: tuple[tuple[MetricValue, ...], ...]
    radius: float

    def _radius(self, point) -> float:
        """The Earth radius at a grid point (``earth.radius`` may be one of the varied keys), m."""
        for v, x in zip(self.varies, point):
            if v.key.key == "earth.radius":
                return float(x)
        return self.radius

    def rows(self) -> list[dict]:
        """Rows with ``snake_case [unit]`` headers; parameters in their display units."""
        from .. import units

        out = []
        for point, vals in zip(self.points, self.values):
            row = {v.column: display(v.key, x) for v, x in zip(self.varies, point)}
            for m, mv in zip(self.metrics, vals):
                if m.unit == "m":       # a horizontal statistic (CEP50, CEP95, 2DRMS) is a length already
                    row[f"{m.name} [m]"] = mv.value
                    if m.kind == "peak":
                        row[f"{m.name}_time [s]"] = mv.time
                    continue
                row[f"{m.name} [rad]"] = mv.value
                row[f"{m.name} [arcsec]"] = units.convert(mv.value, "rad", "arcsec")
                if m.output in POSITION_OUTPUTS:
                    row[f"{m.name}_position [m]"] = mv.value * self._radius(point)
                if m.kind == "peak":
                    row[f"{m.name}_time [s]"] = mv.time
            out.append(row)
        return out

    def frame(self):
        """The sweep as a :class:`pandas.DataFrame`."""
        import pandas as pd

        return pd.DataFrame(self.rows())


def parse_vary(model: Model, text: str) -> Vary:
    """``"KEY=V1,V2,..."`` → :class:`Vary` (values with units unless the parameter is dimensionless).

    Raises
    ------
    InputError
        Without ``=``, with no values, an unknown key or a value of the wrong unit.

    Examples
    --------
    >>> from errbudget.model.modelfile import load_default
    >>> parse_vary(load_default(), "tuning.lag=0.8 s,8 s").values
    (0.8, 8.0)
    """
    key, eq, values = str(text).partition("=")
    if not eq or not key.strip():
        raise InputError(f"expected KEY=V1,V2,... (e.g. 'tuning.mistuning=1e-3,1e-2'), found {text!r}", field="vary")
    pk = resolve_key(model, key)
    parts = [p.strip() for p in values.split(",") if p.strip()]
    if not parts:
        raise InputError(f"expected at least one value after '=', found {text!r}", field=pk.key)
    return Vary(pk, tuple(parse_value(model, pk, p) for p in parts))


def grid(varies) -> list[tuple[float, ...]]:
    """The Cartesian product of the values (last key varying fastest)."""
    return list(itertools.product(*(v.values for v in varies)))


def point_model(model: Model, varies, point) -> Model:
    """``model`` with every swept parameter set to its value at ``point`` (validated)."""
    return with_values(model, [(v.key, x) for v, x in zip(varies, point)])


def _evaluate_point(args) -> tuple[MetricValue, ...]:
    model, varies, point, metrics, step = args
    m = point_model(model, varies, point)
    return tuple(evaluate(m, metric, step=step) for metric in metrics)


def default_workers(n_points: int, metrics=()) -> int:
    """How many processes to use: 1 (serial) below :data:`PARALLEL_MIN_POINTS` for the costliest metric."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    kinds = {getattr(m, "kind", "at") for m in metrics} or {"at"}
    threshold = min(PARALLEL_MIN_POINTS[k] for k in kinds)
    if n_points < threshold or cores < 2:
        return 1
    return min(cores, n_points)


def run_sweep(model: Model, varies, metrics, *, workers: int | None = None, step: float | None = None,
              progress=None) -> SweepResult:
    """Evaluate ``metrics`` at every point of the grid of ``varies``.

    Parameters
    ----------
    model : Model
    varies : sequence of Vary or str
        Swept parameters (strings are parsed with :func:`parse_vary`).
    metrics : sequence of Metric or str
        Metrics (strings are parsed with :func:`errbudget.analysis.metrics.parse_metric`).
    workers : int, optional
        Processes; default :func:`default_workers`. 1 is serial.
    step : float, optional
        Grid step of peak searches, s (default :data:`errbudget.analysis.metrics.DEFAULT_STEP`).
    progress : callable, optional
        ``progress(done, total)`` after each grid point (e.g. :class:`errbudget.render.progress.Progress`).

    Returns
    -------
    SweepResult

    Raises
    ------
    InputError
        For a bad key, value or metric, or a grid point where the model is invalid.
    """
    from .metrics import DEFAULT_STEP, _output_index

    varies = tuple(parse_vary(model, v) if isinstance(v, str) else v for v in varies)
    metrics = tuple(parse_metric(m) if isinstance(m, str) else m for m in metrics)
    if not varies:
        raise InputError("expected at least one --vary KEY=V1,V2,...", field="vary")
    if not metrics:
        raise InputError("expected at least one metric", field="metric")
    keys = [v.key.key for v in varies]
    if len(set(keys)) != len(keys):
        raise InputError(f"each parameter may be varied once, found {keys}", field="vary")
    for m in metrics:
        _output_index(model, m.output)
    step = DEFAULT_STEP if step is None else float(step)
    points = grid(varies)
    for p in points:  # fail early, before any work, on an invalid grid point
        point_model(model, varies, p)
    tasks = [(model, varies, p, metrics, step) for p in points]
    n = default_workers(len(points), metrics) if workers is None else max(1, int(workers))
    report = progress or (lambda done, total: None)
    if n == 1:
        values = []
        for t in tasks:
            values.append(_evaluate_point(t))
            report(len(values), len(tasks))
    else:
        values = _parallel(tasks, n, report)
    return SweepResult(model=model.name, varies=varies, metrics=metrics, points=tuple(points),
                       values=tuple(values), radius=model.earth.radius)


def _parallel(tasks, workers: int, report=lambda done, total: None):
    """Evaluate ``tasks`` in ``workers`` spawned processes, in order.

    Worker processes are started with one BLAS thread each (the matrices are
    small; several BLAS threads per process only contend for the cores).
    """
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    saved = {k: os.environ.get(k) for k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")}
    try:
        for k in saved:
            os.environ[k] = "1"
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
            chunk = max(1, len(tasks) // (4 * workers))
            values = []
            for value in pool.map(_evaluate_point, tasks, chunksize=chunk):
                values.append(value)
                report(len(values), len(tasks))
            return values
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
