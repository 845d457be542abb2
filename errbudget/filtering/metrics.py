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
    from ..analysis.metrics import MetricValue, peak_grid
    from .run import run_filter

    if not model_fixes(model):
        raise InputError(f"a filtered metric needs [[fixes]] in the model, found none in {model.name!r}",
                         field="metric")
    if metric.kind == "peak":   # the sawtooth is smooth between fixes: PEAK_POINTS per interval (and each fix's edge)
        from .interval import PEAK_POINTS

        shortest = min(f.interval for f in model_fixes(model))
        times = peak_grid(metric.start, metric.stop, max(step, shortest / PEAK_POINTS))
    else:
        times = np.array([metric.start])
    result = run_filter(model, times, fixes=model_fixes(model))
    o = result.output_index(metric.output)
    keep = (result.times >= metric.start) & (result.times <= metric.stop)
    values = np.where(keep, result.total_rms[:, o], -np.inf)
    k = int(np.argmax(values))
    return MetricValue(float(values[k]), float(result.times[k]))
