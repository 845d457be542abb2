"""Parameter sweeps: a metric on the grid of parameter values (the report's tables are such sweeps).

``--vary tuning.mistuning=1e-2,1e-3 --vary "sources.velocity step.value=20 m/s,400 m/s"
--metric "peak nav_error over 0..2 h"`` evaluates the metric (:mod:`errbudget.design.metrics`)
at every point of the Cartesian product of the values (row order: last key fastest).

Points that differ only in source magnitudes (``sources.<name>.value``) are
scalings of one propagation, and every plant point is propagated once
(:mod:`errbudget.design.sweep_evaluation`). The grid is cut into chunks of
contiguous points (:func:`chunk_bounds`) that run in this process, on an embedded
Dask ``LocalCluster`` or on an existing Dask cluster
(:mod:`errbudget.engine.execution`) and come back in grid order, the same
bytes wherever they ran; :mod:`errbudget.render.sweep_file` streams them to a
CSV file and resumes an interrupted one.
"""

from __future__ import annotations

import hashlib
import itertools
import pickle
import time
from dataclasses import dataclass, replace

from .. import units
from ..engine.execution import Plan, ordered_map, plan
from ..errors import InputError
from ..model.keys import Vary, display, parse_vary, with_values  # noqa: F401 (parse_vary: the sweep's API)
from ..model.parameters import Model
from ..plant.kinematics import position_radii
from ..plant.mechanisation import POSITION_OUTPUTS
from .cost import sweep_seconds
from .metrics import DEFAULT_STEP, Metric, MetricValue, output_index, distinct_names, parse_metric
from .sweep_evaluation import SweepJob, evaluate_chunk, is_magnitude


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
    radii : dict or None
        Metres per radian of each position output (:func:`errbudget.plant.kinematics.position_radii`:
        R_M north and R_N east on the WGS84 ellipsoid); None: ``radius`` for each.
    point_radii : tuple of dict or None
        The same at each point, when an ``earth.*`` key is swept (radius, latitude, ellipticity).
    """

    model: str
    varies: tuple[Vary, ...]
    metrics: tuple[Metric, ...]
    points: tuple[tuple[float, ...], ...]
    values: tuple[tuple[MetricValue, ...], ...]
    radius: float
    radii: dict | None = None
    point_radii: tuple | None = None

    def _radius(self, k: int, output: str) -> float:
        """Metres per radian of ``output`` at grid point ``k`` of this result, m."""
        radii = self.point_radii[k] if self.point_radii is not None else self.radii
        return float((radii or {}).get(output, self.radius))

    def rows(self) -> list[dict]:
        """Rows with ``snake_case [unit]`` headers; parameters in their display units."""

        out = []
        for k, (point, vals) in enumerate(zip(self.points, self.values)):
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
                    row[f"{m.name}_position [m]"] = mv.value * self._radius(k, m.output)
                if m.kind == "peak":
                    row[f"{m.name}_time [s]"] = mv.time
            out.append(row)
        return out

    def frame(self):
        """The sweep as a :class:`pandas.DataFrame`."""
        import pandas as pd

        return pd.DataFrame(self.rows())


def grid(varies) -> list[tuple[float, ...]]:
    """The Cartesian product of the values (last key varying fastest)."""
    return list(itertools.product(*(v.values for v in varies)))


def point_model(model: Model, varies, point) -> Model:
    """``model`` with every swept parameter set to its value at ``point`` (validated)."""
    return with_values(model, [(v.key, x) for v, x in zip(varies, point)])


#: Grid points per piece of work: about this many pieces per sweep (progress and streaming granularity),
#: between 1 and :data:`MAX_CHUNK_POINTS` points each. A function of the grid only, never of the workers.
TARGET_CHUNKS = 128
MAX_CHUNK_POINTS = 2048


def chunk_bounds(size: int, start: int = 0) -> list[tuple[int, int]]:
    """The pieces ``[a, b)`` of grid indices ``start … size - 1`` (boundaries depend on ``size`` only).

    Examples
    --------
    >>> chunk_bounds(300)[:2], len(chunk_bounds(300))
    ([(0, 3), (3, 6)], 100)
    >>> chunk_bounds(300, start=4)[:2]
    [(4, 6), (6, 9)]
    """
    per = max(1, min(MAX_CHUNK_POINTS, -(-size // TARGET_CHUNKS)))
    edges = range(0, size, per)
    return [(max(a, start), min(a + per, size)) for a in edges if a + per > start]


def prepare(model: Model, varies, metrics, *, step: float | None = None) -> SweepJob:
    """Parse and check a sweep before any work, and return the job its chunks share.

    Every plant point (the values of the swept keys other than source
    magnitudes) and every swept magnitude is validated here, so a grid
    that contains an invalid point fails before any output is written.

    Raises
    ------
    InputError
        For a bad key, value or metric, or a grid point where the model is invalid.
    """

    varies = tuple(parse_vary(model, v) if isinstance(v, str) else v for v in varies)
    metrics = distinct_names(tuple(parse_metric(m) if isinstance(m, str) else m for m in metrics))
    if not varies:
        raise InputError("expected at least one --vary KEY=V1,V2,...", field="vary")
    if not metrics:
        raise InputError("expected at least one metric", field="metric")
    keys = [v.key.key for v in varies]
    if len(set(keys)) != len(keys):
        raise InputError(f"each parameter may be varied once, found {keys}", field="vary")
    for m in metrics:
        output_index(model, m.output)
    step = DEFAULT_STEP if step is None else float(step)
    plant = [v for v in varies if not is_magnitude(v, model)]
    magnitudes = [v for v in varies if is_magnitude(v, model)]
    for p in itertools.product(*(v.values for v in plant)):  # fail early, before any work
        point_model(model, plant, p)
    for v in magnitudes:
        for x in v.values:
            point_model(model, (v,), (x,))
    token = hashlib.sha256(pickle.dumps((model, varies, metrics, step))).hexdigest()
    return SweepJob(model=model, varies=varies, metrics=metrics, step=step, token=token)


def sweep_chunks(job: SweepJob, *, plan: Plan | None = None, start: int = 0):
    """Yield ``((a, b), values)`` for the chunks of grid indices ``[start, size)``, in grid order.

    ``values[i]`` holds the metric values of grid point ``a + i``. The chunks
    run where ``plan`` says (:func:`errbudget.engine.execution.plan`; default serial).
    """

    bounds = chunk_bounds(job.size, start)
    yield from zip(bounds, ordered_map(evaluate_chunk, job, bounds, plan=plan or Plan()))


def result_of(job: SweepJob, first: int, values) -> SweepResult:
    """The points ``first … first + len(values) - 1`` of ``job`` as a :class:`SweepResult`."""
    points = tuple(job.point(i) for i in range(first, first + len(values)))
    point_radii = None
    if any(v.key.section == "earth" for v in job.varies):   # the radii of each point's own Earth and latitude
        point_radii = tuple(position_radii(with_values(job.model, [(v.key, x) for v, x in zip(job.varies, p)],
                                                       check=False)) for p in points)
    return SweepResult(model=job.model.name, varies=job.varies, metrics=job.metrics, points=points,
                       values=tuple(values), radius=job.model.earth.radius, radii=position_radii(job.model),
                       point_radii=point_radii)


def run_sweep(model: Model, varies, metrics, *, workers: int | None = None, step: float | None = None,
              scheduler: str | None = None, plan: Plan | None = None, progress=None) -> SweepResult:
    """Evaluate ``metrics`` at every point of the grid of ``varies``.

    Parameters
    ----------
    model : Model
    varies : sequence of Vary or str
        Swept parameters (strings are parsed with :func:`parse_vary`).
    metrics : sequence of Metric or str
        Metrics (strings are parsed with :func:`errbudget.design.metrics.parse_metric`).
    workers : int, optional
        Worker processes of a local Dask cluster; 1 runs in this process. Default:
        the machine's cores when the work estimate (:func:`errbudget.design.cost.sweep_work`)
        is above :data:`errbudget.engine.execution.LOCAL_CLUSTER_MIN_SECONDS`, else 1.
    step : float, optional
        Grid step of peak searches, s (default :data:`errbudget.design.metrics.DEFAULT_STEP`).
    scheduler : str, optional
        Address of an existing Dask scheduler (default: ``DASK_SCHEDULER_ADDRESS`` if set).
    plan : Plan, optional
        Where to run, overriding ``workers`` and ``scheduler``.
    progress : callable, optional
        ``progress(done, total)`` in grid points.

    Returns
    -------
    SweepResult
        The same values, bit for bit, wherever it ran.

    Raises
    ------
    InputError
        For a bad key, value or metric, or a grid point where the model is invalid.
    """
    job = prepare(model, varies, metrics, step=step)
    if plan is None:
        plan = plan_for(job, workers=workers, scheduler=scheduler)
    values = []
    for (a, b), chunk in sweep_chunks(job, plan=plan):
        values.extend(chunk)
        if progress is not None:
            progress(b, job.size)
    return result_of(job, 0, values)


def plan_for(job: SweepJob, *, workers: int | None = None, scheduler: str | None = None) -> Plan:
    """Where ``job`` runs by default: from its work estimate (:func:`errbudget.design.cost.sweep_seconds`)
    and its pieces (:func:`chunk_bounds`: a one-point sweep, however long, runs in this process)."""

    return plan(seconds=sweep_seconds(job), scheduler=scheduler, workers=workers,
                pieces=len(chunk_bounds(job.size)))


#: One-core seconds, measured, above which the embedded local cluster pays off for a sweep. Its start-up and
#: shut-down cost 3.5 s and a task 14 ms on the 2-core development machine (at load 6,
#: ``benchmarks/bench_dask_overhead.py``), two workers gave 1.39x one (docs/sweep.md), and a 576-point sweep
#: of 8.1 s one-core work took 14 s in one process against 35 s on two local workers at load 6: well above
#: the breakeven of an idle machine (about 12 s), so that a small study is never slower on Dask.
CLUSTER_PAYS_SECONDS = 30.0


def measured_plan(job: SweepJob, *, workers: int | None = None, scheduler: str | None = None,
                  clock=time.process_time) -> tuple[Plan, str | None]:
    """:func:`plan_for`, and with ``workers`` left to choose (no scheduler named): when the estimate would
    start a local cluster, the first two grid points are timed in this process (their plant responses are
    cached, so the serial run reuses them; the second, warm, is the one counted) and the estimate scaled by
    measured over estimated; below :data:`CLUSTER_PAYS_SECONDS` the sweep runs here.

    Returns
    -------
    Plan, str or None
        Where it runs, and a one-line reason when the measurement decided (for stderr).
    """
    chosen = plan_for(job, workers=workers, scheduler=scheduler)
    if workers is not None or chosen.mode != "local":
        return chosen, None
    estimate = sweep_seconds(job)
    first = prepare(job.model, [replace(v, values=v.values[:1]) for v in job.varies], job.metrics, step=job.step)
    k = min(1, job.size - 1)
    if k:
        evaluate_chunk(job, (0, 1))                  # warm-up (and cached for the run)
    t0 = clock()
    evaluate_chunk(job, (k, k + 1))
    one = max(clock() - t0, 1e-6)
    seconds = estimate * one / max(sweep_seconds(first), 1e-9)
    decided = chosen if seconds > CLUSTER_PAYS_SECONDS else Plan("serial")
    where = "in this process" if decided.mode == "serial" else f"on a local cluster of {decided.workers} workers"
    return decided, (f"one grid point took {one * 1e3:.0f} ms here: about {seconds:.1f} s for {job.size} in one "
                     f"process ({'below' if decided.mode == 'serial' else 'above'} the "
                     f"{CLUSTER_PAYS_SECONDS:g} s a local cluster needs to pay off), so {where}")
