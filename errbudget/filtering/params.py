"""The filter as a sweep and allocation target: ``fixes.interval`` / ``fixes.sd`` keys and filtered metrics.

Hooks only; the sweep's execution is unchanged:

* :func:`fix_key`, :func:`fix_value`, :func:`parse_fix_value`, :func:`with_fix_value` — what
  :mod:`errbudget.model.keys` calls for the keys ``fixes.interval``, ``fixes.sd`` (the model's only
  ``[[fixes]]`` entry) and ``fixes[i].interval``, ``fixes[i].sd``. A fix whose start was one interval
  keeps starting one interval after t = 0 when the interval changes.
* :func:`evaluate_filtered` — what :func:`errbudget.analysis.metrics.evaluate` calls for a metric
  written ``"filtered OUTPUT @ TIME"`` or ``"filtered peak OUTPUT over T0..T1"``: the actual RMS of the
  optimal filter with the model's ``[[fixes]]`` (at a fix time, the larger value, just before the fix;
  a peak on a grid of :data:`errbudget.filtering.interval.PEAK_POINTS` points per fix interval, no
  refinement).
"""

from __future__ import annotations

import re
from dataclasses import replace

import numpy as np

from .. import units
from ..errors import InputError
from ..model.schema import check_value
from .fixes import FIX_KEYS, SD_ANGLE, SD_LENGTH, model_fixes

_KEY = re.compile(r"^fixes(?:\[(?P<index>\d+)\])?\.(?P<field>interval|sd)$")


def fix_key(model, text: str):
    """The :class:`errbudget.model.keys.ParamKey` of ``fixes[.i].interval|sd`` (``name`` = the index).

    Raises
    ------
    InputError
        If the model has no such fix, or several fixes and no index.
    """
    from ..model.keys import ParamKey

    m = _KEY.match(text)
    fixes = model_fixes(model)
    if m is None:
        raise InputError("expected fixes.interval, fixes.sd, fixes[i].interval or fixes[i].sd", field=text)
    if not fixes:
        raise InputError(f"model {model.name!r} has no [[fixes]]", field=text)
    if m["index"] is None and len(fixes) > 1:
        raise InputError(f"the model has {len(fixes)} [[fixes]]; name one, e.g. fixes[0].{m['field']}", field=text)
    i = int(m["index"] or 0)
    if i >= len(fixes):
        raise InputError(f"expected an index below {len(fixes)}, found {i}", field=text)
    fix = fixes[i]
    if m["field"] == "interval":
        return ParamKey(text, "fixes", str(i), "interval", ("s",), "s", 1.0)
    return ParamKey(text, "fixes", str(i), "sd", ("m",) if fix.sd_is_length else ("rad",), fix.sd_unit,
                    fix.sd_scale)


def fix_keys(model) -> tuple[str, ...]:
    """The fix keys of ``model`` (for the list of parameters)."""
    fixes = model_fixes(model)
    if len(fixes) == 1:
        return ("fixes.interval", "fixes.sd")
    return tuple(f"fixes[{i}].{f}" for i in range(len(fixes)) for f in ("interval", "sd"))


def fix_value(model, pk) -> float:
    """The parameter's current SI value."""
    return float(getattr(model_fixes(model)[int(pk.name)], pk.field))


def _check(pk, value: float, found=None) -> None:
    if pk.field == "interval":
        check_value(FIX_KEYS["interval"], value, pk.key, found=found)
    else:
        check_value(SD_LENGTH if pk.si_units == ("m",) else SD_ANGLE, value, pk.key, found=found)


def parse_fix_value(model, pk, text) -> float:
    """A value for ``pk`` (``"45 min"``, ``"30 m"``) → SI, checked against the fix's ranges."""
    raw = text.strip() if isinstance(text, str) else text
    value = units.parse(raw, pk.si_units, field=pk.key)[0]
    _check(pk, value, found=raw)
    return value


def with_fix_value(model, pk, value: float, *, check: bool = True):
    """A copy of ``model`` with the fix parameter set to ``value`` (SI)."""
    if check:
        _check(pk, value)
    fixes = list(model_fixes(model))
    i = int(pk.name)
    fix = fixes[i]
    if pk.field == "interval":
        start = value if fix.start == fix.interval else fix.start
        fixes[i] = replace(fix, interval=value, start=start)
    else:
        fixes[i] = replace(fix, sd=value)
    return replace(model, extra={**model.extra, "fixes": tuple(fixes)})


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
