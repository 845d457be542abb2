"""Filtered metrics: the filter as a sweep and allocation target.

:func:`evaluate_filtered` is what :func:`errbudget.analysis.metrics.evaluate` calls for a metric
  written ``"filtered OUTPUT @ TIME"`` or ``"filtered peak OUTPUT over T0..T1"``: the actual RMS of the
  optimal filter with the model's ``[[fixes]]`` (at a fix time, the larger value, just before the fix;
  a peak on a grid of :data:`errbudget.filtering.interval.PEAK_POINTS` points per fix interval, no
  refinement).
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..model.fixes import model_fixes

def filtered_grid(metric, fixes, *, step: float) -> np.ndarray:
    """The output times a filtered metric runs the filter on, s: for a peak, its search grid with
    :data:`errbudget.filtering.interval.PEAK_POINTS` points a fix interval but no closer than ``step``
    (the sawtooth is smooth between fixes; each fix's edge is in the records); else its one time."""
    from ..analysis.metrics import peak_grid
    from .interval import PEAK_POINTS

    if metric.kind != "peak":
        return np.array([metric.start])
    return peak_grid(metric.start, metric.stop, max(step, min(f.interval for f in fixes) / PEAK_POINTS))


def evaluate_filtered(model, metric, *, step: float):
    """The value of a filtered metric: actual RMS of ``metric.output`` with the model's fixes, rad.

    Returns
    -------
    errbudget.analysis.metrics.MetricValue

    Raises
    ------
    InputError
        If the model has no ``[[fixes]]``.
    """
    from ..analysis.metrics import MetricValue
    from .run import run_filter

    if not model_fixes(model):
        raise InputError(f"a filtered metric needs [[fixes]] in the model, found none in {model.name!r}",
                         field="metric")
    result = run_filter(model, filtered_grid(metric, model_fixes(model), step=step), fixes=model_fixes(model))
    o = result.output_index(metric.output)
    keep = (result.times >= metric.start) & (result.times <= metric.stop)
    values = np.where(keep, result.total_rms[:, o], -np.inf)
    k = int(np.argmax(values))
    return MetricValue(float(values[k]), float(result.times[k]))
