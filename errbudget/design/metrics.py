"""Scalar figures of merit of a budget: ``nav_error @ 1 h`` and ``peak nav_error over 0..2 h``.

A metric reduces a model to one number, the total RMS (root-sum-square over
the sources, as in :attr:`errbudget.engine.budget.BudgetResult.total_rms`) of one
output, rad, either at one time or at its maximum over a window. Sweeps and the
report's tables are built from them.

For a three-axis model, ``horizontal CEP50 @ 1 h``, ``horizontal CEP95 @ 4 h``,
``horizontal 2DRMS @ 4 h`` and ``peak horizontal CEP50 over 0..8 h`` are the
statistic of the joint north/east position error, m, exact from the 2×2
covariance summed over the sources (:mod:`errbudget.engine.horizontal`), the
same value as the requirement ``horizontal CEP50 <= … @ …``
(:mod:`errbudget.model.requirements`). :attr:`Metric.unit` says which.

Peaks
-----
The maximum over ``[t0, t1]`` is found by :mod:`errbudget.engine.peaks` (a dense grid, then a bounded
search around every local maximum), the one search of the sweep metrics and of the window requirements
(``nav_error <= 2 nmi over 0..24 h``); its names are re-exported here, where callers have found them.
"""

from __future__ import annotations

import re
from collections import Counter
from dataclasses import dataclass, replace

import numpy as np

from .. import units
from ..engine.budget import run_budget
from ..engine.horizontal import horizontal_values
from ..engine.peaks import (  # noqa: F401  (the peak search's names, re-exported here)
    CANDIDATE_BAND,
    DEFAULT_STEP,
    MAX_CANDIDATES,
    TIE,
    MetricValue,
    WindowPeaks,
    output_index,
    peak_grid,
    refine_peak,
    states_at,
    window_peaks,
)
from ..errors import InputError
from ..filtering.interval import PEAK_POINTS
from ..filtering.run import run_filter
from ..model.fixes import model_fixes
from ..model.requirements import statistic_of as requirement_statistic
from ..model.requirements import parse_window
from ..model.times import time_label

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
        (:func:`errbudget.design.metrics.evaluate_filtered`) instead of the free-inertial budget.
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

    try:
        return requirement_statistic(output, statistic, f" in {text!r}", field)
    except InputError as exc:
        raise InputError(exc.message.replace("'OUTPUT <= VALUE @ TIME'", "'OUTPUT @ TIME'"), field=field) from None




def peak(model, output: str, start: float, stop: float, *, step: float = DEFAULT_STEP,
         statistic: str = "rms", per_time: bool = False) -> MetricValue:
    """Maximum over ``[start, stop]`` of the total RMS of ``output``, rad, and when it occurs, s.

    With ``output="horizontal"`` and ``statistic`` ``"CEP50"``, ``"CEP95"`` or
    ``"2DRMS"``: the maximum of that horizontal statistic, m.

    Parameters
    ----------
    model : Model
        Any model :func:`errbudget.engine.budget.run_budget` accepts.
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


def evaluate(model, metric: Metric, *, step: float = DEFAULT_STEP) -> MetricValue:
    """The value of ``metric`` for ``model`` (total RMS, rad; a horizontal statistic, m)."""
    o = output_index(model, metric.output)
    if metric.filtered:
        return evaluate_filtered(model, metric, step=step)
    if metric.kind == "peak":
        return peak(model, metric.output, metric.start, metric.stop, step=step, statistic=metric.statistic)
    if metric.output == "horizontal":
        budget = run_budget(model, [metric.start])
        return MetricValue(float(horizontal_values(model, budget, metric.statistic)[0]), metric.start)
    value = run_budget(model, [metric.start]).total_rms[0, o]
    return MetricValue(float(value), metric.start)


def window_mean(model, output: str, start: float, stop: float, *, points: int = 4001) -> float:
    """Time average of the total RMS of ``output`` over ``[start, stop]``, rad (Simpson's rule on the engine grid)."""
    from scipy.integrate import simpson

    if output == "horizontal":
        raise InputError("expected a single output for a window mean, found 'horizontal'", field="metric")
    o = output_index(model, output)
    t = np.linspace(start, stop, points)
    y = run_budget(model, t).total_rms[:, o]
    return float(simpson(y, x=t) / (stop - start))


# -- filtered metrics: the filter as a sweep and allocation target -------------------------------------
# evaluate() calls evaluate_filtered for a metric written "filtered OUTPUT @ TIME" or
# "filtered peak OUTPUT over T0..T1": the actual RMS of the optimal filter with the model's [[fixes]]
# (at a fix time, the larger value, just before the fix; a peak on a grid of
# errbudget.filtering.interval.PEAK_POINTS points per fix interval, no refinement).

def filtered_grid(metric, fixes, *, step: float) -> np.ndarray:
    """The output times a filtered metric runs the filter on, s: for a peak, its search grid with
    :data:`errbudget.filtering.interval.PEAK_POINTS` points a fix interval but no closer than ``step``
    (the sawtooth is smooth between fixes; each fix's edge is in the records); else its one time."""
    if metric.kind != "peak":
        return np.array([metric.start])
    return peak_grid(metric.start, metric.stop, max(step, min(f.interval for f in fixes) / PEAK_POINTS))


def evaluate_filtered(model, metric, *, step: float):
    """The value of a filtered metric: actual RMS of ``metric.output`` with the model's fixes, rad.

    Returns
    -------
    errbudget.design.metrics.MetricValue

    Raises
    ------
    InputError
        If the model has no ``[[fixes]]``.
    """
    if not model_fixes(model):
        raise InputError(f"a filtered metric needs [[fixes]] in the model, found none in {model.name!r}",
                         field="metric")
    result = run_filter(model, filtered_grid(metric, model_fixes(model), step=step), fixes=model_fixes(model),
                        total_only=True)
    o = result.output_index(metric.output)
    keep = (result.times >= metric.start) & (result.times <= metric.stop)
    values = np.where(keep, result.total_rms[:, o], -np.inf)
    k = int(np.argmax(values))
    return MetricValue(float(values[k]), float(result.times[k]))
